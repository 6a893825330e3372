"""Self-play speed: our learners against OpenSpiel's regret matching and nashpy's fictitious play.

Run: ``pip install '.[bench]' && python benchmarks/bench_learners.py``
(``open_spiel`` and ``nashpy`` are optional: what is missing is left out).

On the same random zero-sum matrices (8x6, 32x32, 200x200, payoffs uniform in
[0, 1], seed 0), side by side in one run:

* iterations per second of self-play (expected payoffs): ours with Hedge and
  with regret matching on both sides (``analysis.selfplay.self_play``, logging
  only at the end), OpenSpiel's ``regret_matching`` (both players, one call of
  ``iterations`` rounds) and nashpy's ``fictitious_play`` generator;
* the time our self-play takes to bring the NashConv of its average strategies
  to 1e-3 (the round found with a logged run, then timed without logging),
  against the time of the exact equilibrium by scipy's LP (HiGHS).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from analysis.equilibrium import solve_zero_sum
from analysis.selfplay import self_play
from nature_game.base.matrix_game import MatrixGame

SHAPES = ((8, 6), (32, 32), (200, 200))


def rate(function, iterations: int, repeats: int = 3) -> float:
    """Iterations per second of ``function(iterations)``, the best of ``repeats``."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function(iterations)
        best = min(best, time.perf_counter() - start)
    return iterations / best


def time_to(game: MatrixGame, name: str, target: float, limit: int) -> tuple[int | None, float]:
    """The first logged round where NashConv <= target, and the seconds a plain run takes to it."""
    step = 50
    log = self_play(game, name, name, iterations=limit, log_every=step).log
    reached = log[log["nash_conv"] <= target]
    if reached.empty:
        return None, np.nan
    rounds = int(reached["t"].iloc[0])
    start = time.perf_counter()
    self_play(game, name, name, iterations=rounds, log_every=rounds)
    return rounds, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=5000)
    args = parser.parse_args()
    try:
        from open_spiel.python.algorithms import regret_matching as openspiel_rm
    except ImportError:
        openspiel_rm = None
        print("(open_spiel is not installed: its regret matching is left out)")
    try:
        import nashpy
    except ImportError:
        nashpy = None
    rng = np.random.default_rng(0)
    print(f"{'game':>8s} {'what':34s} {'iterations/s':>14s} {'vs OpenSpiel RM':>16s}")
    for shape in SHAPES:
        matrix = rng.random(shape)
        game = MatrixGame.zero_sum(matrix)
        rates = {}
        if openspiel_rm is not None:
            rates["OpenSpiel regret_matching"] = rate(
                lambda t, m=matrix: openspiel_rm.regret_matching([m, -m], iterations=t),
                args.iterations,
            )
        for name in ("hedge", "regret_matching"):
            rates[f"ours, {name} self-play"] = rate(
                lambda t, name=name, game=game: self_play(
                    game, name, name, iterations=t, log_every=t
                ),
                args.iterations,
            )
        if nashpy is not None:

            def fictitious(t, m=matrix):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    for _ in nashpy.Game(m, -m).fictitious_play(iterations=t):
                        pass

            rates["nashpy fictitious_play"] = rate(fictitious, args.iterations)
        reference = rates.get("OpenSpiel regret_matching")
        for what, value in rates.items():
            ratio = f"{value / reference:15.2f}x" if reference else ""
            print(f"{shape[0]:>3d}x{shape[1]:<4d} {what:34s} {value:14,.0f} {ratio}")
        start = time.perf_counter()
        solve_zero_sum(game)
        lp = time.perf_counter() - start
        print(f"{'':8s} exact equilibrium by LP (HiGHS): {lp * 1e3:.2f} ms")
        for name in ("hedge", "regret_matching", "regret_matching_plus", "optimistic_hedge"):
            rounds, seconds = time_to(game, name, 1e-3, limit=100_000)
            if rounds is None:
                print(f"{'':8s} {name}: NashConv 1e-3 not reached in 100,000 rounds")
            else:
                took = f"{seconds * 1e3:.1f} ms ({seconds / lp:.0f}x the LP)"
                print(f"{'':8s} {name}: NashConv <= 1e-3 after {rounds:,} rounds, {took}")


if __name__ == "__main__":
    main()
