"""Several policies of one agent side by side in one batch of games.

:class:`Assigned` lets policy ``which[b]`` act in game ``b``, whatever the
policies are (the expert, a composite, a user's nature agent ...): each acts on
its own games' observations. :class:`AssignedTables` does the same for tabular
driver policies with one gather, for the large batches of composition.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from nature_game.base.errors import ParameterError
from nature_game.game.rules import Rules
from nature_game.policies.policy import DRIVER, Policy, SeedLike, faces_its_driver, facing
from nature_game.policies.tabular import (
    KERNEL_DRIVERS,
    KernelRows,
    StateSpace,
    TabularPolicy,
    kernel_space,
    sample_table,
)

__all__ = ["Assigned", "AssignedTables", "faced"]


def _subset(value: Any, index: slice | np.ndarray) -> Any:
    if isinstance(value, Mapping):
        return {key: _subset(item, index) for key, item in value.items()}
    if isinstance(value, tuple):
        return tuple(_subset(item, index) for item in value)
    return value[index]


class Assigned(Policy):
    """Policies of one agent side by side: game ``b`` is played by ``policies[which[b]]``.

    Args:
        policies: the policies, all for the same agent.
        which: int ``(B,)``, the policy of each game.
    """

    def __init__(self, policies: Sequence[Policy], which: np.ndarray | Sequence[int]) -> None:
        super().__init__()
        if not policies:
            raise ParameterError("give at least one policy")
        agents = {policy.agent for policy in policies}
        if len(agents) != 1:
            raise ParameterError(f"the policies act for different agents: {sorted(agents)}")
        self.agent = agents.pop()  # type: ignore[misc]
        self.policies = list(policies)
        self.which = np.asarray(which, dtype=np.int64)
        if self.which.min() < 0 or self.which.max() >= len(self.policies):
            raise ParameterError(f"which must index the {len(self.policies)} policies")
        self.groups: list[slice | np.ndarray] = []
        for j in range(len(self.policies)):
            index = np.flatnonzero(self.which == j)
            contiguous = index.size and index[-1] - index[0] + 1 == index.size
            self.groups.append(slice(int(index[0]), int(index[-1]) + 1) if contiguous else index)

    def _bind(self, rules: Rules) -> None:
        for policy in self.policies:
            policy.bind(rules)

    def reset(self, seed: SeedLike = None) -> Assigned:
        """Re-seed every policy from its own child of ``seed``."""
        super().reset(seed)
        root = (
            self.seed
            if isinstance(self.seed, np.random.SeedSequence)
            else np.random.SeedSequence(self.seed)
        )
        for policy, child in zip(self.policies, root.spawn(len(self.policies)), strict=True):
            policy.reset(child)
        return self

    def kernel_space(self) -> StateSpace | None:
        """The one space the step kernel plays every policy in, or ``None``."""
        spaces = set(map(kernel_space, self.policies))
        return spaces.pop() if len(spaces) == 1 else None  # None when one cannot be played

    def kernel_draws(self, rows: np.ndarray) -> KernelRows:
        """Each policy's draws for its own games, in order, as one stack of tables.

        ``rows``: int ``(T, B)``, as :class:`~nature_game.policies.tabular.KernelRows` says.

        The policies' tables are stacked when first asked for, and again only when a
        policy gives other tables. For policies the kernel plays, in one space
        (:meth:`kernel_space`, which :meth:`nature_game.policies.episodes.Episodes.play_states`
        checks before it asks).
        """
        parts = [
            p.kernel_draws(rows[:, index])
            for p, index in zip(self.policies, self.groups, strict=True)
        ]
        tables = tuple(part.tables for part in parts)
        cached = getattr(self, "_stacked_from", ())
        if len(cached) != len(tables) or any(
            a is not b for a, b in zip(cached, tables, strict=True)
        ):
            self._stacked, self._stacked_from = np.concatenate(tables), tables
        which = np.empty(rows.shape, dtype=np.int64)
        u = np.empty(rows.shape)
        offset = 0
        for part, index in zip(parts, self.groups, strict=True):
            which[:, index] = part.which + offset
            u[:, index] = part.u
            offset += len(part.tables)
        return KernelRows(self._stacked, which, u)

    def act_batch(self, observation: Any, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """Each policy acts in its own games.

        Tabular policies act on their games' state indices, found once for all the
        games when they share a state space (the same draws and actions).
        """
        out: np.ndarray | None = None
        states: dict[int, np.ndarray] = {}  # by the space's id
        for policy, index in zip(self.policies, self.groups, strict=True):
            if isinstance(index, np.ndarray) and index.size == 0:
                continue
            if type(policy) is TabularPolicy:
                space = id(policy.space)
                if space not in states:
                    states[space] = policy.space.index(observation)
                actions = policy.act_states(states[space][index])
            else:
                actions = policy.act_batch(_subset(observation, index), _subset(info, index))
            if out is None:
                out = np.empty((len(self.which), *np.shape(actions)[1:]), dtype=np.int64)
            out[index] = actions
        return out


class AssignedTables(Policy):
    """Tabular driver policies side by side: game ``b`` follows ``tables[which[b]]``.

    Args:
        tables: float ``(N, n_states, 3)``, the policies' tables.
        space: the state space they index.
        which: int ``(B,)``, the table of each game.
    """

    agent = DRIVER

    def __init__(self, tables: np.ndarray, space: StateSpace, which: np.ndarray) -> None:
        super().__init__()
        self.tables, self.space, self.which = tables, space, which

    def _bind(self, rules: Rules) -> None:
        self.space.check(rules, what="the tabular policies")

    def act_batch(self, observation: np.ndarray, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """Each game's action from its own table."""
        state = self.space.index(observation)
        return sample_table(self.tables, state, self.rng, self.which)

    def kernel_space(self) -> StateSpace:
        """The space the step kernel plays these tables in."""
        return self.space

    def kernel_draws(self, rows: np.ndarray) -> KernelRows:
        """The next steps' draws for the step kernel (a :class:`~.tabular.KernelRows`)."""
        which = np.tile(np.asarray(self.which, dtype=np.int64), (len(rows), 1))
        return KernelRows(self.tables, which, self.rng.random(rows.shape))


