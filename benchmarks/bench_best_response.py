"""Nature's exact best response against a sampled estimate of its value to the same accuracy.

Run: ``python benchmarks/bench_best_response.py [--roads R3,fig4] [--driver expert] [--budget 1]``

For each road (default: ``R3``, a 5x5 basis road, and ``fig4``, 15 rows of 5 lanes), the
expert's normalised discounted value ``(1 - gamma) E[sum_t gamma^t r_t]`` (``gamma = 0.9``)
against nature's best response. Side by side:

* **exact**: :func:`nature_game.exact.best_response_nature`, split into the *solve* (the model
  of the states, the driver's table, the compiled Gauss-Seidel sweeps) and the *value* (the
  model of the response and its exact evaluation, :attr:`BestResponseNature.value`); its
  accuracy is the residual (the optimum is within it) and rounding for the value;
* **sampled**: the same value estimated by rollouts of the response agent against the driver
  in the batched engine (:class:`nature_game.policies.episodes.Episodes`), ``G`` games of
  ``n`` steps with ``gamma^n * 2 <= 1e-6`` (the truncated tail, rewards in ``[-2, 0]``). The
  time to a confidence-interval half-width ``h`` (1.96 standard errors) is measured at
  ``--games`` games and scaled by ``(half-width / h) ** 2`` (the rollouts' time is linear
  in ``G``); ``h`` is 1e-3, 1e-4 and the exact residual.

Each time is the best of ``--repeat`` runs (``bench_exact.best``; the first run of the
process also compiles the sweep, which numba caches on disk). Peak memory is measured apart,
above the start, with :mod:`tracemalloc` (``bench_growth._traced``; numpy reports its arrays
to it), so that its overhead does not enter the times. The exact value is checked to lie
within 4 standard errors of the rollouts' estimate.
"""

from __future__ import annotations

import argparse
import math
import os

import numpy as np
from bench_exact import best
from bench_growth import _traced

import scenarios
from nature_game import exact
from nature_game.game.rules import Rules
from nature_game.policies.episodes import Episodes
from nature_game.policies.rollout import driver_policy

GAMMA = 0.9


def solve(rules: Rules, driver: str, budget: float) -> exact.BestResponseNature:
    return exact.best_response_nature(rules, driver_policy(driver, seed=0), budget=budget)


def value_of(rules: Rules, nature: exact.BestResponseNature) -> float:
    nature.__dict__.pop("value", None)  # evaluate afresh
    return nature.value


def sampled(rules, nature, driver: str, games: int, seed: int) -> tuple[float, float]:
    """The rollouts' mean normalised discounted return and its standard error."""
    steps = math.ceil(math.log(1e-6 / 2) / math.log(GAMMA))
    episodes = Episodes(rules, nature, driver_policy(driver), games=games, seed=seed)
    total, discount = np.zeros(games), 1.0
    for turn in episodes.play(steps):
        total += discount * turn.step.reward
        discount *= GAMMA
    sample = (1 - GAMMA) * total
    return float(sample.mean()), float(sample.std(ddof=1) / math.sqrt(games))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--roads", default="R3,fig4")
    parser.add_argument("--driver", default="expert")
    parser.add_argument("--budget", type=float, default=1.0)
    parser.add_argument("--games", type=int, default=4096)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for road in args.roads.split(","):
        rules = Rules(scenarios.get(road))
        nature, solve_s = best(lambda r=rules: solve(r, args.driver, args.budget), args.repeat)
        value, value_s = best(lambda r=rules, n=nature: value_of(r, n), args.repeat)
        _, solve_peak = _traced(lambda r=rules: solve(r, args.driver, args.budget))
        _, value_peak = _traced(lambda r=rules, n=nature: value_of(r, n))
        (mean, se), mc_s = best(
            lambda r=rules, n=nature: sampled(r, n, args.driver, args.games, 1), args.repeat
        )
        _, mc_peak = _traced(lambda r=rules, n=nature: sampled(r, n, args.driver, args.games, 1))
        assert abs(mean - value) < 4 * se, (road, mean, value, se)
        print(
            f"\n{road}: {nature.model.n_states:,} states, {args.driver} against the best "
            f"response at budget {args.budget}: value {value:.6f}, residual "
            f"{nature.residual:.1e}, {nature.sweeps} sweeps"
        )
        print(
            f"exact: solve {solve_s:.2f} s ({solve_peak:.0f} MiB peak), value "
            f"{value_s:.2f} s ({value_peak:.0f} MiB), {solve_s + value_s:.2f} s in all"
        )
        print(
            f"sampled, {args.games:,} games: {mc_s:.2f} s ({mc_peak:.1f} MiB), "
            f"{mean:.6f} +- {1.96 * se:.1e} (95% half-width)"
        )
        print(f"{'half-width':>11s} {'games':>16s} {'sampled (s)':>14s} {'vs exact':>10s}")
        for target in (1e-3, 1e-4, nature.residual):
            needed = math.ceil(args.games * (1.96 * se / target) ** 2)
            seconds = mc_s * needed / args.games
            ratio = seconds / (solve_s + value_s)
            print(f"{target:>11.1e} {needed:>16,} {seconds:>14,.1f} {ratio:>9,.1f}x")


if __name__ == "__main__":
    main()
