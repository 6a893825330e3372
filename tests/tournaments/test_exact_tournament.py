"""Road scenarios with the exact meta-game (issue 6): the tables, the agreement, the identity.

A road scenario's meta-game is estimated by rollouts by default; ``metagame="exact"``
computes it on the MDP of :mod:`nature_game.exact`. These tests play small tournaments both
ways on road R3 and check what a researcher relies on: the exact table is the model's, it
agrees with the estimate within its standard errors, the two are different tournaments (the
fingerprint, the manifest, a refused resume), old manifests still read, the report says which,
and a game too big to enumerate is refused before anything is written.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import scenarios
from analysis.reports.reproduce import write_report
from analysis.tournaments.run import run_tournament
from analysis.tournaments.spec import GameSource, Tournament, exact_game
from analysis.tournaments.store import ResultsDirectoryError, load_tournament
from nature_game import Road, Rules, exact
from nature_game.base.errors import ParameterError
from nature_game.cli import main
from nature_game.exact import ModelTooLargeError
from nature_game.policies.nature import CAR_STRATEGIES, nature_policy
from nature_game.policies.policy import RandomDriver
from nature_game.policies.rollout import driver_policy

STEPS = 40


def small(metagame: str | None, kind: str = "metagame", games: int = 256) -> Tournament:
    return Tournament(
        drivers=("hedge", "expert"),
        natures=("hedge", "two_cars"),
        scenarios=(GameSource(kind, "R3", games=games, steps=STEPS, metagame=metagame),),
        iterations=30,
        seeds=1,
    )


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same small tournament on R3, exact and estimated."""
    base = tmp_path_factory.mktemp("exact_tournament")
    return {
        method: run_tournament(small(method), base / method) for method in ("exact", "estimate")
    }


def wide_road(tmp_path) -> str:
    """A road of 7 lanes: random_lane's model fits (324,660 states), two_cars's does not."""
    path = tmp_path / "wide.road"
    path.write_text(Road(np.ones((5, 7))).to_text())
    return str(path)


def test_the_exact_tournaments_games_are_the_exact_models(runs):
    result = runs["exact"]
    rules = Rules(scenarios.get("R3"))
    natures = {name: nature_policy(name) for name in CAR_STRATEGIES}
    table = pd.read_parquet(result.directory / "games.parquet")
    assert table["standard_error"].isna().all()
    game = result.games["R3"]
    assert game.standard_errors is None
    assert list(game.row_names) == ["random", "expert"]
    assert list(game.col_names) == list(CAR_STRATEGIES)
    cells = table.pivot(index="row", columns="col", values="row_payoff")
    cells = cells.loc[game.row_names, game.col_names].to_numpy()
    np.testing.assert_array_equal(cells, game.row_payoffs)
    # the random driver's row is exact.meta_game's, to the bit
    reference = exact.meta_game({"random": RandomDriver()}, natures, rules, steps=STEPS)
    np.testing.assert_array_equal(game.row_payoffs[0], reference.row_payoffs[0])
    # and the whole game is exact_game's (the expert through its action table)
    drivers = {name: driver_policy(name, seed=0) for name in ("random", "expert")}
    again = exact_game(drivers, natures, rules, steps=STEPS)
    np.testing.assert_array_equal(game.row_payoffs, again.row_payoffs)
    np.testing.assert_array_equal(game.col_payoffs, -game.row_payoffs)


def test_the_exact_game_agrees_with_the_estimate(runs):
    exact_game_, estimated = runs["exact"].games["R3"], runs["estimate"].games["R3"]
    se = estimated.standard_errors
    assert se is not None and np.all(se > 0)
    z = np.abs(exact_game_.row_payoffs - estimated.row_payoffs) / se
    assert z.max() < 4.5, z


def test_exact_and_estimate_are_different_tournaments(runs, tmp_path):
    exact_run, estimated = runs["exact"], runs["estimate"]
    assert exact_run.fingerprint != estimated.fingerprint
    manifest = json.loads((exact_run.directory / "tournament.json").read_text())
    assert manifest["version"] == 3
    assert manifest["tournament"]["scenarios"][0]["metagame"] == "exact"
    manifest = json.loads((estimated.directory / "tournament.json").read_text())
    assert manifest["tournament"]["scenarios"][0]["metagame"] == "estimate"
    before = {p: p.stat().st_mtime_ns for p in exact_run.directory.rglob("*")}
    for directory, other in ((exact_run.directory, "estimate"), (estimated.directory, "exact")):
        with pytest.raises(ResultsDirectoryError, match="another tournament"):
            run_tournament(small(other), directory, resume=True)
    assert {p: p.stat().st_mtime_ns for p in exact_run.directory.rglob("*")} == before
    assert load_tournament(exact_run.directory) == exact_run


