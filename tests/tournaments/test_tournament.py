"""Tournaments: entrants, seeds, vectorised units, the results directory, the three engines."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support import start_as_a_terminal_would

import scenarios
from agents import learner
from analysis.equilibrium import nash_conv
from analysis.selfplay import Match, play_matches, self_play
from analysis.tournaments.leaderboard import leaderboard, payoff_table
from analysis.tournaments.run import SchedulerError, run_tasks, run_tournament
from analysis.tournaments.spec import (
    GameSource,
    Tournament,
    parse_entrant,
    parse_entrants,
    play_unit,
)
from analysis.tournaments.store import ResultsDirectoryError, load_tournament
from nature_game.base.errors import ParameterError, UnknownNameError
from nature_game.base.matrix_game import MatrixGame
from nature_game.game.rules import Rules
from nature_game.policies.metagame import estimate, sample_rounds
from nature_game.policies.nature import nature_policy
from nature_game.policies.rollout import driver_policy

A = np.random.default_rng(86).random((8, 6))


@pytest.fixture
def payoffs(tmp_path) -> Path:
    path = tmp_path / "g86.csv"
    np.savetxt(path, A, delimiter=",")
    return path


def small(payoffs: Path, **changes) -> Tournament:
    settings = dict(
        drivers=("hedge", "regret_matching", "exp3"),
        natures=("hedge", "fictitious_play", "col_2"),
        scenarios=(GameSource("payoffs", str(payoffs)),),
        iterations=200,
        seeds=2,
        batch=4,
        log_every=50,
    )
    settings.update(changes)
    return Tournament(**settings)


def snapshot(directory: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(directory)): p.read_bytes() for p in directory.rglob("*") if p.is_file()
    }


# -- entrants ---------------------------------------------------------------------------------


def test_entrants_are_parsed_with_their_hyperparameters():
    assert parse_entrants("hedge, hedge(eta=0.1), fixed(strategy=[0.5, 0.5]),exp3") == [
        "hedge",
        "hedge(eta=0.1)",
        "fixed(strategy=[0.5, 0.5])",
        "exp3",
    ]
    entrant = parse_entrant("hedge(eta=0.1)")
    assert (entrant.label, entrant.name, dict(entrant.params)) == (
        "hedge(eta=0.1)",
        "hedge",
        {"eta": 0.1},
    )
    made = entrant.make(["a", "b"], "driver")
    assert made.get_params()["eta"] == 0.1


def test_an_entrant_that_names_a_strategy_plays_it_every_round():
    game = MatrixGame.zero_sum(A)
    fixed = parse_entrant("col_2").make(game.col_names, "nature")
    fixed.reset(6)
    np.testing.assert_array_equal(fixed.strategy(), np.eye(6)[2])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("hedge(eta=)", "cannot read its parameters"),
        ("hedge(0.1)", "key=value"),
        ("hedge(eta=x)", "must be a Python literal"),
        ("hedge eta", "write a learner as name or name"),
    ],
)
def test_malformed_entrants_are_refused(text, message):
    with pytest.raises(ParameterError, match=message):
        parse_entrant(text)


def test_an_unbalanced_list_of_entrants_is_refused():
    with pytest.raises(ParameterError, match="cannot read the entrants"):
        parse_entrants("hedge(eta=0.1,exp3")


def test_an_unknown_entrant_lists_the_learners_and_the_strategies(payoffs):
    with pytest.raises(UnknownNameError, match=r"hedgehog.*regret_matching.*col_5"):
        small(payoffs, natures=("hedgehog",)).prepare()
    with pytest.raises(ParameterError, match="takes eta, seed; not gamma"):
        small(payoffs, drivers=("hedge(gamma=1)",)).prepare()
    with pytest.raises(ParameterError, match="more than once"):
        small(payoffs, drivers=("hedge", "hedge"))


# -- seeds, the plan, and a unit against single matches ----------------------------------------


def test_match_seeds_are_the_master_seeds_spawn_tree(payoffs):
    tournament = small(payoffs, seed=7)
    plan = tournament.plan()
    assert len(plan) == 2 * 3 * 3 and plan["match"].tolist() == list(range(18))
    children = np.random.SeedSequence(7).spawn(2)[0].spawn(18)
    for match in (0, 5, 17):
        np.testing.assert_array_equal(
            tournament.match_seed(match).generate_state(4), children[match].generate_state(4)
        )
    units = tournament.units()
    assert [u.matches for u in units][:2] == [(0, 1, 2, 3), (4, 5, 6, 7)]
    assert sum(len(u.matches) for u in units) == 18


def test_a_unit_plays_each_match_as_self_play_would(payoffs):
    tournament = small(payoffs)
    (ready,) = tournament.prepare()
    unit = tournament.units()[1]
    frames = play_unit(tournament, ready, unit)
    plan = tournament.plan().set_index("match")
    for match in unit.matches:
        row = plan.loc[match]
        nature = parse_entrant(row["nature"]).make(ready.game.col_names, "nature")
        alone = self_play(
            ready.game,
            learner(row["driver"]),
            nature,
            iterations=200,
            seed=tournament.match_seed(match),
            log_every=50,
        )
        summary = frames["summary"].set_index("match").loc[match]
        assert summary["value"] == pytest.approx(alone.mean_value, abs=1e-12)
        assert summary["nash_conv"] == pytest.approx(alone.log["nash_conv"].iloc[-1], abs=1e-12)
        assert summary["driver_regret"] == pytest.approx(
            alone.log["driver_regret"].iloc[-1], abs=1e-12
        )
        # NashConv cross-checked against analysis.equilibrium on the logged average strategies
        mine = frames["strategies"][
            (frames["strategies"]["match"] == match) & (frames["strategies"]["t"] == 200)
        ]
        x = mine[mine["player"] == "driver"]["average"].to_numpy()
        y = mine[mine["player"] == "nature"]["average"].to_numpy()
        assert nash_conv(ready.game, x, y).nash_conv == pytest.approx(
            summary["nash_conv"], abs=1e-12
        )


def test_fixed_pure_strategies_give_the_known_value_and_regrets(payoffs):
    tournament = small(payoffs, drivers=("row_3",), natures=("col_1", "col_4"), seeds=1)
    (ready,) = tournament.prepare()
    frames = play_unit(tournament, ready, tournament.units()[0])
    summary = frames["summary"]
    np.testing.assert_allclose(summary["value"], [A[3, 1], A[3, 4]], atol=1e-12)
    np.testing.assert_allclose(
        summary["driver_regret"], [A[:, 1].max() - A[3, 1], A[:, 4].max() - A[3, 4]], atol=1e-12
    )
    # nature minimises A: its regret is how much lower the best column would have been
    np.testing.assert_allclose(
        summary["nature_regret"], [A[3, 1] - A[3].min(), A[3, 4] - A[3].min()], atol=1e-12
    )


def test_matches_played_together_equal_matches_played_alone():
    rng = np.random.default_rng(3)
    games = [MatrixGame.zero_sum(rng.random((4, 3))), MatrixGame(rng.random((2, 3, 5)), None, None)]
    names = ["hedge", "exp3", "regret_matching_plus", "fictitious_play", "optimistic_hedge"]
    for payoffs_kind in ("expected", "sampled"):
        specs = [(games[k % 2], names[k % 5], names[(k + 2) % 5]) for k in range(10)]
        seeds = [np.random.SeedSequence([k, 1]) for k in range(10)]

        def matches(specs=specs, seeds=seeds):
            return [
                Match(g, learner(d), learner(n), s)
                for (g, d, n), s in zip(specs, seeds, strict=True)
            ]

        together = play_matches(matches(), iterations=150, payoffs=payoffs_kind, log_every=30)
        for k, match in enumerate(matches()):
            alone = play_matches([match], iterations=150, payoffs=payoffs_kind, log_every=30)
            np.testing.assert_allclose(together.regret[:, k], alone.regret[:, 0], atol=1e-12)
            np.testing.assert_allclose(together.mean_value[k], alone.mean_value[0], atol=1e-12)


# -- the leaderboard -------------------------------------------------------------------------


def test_leaderboard_known_answer():
    summary = pd.DataFrame(
        {
            "scenario": "g",
            "seed": [0, 0, 1, 1, 0, 0, 1, 1],
            "driver": ["a", "a", "a", "a", "b", "b", "b", "b"],
            "nature": ["x", "y"] * 4,
            "value": [1.0, 3.0, 3.0, 5.0, 0.0, 0.0, 1.0, 1.0],
            "nature_value": [-1.0, -3.0, -3.0, -5.0, 0.0, 0.0, -1.0, -1.0],
            "driver_regret": 0.1,
            "nature_regret": 0.2,
            "nash_conv": 0.3,
        }
    )
    board = leaderboard(summary).set_index(["role", "learner"])
    # a: seed means 2 and 4 -> 3 +- t(0.975, 1) * 1 = 12.706
    assert board.loc[("driver", "a"), "score"] == pytest.approx(3.0)
    assert board.loc[("driver", "a"), "ci_high"] == pytest.approx(3.0 + 12.7062047, rel=1e-6)
    assert board.loc[("driver", "a"), "rank"] == 1 and board.loc[("driver", "b"), "rank"] == 2
    # nature x: its payoffs -1, -3, 0, -1 -> mean over seeds of (-0.5, -2) = -1.25
    assert board.loc[("nature", "x"), "score"] == pytest.approx(-1.25)
    assert board.loc[("nature", "x"), "rank"] == 1
    table = payoff_table(summary, "g")
    assert table.loc["a", "y"] == pytest.approx(4.0) and list(table.columns) == ["x", "y"]


def test_leaderboard_with_one_seed_has_no_interval():
    summary = pd.DataFrame(
        {
            "scenario": "g",
            "seed": 0,
            "driver": ["a"],
            "nature": ["x"],
            "value": [1.0],
            "nature_value": [-1.0],
            "driver_regret": 0.0,
            "nature_regret": 0.0,
            "nash_conv": 0.0,
        }
    )
    board = leaderboard(summary)
    assert board["ci_low"].isna().all() and board["ci_high"].isna().all()


# -- the results directory and the engines ----------------------------------------------------


def test_the_three_engines_give_the_same_tables(payoffs, tmp_path):
    import distributed  # the test extra installs it (nature-game[cluster])

    tournament = small(payoffs)
    serial = run_tournament(tournament, tmp_path / "serial")
    processes = run_tournament(tournament, tmp_path / "jobs2", jobs=2)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, dashboard_address=":0", processes=True
    ) as cluster:
        dask = run_tournament(tournament, tmp_path / "dask", scheduler=cluster.scheduler_address)
    for other in (processes, dask):
        for table in ("summary", "log", "strategies", "leaderboard"):
            pd.testing.assert_frame_equal(
                getattr(serial, table), getattr(other, table), check_exact=True
            )
    assert serial == load_tournament(tmp_path / "serial")  # the round trip
    summary = pd.read_parquet(tmp_path / "serial" / "summary.parquet")
    assert list(summary.columns[:12]) == [
        "match",
        "scenario",
        "seed",
        "driver",
        "nature",
        "iterations",
        "value",
        "nature_value",
        "nash_conv",
        "exploitability",
        "driver_regret",
        "nature_regret",
    ]
    assert len(summary) == 18 and set(summary["driver"]) == {"hedge", "regret_matching", "exp3"}


def _nature_game(*args: str) -> list[str]:
    return [sys.executable, "-m", "nature_game.cli", *args]


def test_a_tournament_killed_mid_run_resumes_to_the_same_summary(payoffs, tmp_path):
    args = [
        "tournament",
        "--payoffs",
        str(payoffs),
        "--drivers",
        "hedge,regret_matching,mw,exp3",
        "--natures",
        "hedge,fictitious_play,exp3,optimistic_hedge",
        "--iterations",
        "1500",
        "--seeds",
        "6",
        "--batch",
        "3",
        "--no-report",
        "--no-progress",
    ]
    killed = tmp_path / "killed"
    process = subprocess.Popen(
        _nature_game(*args, "--out", str(killed)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    parts = killed / "parts"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(parts.glob("*.summary.parquet"))) < 3:
        if process.poll() is not None:
            pytest.fail("the tournament ended before it could be killed")
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait()
    finished = {p.name: p.stat().st_mtime_ns for p in parts.glob("*.summary.parquet")}
    assert 3 <= len(finished) < 32 and not (killed / "summary.parquet").exists()
    # resuming plays only the rest: the finished units' files are not written again
    resumed = subprocess.run(
        _nature_game(*args, "--out", str(killed), "--resume"),
        capture_output=True,
        text=True,
        check=False,
    )
    assert resumed.returncode == 0, resumed.stderr
    for name, mtime in finished.items():
        assert (parts / name).stat().st_mtime_ns == mtime
    whole = tmp_path / "whole"
    complete = subprocess.run(
        _nature_game(*args, "--out", str(whole)), capture_output=True, text=True, check=False
    )
    assert complete.returncode == 0, complete.stderr
    for table in ("summary", "log", "strategies", "leaderboard"):
        pd.testing.assert_frame_equal(
            pd.read_parquet(killed / f"{table}.parquet"),
            pd.read_parquet(whole / f"{table}.parquet"),
            check_exact=True,
        )


def test_ctrl_c_saves_the_finished_matches_and_says_how_to_resume(payoffs, tmp_path):
    out = tmp_path / "interrupted"
    args = [
        "tournament",
        "--payoffs",
        str(payoffs),
        "--iterations",
        "3000",
        "--seeds",
        "4",
        "--batch",
        "4",
        "--no-report",
        "--no-progress",
        "--out",
        str(out),
    ]
    process = start_as_a_terminal_would(
        _nature_game(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list((out / "parts").glob("*.summary.parquet")):
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "stopping once the unit in progress is saved" in stderr
    assert "matches are saved" in stderr and "--resume" in stderr
    assert list((out / "parts").glob("*.summary.parquet"))


def test_resume_refuses_another_tournament_and_changes_nothing(payoffs, tmp_path):
    out = tmp_path / "run"
    run_tournament(small(payoffs), out)
    before = snapshot(out)
    with pytest.raises(
        ResultsDirectoryError, match=r"another tournament.*iterations 200 there, 300 here"
    ):
        run_tournament(small(payoffs, iterations=300), out, resume=True)
    with pytest.raises(ResultsDirectoryError, match="use --force to replace it"):
        run_tournament(small(payoffs, iterations=300), out)
    with pytest.raises(ResultsDirectoryError, match="already holds this tournament, finished"):
        run_tournament(small(payoffs), out)
    assert snapshot(out) == before
    replaced = run_tournament(small(payoffs, iterations=300), out, force=True)
    assert (replaced.summary["iterations"] == 300).all()


def test_a_changed_payoff_file_makes_another_tournament(payoffs, tmp_path):
    out = tmp_path / "run"
    run_tournament(small(payoffs, seeds=1), out)
    np.savetxt(payoffs, A + 1, delimiter=",")
    with pytest.raises(ResultsDirectoryError, match="files its scenarios read have changed"):
        run_tournament(small(payoffs, seeds=1), out, resume=True)


def test_resume_finishes_a_version_2_directory_whose_parts_lack_the_labels(payoffs, tmp_path):
    """Version 2 wrote a unit's parts without the labels (the log round by round)."""
    out = tmp_path / "run"
    tournament = small(payoffs)
    whole = run_tournament(tournament, out)
    for table in ("summary", "log", "strategies", "leaderboard"):
        (out / f"{table}.parquet").unlink()
    for part in (out / "parts").glob("*.parquet"):
        frame = pd.read_parquet(part).drop(columns=["scenario", "seed", "driver", "nature"])
        if part.name.endswith(".log.parquet"):
            frame = frame.sort_values(["t", "match"], kind="stable")
        frame.to_parquet(part, index=False)
    manifest = json.loads((out / "tournament.json").read_text())
    assert manifest["version"] == 3
    (out / "tournament.json").write_text(json.dumps({**manifest, "version": 2, "complete": False}))
    resumed = run_tournament(tournament, out, resume=True)
    assert resumed == whole == load_tournament(out)
    assert json.loads((out / "tournament.json").read_text())["version"] == 3


