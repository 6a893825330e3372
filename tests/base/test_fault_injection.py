"""Runs killed with SIGKILL at random moments and at every step of the commit, then run again.

A fork server (``runs_support.Zygote``) imports the project once; each run is a child it
forks, killed after a delay drawn from a generator seeded by :data:`SEED` (spread over the
whole run) or at the n-th change to the disk its commit makes. After every kill the results
directory is read as a user would: a finished run is never lost (a ``--force`` rerun over it
leaves the old run or the new one, whole, each compared frame by frame), an unfinished one
runs again or resumes to the tables of a run never killed, the user's own file stays, and
the leftovers of the killed runs are gone once the next run has finished. Two runs started at
the same instant on one ``--out``: one proceeds, the other is refused in one line.

About 60 s on a loaded 2-core machine (the reproduce runs are ``runs_support.TINY``).
"""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest
from runs_support import (
    Zygote,
    leftovers,
    payoff_file,
    run_state,
    same_run,
    same_tables,
    tournament_state,
)

from nature_game.base import rundir

pytestmark = pytest.mark.slow

SEED = 20261216
NOTES = "the user's notes, which no run may touch"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    zygote = Zygote(tmp_path_factory.mktemp("server"))
    yield zygote
    zygote.close()


def _outcome(reply) -> bool:
    """Whether the run was killed (else it must have finished cleanly)."""
    result = reply["results"][0]
    assert result["killed"] or result["code"] == 0, result["stderr"]
    return result["killed"]


def _reset(directory, source) -> None:
    shutil.rmtree(directory, ignore_errors=True)
    shutil.copytree(source, directory, symlinks=True)
    (directory / "notes.txt").write_text(NOTES)


def test_a_killed_reproduce_never_loses_a_finished_run_and_runs_again_to_the_same_tables(
    server, tmp_path
):
    rng = np.random.default_rng(SEED)
    reference = run_state(server.reference)
    kills = 0
    # a fresh run killed at random moments: nothing, or the whole run; then it runs again
    fresh = tmp_path / "fresh"
    for delay in rng.uniform(0.05, server.seconds, size=3):
        job = {"kind": "reproduce", "out": str(fresh), "seed": 0, "force": True}
        kills += _outcome(server.run(job, after=float(delay)))
        if fresh.is_dir() and any(p.name != ".nature-game" for p in fresh.iterdir()):
            assert same_run(run_state(fresh), reference)
    assert _outcome(server.run(job)) is False
    assert same_run(run_state(fresh), reference)
    assert not leftovers(fresh)

    # a --force rerun over a finished run, killed at random moments and at its commit's steps;
    # with the reference's library and demonstrations, it writes the reference's tables
    library = {
        "primitives": str(server.reference / "primitives"),
        "demonstrations": str(server.reference / "demonstrations.parquet"),
    }
    old = tmp_path / "old"
    reply = server.run({"kind": "reproduce", "out": str(old), "seed": 1, **library})
    assert _outcome(reply) is False
    seconds = reply["seconds"]
    states = {"old": run_state(old), "new": reference}
    target = tmp_path / "target"
    trials = [("after", float(t)) for t in rng.uniform(0.05, seconds * 1.1, size=2)]
    # killed as the user's file is linked into the new run, at the swap, as the old is deleted
    trials += [("at_step", step) for step in ("link", "exchange", "rmtree")]
    trials += [("in_place", int(step)) for step in rng.integers(1, 22, size=2)]
    for kind, point in trials:
        _reset(target, old)
        job = {"kind": "reproduce", "out": str(target), "seed": 0, "force": True, **library}
        if kind == "in_place":  # --out . inside the run: its entries are moved in place
            job["cwd"] = str(target)
        kill = {"after": point} if kind == "after" else {"at_step": point}
        kills += _outcome(server.run(job, **kill))
        if kind == "in_place":
            with rundir.locked(target):  # the next run to lock it finishes the commit
                pass
        state = run_state(target)
        assert same_run(state, states["old"]) or same_run(state, states["new"]), (kind, point)
        assert (target / "notes.txt").read_text() == NOTES
    assert _outcome(server.run({**job, "cwd": None})) is False
    assert same_run(run_state(target), states["new"])
    assert (target / "notes.txt").read_text() == NOTES
    assert not leftovers(target)
    assert kills >= 7


