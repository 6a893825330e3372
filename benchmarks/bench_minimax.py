"""The game's exact value and the double oracle: time and memory.

Run: ``python benchmarks/bench_minimax.py [--budget 0.5] [--rounds 2]``

* **minimax per road**: :func:`nature_game.exact.minimax` (building the model of every
  legal spawn set, then Shapley's value iteration with a compiled 3 x K simplex per state)
  on a basis road (one region), ``fig4`` (three regions) and ``fig5``; wall time, sweeps,
  the time per sweep and per state, and the peak of the memory Python allocates
  (``tracemalloc``: numpy's arrays, the model's included);
* **how it grows**: the same on an all-paved road of 5 rows with 3 to 6 lanes (horizon 3),
  and on ``R3`` with horizon 1 to 5;
* **the double oracle**: :func:`nature_game.learning.growth.grow` from the legacy library
  (``R1``, ``R3``) on ``NARROW``, its time per round, at horizon 3 and 5.

The first call compiles the sweep (numba, cached on disk); a warm-up solve runs first.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc
from pathlib import Path

import numpy as np

import scenarios
from nature_game import Road, Rules, exact
from nature_game.learning.growth import grow
from nature_game.learning.primitives import Library, load_library, rules_signature
from nature_game.policies.tabular import StateSpace

LEGACY = Path(__file__).parents[1] / "tests" / "data" / "legacy" / "library"


def measured(run) -> tuple[object, float, float]:
    """``run()``'s result, its wall time and the peak of traced memory in MiB."""
    tracemalloc.start()
    start = time.perf_counter()
    result = run()
    seconds = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return result, seconds, peak


def minimax_row(label: str, rules: Rules, budget: float) -> None:
    game, seconds, peak = measured(lambda: exact.minimax(rules, budget=budget))
    states = game.model.n_states
    print(
        f"| {label} | {rules.lanes} | {rules.horizon} | {states:,} | {game.iterations} | "
        f"{seconds:.2f} | {1e3 * seconds / game.iterations:.0f} | "
        f"{1e9 * seconds / game.iterations / states:.0f} | {peak:.0f} | {game.value:.4f} |"
    )


def header() -> None:
    print(
        "| road | lanes | horizon | states | sweeps | seconds | ms/sweep | ns/state/sweep "
        "| peak MiB | value |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=float, default=0.5)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    exact.minimax(Rules(scenarios.get("R1"), horizon=1), budget=args.budget)  # compile
    print(f"minimax, budget {args.budget}, gamma 0.9, tolerance 1e-6\n")
    header()
    for name in ("R3", "NARROW", "fig4", "fig5"):
        minimax_row(name, Rules(scenarios.get(name)), args.budget)
    print("\nlanes (5 rows, all paved, horizon 3)\n")
    header()
    for lanes in (3, 4, 5, 6):
        minimax_row("paved", Rules(Road(np.ones((5, lanes)), region_length=5), horizon=3), 0.5)
    print("\nhorizon (R3)\n")
    header()
    for horizon in (1, 2, 3, 4, 5):
        minimax_row("R3", Rules(scenarios.get("R3"), horizon=horizon), args.budget)
    print(f"\nthe double oracle on NARROW, budget {args.budget}\n")
    print("| horizon | round | primitives | seconds | exploitability |")
    print("|---:|---:|---:|---:|---:|")
    for horizon in (3, 5):
        rules = Rules(scenarios.get("NARROW"), horizon=horizon)
        if horizon == 5:
            library = load_library(LEGACY)
        else:
            space = StateSpace.of(rules)
            primitives = {}
            for name in ("R1", "R3"):
                model = exact.build_model(Rules(scenarios.get(name), horizon=horizon), "mixture")
                table = exact.value_iteration(model, gamma=0.9).table
                primitives[name] = exact.observation_policy(model, table)
            assert primitives["R1"].space == space
            library = Library(primitives, {}, rules_signature(rules))
        growth = grow(rules, library, budget=args.budget, epsilon=1e-3, rounds=args.rounds)
        for row in growth.table.itertuples():
            print(
                f"| {horizon} | {row.round} | {row.primitives} | {row.seconds:.1f} | "
                f"{row.exploitability:.4f} |"
            )


if __name__ == "__main__":
    main()