def test_resume_refuses_a_corrupt_directory(payoffs, tmp_path):
    out = tmp_path / "run"
    tournament = small(payoffs)
    run_tournament(tournament, out)
    (out / "summary.parquet").unlink()
    part = out / "parts" / "00001.summary.parquet"
    part.write_bytes(part.read_bytes()[:40])  # a torn file
    before = snapshot(out)
    with pytest.raises(ResultsDirectoryError, match=r"00001\.summary\.parquet.*cannot be read"):
        run_tournament(tournament, out, resume=True)
    (out / "parts" / "stray.parquet").write_bytes(b"")
    with pytest.raises(ResultsDirectoryError, match="which no unit of this tournament writes"):
        run_tournament(tournament, out, resume=True)
    (out / "parts" / "stray.parquet").unlink()
    (out / "tournament.json").write_text("{not json")
    with pytest.raises(ResultsDirectoryError, match="manifest cannot be read"):
        run_tournament(tournament, out, resume=True)
    after = snapshot(out)
    after.pop("tournament.json")
    before.pop("tournament.json")
    assert after == before


def test_other_directories_are_refused(payoffs, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ResultsDirectoryError, match="holds no tournament"):
        run_tournament(small(payoffs), tmp_path, force=True)
    with pytest.raises(ResultsDirectoryError, match="nothing to resume"):
        run_tournament(small(payoffs), tmp_path / "empty", resume=True)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_an_unreachable_scheduler_is_a_clear_error_not_a_hang(payoffs, tmp_path):
    with socket.socket() as sock:  # a local port nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    start = time.monotonic()
    with pytest.raises(SchedulerError, match=rf"could not reach the Dask scheduler at {address}"):
        run_tournament(small(payoffs), tmp_path / "out", scheduler=address, connect_timeout=2)
    assert time.monotonic() - start < 30
    assert not (tmp_path / "out").exists()  # nothing written
    with pytest.raises(SchedulerError, match="could not reach"):
        list(run_tasks(print, [(1,)], scheduler=address, timeout=1))


