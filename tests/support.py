"""Helpers shared by the tests: hypothesis strategies and an independent oracle of the rules."""

from __future__ import annotations

import math
import signal
import subprocess
from pathlib import Path

import numpy as np
from hypothesis import strategies as st
from scipy.stats import norm

from nature_game import Road
from nature_game.game.features import truncation_steps
from nature_game.policies.episodes import Episodes

#: The repository's root (the tests sit in folders that mirror the packages).
ROOT = Path(__file__).resolve().parents[1]

#: The chance that a test comparing Monte Carlo estimates with exact values fails on a
#: correct build, over all its comparisons: one seed in a thousand.
FALSE_ALARM = 1e-3


def z_bound(comparisons: int, false_alarm: float = FALSE_ALARM) -> float:
    """The |z| that ``comparisons`` two-sided normal tests may reach with ``false_alarm`` in all.

    Bonferroni: each comparison at level ``false_alarm / comparisons``, so the chance
    that any of them exceeds the bound when every estimate is unbiased is at most
    ``false_alarm`` (for 1 comparison 3.29, 10: 3.89, 100: 4.42, 1,000: 4.89).
    """
    return float(norm.isf(false_alarm / (2 * comparisons)))


def rollout_z(rules, nature, driver, value: float, *, gamma: float = 0.9, seed: int = 7) -> float:
    """How many standard errors sampled games put an exact normalised value off.

    4,000 games of 150 steps (``gamma^150 < 2e-7``: the truncation is far below the error)
    of ``driver`` against ``nature`` in the batched engine; ``z`` of their mean normalised
    discounted return ``(1 - gamma) sum_t gamma^t r_t`` against ``value``.
    """
    games, steps = 4000, 150
    episodes = Episodes(rules, nature, driver, games=games, seed=seed)
    total, discount = np.zeros(games), 1.0
    for turn in episodes.play(steps):
        total += discount * turn.step.reward
        discount *= gamma
    sample = (1 - gamma) * total
    return float((sample.mean() - value) / (sample.std(ddof=1) / np.sqrt(games)))


def mwal_delta(k: int, iterations: int) -> float:
    """Syed & Schapire's Delta_T for ``k`` features: ``sqrt(2 ln k / T) + ln k / T`` (Theorem 2)."""
    return math.sqrt(2 * math.log(k) / iterations) + math.log(k) / iterations


def truncation_bounds(gamma: float) -> tuple[float, float]:
    """What truncating a discounted sum at ``truncation_steps(gamma)`` can cost.

    Returns ``(tail, truncation)``: the dropped tail ``sum_{t > n} gamma^t`` of one feature
    expectation (phi in [0, 1]), and ``2 gamma^n / (1 - gamma)``, how far two truncated
    feature expectations of the same occupancy can differ (each occupancy exceeds the
    truncated one by a mass of ``gamma^n / (1 - gamma)`` at most, and each drops a tail of
    at most that).
    """
    n = truncation_steps(gamma)
    return gamma ** (n + 1) / (1 - gamma), 2 * gamma**n / (1 - gamma)


@st.composite
def roads(draw, *, max_lanes: int = 6, max_regions: int = 3, region_lengths=(1, 2, 5)):
    """Random 0/1 roads of a few regions (and, now and then, in-between navigability)."""
    region_length = draw(st.sampled_from(region_lengths))
    lanes = draw(st.integers(1, max_lanes))
    rows = region_length * draw(st.integers(1, max_regions))
    digits = draw(
        st.lists(
            st.lists(st.sampled_from([0, 9, 0, 9, 4]), min_size=lanes, max_size=lanes),
            min_size=rows,
            max_size=rows,
        )
    )
    return Road(np.array(digits) / 9, region_length)


class ReferenceGame:
    """One game played by the words of docs/game.md ("One time step"), in plain Python: the oracle.

    It shares no code with the engine: cars are a dict ``lane -> distance``.
    """

    def __init__(
        self,
        road: Road,
        *,
        horizon=5,
        max_spawn=2,
        rewards=(0.0, -1.0, -1.0),
        terrain=None,
        row=0,
        lane=0,
    ):
        self.paved = [[bool(v >= 0.5) for v in r] for r in road.navigability]
        self.lanes, self.length, self.horizon = road.lanes, road.length, horizon
        self.max_spawn = max_spawn
        self.paved_reward, self.unpaved_reward, self.collision_reward = rewards
        self.row, self.lane, self.cars = row, lane, {}

    def free_lanes(self):
        return [lane for lane in range(self.lanes) if lane not in self.cars]

    def step(self, spawn_lanes, action):
        """Apply nature's lanes and the driver's action; return (reward, deviation, collision)."""
        assert len(spawn_lanes) <= self.max_spawn
        assert all(lane not in self.cars for lane in spawn_lanes), "the mask rules this out"
        # 2. the driver's action: moving past the edge leaves the lane unchanged
        new_lane = self.lane + (action - 1)
        if not 0 <= new_lane < self.lanes:
            new_lane = self.lane
        # 3. the world: the driver moves and advances one row, the road repeats
        self.lane, self.row = new_lane, (self.row + 1) % self.length
        collision = False
        cars = {}
        for lane, distance in self.cars.items():
            distance -= 1
            if distance == 0:
                collision = collision or lane == self.lane
                continue  # every car at distance 0 is removed
            cars[lane] = distance
        for lane in spawn_lanes:
            cars[lane] = self.horizon
        self.cars = cars
        # 4. the reward of the cell moved into
        paved = self.paved[self.row][self.lane]
        reward = (self.paved_reward if paved else self.unpaved_reward) + (
            self.collision_reward if collision else 0.0
        )
        return reward, not paved, collision

    def distances(self):
        return [self.cars.get(lane, self.horizon + 1) for lane in range(self.lanes)]


def start_as_a_terminal_would(argv: list[str], **options) -> subprocess.Popen:
    """``subprocess.Popen(argv, **options)`` with SIGINT as a terminal's foreground job has it.

    A shell without job control starts a background job (``pytest ... &``, a CI runner's
    step) with SIGINT ignored, and an ignored signal stays ignored across ``exec``: a
    command started from there rightly ignores Ctrl-C, and a test that sends it one would
    see it run to the end (status 0). A handled signal, unlike an ignored one, is reset to
    its default by ``exec``, so Python's own handler is installed (and SIGINT unblocked) in
    this process while the command is started.
    """
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    try:
        return subprocess.Popen(argv, **options)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        signal.signal(signal.SIGINT, previous)
