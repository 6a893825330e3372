"""``nature-game reproduce`` now against the code before the speed work, side by side.

Run: ``python benchmarks/bench_speedup.py [--quick] [--jobs N] [--baseline REF] [--rounds K]``

The baseline is a commit of this repository (by default :data:`BASELINE`, the last commit
before issue 6's speed work; tag ``issue6-baseline``), unpacked with ``git archive`` into a
temporary folder and run from there with the same interpreter and the same installed
dependencies (``PYTHONPATH`` puts its packages first; the script checks that they are the
ones imported). The two alternate, ``--rounds`` times each (1 by default), each a fresh
``reproduce`` of the embedded roads with seed 0 into a fresh directory, so a change in the
machine's load falls on both; the figure is each side's shortest wall-clock time and their
ratio. It then says whether the two runs' tables are equal (the speed work is meant to leave
the results exactly as they were) and, if not, which differ and by how much.

Each side first runs ``reproduce --quick`` once, untimed in the figure: numba compiles the
kernels on a checkout's first run and caches them beside the modules, and the figure is
the time of a run that finds them cached, as every run after a user's first does (the
warm-up's time is printed, compiling included).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
#: The last commit before issue 6's speed work.
BASELINE = "84b906e"
_RUN = (
    "import sys, nature_game; "
    "assert nature_game.__file__.startswith(sys.argv[1]), nature_game.__file__; "
    "from nature_game.cli import main; sys.exit(main(sys.argv[2:]))"
)


def unpack(ref: str, folder: Path) -> Path:
    """The tree of commit ``ref`` in ``folder``."""
    archive = subprocess.run(
        ["git", "archive", "--format=tar", ref], cwd=ROOT, capture_output=True, check=True
    ).stdout
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def run(tree: Path, out: Path, options: list[str]) -> float:
    """Seconds of one ``reproduce`` with the code of ``tree``."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    command = [sys.executable, "-c", _RUN, str(tree), "reproduce", "--out", str(out)]
    start = time.perf_counter()
    subprocess.run([*command, "--no-progress", *options], env=env, check=True, cwd=tree)
    return time.perf_counter() - start


def compare(before: Path, after: Path) -> list[str]:
    """How the Parquet tables of two runs differ (empty: all equal)."""
    differences = []
    for path in sorted(before.rglob("*.parquet")):
        name = path.relative_to(before)
        other = after / name
        if not other.exists():
            differences.append(f"{name}: missing after")
            continue
        a, b = pd.read_parquet(path), pd.read_parquet(other)
        if a.equals(b):
            continue
        if list(a.columns) != list(b.columns) or len(a) != len(b):
            differences.append(f"{name}: columns or rows differ")
            continue
        numbers = a.select_dtypes("number").columns
        gap = max(
            (
                float(np.nanmax(np.abs(a[c].to_numpy(float) - b[c].to_numpy(float))))
                for c in numbers
            ),
            default=0.0,
        )
        differences.append(f"{name}: differs, largest numeric gap {gap:.3g}")
    return differences


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the quick run")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--baseline", default=BASELINE, help="the commit to compare against")
    parser.add_argument("--rounds", type=int, default=1, help="runs of each side")
    args = parser.parse_args()
    options = ["--jobs", str(args.jobs), *(["--quick"] if args.quick else [])]
    with tempfile.TemporaryDirectory() as folder:
        base = unpack(args.baseline, Path(folder) / "baseline")
        times: dict[str, list[float]] = {"baseline": [], "now": []}
        for side, tree in (("baseline", base), ("now", ROOT)):  # numba compiles and caches
            seconds = run(tree, Path(folder) / f"warm-up-{side}", ["--quick"])
            print(
                f"{side:9s} warm-up (--quick, compiles the kernels): {seconds:5.1f} s", flush=True
            )
        for k in range(args.rounds):
            for side, tree in (("baseline", base), ("now", ROOT)):
                times[side].append(run(tree, Path(folder) / f"{side}{k}", options))
                print(f"{side:9s} run {k + 1}: {times[side][-1]:7.1f} s", flush=True)
        before, now = min(times["baseline"]), min(times["now"])
        what = "quick" if args.quick else "full"
        print(
            f"\nreproduce ({what}, --jobs {args.jobs}): baseline {args.baseline} {before:.1f} s, "
            f"now {now:.1f} s: {before / now:.2f}x faster"
        )
        differences = compare(Path(folder) / "baseline0", Path(folder) / "now0")
        print("tables: " + ("all equal" if not differences else "; ".join(differences)))


if __name__ == "__main__":
    main()
