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

from nature_game.base.errors import ParameterError
from nature_game.base.seeding import as_seed_sequence, children
from nature_game.game.engine import Engine, Step, TabularStep
from nature_game.game.rules import Rules
from nature_game.policies.nature import Nature
from nature_game.policies.policy import Policy, facing
from nature_game.policies.tabular import kernel_space

__all__ = ["DRAWS_AHEAD", "Episodes", "Turn"]

#: The game-steps a tabular driver draws for at once in :meth:`Episodes.play_states`: the
#: steps of a block are ``DRAWS_AHEAD // B`` (at least one). Small batches then pay for
#: one draw a block rather than a step; the block's draws take 16 bytes a game-step.
DRAWS_AHEAD = 1 << 16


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
        nature: nature's policy (told its driver by
            :func:`~nature_game.policies.policy.facing`, then bound and re-seeded here).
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
        self.nature = facing(nature, driver).bind(rules).reset(nature_seed)
        self.driver = driver.bind(rules).reset(driver_seed)

    def play(self, steps: int) -> Iterator[Turn]:
        """Play ``steps`` steps and yield each (each agent acts on its own observation)."""
        engine = self.engine
        for _ in range(steps):
            observation = engine.driver_observation()
            action = self.driver.act(observation, engine.driver_info())
            step = engine.step(self.nature.act(engine.nature_view()), action)
            yield Turn(observation, action, step)

    def play_outcomes(self, steps: int, space: object = None) -> Iterator[TabularStep]:
        """:meth:`play`, each step as a :class:`TabularStep`.

        The state is the index of the driver's observation in ``space`` (``None``
        without one); then its action and what it met.
        """
        for observation, action, step in self.play(steps):
            state = None if space is None else space.index(observation)
            yield TabularStep(
                state, action, step.lane, ~step.deviation, step.collision, step.reward
            )

    @property
    def compiled(self) -> bool:
        """Whether :meth:`play_states` plays these games in one kernel a step.

        It does for a tabular driver the kernel can play
        (:func:`~nature_game.policies.tabular.kernel_space`: a
        :class:`~nature_game.policies.tabular.TabularPolicy`, tables side by side, a composite,
        or such policies :class:`~nature_game.policies.stacked.Assigned` to the games)
        against a :class:`~nature_game.policies.nature.Nature` of a built-in car strategy (or a
        mixture of them) with fixed terrain, in a game without terrain control.
        """
        return (
            kernel_space(self.driver) is not None
            and type(self.nature) is Nature
            and self.nature.compiled
            and not self.engine.rules.terrain_control
        )

    def play_states(self, steps: int) -> Iterator[TabularStep]:
        """Play ``steps`` steps of a tabular driver; yield each as a :class:`TabularStep`.

        The same games as :meth:`play`, given by the driver's state index rather than
        its observation. When :attr:`compiled`, each step is one kernel
        (:meth:`Engine.step_tabular`), fed the draws the policies would make, in their
        order (the driver's ``kernel_draws``); else it is :meth:`play`. The driver
        draws for up to :data:`DRAWS_AHEAD` game-steps at a time (its rows are known in
        advance), so after a loop stopped early its generator is ahead of the games.

        Raises:
            ParameterError: when the driver has no state space.
        """
        space = kernel_space(self.driver) or getattr(self.driver, "space", None)
        if space is None:
            raise ParameterError(f"play_states needs a tabular driver, not {self.driver!r}")
        if not self.compiled:
            yield from self.play_outcomes(steps, space)
            return
        engine, driver, nature = self.engine, self.driver, self.nature
        games = engine.batch_size
        paved_at_spawn = nature.paved_at_spawn()
        block = max(1, DRAWS_AHEAD // games)
        for first in range(0, steps, block):
            # the driver's draws for the block's steps at once, as its act_batch draws them
            plan = driver.kernel_draws(engine.rows_ahead(min(block, steps - first)))
            for u, which in zip(plan.u, plan.which, strict=True):
                draws = nature.cars.draw(nature.rng, games)  # as Nature.act_batch draws
                yield engine.step_tabular(plan.tables, space, u, draws, paved_at_spawn, which)
