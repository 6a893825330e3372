"""Batched episodes of a driver against nature, seeded the one way all of nature-game seeds them.

Every part that plays games (rollouts, feature expectations, demonstrations, MC
control, composition, assessment) plays them through :class:`Episodes`: one
engine of ``B`` games, and one ``SeedSequence`` split into three children, in
this order, for the start lanes, nature's policy and the driver's policy. So a
one-game rollout with seed ``s`` is the episode that ``nature-game play`` shows
with ``--seed s``, and the same seed gives the same games everywhere.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from nature_game.engine import Engine, Step
from nature_game.policy import Policy
from nature_game.rules import Rules
from nature_game.seeding import as_seed_sequence, children

__all__ = ["Episodes", "Turn"]


class Turn(NamedTuple):
    """One step of every game.

    Attributes:
        observation: the driver's observation before it acted, int ``(B, 2 + W)``.
        action: the driver's action, int ``(B,)``.
        step: what the step produced.
    """

    observation: np.ndarray
    action: np.ndarray
    step: Step


class Episodes:
    """``games`` games of ``driver`` against ``nature`` under ``rules``, seeded from ``seed``.

    Args:
        rules: the game.
        nature: nature's policy (bound and re-seeded here).
        driver: the driver's policy (bound and re-seeded here).
        games: ``B``.
        seed: the master seed of these games.
        row: the start row.

    Attributes:
        engine: the engine, for the state between steps.
    """

    def __init__(
        self,
        rules: Rules,
        nature: Policy,
        driver: Policy,
        *,
        games: int,
        seed: int | np.random.SeedSequence,
        row: int = 0,
    ) -> None:
        start, nature_seed, driver_seed = children(as_seed_sequence(seed), 3)
        self.engine = Engine(rules, batch_size=games)
        self.engine.reset(start, row=row)
        self.nature = nature.bind(rules).reset(nature_seed)
        self.driver = driver.bind(rules).reset(driver_seed)

    def play(self, steps: int) -> Iterator[Turn]:
        """Play ``steps`` steps and yield each (each agent acts on its own observation)."""
        engine = self.engine
        for _ in range(steps):
            observation = engine.driver_observation()
            action = self.driver.act(observation, engine.driver_info())
            step = engine.step(self.nature.act(engine.nature_view()), action)
            yield Turn(observation, action, step)