def test_a_killed_tournament_resumes_to_the_same_tables_and_a_forced_one_never_loses_the_old(
    server, tmp_path
):
    rng = np.random.default_rng(SEED + 1)
    payoffs = payoff_file(tmp_path / "g86.csv")
    whole = tmp_path / "whole"
    reply = server.run({"kind": "tournament", "out": str(whole), "payoffs": str(payoffs)})
    assert _outcome(reply) is False
    seconds, reference = reply["seconds"], tournament_state(whole)
    kills = 0
    # killed at random moments, resumed each time (itself killed), then resumed to the end
    killed = tmp_path / "killed"
    for delay in rng.uniform(0.02, seconds, size=6):
        job = {
            "kind": "tournament",
            "out": str(killed),
            "payoffs": str(payoffs),
            "resume": (killed / "tournament.json").is_file(),
        }
        kills += _outcome(server.run(job, after=float(delay)))
    reply = server.run({**job, "resume": (killed / "tournament.json").is_file()})
    assert _outcome(reply) is False
    assert same_tables(tournament_state(killed), reference)
    assert not leftovers(killed)

    # --force over a finished tournament, killed at random moments and at its commit's steps
    old = tmp_path / "old"
    reply = server.run(
        {"kind": "tournament", "out": str(old), "payoffs": str(payoffs), "changes": {"seeds": 2}}
    )
    assert _outcome(reply) is False
    before = tournament_state(old)
    target = tmp_path / "target"
    _reset(target, old)
    trials = [("after", float(t)) for t in rng.uniform(0.02, seconds * 1.2, size=3)]
    trials += [("at_step", step) for step in (1, "link", "exchange", "rmtree")]
    trials += [("in_place", int(step)) for step in rng.integers(1, 22, size=2)]
    for kind, point in trials:
        if (target / "tournament.json").is_file() and same_tables(
            tournament_state(target), reference
        ):
            _reset(target, old)  # each trial replaces the old tournament
        job = {"kind": "tournament", "out": str(target), "payoffs": str(payoffs), "force": True}
        if kind == "in_place":
            job["cwd"] = str(target)
        kill = {"after": point} if kind == "after" else {"at_step": point}
        kills += _outcome(server.run(job, **kill))
        if kind == "in_place":
            with rundir.locked(target):
                pass
        state = tournament_state(target)
        assert same_tables(state, before) or same_tables(state, reference), (kind, point)
        assert (target / "notes.txt").read_text() == NOTES
    assert _outcome(server.run({**job, "cwd": None})) is False
    assert same_tables(tournament_state(target), reference)
    assert (target / "notes.txt").read_text() == NOTES
    assert not leftovers(target)
    assert kills >= 12


def test_two_runs_started_at_once_on_one_out_one_proceeds_and_the_other_is_refused(
    server, tmp_path
):
    payoffs = payoff_file(tmp_path / "g86.csv")
    out = tmp_path / "shared"
    argv = ["tournament", "--payoffs", str(payoffs), "--out", str(out), "--iterations", "300"]
    argv += ["--drivers", "hedge,regret_matching", "--natures", "hedge,exp3", "--seeds", "4"]
    argv += ["--batch", "1", "--no-report", "--no-progress"]
    reply = server.run({"kind": "cli", "argv": argv}, {"kind": "cli", "argv": argv})
    codes = sorted(result["code"] for result in reply["results"])
    assert codes == [0, 2], reply
    refused = next(r for r in reply["results"] if r["code"] == 2)["stderr"].strip()
    assert "\n" not in refused
    assert re.fullmatch(
        rf"nature-game: error: {re.escape(str(out))} is in use by another nature-game run "
        r"\(pid \d+ on .+, since .+\); wait for it to finish, or choose another --out",
        refused,
    ), refused
    result = tournament_state(out)  # the survivor's tournament, complete and checked
    assert len(result["summary"]) == 2 * 2 * 4
    assert not leftovers(out)
