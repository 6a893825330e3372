"""The time of each stage of ``nature-game reproduce``, and the batched rollouts' share of it.

Run: ``python benchmarks/bench_reproduce.py [--quick] [--jobs N] [--regions in-context|isolated]
[--command]``.

Each run writes the report as the command line does (its figures drawn on the stages'
pool). With ``--command`` the command itself, ``nature-game reproduce --out DIR --jobs N
--no-progress``, is run in a fresh process and timed from outside: the interpreter's start,
the imports, the stages and the report, what a user waits for.

With ``--jobs 1`` (the default) the run is instrumented: the time spent playing
games, that is stepping the engine, building observations and letting the
policies act (``Engine.step``, ``Engine.driver_observation``,
``Engine.nature_view``, ``Engine.driver_info``, ``Policy.act``,
``nature_game.policies.tabular.sample_actions``, ``StateSpace.index``), is summed per
stage, counting nested calls once. The rest is learning and bookkeeping (MC
control's returns and averages, MWAL's updates, composition's weights,
writing tables, the report). With ``--jobs N > 1`` only the stages' wall time
is measured.
"""

from __future__ import annotations

import argparse
import functools
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import nature_game.learning.composition
import nature_game.policies.tabular
from analysis.reports.reproduce import write_report
from nature_game import Engine, Policy
from nature_game.learning.pipeline import QUICK, Settings, reproduce
from nature_game.policies.tabular import StateSpace

_state = {"depth": 0, "stage": "other"}
_spent: dict[str, float] = {}


def timed(function):
    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        if _state["depth"]:
            return function(*args, **kwargs)
        _state["depth"] += 1
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            _spent[_state["stage"]] = _spent.get(_state["stage"], 0.0) + time.perf_counter() - start
            _state["depth"] -= 1

    return wrapper


def instrument() -> None:
    for cls, name in [
        (Engine, "step"),
        (Engine, "driver_observation"),
        (Engine, "nature_view"),
        (Engine, "driver_info"),
        (Policy, "act"),
        (StateSpace, "index"),
    ]:
        setattr(cls, name, timed(getattr(cls, name)))
    sample = timed(nature_game.policies.tabular.sample_actions)
    for module in (nature_game.policies.tabular, nature_game.learning.composition):
        module.sample_actions = sample


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--regions", default="in-context", help="composition's regions: in-context or isolated"
    )
    parser.add_argument(
        "--command", action="store_true", help="time the command line, in a fresh process"
    )
    args = parser.parse_args()
    if args.command:
        command(args)
        return
    if args.jobs == 1:
        instrument()

    def progress(stage: str, done: int, total: int) -> None:
        _state["stage"] = stage

    settings = (QUICK if args.quick else Settings()).replace(seed=args.seed, regions=args.regions)
    work = Path(tempfile.mkdtemp())
    try:
        start = time.perf_counter()
        out = reproduce(
            work / "run",
            settings,
            jobs=args.jobs,
            progress=progress,
            finish=lambda directory, name, pool: write_report(directory, name=name, pool=pool),
        )
        total = time.perf_counter() - start
        stages = json.loads((out / "run.json").read_text())["stages"]
    finally:
        shutil.rmtree(work)
    kind = "--quick" if args.quick else "full"
    print(f"nature-game reproduce ({kind}, --jobs {args.jobs}, seed {args.seed}): {total:.1f} s")
    print(f"{'stage':12s} {'seconds':>9s} {'rollouts':>10s} {'share':>7s}")
    for stage, seconds in stages.items():
        played = _spent.get(stage)
        share = f"{played / seconds:7.0%}" if played is not None and seconds > 0 else "      -"
        played_text = f"{played:10.1f}" if played is not None else "         -"
        print(f"{stage:12s} {seconds:9.1f} {played_text} {share}")
    if args.jobs == 1:
        played = sum(_spent.values())
        print(f"{'all':12s} {total:9.1f} {played:10.1f} {played / total:7.0%}")


def command(args: argparse.Namespace) -> None:
    """``nature-game reproduce`` in a fresh process, its wall time and its stages."""
    if args.regions != "in-context":
        raise SystemExit("--command runs the command's defaults: leave --regions out")
    work = Path(tempfile.mkdtemp())
    argv = [sys.executable, "-m", "nature_game.cli", "reproduce", "--out", str(work / "run")]
    argv += ["--jobs", str(args.jobs), "--seed", str(args.seed), "--no-progress"]
    argv += ["--quick"] if args.quick else []
    try:
        start = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
        total = time.perf_counter() - start
        stages = json.loads((work / "run" / "run.json").read_text())["stages"]
    finally:
        shutil.rmtree(work)
    kind = "--quick" if args.quick else "full"
    print(f"the command (nature-game reproduce, {kind}, --jobs {args.jobs}): {total:.1f} s")
    shown = " ".join(f"{stage} {seconds:.1f}" for stage, seconds in stages.items())
    rest = total - sum(stages.values())
    print(f"  its stages (s): {shown}; the rest (start, imports, writing) {rest:.1f}")


if __name__ == "__main__":
    main()
