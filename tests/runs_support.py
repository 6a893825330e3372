"""Helpers of the results-directory tests: a tiny run, a small tournament, a fork server.

:data:`TINY` is the whole ``reproduce`` pipeline at a fraction of ``QUICK``'s size (about
2 s here). :func:`zygote` is the fault-injection tests' server: one process that imports the
project once and then plays each task it reads on standard input in a forked child, killed
with SIGKILL after a given time or at the given step of the commit, so that a kill costs
the run's time and not the interpreter's start.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from nature_game.learning.pipeline import QUICK

#: The pipeline, as small as it goes: every stage, every road, a few games each.
TINY = QUICK.replace(
    demo_games=2,
    demo_steps=5,
    mwal_iterations=1,
    mc_games=8,
    mc_credit=5,
    mc_sweeps=1,
    mc_warm_sweeps=1,
    mu_games=4,
    eval_games=2,
    eval_steps=5,
    compose_iterations=2,
    compose_games=1,
    compose_steps=2,
    assess_steps=5,
    assess_seeds=1,
)

#: A tournament on an 8x6 payoff file: 64 matches in 8 units (a kill loses at most one).
SMALL = dict(
    drivers=["hedge", "regret_matching", "mw", "exp3"],
    natures=["hedge", "fictitious_play", "exp3", "optimistic_hedge"],
    iterations=120,
    seeds=4,
    batch=8,
    log_every=30,
)


def payoff_file(path: Path) -> Path:
    """An 8x6 game's payoff file (the tournament tests')."""
    np.savetxt(path, np.random.default_rng(86).random((8, 6)), delimiter=",")
    return path


def tournament(payoffs: Path, **changes: Any):
    """:data:`SMALL` on ``payoffs``, with ``changes``."""
    from analysis.tournaments.spec import GameSource, Tournament

    settings = {**SMALL, **changes}
    settings = {k: tuple(v) if isinstance(v, list) else v for k, v in settings.items()}
    return Tournament(scenarios=(GameSource("payoffs", str(payoffs)),), **settings)


def tables(directory: Path) -> dict[str, pd.DataFrame]:
    """Every Parquet table of a run, by path relative to it (the bookkeeping left out)."""
    return {
        str(path.relative_to(directory)): pd.read_parquet(path)
        for path in sorted(directory.rglob("*.parquet"))
        if ".nature-game" not in path.parts and "parts" not in path.parts
    }


def same_tables(a: dict[str, pd.DataFrame], b: dict[str, pd.DataFrame]) -> bool:
    """Whether two runs' tables are equal, frame by frame, exactly."""
    if a.keys() != b.keys():
        return False
    for name in a:
        try:
            pd.testing.assert_frame_equal(a[name], b[name], check_exact=True)
        except AssertionError:
            return False
    return True


def policy_files(directory: Path) -> dict[str, bytes]:
    """A library's policy files' bytes, by name."""
    return {path.name: path.read_bytes() for path in sorted(directory.glob("*.npz"))}


# -- the fork server --------------------------------------------------------------------------

_STEPS = (
    (os, "rename"),
    (os, "replace"),
    (os, "link"),
    (os, "unlink"),
    (shutil, "rmtree"),
    (shutil, "copy2"),
)


def _arm(step: int | str) -> None:
    """SIGKILL this process at a change to the disk its commit makes.

    ``step``: the n-th change (any of :data:`_STEPS` or the swap), or the first call of the
    one named (``"link"``, ``"exchange"``, ``"rmtree"`` ...).
    """
    from nature_game.base import rundir

    state = {"in_commit": False, "count": 0}

    def counted(name, function):
        def call(*args, **kwargs):
            if state["in_commit"]:
                state["count"] += 1
                if state["count"] == step or name == step:
                    os.kill(os.getpid(), signal.SIGKILL)
            return function(*args, **kwargs)

        return call

    for module, name in _STEPS:
        setattr(module, name, counted(name, getattr(module, name)))
    rundir.exchange = counted("exchange", rundir.exchange)
    commit = rundir.commit

    def committing(*args, **kwargs):
        state["in_commit"] = True
        try:
            return commit(*args, **kwargs)
        finally:
            state["in_commit"] = False

    rundir.commit = committing


def _run_job(job: dict[str, Any]) -> int:
    from nature_game.base.errors import NatureGameError

    if job.get("cwd"):
        os.chdir(job["cwd"])
    try:
        if job["kind"] == "reproduce":
            from nature_game.learning.pipeline import reproduce

            reproduce(
                job["out"],
                TINY.replace(seed=job["seed"]),
                primitives=job.get("primitives"),
                demonstrations=job.get("demonstrations"),
                force=job.get("force", False),
            )
        elif job["kind"] == "tournament":
            from analysis.tournaments.run import run_tournament

            run_tournament(
                tournament(Path(job["payoffs"]), **job.get("changes", {})),
                job["out"],
                resume=job.get("resume", False),
                force=job.get("force", False),
            )
        else:
            from nature_game.cli import main

            return main(job["argv"])
    except NatureGameError as err:
        print(f"nature-game: error: {err}", file=sys.stderr)
        return 2
    return 0


