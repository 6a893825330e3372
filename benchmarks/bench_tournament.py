"""Tournament speed: eight driver learners by eight nature learners on an 8x6 game.

Run: ``pip install '.[bench]' && python benchmarks/bench_tournament.py``

The game is a random zero-sum 8x6 matrix (payoffs uniform in [0, 1], seed 0),
as a payoff file; the tournament is :data:`analysis.tournaments.spec.DEFAULT_LEARNERS`
on both sides (64 pairings), ``--seeds`` repetitions, ``--iterations`` rounds a
match, logged every ``T / 100`` rounds. Side by side in one run, each a whole
``run_tournament`` into a fresh directory (every match's files written, the
tables joined at the end):

* serial, match by match (``--batch 1``);
* ``--jobs 2``, match by match;
* vectorised, ``--batch 64``, ``256``, the default
  (:data:`analysis.tournaments.spec.DEFAULT_BATCH`, units of equal size) and all the matches;
* vectorised on ``--jobs 2``;

and, as the reference, OpenSpiel's ``regret_matching`` (both players, one call
of ``T`` rounds a match) run match by match, 64 matches. The figure compared is
iterations (match-rounds) per second. A last line times the play alone
(``play_unit`` of every unit, in memory), to show what writing the files and
joining the tables add.

Every figure is the best of ``--repeat`` runs (3 by default), after one small
tournament that warms up the imports and the Parquet writer, so that a
momentary load on this shared machine does not decide a ratio.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from analysis.tournaments.run import run_tournament
from analysis.tournaments.spec import DEFAULT_BATCH, GameSource, Tournament, play_unit


def best_time(run, repeat: int) -> float:
    """The shortest of ``repeat`` wall-clock times of ``run()``."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def openspiel_rate(matrix: np.ndarray, iterations: int, matches: int, repeat: int) -> float | None:
    """Iterations per second of OpenSpiel's regret matching, ``matches`` matches one by one."""
    try:
        from open_spiel.python.algorithms import regret_matching
    except ImportError:
        return None

    def run() -> None:
        for _ in range(matches):
            regret_matching.regret_matching([matrix, -matrix], iterations=iterations)

    return matches * iterations / best_time(run, repeat)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    args = parser.parse_args()
    matrix = np.random.default_rng(0).random((8, 6))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "g8x6.csv"
        np.savetxt(path, matrix, delimiter=",")
        base = Tournament(
            scenarios=(GameSource("payoffs", str(path)),),
            iterations=args.iterations,
            seeds=args.seeds,
        )
        matches = len(base.plan())
        # warm-up: the imports, the learners' first calls, the first Parquet files
        run_tournament(
            Tournament(**{**base.__dict__, "iterations": 10, "seeds": 1}), Path(folder) / "warm"
        )
        reference = openspiel_rate(matrix, args.iterations, 64, args.repeat)
        modes = {
            "serial, match by match (--batch 1)": (1, 1),
            "--jobs 2, match by match": (1, 2),
            "vectorised, --batch 64": (64, 1),
            "vectorised, --batch 256": (256, 1),
            f"vectorised, --batch {DEFAULT_BATCH} (the default)": (DEFAULT_BATCH, 1),
            f"vectorised, --batch {matches}": (matches, 1),
            "vectorised, --batch 256, --jobs 2": (256, 2),
            f"vectorised, --batch {DEFAULT_BATCH}, --jobs 2": (DEFAULT_BATCH, 2),
        }
        print(
            f"{matches} matches of {args.iterations} rounds ({args.seeds} seeds x 8 x 8 learners)"
            " on an 8x6 game"
        )
        print(f"{'what':40s} {'matches/s':>10s} {'iterations/s':>14s} {'vs OpenSpiel':>13s}")
        if reference is not None:
            print(
                f"{'OpenSpiel regret_matching, one by one':40s} "
                f"{reference / args.iterations:10,.1f} {reference:14,.0f} {1:12.2f}x"
            )
        else:
            print("(open_spiel is not installed: no reference)")

        def show(what: str, seconds: float) -> None:
            rate = matches * args.iterations / seconds
            ratio = f"{rate / reference:12.2f}x" if reference else ""
            print(f"{what:40s} {matches / seconds:10,.1f} {rate:14,.0f} {ratio}")

        runs = iter(range(10**6))
        for what, (batch, jobs) in modes.items():
            tournament = Tournament(**{**base.__dict__, "batch": batch})

            def run(tournament=tournament, jobs=jobs) -> None:
                run_tournament(tournament, Path(folder) / f"run{next(runs)}", jobs=jobs)

            show(what, best_time(run, args.repeat))
        # the play alone, in memory: what the files and the joining cost on top of it
        tournament = Tournament(**{**base.__dict__, "batch": matches})
        (ready,) = tournament.prepare()

        def play() -> None:
            for unit in tournament.units():
                play_unit(tournament, ready, unit)

        show(f"(the play alone, --batch {matches}, no files)", best_time(play, args.repeat))


if __name__ == "__main__":
    main()
