"""Nature's policy files by name (issue 16): ``nature_policy("DIR/nature.npz")``.

``minimax ROAD --out DIR`` writes the worst-case nature as ``DIR/nature.npz``, "loadable
wherever a learned policy file goes"; but ``--nature DIR/nature.npz`` was an unknown nature
name, while ``--driver DIR/driver.npz`` loaded the driver.
"""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest
from support import z_bound

import scenarios
from analysis.tournaments.spec import GameSource, Tournament
from nature_game import ParameterError, Rules, nature_policy
from nature_game.cli import main
from nature_game.policies.episodes import Episodes
from nature_game.policies.nature import strategy_set
from nature_game.policies.tabular import PolicyFileError, StateSpace, TabularPolicy

GAMMA = 0.9


@pytest.fixture(scope="module")
def minimax_out(tmp_path_factory):
    """``minimax NARROW --budget 0.5 --out DIR``: the directory and the JSON it printed."""
    out = tmp_path_factory.mktemp("minimax")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["minimax", "NARROW", "--budget", "0.5", "--out", str(out)]) == 0
    return out, json.loads(printed.getvalue())


def test_the_worst_case_nature_loads_by_its_file_name_and_plays_its_value(minimax_out, capsys):
    """Guards ``nature_policy(PATH.npz)``: the minimax pair, in the engine, plays the value.

    3,000 games of 150 steps (gamma^150 < 2e-7) of the minimax driver against the nature
    loaded by its file name; the mean normalised discounted return is within ``z_bound(1)``
    standard errors (and the residual) of the minimax value.
    """
    tmp_path, printed = minimax_out
    driver_file, nature_file = tmp_path / "driver.npz", tmp_path / "nature.npz"
    exploit = ["exploit", "NARROW", "--driver", str(driver_file), "--budget", "0.5"]
    assert main(exploit) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["value_best_response"] == pytest.approx(
        printed["value"], abs=printed["residual"] + found["residual"]
    )
    rules = Rules(scenarios.get("NARROW"))
    nature = nature_policy(str(nature_file), seed=1)
    episodes = Episodes(rules, nature, TabularPolicy.load(driver_file), games=3000, seed=5)
    total, discount = np.zeros(3000), 1.0
    for turn in episodes.play(150):
        total += discount * turn.step.reward
        discount *= GAMMA
    sample = (1 - GAMMA) * total
    error = sample.std(ddof=1) / np.sqrt(len(sample))
    assert abs(sample.mean() - printed["value"]) < z_bound(1) * error + printed["residual"]
    # and on the command line, wherever a nature goes
    play = ["play", "NARROW", "--nature", str(nature_file), "--driver", str(driver_file)]
    assert main([*play, "--steps", "5"]) == 0
    capsys.readouterr()


def test_a_file_that_is_no_nature_table_is_refused_naming_it(tmp_path):
    """Guards the refusals: a driver's file and a corrupt file, each in one line naming it."""
    space = StateSpace.of(Rules(scenarios.get("R1")))
    driver = TabularPolicy.uniform(space).save(tmp_path / "driver.npz")
    corrupt = tmp_path / "nature.npz"
    corrupt.write_bytes(b"PK\x03\x04 not really a zip")
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, header=np.array(json.dumps({"kind": "something_else"})))
    for path, words in [
        (driver, "a driver's policy file, not a nature's"),
        (corrupt, "a damaged or truncated numpy file"),
        (foreign, "no reader of kind 'something_else'"),
        (tmp_path / "missing.npz", "no such nature policy file"),
    ]:
        with pytest.raises(PolicyFileError) as caught:
            nature_policy(str(path))
        message = str(caught.value)
        assert message.startswith(str(path)) and words in message and "\n" not in message


def test_a_nature_file_is_a_strategy_of_a_nature_learner_and_a_tournament_column(minimax_out):
    """Guards ``--nature-cars PATH.npz`` and a tournament's nature entrant ``PATH.npz``."""
    nature_file = str(minimax_out[0] / "nature.npz")
    makers = strategy_set(["random_lane", nature_file])
    assert list(makers) == ["random_lane", nature_file]
    assert type(makers[nature_file]()).__name__ == "TableNature"
    with pytest.raises(ParameterError, match="plays with the terrain as given"):
        strategy_set([nature_file], ["fixed", "pothole"])
    tournament = Tournament(
        drivers=("hedge", "expert"),
        natures=("hedge", nature_file),
        scenarios=(GameSource("metagame", "NARROW", games=8, steps=10),),
        iterations=5,
        seeds=1,
    )
    assert tournament.nature_policies() == (nature_file,)
    (ready,) = tournament.prepare()
    assert ready.game.col_names[-1] == nature_file
