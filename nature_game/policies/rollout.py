"""Batched rollouts: a driver policy against a nature policy, ``B`` games at once.

:func:`rollout` plays ``games`` independent games of ``steps`` steps each on
the batched engine and summarises each game in one row of a tidy
``pandas.DataFrame``. All its randomness comes from one master ``seed``:
the start lanes, nature and the driver are seeded from it as
:class:`~nature_game.policies.episodes.Episodes` seeds every game, so the same seed
gives the same frame.

Example:
    >>> from nature_game import rollout
    >>> frame = rollout("random", "mixture", "R3", games=8, steps=100, seed=0)
    >>> list(frame.columns[:6])
    ['seed', 'game', 'steps', 'deviations', 'collisions', 'reward']
    >>> int(frame["steps"].sum())
    800
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import scenarios
from nature_game.base import checks
from nature_game.base.errors import ParameterError, UnknownNameError
from nature_game.game.road import Road
from nature_game.game.rules import Rules
from nature_game.policies.episodes import Episodes
from nature_game.policies.expert import Expert
from nature_game.policies.nature import nature_policy
from nature_game.policies.policy import DRIVER, NATURE, Policy, RandomDriver, load_policy
from nature_game.policies.tabular import TabularPolicy

__all__ = ["DRIVERS", "DRIVER_ENTRY_POINTS", "driver_policy", "resolve_policy", "rollout"]

#: The built-in driver policies by name.
DRIVERS: dict[str, type[Policy]] = {"random": RandomDriver, "expert": Expert}


#: The entry-point group where installed packages offer driver policies.
DRIVER_ENTRY_POINTS = "nature_game.drivers"


def driver_policy(name: str, *, seed: int | None = None) -> Policy:
    """A driver policy: built in, learned (its ``.npz`` file), or a user's ``"module:Name"``.

    ``driver_policy("expert", seed=0)``, ``driver_policy("results/primitives/R3.npz")``.
    """
    if name in DRIVERS:
        return DRIVERS[name](seed=seed)
    if name.endswith(".npz") and Path(name).is_file():
        return TabularPolicy.load(name, seed=seed)
    user = load_policy(name, DRIVER, seed=seed, group=DRIVER_ENTRY_POINTS)
    if user is not None:
        return user
    raise UnknownNameError(
        "driver policy (or policy file)", name, [*DRIVERS, "PATH.npz", "module:Name"]
    )


def resolve_policy(policy: Policy | str, agent: str) -> Policy:
    """A policy object as given (checking its agent), or the built-in one it names."""
    if isinstance(policy, str):
        return nature_policy(policy) if agent == NATURE else driver_policy(policy)
    if not isinstance(policy, Policy):
        raise ParameterError(f"expected a Policy or a policy name for {agent}, not {policy!r}")
    if policy.agent != agent:
        raise ParameterError(f"{policy!r} acts for {policy.agent}, not for {agent}")
    return policy


def rollout(
    driver: Policy | str,
    nature: Policy | str,
    road: Road | str | PathLike[str] | Rules,
    *,
    games: int = 64,
    steps: int = 1000,
    seed: int = 0,
    start_row: int = 0,
    **rules_options: Any,
) -> pd.DataFrame:
    """Play ``games`` games of ``driver`` against ``nature`` and summarise each.

    The policies are bound to the game and re-seeded from ``seed``.

    Args:
        driver: a driver policy, or a name from :data:`DRIVERS`.
        nature: a nature policy, or a built-in strategy name.
        road: a ``Road``, a built-in road name or a road file; or complete
            ``Rules`` (then ``rules_options`` must be empty).
        games: ``B``, how many games to play at once.
        steps: how many steps each game lasts.
        seed: the master seed.
        start_row: the row every game starts at.
        **rules_options: ``horizon``, ``max_spawn``, the rewards,
            ``terrain_control`` (see :class:`~nature_game.game.rules.Rules`).

    Returns:
        One row per game: ``seed``, ``game``, ``steps``, ``deviations`` and
        ``collisions`` (counts), ``reward`` (the driver's total), then
        ``lane_use_0`` .. ``lane_use_{W-1}``, the share of steps that ended in
        each lane.
    """
    if isinstance(road, Rules):
        if rules_options:
            raise ParameterError(f"pass Rules or rule options, not both: {sorted(rules_options)}")
        rules = road
    else:
        rules = Rules(scenarios.resolve(road), **rules_options)
    steps = checks.positive_integer("steps", steps)
    episodes = Episodes(
        rules,
        resolve_policy(nature, NATURE),
        resolve_policy(driver, DRIVER),
        games=games,
        seed=seed,
        row=start_row,
    )
    deviations = np.zeros(games, dtype=np.int64)
    collisions = np.zeros(games, dtype=np.int64)
    reward = np.zeros(games, dtype=np.float64)
    lane_steps = np.zeros((games, rules.lanes), dtype=np.int64)
    game_index = np.arange(games)
    for _, _, step in episodes.play(steps):
        deviations += step.deviation
        collisions += step.collision
        reward += step.reward
        lane_steps[game_index, step.lane] += 1

    frame = pd.DataFrame(
        {
            "seed": np.full(games, seed, dtype=np.int64),
            "game": np.arange(games, dtype=np.int64),
            "steps": np.full(games, steps, dtype=np.int64),
            "deviations": deviations,
            "collisions": collisions,
            "reward": reward,
        }
    )
    for lane in range(rules.lanes):
        frame[f"lane_use_{lane}"] = lane_steps[:, lane] / steps
    return frame