def test_a_scheduler_without_workers_is_a_clear_error(payoffs, tmp_path):
    import distributed  # the test extra installs it (nature-game[cluster])

    with (
        distributed.LocalCluster(n_workers=0, dashboard_address=":0") as cluster,
        pytest.raises(SchedulerError, match="has no workers"),
    ):
        run_tournament(
            small(payoffs),
            tmp_path / "out",
            scheduler=cluster.scheduler_address,
            connect_timeout=1,
        )
    assert not (tmp_path / "out").exists()


def test_the_command_line_refuses_bad_input_with_one_line(payoffs, tmp_path, capsys):
    from nature_game.cli import main

    assert (
        main(
            [
                "tournament",
                "--out",
                str(tmp_path / "a"),
                "--payoffs",
                str(payoffs),
                "--drivers",
                "nope",
            ]
        )
        == 2
    )
    assert "nope" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2\n3\n")
    assert main(["tournament", "--out", str(tmp_path / "b"), "--payoffs", str(bad)]) == 2
    assert "bad.csv" in capsys.readouterr().err


# -- scenarios on roads ------------------------------------------------------------------------


def test_rounds_in_the_environment_average_to_the_estimated_metagame():
    rules = Rules(scenarios.get("R3"))
    drivers = {"expert": driver_policy("expert", seed=0), "random": driver_policy("random", seed=0)}
    natures = {n: nature_policy(n) for n in ("two_cars", "none")}
    rounds = sample_rounds(drivers, natures, rules, rounds=300, steps=40, seed=1)
    game = estimate(drivers, natures, rules, games=300, steps=40, seed=2)
    spread = rounds.std(axis=0, ddof=1) / np.sqrt(300)
    combined = np.sqrt(spread**2 + game.standard_errors**2)
    assert (np.abs(rounds.mean(axis=0) - game.row_payoffs) < 4 * combined + 1e-12).all()
    # the first rounds do not depend on how many are asked for
    np.testing.assert_array_equal(
        sample_rounds(drivers, natures, rules, rounds=70, steps=40, seed=1), rounds[:70]
    )


