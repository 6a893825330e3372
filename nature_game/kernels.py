"""The game's compiled kernels (numba): free lanes, and nature's built-in car strategies.

:func:`free_lanes` is the rule of which lanes hold no car (the engine's mask and
nature's strategies both ask it). The rules of :mod:`nature_game.nature`'s
``random_lane``, ``random_paved_lane``,
``two_cars`` and ``none`` (SPEC section 3), and the ``mixture`` of them, are
written here once, game by game, on lane bitmasks (lane ``j`` is bit ``j``).
The classes of :mod:`nature_game.nature` draw the uniforms with the nature
policy's generator and call :func:`spawn_bits`; they hold no second copy of the
rules.

**The draws are numpy's, in numpy's order.** A strategy of *kind* ``k`` uses
``DRAWS[k]`` uniforms per game and step, one row of ``B`` each: first ``on``
(a car comes when ``on < p``), then the lane, then (``two_cars``) the second
lane. A mixture's components draw their rows in turn, then one integer per game
picks the component (``Generator.integers(0, n_components, B)``). Drawing all the
rows in one ``Generator.random((rows, B))`` gives the same numbers as drawing
them one row at a time, so the games are exactly those of the numpy strategies
these replace (``tests/test_policies.py`` checks them against a plain-numpy
statement of the rules with ``array_equal``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "DRAWS",
    "NO_CARS",
    "RANDOM_LANE",
    "RANDOM_PAVED_LANE",
    "TWO_CARS",
    "choose_lane",
    "free_lanes",
    "spawn_bits",
]

#: The kinds of built-in car strategy.
RANDOM_LANE, RANDOM_PAVED_LANE, TWO_CARS, NO_CARS = 0, 1, 2, 3
#: The uniform draws per game and step of each kind: ``on``, then its lane or lanes.
DRAWS = (2, 2, 3, 0)


@njit("void(int64[:, :], int64, int64[:])", cache=True, nogil=True)
def free_lanes(distance: np.ndarray, horizon: int, out: np.ndarray) -> None:
    """Each game's bitmask of free lanes into ``out``: those whose car is beyond ``horizon``.

    SPEC section 2: a lane's distance is ``H + 1`` when it holds no car, so a lane
    is free when its distance exceeds the horizon. ``distance``: int ``(B, W)``.
    """
    for game in range(distance.shape[0]):
        bits = 0
        for lane in range(distance.shape[1]):
            if distance[game, lane] > horizon:
                bits |= 1 << lane
        out[game] = bits


@njit("int64(int64, float64)", cache=True, nogil=True)
def choose_lane(candidates: int, u: float) -> int:
    """One of the lanes of the bitmask ``candidates``, by the uniform ``u`` in ``[0, 1)``.

    The ``j``-th lane (lowest first) with ``j = floor(u n)`` of ``n`` candidates,
    so each with probability ``1 / n``; 0 (no lane) when there is no candidate.
    """
    count = 0
    rest = candidates
    while rest:
        rest &= rest - 1
        count += 1
    if count == 0:
        return 0
    rest = candidates
    for _ in range(int(u * count)):
        rest &= rest - 1
    return rest & -rest


@njit("int64(int64, float64, float64[:, :], int64, int64, int64, int64)", cache=True, nogil=True)
def _spawn_one(kind: int, p: float, u: np.ndarray, row: int, game: int, free: int, paved: int):
    """One game's spawn of one strategy, from its draws ``u[row:, game]``."""
    if kind == NO_CARS or not u[row, game] < p:
        return 0
    if kind == RANDOM_LANE:
        return choose_lane(free, u[row + 1, game])
    if kind == RANDOM_PAVED_LANE:
        candidates = free & paved
        return choose_lane(free if candidates == 0 else candidates, u[row + 1, game])
    first = choose_lane(free, u[row + 1, game])  # TWO_CARS
    return first | choose_lane(free & ~first, u[row + 2, game])


@njit(
    "void(int64[:], float64[:], int64[:], int64[:], int64[:], int64[:], float64[:, :], int64[:])",
    cache=True,
    nogil=True,
)
def spawn_bits(
    kinds: np.ndarray,
    p: np.ndarray,
    rows: np.ndarray,
    pick: np.ndarray,
    free: np.ndarray,
    paved: np.ndarray,
    u: np.ndarray,
    out: np.ndarray,
) -> None:
    """Each game's lanes to spawn in, into ``out`` (bitmasks ``(B,)``).

    Args:
        kinds: each component's kind.
        p: each component's spawn probability.
        rows: each component's first row of ``u``.
        pick: the component each game plays, int ``(B,)`` (all 0 for one strategy).
        free: bitmasks ``(B,)`` of the lanes that hold no car.
        paved: bitmasks ``(B,)`` of the lanes paved at the spawn row.
        u: the uniforms, float ``(sum of the components' DRAWS, B)``.
        out: int ``(B,)``, written.
    """
    for game in range(free.size):
        c = pick[game]
        out[game] = _spawn_one(kinds[c], p[c], u, rows[c], game, free[game], paved[game])