def test_an_old_manifest_without_the_field_reads_as_estimated(runs, tmp_path):
    """Version 1 (before the field): its road games were estimated, its fingerprint holds."""
    estimated = runs["estimate"]
    old = tmp_path / "old"
    old.mkdir()
    for path in estimated.directory.glob("*.parquet"):
        (old / path.name).write_bytes(path.read_bytes())
    manifest = json.loads((estimated.directory / "tournament.json").read_text())
    manifest["version"] = 1
    for scenario in manifest["tournament"]["scenarios"]:
        del scenario["metagame"]
    (old / "tournament.json").write_text(json.dumps(manifest))
    loaded = load_tournament(old)
    assert loaded.tournament == small("estimate") == small(None)
    assert loaded.fingerprint == small("estimate").fingerprint() == estimated.fingerprint
    manifest["version"] = 4
    (old / "tournament.json").write_text(json.dumps(manifest))
    with pytest.raises(ResultsDirectoryError, match="version 4"):
        load_tournament(old)


def test_auto_is_settled_when_the_scenario_is_made(tmp_path):
    assert GameSource("metagame", "R3", metagame="auto").metagame == "exact"
    wide = wide_road(tmp_path)
    assert GameSource("metagame", wide, metagame="auto").metagame == "estimate"
    assert GameSource("env", "R3", metagame="auto").metagame == "exact"
    assert GameSource("metagame", "R3").metagame == "estimate"
    too_big = GameSource("metagame", wide, metagame="exact")  # made, and recorded as asked
    with pytest.raises(ModelTooLargeError, match=r"5,326,335 states.*max_states=2,000,000"):
        too_big.prepare(np.random.SeedSequence(0))
    with pytest.raises(ModelTooLargeError, match="two_cars"):
        Tournament(scenarios=(GameSource("metagame", "R3"), too_big)).prepare()
    with pytest.raises(ParameterError, match="metagame must be one of"):
        GameSource("metagame", "R3", metagame="exactly")
    with pytest.raises(ParameterError, match="takes no metagame"):
        GameSource("payoffs", "game.csv", metagame="exact")


def test_the_report_says_exact(runs, tmp_path):
    directory = runs["exact"].directory
    write_report(directory)
    markdown = (directory / "report.md").read_text(encoding="utf-8")
    assert (
        "| scenario 1 | R3: road R3's exact meta-game (the MDP of nature_game.exact), episodes "
        f"of {STEPS} steps (2 × 5, zero-sum) |" in markdown
    )
    assert "exact (the MDP of nature_game.exact), with no sampling error" in markdown
    assert "standard error" not in markdown
    assert "estimated from" not in markdown


def test_in_the_environment_only_the_reference_game_is_exact(tmp_path):
    """The rounds are the same episodes; NashConv is measured in the exact game."""
    played = {
        method: run_tournament(small(method, kind="env", games=16), tmp_path / method)
        for method in ("exact", "estimate")
    }
    exact_run, estimated = played["exact"], played["estimate"]
    pd.testing.assert_series_equal(exact_run.summary["value"], estimated.summary["value"])
    assert exact_run.games["R3"].standard_errors is None
    assert not np.allclose(exact_run.summary["nash_conv"], estimated.summary["nash_conv"])
    run = exact_run.tournament.scenarios[0]
    assert (run.kind, run.metagame) == ("env", "exact")


def test_exact_on_a_game_too_big_is_an_error_that_writes_nothing(tmp_path, capsys):
    wide = wide_road(tmp_path)
    out = tmp_path / "out"
    where = ["--out", str(out), "--road", wide]
    for command in (
        ["tournament", *where, "--exact"],
        ["tournament", *where, "--in-env", "--metagame", "exact"],
        ["selfplay", *where, "--driver", "hedge", "--nature", "hedge", "--exact"],
    ):
        assert main(command) == 2
        error = capsys.readouterr().err
        assert "5,326,335 states" in error and "max_states=2,000,000" in error
        assert "two_cars" in error
        assert not out.exists()
    payoffs = tmp_path / "game.csv"
    payoffs.write_text("1,0\n0,1\n")
    assert main(["tournament", "--out", str(out), "--payoffs", str(payoffs), "--exact"]) == 2
    assert "go with --road" in capsys.readouterr().err
    assert not out.exists()


def test_the_command_line_plays_the_exact_game(tmp_path, capsys):
    out = tmp_path / "cli"
    command = ["selfplay", "--out", str(out), "--road", "R3", "--steps", str(STEPS)]
    command += ["--driver", "hedge", "--nature", "hedge", "--iterations", "20", "--exact"]
    assert main(command) == 0
    capsys.readouterr()
    result = load_tournament(out)
    assert result.tournament.scenarios[0].metagame == "exact"
    assert result.games["R3"].standard_errors is None
    drivers = {name: driver_policy(name, seed=0) for name in ("random", "expert")}
    natures = {name: nature_policy(name) for name in CAR_STRATEGIES}
    rules = Rules(scenarios.get("R3"))
    reference = exact_game(drivers, natures, rules, steps=STEPS)
    np.testing.assert_array_equal(result.games["R3"].row_payoffs, reference.row_payoffs)