def _child(job: dict[str, Any], kill: dict[str, Any]) -> None:
    code = 1
    try:
        with open(job["stderr"], "w", encoding="utf-8") as log:
            os.dup2(log.fileno(), 2)
        with open(os.devnull, "w") as nothing:  # standard output is the server's replies
            os.dup2(nothing.fileno(), 1)
        if "at_step" in kill:
            _arm(kill["at_step"])
        code = _run_job(job)
    except BaseException:
        traceback.print_exc()
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def _serve(task: dict[str, Any]) -> dict[str, Any]:
    kill = task.get("kill") or {}
    started = time.monotonic()
    children = []
    for job in task["jobs"]:
        pid = os.fork()
        if pid == 0:
            _child(job, kill)
        children.append(pid)
    statuses: dict[int, int] = {}
    if "after" in kill:
        deadline = started + kill["after"]
        while time.monotonic() < deadline:
            pid, status = os.waitpid(children[0], os.WNOHANG)
            if pid:
                statuses[pid] = status
                break
            time.sleep(0.002)
        else:
            os.kill(children[0], signal.SIGKILL)
    for pid in children:
        if pid not in statuses:
            statuses[pid] = os.waitpid(pid, 0)[1]
    seconds = time.monotonic() - started
    results = []
    for pid, job in zip(children, task["jobs"], strict=True):
        status = statuses[pid]
        killed = os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
        results.append(
            {
                "killed": killed,
                "code": None if killed else os.waitstatus_to_exitcode(status),
                "stderr": Path(job["stderr"]).read_text(encoding="utf-8"),
            }
        )
    return {"results": results, "seconds": seconds}


def zygote() -> None:
    """Serve tasks, one JSON object per line of standard input, a JSON reply per line.

    First it makes the reference run (:data:`TINY`, seed 0, never killed) and says where.
    A task: ``{"jobs": [job, ...], "kill": {"after": seconds} | {"at_step": n} | {}}``;
    each job runs in a child forked at once (the first is the one killed).
    """
    from analysis.tournaments.run import run_tournament  # noqa: F401 - imported once, here
    from nature_game.learning import pipeline

    reference = Path(sys.argv[1]) / "reference"
    started = time.monotonic()
    pipeline.reproduce(reference, TINY)  # it also loads every compiled kernel
    reply = {"reference": str(reference), "seconds": time.monotonic() - started}
    print(json.dumps(reply), flush=True)
    for line in sys.stdin:
        print(json.dumps(_serve(json.loads(line))), flush=True)


class Zygote:
    """The fork server, started in a subprocess (see :func:`zygote`)."""

    def __init__(self, scratch: Path) -> None:
        scratch.mkdir(parents=True, exist_ok=True)
        environment = {
            **os.environ,
            "OPENBLAS_NUM_THREADS": "1",
            "OMP_NUM_THREADS": "1",
            "MKL_NUM_THREADS": "1",
        }
        self.process = subprocess.Popen(
            [sys.executable, "-c", "import runs_support; runs_support.zygote()", str(scratch)],
            cwd=Path(__file__).parent,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=environment,
        )
        self.scratch = scratch
        self.count = 0
        ready = json.loads(self.process.stdout.readline())
        self.reference, self.seconds = Path(ready["reference"]), ready["seconds"]

    def run(self, *jobs: dict[str, Any], **kill: Any) -> dict[str, Any]:
        """Play ``jobs`` at once, the first killed as ``kill`` says; the reply."""
        for job in jobs:
            self.count += 1
            job.setdefault("stderr", str(self.scratch / f"stderr-{self.count}.txt"))
        self.process.stdin.write(json.dumps({"jobs": list(jobs), "kill": kill}) + "\n")
        self.process.stdin.flush()
        return json.loads(self.process.stdout.readline())

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait(timeout=60)
        self.process.stdout.close()


# -- what a results directory holds ----------------------------------------------------------


def run_state(directory: Path) -> dict[str, Any]:
    """A finished ``reproduce`` run, read and checked as its users read it.

    Its report tables (:func:`analysis.reports.reproduce.load_results` checks their schemas), its
    library (:func:`nature_game.learning.primitives.load_library`, checksums included), its
    demonstrations and ``run.json``; returned as the seed, every table and the policy files.
    """
    import scenarios
    from analysis.reports.reproduce import load_results
    from nature_game.learning import demonstrations as demos
    from nature_game.learning.primitives import load_library

    load_results(directory)
    load_library(directory / "primitives", expect=scenarios.BASIS)
    demos.load(directory / "demonstrations.parquet")
    run = json.loads((directory / "run.json").read_text(encoding="utf-8"))
    return {
        "seed": run["seed"],
        "tables": tables(directory),
        "policies": policy_files(directory / "primitives"),
    }


def same_run(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two :func:`run_state` are the same run: seed, tables and policies."""
    return (
        a["seed"] == b["seed"]
        and a["policies"] == b["policies"]
        and same_tables(a["tables"], b["tables"])
    )


def tournament_state(directory: Path) -> dict[str, pd.DataFrame]:
    """A finished tournament's tables, read and checked (:func:`load_tournament`)."""
    from analysis.tournaments.store import load_tournament

    result = load_tournament(directory)
    return {
        "games": pd.read_parquet(directory / "games.parquet"),
        **{name: getattr(result, name) for name in ("summary", "log", "strategies", "leaderboard")},
    }


def leftovers(directory: Path) -> list[Path]:
    """What killed runs of ``directory`` left: staging directories and temporary files."""
    found = list(directory.parent.glob(f".{directory.name}.partial-*"))
    bookkeeping = directory / ".nature-game"
    if bookkeeping.is_dir():
        found += [p for p in bookkeeping.iterdir() if p.name not in ("lock", "files.json")]
    found += [p for p in directory.rglob("*.tmp")]
    return found
