r"""Feature maps and discounted feature expectations (docs/game.md; the paper's section II.A).

A feature map gives each state a vector ``phi(s)`` in ``[-1, 1]^k``; the true
reward is assumed to be ``w* . phi(s)``. The feature expectations of a policy
are ``mu(pi) = E[sum_t gamma^t phi(s_t)]`` (Rosman & Ramamoorthy, section II.A;
Syed & Schapire 2007), from the start state ``s_0`` (row 0, a uniformly drawn
lane, no cars). A state's features depend on the driver's lane, whether its
cell is paved and whether the step into it was a collision:

* ``lanes`` (the paper's six, for five lanes): ``lane_0 .. lane_{W-1}``, one
  indicator per lane, then ``no_collision``;
* ``terrain``: ``on_paved``, ``no_collision``;
* ``lanes+terrain``: ``lane_0 .. lane_{W-1}``, ``on_paved``, ``no_collision``.

:func:`nature_game.policies.feature_rollouts.feature_expectations` estimates ``mu`` by
batched rollouts, and :func:`nature_game.exact.model.feature_expectations` computes it exactly;
both truncate after :func:`truncation_steps` steps, where the discounted tail is below
``tolerance``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from nature_game.base.errors import ParameterError, UnknownNameError

__all__ = [
    "FEATURES",
    "FeatureExpectations",
    "FeatureMap",
    "feature_map",
    "truncation_steps",
]


@njit(cache=True, nogil=True)
def feature(k, lane, paved, collision, lanes, with_lanes, with_paved):
    """Feature ``k`` of one state: the features of the module docstring.

    The one statement of the features: :func:`phi_into`, :meth:`FeatureMap.values`,
    the compiled sums (:meth:`FeatureMap.add_discounted`) and MC control's returns
    all compute them with it. ``lanes`` is the road's; ``with_lanes`` and
    ``with_paved`` say which features the map has (:meth:`FeatureMap.kernel_arguments`).
    """
    first = lanes if with_lanes else 0  # the column of the next feature
    if k < first:
        return 1.0 if lane == k else 0.0
    if with_paved and k == first:
        return 1.0 if paved else 0.0
    return 0.0 if collision else 1.0


@njit(cache=True, nogil=True)
def check_lane(lane, lanes):
    """Raise ``IndexError`` for a lane outside ``0 .. lanes - 1`` (the features have none)."""
    if lane < 0 or lane >= lanes:
        raise IndexError("a lane outside the road")


@njit(cache=True, nogil=True)
def phi_into(out, lane, paved, collision, lanes, with_lanes, with_paved):
    """One state's ``phi`` into ``out`` (float ``(k,)``), by :func:`feature`.

    Raises:
        IndexError: for a lane outside ``0 .. lanes - 1``.
    """
    check_lane(lane, lanes)
    for k in range(out.size):
        out[k] = feature(k, lane, paved, collision, lanes, with_lanes, with_paved)


@njit(cache=True, nogil=True)
def _rows(lane, paved, collision, lanes, with_lanes, with_paved, out):
    """:func:`phi_into` of every state, into the rows of ``out``."""
    for i in range(lane.size):
        phi_into(out[i], lane[i], paved[i], collision[i], lanes, with_lanes, with_paved)


@njit(cache=True, nogil=True)
def _add_discounted(lane, paved, collision, lanes, with_lanes, with_paved, discount, total, phi):
    """``total[i] += discount * phi(state i)`` for every state (``phi``: a row's buffer)."""
    for i in range(lane.size):
        phi_into(phi, lane[i], paved[i], collision[i], lanes, with_lanes, with_paved)
        for k in range(phi.size):
            total[i, k] += discount * phi[k]


@dataclass(frozen=True)
class FeatureMap:
    """A named feature map: which of the three kinds of features it includes."""

    name: str
    lanes: bool
    paved: bool

    def kernel_arguments(self, lanes: int) -> tuple[int, bool, bool]:
        """What :func:`phi_into` needs to know of this map on a road of ``lanes`` lanes."""
        return int(lanes), bool(self.lanes), bool(self.paved)

    def _states(
        self, lane: np.ndarray, on_paved: np.ndarray, collision: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The states' lanes, paved flags and collisions as the kernels take them."""
        lane = np.ascontiguousarray(lane, dtype=np.int64).reshape(-1)
        on_paved = np.ascontiguousarray(on_paved, dtype=bool).reshape(-1)
        collision = np.ascontiguousarray(collision, dtype=bool).reshape(-1)
        if not lane.size == on_paved.size == collision.size:
            raise ParameterError(
                f"features of {lane.size} lanes, {on_paved.size} paved flags and "
                f"{collision.size} collisions: they must be one per state"
            )
        return lane, on_paved, collision

    def _check_rows(self, array: np.ndarray, n: int, lanes: int, what: str) -> None:
        """Refuse ``array`` unless it is C-contiguous float ``(n, k)``: features, a row a state."""
        width = len(self.names(lanes))
        if array.shape != (n, width) or array.dtype != np.float64 or not array.flags.c_contiguous:
            raise ParameterError(f"{what} must be C-contiguous float ({n}, {width})")

    def names(self, lanes: int) -> tuple[str, ...]:
        """The features' names for a road of ``lanes`` lanes."""
        out = [f"lane_{lane}" for lane in range(lanes)] if self.lanes else []
        if self.paved:
            out.append("on_paved")
        out.append("no_collision")
        return tuple(out)

    def values(
        self,
        lane: np.ndarray,
        on_paved: np.ndarray,
        collision: np.ndarray,
        lanes: int,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """``phi`` of ``B`` states, float ``(B, k)``.

        Args:
            lane: the driver's lane, int ``(B,)``.
            on_paved: whether its cell is paved, bool ``(B,)``.
            collision: whether the step into it was a collision, bool ``(B,)``.
            lanes: ``W``.
            out: a C-contiguous float ``(B, k)`` array to write ``phi`` into (and return).

        Raises:
            IndexError: for a lane outside the road.
        """
        lane, on_paved, collision = self._states(lane, on_paved, collision)
        if out is None:
            out = np.empty((lane.size, len(self.names(lanes))))
        self._check_rows(out, lane.size, lanes, "out")
        _rows(lane, on_paved, collision, *self.kernel_arguments(lanes), out)
        return out

    def add_discounted(
        self,
        total: np.ndarray,
        discount: float,
        lane: np.ndarray,
        on_paved: np.ndarray,
        collision: np.ndarray,
        lanes: int,
    ) -> None:
        """``total += discount * values(lane, on_paved, collision, lanes)``, in place, compiled.

        The same floating-point sums as that numpy statement, without its arrays.
        ``total``: C-contiguous float ``(B, k)``.
        """
        lane, on_paved, collision = self._states(lane, on_paved, collision)
        self._check_rows(total, lane.size, lanes, "total")
        arguments = self.kernel_arguments(lanes)
        _add_discounted(
            lane, on_paved, collision, *arguments, float(discount), total, np.empty(total.shape[1])
        )


#: The built-in feature maps by name.
FEATURES: dict[str, FeatureMap] = {
    "lanes": FeatureMap("lanes", lanes=True, paved=False),
    "terrain": FeatureMap("terrain", lanes=False, paved=True),
    "lanes+terrain": FeatureMap("lanes+terrain", lanes=True, paved=True),
}


def feature_map(name: str | FeatureMap) -> FeatureMap:
    """A feature map as given, or the built-in one of that name."""
    if isinstance(name, FeatureMap):
        return name
    if name not in FEATURES:
        raise UnknownNameError("feature map", str(name), FEATURES)
    return FEATURES[name]


def truncation_steps(gamma: float, tolerance: float = 1e-3) -> int:
    """The steps ``n`` after which ``sum_{t >= n} gamma^t`` is below ``tolerance``."""
    if not 0 <= gamma < 1:
        raise ParameterError(f"the discount gamma must be in [0, 1), not {gamma}")
    if gamma == 0:
        return 1
    return max(1, math.ceil(math.log(tolerance * (1 - gamma)) / math.log(gamma)))


@dataclass(frozen=True)
class FeatureExpectations:
    """Estimated discounted feature expectations of a policy.

    Attributes:
        names: the features' names.
        mean: ``mu``, float ``(k,)``.
        se: the standard error of each component over the games, float ``(k,)``.
        games: how many independent games the estimate averages.
        gamma: the discount.
    """

    names: tuple[str, ...]
    mean: np.ndarray
    se: np.ndarray
    games: int
    gamma: float
