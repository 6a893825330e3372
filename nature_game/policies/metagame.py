"""The meta-game of a road (docs/game.md), estimated by playing every pair on the engine.

``G[i, j]`` is the driver's expected reward per step when policy ``i`` drives
against nature's strategy ``j``, on a road or a region; the driver maximises,
nature minimises. :func:`estimate` plays every pair at once on the batched
engine, with standard errors over the games, and gives a
:class:`~nature_game.base.matrix_game.MatrixGame`; :func:`sample_rounds` plays the
meta-game afresh every round, for play in the environment.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from nature_game.base.errors import ParameterError
from nature_game.base.matrix_game import MatrixGame
from nature_game.base.seeding import as_seed_sequence, child
from nature_game.game.rules import Rules
from nature_game.policies.episodes import Episodes
from nature_game.policies.policy import DRIVER, NATURE, Policy
from nature_game.policies.stacked import Assigned, faced

__all__ = ["ROUNDS_PER_BATCH", "estimate", "sample_rounds"]


def _check_sides(drivers: Mapping[str, Policy], natures: Mapping[str, Policy]) -> None:
    if not drivers or not natures:
        raise ParameterError("the meta-game needs at least one driver and one nature strategy")
    for name, policy in drivers.items():
        if policy.agent != DRIVER:
            raise ParameterError(f"{name!r} is not a driver policy")
    for name, policy in natures.items():
        if policy.agent != NATURE:
            raise ParameterError(f"{name!r} is not a nature policy")


def _play_pairs(
    drivers: Sequence[Policy],
    natures: Sequence[Policy],
    rules: Rules,
    *,
    games: int,
    steps: int,
    seed: int | np.random.SeedSequence,
) -> np.ndarray:
    """Mean per-step reward of ``games`` games of every pair, at once: ``(m, n, games)``.

    A nature that answers its driver plays, against each driver, its answer to that one
    (:func:`~nature_game.policies.stacked.faced`).
    """
    m, n = len(drivers), len(natures)
    block = np.arange(m * n * games) // games  # i * n + j
    driver = Assigned(list(drivers), block // n)
    nature = faced(list(natures), list(drivers), block % n, block // n)
    episodes = Episodes(rules, nature, driver, games=m * n * games, seed=seed)
    reward = np.zeros(m * n * games)
    for _, _, step in episodes.play(steps):
        reward += step.reward
    return (reward / steps).reshape(m, n, games)


def estimate(
    drivers: Mapping[str, Policy],
    natures: Mapping[str, Policy],
    rules: Rules,
    *,
    games: int = 256,
    steps: int = 200,
    seed: int | np.random.SeedSequence = 0,
) -> MatrixGame:
    """Estimate the meta-game on ``rules.road``: every driver against every nature strategy.

    ``G[i, j]`` is the mean per-step reward of driver ``i`` against nature
    ``j`` over ``games`` games of ``steps`` steps, its standard error from the
    spread over games; all ``m * n * games`` games are played at once.

    Returns:
        The zero-sum :class:`MatrixGame` (the driver maximises ``G``) with standard errors.
    """
    _check_sides(drivers, natures)
    per_game = _play_pairs(
        list(drivers.values()), list(natures.values()), rules, games=games, steps=steps, seed=seed
    )
    se = per_game.std(axis=2, ddof=1) / math.sqrt(games) if games > 1 else None
    return MatrixGame.zero_sum(per_game.mean(axis=2), list(drivers), list(natures), se)


#: Rounds whose episodes :func:`sample_rounds` plays in one batch (part of what a seed means).
ROUNDS_PER_BATCH = 64


def sample_rounds(
    drivers: Mapping[str, Policy],
    natures: Mapping[str, Policy],
    rules: Rules,
    *,
    rounds: int,
    steps: int = 200,
    seed: int | np.random.SeedSequence = 0,
) -> np.ndarray:
    """The meta-game played afresh in the environment every round: ``(rounds, m, n)``.

    Entry ``[t, i, j]`` is the mean per-step reward of one episode of ``steps``
    steps of driver ``i`` against nature's strategy ``j``, a new episode for
    every round and pair; its expectation is :func:`estimate`'s ``G[i, j]``.
    The episodes of :data:`ROUNDS_PER_BATCH` rounds are played at once, those of
    batch ``b`` seeded from child ``b`` of ``seed`` (:func:`nature_game.base.seeding.child`);
    a last, partial batch is played whole and cut, so round ``t``'s payoffs depend
    only on the seed and ``t``, not on how many rounds are asked for.
    """
    _check_sides(drivers, natures)
    if rounds < 1 or steps < 1:
        raise ParameterError(f"rounds and steps must be positive, not {rounds} and {steps}")
    root = as_seed_sequence(seed)
    batches = [
        _play_pairs(
            list(drivers.values()),
            list(natures.values()),
            rules,
            games=ROUNDS_PER_BATCH,
            steps=steps,
            seed=child(root, batch),
        )
        for batch in range(-(-rounds // ROUNDS_PER_BATCH))
    ]
    return np.moveaxis(np.concatenate(batches, axis=2), 2, 0)[:rounds]
