"""Steps per second: the wrapped AEC loop, raw_env, and the batched engine, side by side.

Run: ``python benchmarks/bench_engine.py [--seconds S]``. Every figure comes from
this one run, so the ratios compare like with like on a shared, noisy machine.

* AEC loops follow PettingZoo's own ``performance_benchmark``: ``env.agent_iter()``,
  ``env.last()``, a random legal action (``random.choice`` over the
  ``action_mask`` where there is one, ``action_space.sample()`` otherwise),
  ``env.step()``; a *step* is one agent's turn. PettingZoo's rock-paper-scissors
  (``rps_v2``) runs through the same loop as a reference, if pygame is installed.
* The batched engine plays ``B`` games at once; each step draws a uniformly
  random legal action for nature (from its action mask) and a random action
  for the driver in every game, then steps all games. An *env-step* is one
  game advancing one step, a full cycle of both agents: so the AEC loop's
  cycles per second are its steps per second divided by two.
"""

from __future__ import annotations

import argparse
import random
import time

import numpy as np

import nature_game
from nature_game import Engine, Rules
import scenarios

ROAD = "fig4"


def aec_steps_per_second(env, seconds: float) -> float:
    """Agent turns per second of PettingZoo's performance_benchmark loop."""
    env.reset(seed=0)
    turns = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for agent in env.agent_iter(env.num_agents):
            obs, reward, termination, truncation, info = env.last()
            if termination or truncation:
                action = None
            elif isinstance(obs, dict) and "action_mask" in obs:
                action = random.choice(np.flatnonzero(obs["action_mask"]).tolist())
            else:
                action = env.action_space(agent).sample()
            env.step(action)
            turns += 1
            if all(env.terminations.values()) or all(env.truncations.values()):
                env.reset()
    return turns / (time.perf_counter() - start)


def random_legal(mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One uniformly random legal action per row of a bool mask ``(B, n)``."""
    cumulative = np.cumsum(mask, axis=1)
    k = (rng.random(len(mask)) * cumulative[:, -1]).astype(np.int64)
    return (cumulative <= k[:, None]).sum(axis=1)


def engine_env_steps_per_second(batch: int, seconds: float) -> float:
    engine = Engine(Rules(scenarios.get(ROAD)), batch_size=batch)
    engine.reset(seed=0)
    rng = np.random.default_rng(0)
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(16):
            nature = random_legal(engine.nature_mask(), rng)
            driver = rng.integers(0, 3, size=batch)
            engine.step(nature, driver)
        steps += 16
    return batch * steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="time per measurement")
    args = parser.parse_args()
    random.seed(0)
    rows = []
    try:
        from pettingzoo.classic import rps_v2

        rows.append(("rps_v2, wrapped AEC loop (reference)", "steps/s",
                     aec_steps_per_second(rps_v2.env(max_cycles=10**9), args.seconds)))
    except ImportError:
        print("(pygame is not installed: skipping PettingZoo's rock-paper-scissors)")
    wrapped = aec_steps_per_second(nature_game.env(road=ROAD, max_steps=10**9), args.seconds)
    rows.append((f"nature_game.env({ROAD!r}), wrapped AEC loop", "steps/s", wrapped))
    rows.append((f"nature_game.raw_env({ROAD!r}), AEC loop", "steps/s",
                 aec_steps_per_second(nature_game.raw_env(road=ROAD, max_steps=10**9), args.seconds)))
    engine_rates = {}
    for batch in (1, 256, 4096):
        engine_rates[batch] = engine_env_steps_per_second(batch, args.seconds)
        rows.append((f"Engine, B = {batch}", "env-steps/s", engine_rates[batch]))
    print(f"{'what':48s} {'unit':>12s} {'rate':>14s}")
    for what, unit, rate in rows:
        print(f"{what:48s} {unit:>12s} {rate:14,.0f}")
    print()
    print(f"wrapped AEC loop, cycles/s (= steps/s / 2): {wrapped / 2:,.0f}")
    print(f"batched engine B=4096 / wrapped AEC loop (env-steps/s over steps/s): "
          f"{engine_rates[4096] / wrapped:,.0f}x")
    print(f"batched engine B=4096 / wrapped AEC loop (env-steps/s over cycles/s): "
          f"{engine_rates[4096] / (wrapped / 2):,.0f}x")


if __name__ == "__main__":
    main()
