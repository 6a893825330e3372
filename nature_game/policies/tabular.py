"""Tabular driver policies: an action distribution for every driver observation.

The driver observes its lane, its row within the region and, per lane, the
distance to the car ahead (``1..H``, or ``H + 1`` for none): docs/game.md, "One time step".
:class:`StateSpace` numbers these observations ``0 .. n_states - 1``, and a
:class:`TabularPolicy` holds a row of three action probabilities (left, stay,
right) per state. Policies are saved to and loaded from ``.npz`` files with
their metadata.

Example:
    >>> import scenarios
    >>> from nature_game import Rules
    >>> space = StateSpace.of(Rules(scenarios.get("R3")))
    >>> space.n_states
    194400
    >>> policy = TabularPolicy.uniform(space)
    >>> policy.probabilities(np.array([[2, 0, 6, 6, 6, 6, 6]])).tolist()
    [[0.3333333333333333, 0.3333333333333333, 0.3333333333333333]]
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from nature_game.base.errors import NatureGameError, ParameterError
from nature_game.base.inputs import load_arrays, real_array
from nature_game.game import kernels
from nature_game.game.rules import Rules
from nature_game.policies.policy import DRIVER, Policy, SeedLike

__all__ = ["MAX_STATES", "PolicyFileError", "StateSpace", "TabularPolicy"]

#: The most states a tabular policy may have (a table of 3 float64 per state).
MAX_STATES = 20_000_000
_FORMAT = "nature-game tabular policy"
#: The ``format`` in the header of a tabular (driver) policy's file.
FILE_FORMAT = _FORMAT
_FORMAT_VERSION = 1
N_ACTIONS = 3


class PolicyFileError(NatureGameError, ValueError):
    """A policy file that cannot be read, or that does not fit the game."""


@dataclass(frozen=True)
class StateSpace:
    """The driver's observations, numbered: ``lanes * region_length * (H + 1) ** lanes`` states.

    The index of an observation ``[lane, row_in_region, d_0, .., d_{W-1}]`` is
    ``(lane * region_length + row_in_region) * (H + 1) ** W + sum_l (d_l - 1) * (H + 1) ** l``.
    """

    lanes: int
    region_length: int
    horizon: int

    def __post_init__(self) -> None:
        if self.n_states > MAX_STATES:
            raise ParameterError(
                f"a tabular policy for {self.lanes} lanes, regions of {self.region_length} rows "
                f"and horizon {self.horizon} needs {self.n_states:,} states "
                f"(about {self.n_states * N_ACTIONS * 8 / 2**30:.1f} GiB); "
                f"the most is {MAX_STATES:,}"
            )

    @classmethod
    def of(cls, rules: Rules) -> StateSpace:
        """The state space of the driver in the game of ``rules``."""
        return cls(rules.lanes, rules.road.region_length, rules.horizon)

    @property
    def n_states(self) -> int:
        """How many observations there are."""
        return self.lanes * self.region_length * (self.horizon + 1) ** self.lanes

    def kernel_index(self) -> tuple[np.ndarray, int, int, int]:
        """:meth:`index` as :func:`nature_game.game.kernels.step_tabular` computes it.

        The weights of the observation's entries, the offset, the cap on a distance
        (none: ``H + 1``), and the region length.
        """
        strides, offset = self._strides
        return strides, offset, self.horizon + 1, self.region_length

    @functools.cached_property
    def _strides(self) -> tuple[np.ndarray, int]:
        base = self.horizon + 1
        car = base ** np.arange(self.lanes, dtype=np.int64)
        block = base**self.lanes
        strides = np.concatenate(([self.region_length * block, block], car))
        return strides, int(car.sum())

    def index(self, observation: np.ndarray) -> np.ndarray:
        """The state index of each observation, int ``(B,)`` from int ``(B, 2 + W)``."""
        strides, offset = self._strides
        return np.asarray(observation, dtype=np.int64) @ strides - offset

    def observation(self, index: np.ndarray) -> np.ndarray:
        """The observations of state indices (the inverse of :meth:`index`), int ``(B, 2 + W)``."""
        index = np.asarray(index, dtype=np.int64)
        base = self.horizon + 1
        block = base**self.lanes
        out = np.empty((len(index), 2 + self.lanes), dtype=np.int64)
        cell, cars = np.divmod(index, block)
        out[:, 0], out[:, 1] = np.divmod(cell, self.region_length)
        for lane in range(self.lanes):
            cars, digit = np.divmod(cars, base)
            out[:, 2 + lane] = digit + 1
        return out

    def check(self, rules: Rules, what: str = "this policy") -> None:
        """Refuse the game of ``rules`` if it has other lanes, region length or horizon."""
        other = StateSpace.of(rules)
        if other != self:
            raise ParameterError(
                f"{what} was made for {self.lanes} lanes, regions of {self.region_length} rows and "
                f"horizon {self.horizon}; this game has {other.lanes} lanes, regions of "
                f"{other.region_length} rows and horizon {other.horizon}"
            )


def _flat_rows(tables: np.ndarray, state: np.ndarray, which: np.ndarray | None) -> np.ndarray:
    """The rows of ``state`` in ``tables`` (or of ``which``'s tables), in the flattened stack."""
    if which is None:
        return np.asarray(state, dtype=np.int64)
    return np.asarray(which, dtype=np.int64) * tables.shape[1] + state


def table_rows(
    tables: np.ndarray, state: np.ndarray, which: np.ndarray | None = None
) -> np.ndarray:
    """``tables[state]``, or ``tables[which, state]`` of a stack of tables: float ``(B, 3)``.

    One ``take`` over the flattened rows: the same rows as fancy indexing, in a
    fraction of its time.
    """
    return tables.reshape(-1, tables.shape[-1]).take(_flat_rows(tables, state, which), axis=0)


def sample_actions(probabilities: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row of ``probabilities`` (float ``(B, 3)``), drawn with ``rng``.

    Inverse-CDF sampling with one uniform per row: action ``a`` where
    ``u`` falls in ``[p_0 + .. + p_{a-1}, p_0 + .. + p_a)``
    (:func:`nature_game.game.kernels.sample_rows`, the two partial sums written out).
    """
    probabilities = np.asarray(probabilities, dtype=np.float64)
    return sample_table(probabilities, np.arange(len(probabilities)), rng)


def sample_table(
    tables: np.ndarray,
    state: np.ndarray,
    rng: np.random.Generator,
    which: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`sample_actions` of :func:`table_rows`, without gathering the rows first.

    The same draws (one uniform per game, with ``rng``) and the same actions.
    """
    rows = _flat_rows(tables, state, which)
    u = rng.random(len(rows))
    out = np.empty(len(rows), dtype=np.int64)
    kernels.sample_rows(tables.reshape(-1, tables.shape[-1]), rows, u, out)
    return out


#: The driver classes whose ``kernel_draws`` draw as their ``act_batch`` does, so that the
#: step kernel can play them (exactly these classes: a subclass may act otherwise).
KERNEL_DRIVERS: set[type] = set()


def kernel_space(driver: Policy) -> Any:
    """The state space the step kernel plays ``driver`` in, or ``None`` if it cannot.

    A driver of :data:`KERNEL_DRIVERS` says (``kernel_space()``): its tables' space, or for
    policies side by side the one space they all share.
    """
    return driver.kernel_space() if type(driver) in KERNEL_DRIVERS else None


class KernelRows(NamedTuple):
    """What a tabular driver gives the step kernel for its next steps (``kernel_draws(rows)``).

    ``kernel_draws(rows)`` takes the rows the games act in at each of ``T`` steps, int
    ``(T, B)`` (:meth:`nature_game.game.engine.Engine.rows_ahead`), and draws what ``T`` calls
    of ``act_batch`` draw, in their order.

    Attributes:
        tables: its tables, float ``(K, n_states, 3)`` (the same at every step).
        which: each game's table among them at each step, int ``(T, B)``.
        u: each game's uniform for its action at each step, float ``(T, B)``.
    """

    tables: np.ndarray
    which: np.ndarray
    u: np.ndarray


#: How far a row of a policy's table may sum from 1: ``np.allclose``'s default
#: ``rtol`` (1e-5) and an ``atol`` of 1e-6, as the numpy check before.
_ROW_SUM_TOLERANCE = 1e-6 + 1e-5


class TabularPolicy(Policy):
    """A stochastic driver policy: three action probabilities per observation.

    Args:
        table: float ``(n_states, 3)``, each row a distribution over left, stay, right.
        space: the state space the table indexes.
        metadata: anything worth keeping with the policy (JSON-serialisable).
        seed: seeds the policy's generator.
    """

    agent = DRIVER

    def __init__(
        self,
        table: np.ndarray,
        space: StateSpace,
        *,
        metadata: Mapping[str, Any] | None = None,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(seed=seed)
        table = np.ascontiguousarray(table, dtype=np.float64)
        if table.shape != (space.n_states, N_ACTIONS):
            raise ParameterError(
                f"the table must have shape ({space.n_states}, {N_ACTIONS}), not {table.shape}"
            )
        status = kernels.check_table(table, _ROW_SUM_TOLERANCE)
        if status == 1:
            raise ParameterError("a policy's probabilities must be finite and non-negative")
        if status == 2:
            raise ParameterError("each row of a policy's table must sum to 1")
        self.table = table
        self.space = space
        self.metadata = dict(metadata or {})

    @classmethod
    def uniform(cls, space: StateSpace, **kwargs: Any) -> TabularPolicy:
        """The policy that moves left, stays or moves right with probability 1/3 everywhere."""
        return cls(np.full((space.n_states, N_ACTIONS), 1 / N_ACTIONS), space, **kwargs)

    @classmethod
    def epsilon_greedy(
        cls,
        q: np.ndarray,
        space: StateSpace,
        epsilon: float,
        *,
        known: np.ndarray | None = None,
        **kwargs: Any,
    ) -> TabularPolicy:
        """The epsilon-soft policy greedy in ``q`` (Sutton & Barto, section 5.4).

        The greedy action gets ``1 - epsilon + epsilon / 3``, the others
        ``epsilon / 3``; ties share the greedy mass. States where ``known`` is
        false (never visited) get the uniform distribution.
        """
        if not 0 <= epsilon <= 1:
            raise ParameterError(f"epsilon must be in [0, 1], not {epsilon}")
        q = np.asarray(q, dtype=np.float64)
        best = q == q.max(axis=1, keepdims=True)
        greedy = best / best.sum(axis=1, keepdims=True)
        table = (1 - epsilon) * greedy + epsilon / N_ACTIONS
        if known is not None:
            table[~np.asarray(known, dtype=bool)] = 1 / N_ACTIONS
        return cls(table, space, **kwargs)

    def _bind(self, rules: Rules) -> None:
        self.space.check(rules)

    def probabilities(
        self, observation: np.ndarray, info: Mapping[str, np.ndarray] | None = None
    ) -> np.ndarray:
        """The action distribution for each observation, float ``(B, 3)``.

        The :class:`~nature_game.policies.policy.DriverModel` protocol; ``info`` is not
        read (the table sees only the observation).
        """
        return table_rows(self.table, self.space.index(np.atleast_2d(observation)))

    def act_batch(self, observation: np.ndarray, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """Draw each game's action from its state's distribution."""
        return self.act_states(self.space.index(observation))

    def act_states(self, state: np.ndarray) -> np.ndarray:
        """:meth:`act_batch` given the games' state indices in :attr:`space`."""
        return sample_table(self.table, state, self.rng)

    def kernel_space(self) -> StateSpace:
        """The space the step kernel plays this policy in (see :func:`kernel_space`)."""
        return self.space

    def kernel_draws(self, rows: np.ndarray) -> KernelRows:
        """The next steps' draws for the step kernel (see :class:`KernelRows`).

        One uniform a game a step: ``Generator.random((T, B))`` gives the numbers of ``T``
        calls of ``random(B)``.
        """
        if getattr(self, "_stacked_for", None) is not self.table:  # the table as a stack of one
            self._stacked, self._stacked_for = self.table[None], self.table
        which = np.zeros(rows.shape, dtype=np.int64)
        return KernelRows(self._stacked, which, self.rng.random(rows.shape))

    # -- files ---------------------------------------------------------------

    def save(self, path: str | PathLike[str]) -> Path:
        """Write the policy and its metadata to ``path`` (an ``.npz`` file); return the path."""
        path = Path(path)
        header = {
            "format": _FORMAT,
            "version": _FORMAT_VERSION,
            "space": {
                "lanes": self.space.lanes,
                "region_length": self.space.region_length,
                "horizon": self.space.horizon,
            },
            "metadata": self.metadata,
        }
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as handle:
            np.savez_compressed(handle, table=self.table, header=np.array(json.dumps(header)))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | PathLike[str], *, seed: SeedLike = None) -> TabularPolicy:
        """Read a policy written by :meth:`save`.

        Raises:
            PolicyFileError: for a file that is missing, not a policy, of
                another format version, or whose table is malformed.
        """
        path = Path(path)
        if not path.is_file():
            raise PolicyFileError(f"{path}: no such policy file")
        if path.suffix.lower() != ".npz":
            raise PolicyFileError(f"{path}: a policy file is an .npz file")
        arrays = load_arrays(path, PolicyFileError, "a nature-game policy file")
        missing = [name for name in ("header", "table") if name not in arrays]
        if missing:
            raise PolicyFileError(
                f"{path}: not a nature-game policy file (no array {missing[0]!r}; it holds "
                f"{', '.join(map(repr, sorted(arrays))) or 'none'})"
            )
        header_array = arrays["header"]
        try:
            if header_array.dtype.kind != "U" or header_array.ndim != 0:
                raise ValueError(f"{header_array.shape} {header_array.dtype}")
            header = json.loads(str(header_array))
        except (ValueError, RecursionError) as err:
            raise PolicyFileError(
                f"{path}, array 'header': not a policy file's header, JSON text ({err})"
            ) from None
        if not isinstance(header, dict) or header.get("format") != _FORMAT:
            raise PolicyFileError(f"{path}: not a nature-game policy file")
        if header.get("version") != _FORMAT_VERSION:
            raise PolicyFileError(
                f"{path}: policy file version {header.get('version')}; this nature-game reads "
                f"version {_FORMAT_VERSION}"
            )
        fields = header.get("space")
        sizes = ("lanes", "region_length", "horizon")
        if (
            not isinstance(fields, dict)
            or sorted(fields) != sorted(sizes)
            or not all(type(fields[k]) is int and fields[k] >= 1 for k in sizes)
        ):
            raise PolicyFileError(
                f"{path}, array 'header': its space must give {', '.join(sizes)} as positive "
                f"integers, not {fields!r}"
            )
        metadata = header.get("metadata")
        if metadata is not None and not isinstance(metadata, dict):
            raise PolicyFileError(f"{path}, array 'header': its metadata is not a JSON object")
        try:
            space = StateSpace(**fields)
        except ParameterError as err:
            raise PolicyFileError(f"{path}, array 'header': {err}") from None
        table = real_array(arrays["table"], f"{path}, array 'table'", PolicyFileError)
        try:
            return cls(table, space, metadata=metadata, seed=seed)
        except ParameterError as err:
            raise PolicyFileError(f"{path}, array 'table': {err}") from None


KERNEL_DRIVERS.add(TabularPolicy)
