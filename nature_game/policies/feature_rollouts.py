"""Discounted feature expectations estimated by batched rollouts (the paper's section II.A).

``mu(pi) = E[sum_t gamma^t phi(s_t)]`` of a driver against nature, from the start state,
for a feature map of :mod:`nature_game.game.features`: :func:`feature_expectations` plays
``games`` independent games at once and gives the mean and the standard error of each
component over them; the rollouts are truncated after
:func:`~nature_game.game.features.truncation_steps` steps.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from nature_game.base.errors import ParameterError
from nature_game.game.features import FeatureExpectations, FeatureMap, feature_map, truncation_steps
from nature_game.game.rules import Rules
from nature_game.policies.episodes import Episodes
from nature_game.policies.policy import DRIVER, NATURE, Policy
from nature_game.policies.tabular import kernel_space

__all__ = ["discounted_rollout", "feature_expectations"]


def discounted_rollout(
    driver: Policy,
    nature: Policy,
    rules: Rules,
    features: FeatureMap,
    *,
    gamma: float,
    games: int,
    steps: int,
    seed: np.random.SeedSequence,
    on_state: Callable[[np.ndarray, float], None] | None = None,
) -> np.ndarray:
    """Per game, ``sum_t gamma^t phi(s_t)`` over ``steps`` steps: float ``(games, k)``.

    ``on_state(state, discount)`` is called with the driver's state index (in its
    tabular policy's space) and ``gamma^t`` at every state the driver acts in. A
    tabular driver plays by :meth:`Episodes.play_states`, the same games.

    Raises:
        ParameterError: for ``on_state`` with a driver that is not tabular.
    """
    episodes = Episodes(rules, nature, driver, games=games, seed=seed)
    lane = episodes.engine.lane
    on_paved = rules.road.paved[episodes.engine.row, lane]
    total = features.values(lane, on_paved, np.zeros(games, dtype=bool), rules.lanes)
    if kernel_space(driver) is not None:
        turns = episodes.play_states(steps)
    elif on_state is not None:
        raise ParameterError(f"on_state needs a tabular driver, not {driver!r}")
    else:
        turns = episodes.play_outcomes(steps)
    discount = 1.0
    for step in turns:
        if on_state is not None:
            on_state(step.state, discount)
        discount *= gamma
        features.add_discounted(total, discount, step.lane, step.paved, step.collision, rules.lanes)
    return total


def feature_expectations(
    driver: Policy,
    nature: Policy,
    rules: Rules,
    features: str | FeatureMap = "lanes",
    *,
    gamma: float = 0.9,
    games: int = 1024,
    steps: int | None = None,
    seed: int | np.random.SeedSequence = 0,
) -> FeatureExpectations:
    """Estimate ``mu(driver)`` against ``nature`` by ``games`` batched rollouts.

    Args:
        driver: the driver's policy (bound and re-seeded here).
        nature: nature's policy (bound and re-seeded here).
        rules: the game.
        features: a feature map or its name.
        gamma: the discount.
        games: independent games to average.
        steps: rollout length; by default :func:`truncation_steps` of ``gamma``.
        seed: the master seed.
    """
    if driver.agent != DRIVER or nature.agent != NATURE:
        raise ParameterError("feature_expectations needs a driver policy and a nature policy")
    fmap = feature_map(features)
    steps = truncation_steps(gamma) if steps is None else steps
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    totals = discounted_rollout(
        driver, nature, rules, fmap, gamma=gamma, games=games, steps=steps, seed=seq
    )
    se = (
        totals.std(axis=0, ddof=1) / math.sqrt(games)
        if games > 1
        else np.full(totals.shape[1], np.nan)
    )
    return FeatureExpectations(fmap.names(rules.lanes), totals.mean(axis=0), se, games, gamma)
