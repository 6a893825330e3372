"""Steps per second: the wrapped AEC loop, raw_env, and the batched engine, side by side.

Run: ``python benchmarks/bench_engine.py [--seconds S]``. Every figure comes from
this one run, so the ratios compare like with like on a shared, noisy machine.

* AEC loops, two of them; a *step* is one agent's turn (``env.step`` once):

  - *benchmark loop*: PettingZoo's own ``pettingzoo.test.performance_benchmark``,
    line for line: ``env.agent_iter(env.num_agents)``, ``env.last()``, a random
    legal action (``random.choice`` over the ``action_mask`` where there is one,
    ``action_space.sample()`` otherwise), ``env.step()``, and a check of
    ``env.terminations`` and ``env.truncations`` after every step;
  - *usage loop*: the loop of PettingZoo's documentation,
    ``for agent in env.agent_iter(): ... env.last() ...
    env.action_space(agent).sample(mask) ... env.step(action)``.

  PettingZoo's rock-paper-scissors (``rps_v2``) runs through the same loops as a
  reference, if pygame is installed (``pip install '.[bench]'``).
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
import warnings

import numpy as np

import nature_game
import scenarios
from nature_game import Engine, Rules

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


def usage_loop_steps_per_second(env, seconds: float) -> float:
    """Agent turns per second of the loop in PettingZoo's documentation."""
    env.reset(seed=0)
    for agent in env.possible_agents:
        env.action_space(agent).seed(0)
    turns = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for agent in env.agent_iter(2000):
            observation, reward, termination, truncation, info = env.last()
            if termination or truncation:
                action = None
            elif isinstance(observation, dict) and "action_mask" in observation:
                action = env.action_space(agent).sample(observation["action_mask"])
            else:
                action = env.action_space(agent).sample()
            env.step(action)
            turns += 1
        if not env.agents:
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
    loops = {"benchmark loop": aec_steps_per_second, "usage loop": usage_loop_steps_per_second}
    rows = []
    rps = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            from pettingzoo.classic import rps_v2

        rps = rps_v2
    except ImportError:
        print("(pygame is not installed: PettingZoo's rock-paper-scissors is left out)")
    wrapped = {}
    for loop, measure in loops.items():
        if rps is not None:
            rows.append(
                (
                    f"rps_v2.env(), wrapped, {loop}",
                    "steps/s",
                    measure(rps.env(max_cycles=10**9), args.seconds),
                )
            )
        wrapped[loop] = measure(nature_game.env(road=ROAD, max_steps=10**9), args.seconds)
        rows.append((f"nature_game.env({ROAD!r}), wrapped, {loop}", "steps/s", wrapped[loop]))
        rows.append(
            (
                f"nature_game.raw_env({ROAD!r}), {loop}",
                "steps/s",
                measure(nature_game.raw_env(road=ROAD, max_steps=10**9), args.seconds),
            )
        )
    engine_rates = {}
    for batch in (1, 256, 4096):
        engine_rates[batch] = engine_env_steps_per_second(batch, args.seconds)
        rows.append((f"Engine, B = {batch}", "env-steps/s", engine_rates[batch]))
    print(f"{'what':58s} {'unit':>12s} {'rate':>12s}")
    for what, unit, rate in rows:
        print(f"{what:58s} {unit:>12s} {rate:12,.0f}")
    print()
    for loop, rate in wrapped.items():
        print(
            f"batched engine at B = 4096 / wrapped AEC {loop}: {engine_rates[4096] / rate:,.0f}x "
            f"(env-steps/s over steps/s); {engine_rates[4096] / (rate / 2):,.0f}x over cycles/s"
        )


if __name__ == "__main__":
    main()