def test_a_tournament_on_a_road_in_the_environment(tmp_path):
    tournament = Tournament(
        drivers=("hedge", "expert"),
        natures=("exp3", "two_cars"),
        scenarios=(GameSource("env", "R3", games=32, steps=20),),
        iterations=120,
        seeds=2,
        log_every=40,
    )
    result = run_tournament(tournament, tmp_path / "env")
    game = result.games["R3"]
    assert game.row_names == ("random", "expert") and "two_cars" in game.col_names
    assert len(result.summary) == 8
    # the fixed pair's value is the mean of its own cell of that repetition's rounds
    (ready,) = tournament.prepare()
    column = game.col_names.index("two_cars")
    fixed = result.summary[
        (result.summary["driver"] == "expert") & (result.summary["nature"] == "two_cars")
    ]
    for repetition, value in zip(fixed["seed"], fixed["value"], strict=True):
        rounds = ready.rounds(int(repetition), 120)
        assert value == pytest.approx(rounds[:, 1, column].mean(), abs=1e-12)
    assert fixed["value"].nunique() == 2  # each repetition plays its own episodes
    again = run_tournament(tournament, tmp_path / "again")
    pd.testing.assert_frame_equal(result.summary, again.summary, check_exact=True)


def test_vectorised_units_give_the_match_by_match_results(payoffs, tmp_path):
    """Played 1 by 1 or 18 at once, every match's results agree (to rounding)."""
    one = run_tournament(small(payoffs, batch=1), tmp_path / "one")
    many = run_tournament(small(payoffs, batch=18), tmp_path / "many")
    assert len(small(payoffs, batch=1).units()) == 18 and len(small(payoffs, batch=18).units()) == 1
    for table in ("summary", "log", "strategies"):
        pd.testing.assert_frame_equal(getattr(one, table), getattr(many, table), rtol=0, atol=1e-12)
    # the one unit's parts are the tables (copied, not rewritten): read back the same
    assert load_tournament(tmp_path / "many") == many and load_tournament(tmp_path / "one") == one
