"""Exact evaluation of a primitive against Monte Carlo rollouts to the same accuracy.

Run: ``python benchmarks/bench_exact.py [--road R3] [--steps 200]``

A primitive (an epsilon-soft table over the driver's observations, seeded) on a 5x5 basis road
against the paper's nature (``mixture``), its expected reward per step over episodes of
``--steps`` steps from row 0: what the meta-game and the assessment estimate. Side by side:

* **exact**: building the model of the road and nature (:func:`nature_game.exact.build_model`,
  once per road and nature, shared by every primitive) and the exact evaluation
  (:func:`nature_game.exact.evaluate`), whose error is rounding;
* **Monte Carlo**: :func:`nature_game.policies.rollout.rollout` of ``G`` games. Its standard error
  falls as ``1 / sqrt(G)``; the time to a target standard error is measured at 4,096 games and
  scaled by ``(se / target) ** 2`` (the rollouts' time is linear in ``G``), and measured
  directly where that is under half a minute.

Each time is the best of three. The exact value is checked to lie within 4 standard errors of
every Monte Carlo estimate.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import scenarios
from nature_game import exact
from nature_game.game.rules import Rules
from nature_game.policies.rollout import rollout
from nature_game.policies.tabular import StateSpace, TabularPolicy

TARGETS = (1e-3, 1e-4, 1e-5)


def best(run, repeat: int = 3) -> tuple[object, float]:
    """``run()``'s result and its shortest time of ``repeat``."""
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return result, min(times)


def monte_carlo(policy, rules, games: int, steps: int, seed: int) -> tuple[float, float]:
    """The mean reward per step of ``games`` rollouts and its standard error."""
    frame = rollout(policy, "mixture", rules, games=games, steps=steps, seed=seed)
    per_game = frame["reward"].to_numpy() / steps
    return float(per_game.mean()), float(per_game.std(ddof=1) / math.sqrt(games))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road", default="R3")
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    rules = Rules(scenarios.get(args.road))
    space = StateSpace.of(rules)
    rng = np.random.default_rng(0)
    policy = TabularPolicy(0.9 * rng.dirichlet(np.ones(3), space.n_states) + 0.1 / 3, space)
    model, build_s = best(lambda: exact.build_model(rules, "mixture"))
    evaluation, eval_s = best(lambda: exact.evaluate(model, policy, steps=args.steps))
    value = evaluation.reward_per_step
    print(f"road {args.road}, nature mixture, {args.steps} steps, {model.n_states:,} states")
    print(f"exact: build {build_s:.3f} s, evaluate {eval_s:.3f} s; reward per step {value:.6f}")
    games = 4096
    (mean, se), mc_s = best(lambda: monte_carlo(policy, rules, games, args.steps, 1))
    assert abs(mean - value) < 4 * se, (mean, value, se)
    print(f"Monte Carlo, {games:,} games: {mc_s:.3f} s, {mean:.6f} +- {se:.2e} (se)")
    print(
        f"{'target se':>10s} {'games':>14s} {'MC time (s)':>12s} "
        f"{'vs evaluate':>12s} {'vs both':>9s}"
    )
    for k, target in enumerate(TARGETS):
        needed = math.ceil(games * (se / target) ** 2)
        seconds = mc_s * needed / games
        how = "scaled"
        if seconds < 30:  # measure directly where it takes less than half a minute
            (mean_k, se_k), seconds = best(
                lambda n=needed, k=k: monte_carlo(policy, rules, n, args.steps, 2 + k), repeat=1
            )
            assert abs(mean_k - value) < 4 * se_k, (mean_k, value, se_k)
            how = f"measured, se {se_k:.1e}"
        print(
            f"{target:10.0e} {needed:14,d} {seconds:12.2f} {seconds / eval_s:11.1f}x "
            f"{seconds / (eval_s + build_s):8.1f}x  ({how})"
        )


if __name__ == "__main__":
    main()
