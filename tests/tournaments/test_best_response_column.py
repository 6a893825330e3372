"""Nature's exact best response as a tournament entrant on a road, beside learners (issue 15).

It was refused as a column ("answers one driver"): a road scenario made one nature object
per entrant, bound without a driver. Now its column is, in each driver's row, its answer to
that driver: on an exact meta-game, the exact best-response values.
"""

from __future__ import annotations

import pandas as pd
import pytest

from analysis.tournaments.spec import GameSource, Tournament
from nature_game import exact
from nature_game.cli import main
from nature_game.policies.rollout import driver_policy

RESPONSE = "nature_game.exact:BestResponseNature"
STEPS = 30


def test_the_best_response_column_answers_each_fixed_driver_exactly(tmp_path, capsys):
    """Guards the per-row answers of the exact game: each row's value is its own response's."""
    out = tmp_path / "run"
    command = ["tournament", "--out", str(out), "--road", "R3", "--exact", "--no-progress"]
    command += ["--drivers", "hedge,expert,random", "--natures", f"{RESPONSE},hedge"]
    assert main([*command, "--steps", str(STEPS), "--iterations", "10", "--seeds", "1"]) == 0
    capsys.readouterr()
    summary = pd.read_parquet(out / "summary.parquet").set_index(["driver", "nature"])
    rules = GameSource("metagame", "R3").rules()
    for name in ("expert", "random"):
        driver = driver_policy(name, seed=0)
        response = exact.best_response_nature(rules, driver_policy(name, seed=0))
        truth = exact.meta_game({name: driver}, {"response": response}, rules, steps=STEPS)
        value = summary.loc[(name, RESPONSE), "value"]
        assert value == pytest.approx(truth.row_payoffs[0, 0], abs=1e-12)
    # harsher than every car strategy against the driver it answers
    (ready,) = Tournament(
        drivers=("expert",),
        natures=(RESPONSE,),
        scenarios=(GameSource("metagame", "R3", steps=STEPS, metagame="exact"),),
        iterations=5,
        seeds=1,
    ).prepare()
    row = ready.game.row_payoffs[ready.game.row_names.index("expert")]
    assert row[-1] <= row[:-1].min()


def test_best_response_names_the_learner_in_a_tournament():
    """The learner's name wins (docs/tournaments.md): the nature is spelled by its class."""
    tournament = Tournament(
        drivers=("hedge",),
        natures=("best_response", RESPONSE),
        scenarios=(GameSource("metagame", "R1", games=4, steps=5),),
    )
    assert tournament.nature_policies() == (RESPONSE,)