KERNEL_DRIVERS.update((Assigned, AssignedTables))


def faced(
    natures: Sequence[Policy],
    drivers: Sequence[Policy],
    nature_of: np.ndarray,
    driver_of: np.ndarray,
) -> Assigned:
    """Nature's policy of games ``b``: ``natures[nature_of[b]]`` against ``drivers[driver_of[b]]``.

    :class:`Assigned` ``(natures, nature_of)``, but a nature that answers its driver
    (:meth:`~nature_game.policies.policy.Policy.face`) plays, in each driver's games, its
    own answer to that driver (:func:`~nature_game.policies.policy.facing`): the answer to
    the first driver it meets takes its place in the list, those to the others are added
    after ``natures``, so each pairing has a policy of its own. Where no nature answers
    its driver it is exactly ``Assigned(natures, nature_of)`` (the same seeds: the
    policies keep their places, and the added ones take the children after them).
    """
    policies = list(natures)
    nature_of = np.asarray(nature_of, dtype=np.int64)
    driver_of = np.asarray(driver_of, dtype=np.int64)
    which = nature_of.copy()
    for j, nature in enumerate(natures):
        if not faces_its_driver(nature):
            continue
        mine = nature_of == j
        for k, i in enumerate(np.unique(driver_of[mine])):
            slot = j if k == 0 else len(policies)
            answer = facing(nature, drivers[i])
            if k == 0:
                policies[j] = answer
            else:
                policies.append(answer)
            which[mine & (driver_of == i)] = slot
    return Assigned(policies, which)
