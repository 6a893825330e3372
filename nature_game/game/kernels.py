"""The game's compiled kernels (numba): the step, free lanes, nature's strategies, draws.

:func:`step` is the rule of a time step (docs/game.md, "One time step"), for every game;
:class:`nature_game.game.engine.Engine` validates the actions and calls it.
:func:`free_lanes` is the rule of which lanes hold no car (the engine's mask and
nature's strategies both ask it). The rules of :mod:`nature_game.policies.nature`'s
``random_lane``, ``random_paved_lane``,
``two_cars`` and ``none`` (docs/game.md, "Nature's strategies"), and the ``mixture`` of them, are
written here once, game by game, on lane bitmasks (lane ``j`` is bit ``j``).
The classes of :mod:`nature_game.policies.nature` draw the uniforms with the nature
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

import functools

import numpy as np
from numba import njit

__all__ = [
    "DRAWS",
    "NO_CARS",
    "RANDOM_LANE",
    "RANDOM_PAVED_LANE",
    "TWO_CARS",
    "check_table",
    "choose_lane",
    "free_lanes",
    "lane_tables",
    "sample_rows",
    "spawn_bits",
    "step",
]

#: The kinds of built-in car strategy.
RANDOM_LANE, RANDOM_PAVED_LANE, TWO_CARS, NO_CARS = 0, 1, 2, 3
#: The uniform draws per game and step of each kind: ``on``, then its lane or lanes.
DRAWS = (2, 2, 3, 0)


@njit(cache=True, nogil=True)
def _free(distance: np.ndarray, game: int, horizon: int) -> int:
    """Game ``game``'s bitmask of free lanes (see :func:`free_lanes`)."""
    bits = 0
    for lane in range(distance.shape[1]):
        if distance[game, lane] > horizon:
            bits |= 1 << lane
    return bits


@njit("void(int64[:, :], int64, int64[:])", cache=True, nogil=True)
def free_lanes(distance: np.ndarray, horizon: int, out: np.ndarray) -> None:
    """Each game's bitmask of free lanes into ``out``: those whose car is beyond ``horizon``.

    docs/game.md ("One time step"): a lane's distance is ``H + 1`` when it holds no car, so a lane
    is free when its distance exceeds the horizon. ``distance``: int ``(B, W)``.
    """
    for game in range(distance.shape[0]):
        out[game] = _free(distance, game, horizon)


@functools.cache
def lane_tables(lanes: int) -> tuple[np.ndarray, np.ndarray]:
    """What :func:`choose_lane` reads, for every bitmask of ``lanes`` lanes.

    Each mask's number of lanes, int ``(2**lanes,)``, and its lanes as bits, lowest
    first, int ``(2**lanes, lanes)`` (0 past the last; 8 MB at the 16 lanes a road may
    have, 1.3 KB at five).
    """
    masks = np.arange(1 << lanes, dtype=np.int64)
    bits = (masks[:, None] >> np.arange(lanes)) & 1
    count = bits.sum(axis=1)
    nth = np.zeros((1 << lanes, max(lanes, 1)), dtype=np.int64)
    for mask in range(1 << lanes):
        lane_bits = [1 << lane for lane in range(lanes) if bits[mask, lane]]
        nth[mask, : len(lane_bits)] = lane_bits
    return count, nth


@njit("int64(int64, float64, int64[::1], int64[:, ::1])", cache=True, nogil=True)
def choose_lane(candidates: int, u: float, count: np.ndarray, nth: np.ndarray) -> int:
    """One of the lanes of the bitmask ``candidates``, by the uniform ``u`` in ``[0, 1)``.

    The ``j``-th lane (lowest first) with ``j = floor(u n)`` of ``n`` candidates,
    so each with probability ``1 / n``; 0 (no lane) when there is no candidate.
    ``count`` and ``nth`` are :func:`lane_tables`: two lookups, no branch.
    """
    return nth[candidates, int(u * count[candidates])]


@njit(cache=True, nogil=True)
def _spawn_one(kind, p, u, row, game, free, paved, count, nth):
    """One game's spawn of one strategy, from its draws ``u[row:, game]``.

    Every kind's rule at once, the kind choosing among them by masks rather than
    branches (a mixture's games play kinds at random, and branches on them
    mispredict): ``on`` (a car comes) from ``u[row]``, the first lane from
    ``u[row + 1]`` among the free lanes (``random_paved_lane``: the free paved ones,
    if any), ``two_cars``' second from ``u[row + 2]`` among the rest. The rows a
    kind does not draw are not read for it (a read past the last row is clamped and
    masked out).
    """
    last = u.shape[0] - 1
    if last < 0:  # nothing drawn: only strategies that spawn nothing
        return 0
    on = np.int64(u[min(row, last), game] < p) & np.int64(kind != NO_CARS)
    both = free & paved
    candidates = both if (kind == RANDOM_PAVED_LANE) & (both != 0) else free
    first = choose_lane(candidates, u[min(row + 1, last), game], count, nth)
    second = choose_lane(free & ~first, u[min(row + 2, last), game], count, nth)
    return (first | second & -np.int64(kind == TWO_CARS)) & -on


@njit(
    "void(int64[:], float64[:], int64[:], int64[:], float64[:, :], int64[:], int64[:],"
    " int64[::1], int64[:, ::1], int64[:])",
    cache=True,
    nogil=True,
)
def spawn_bits(
    kinds: np.ndarray,
    p: np.ndarray,
    rows: np.ndarray,
    pick: np.ndarray,
    u: np.ndarray,
    free: np.ndarray,
    paved: np.ndarray,
    count: np.ndarray,
    nth: np.ndarray,
    out: np.ndarray,
) -> None:
    """Each game's lanes to spawn in, into ``out`` (bitmasks ``(B,)``).

    Args:
        kinds: each component's kind.
        p: each component's spawn probability.
        rows: each component's first row of ``u``.
        pick: the component each game plays, int ``(B,)`` (all 0 for one strategy).
        u: the uniforms, float ``(sum of the components' DRAWS, B)``.
        free: bitmasks ``(B,)`` of the lanes that hold no car.
        paved: bitmasks ``(B,)`` of the lanes paved at the spawn row.
        count: :func:`lane_tables`' lane counts of the road's width.
        nth: :func:`lane_tables`' lanes of each mask.
        out: int ``(B,)``, written.
    """
    for game in range(free.size):
        c = pick[game]
        out[game] = _spawn_one(
            kinds[c], p[c], u, rows[c], game, free[game], paved[game], count, nth
        )


@njit(cache=True, nogil=True)
def _sample(table: np.ndarray, row: int, u: float) -> int:
    """The action of row ``row`` of ``table`` for the uniform ``u`` (see :func:`sample_rows`)."""
    if row < 0 or row >= table.shape[0]:
        raise IndexError("a state index outside the policy's table")
    first = table[row, 0]
    return np.int64(u >= first) + np.int64(u >= first + table[row, 1])


@njit("void(float64[:, :], int64[:], float64[:], int64[:])", cache=True, nogil=True)
def sample_rows(table: np.ndarray, rows: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    """One action per game from row ``rows[i]`` of ``table`` (float ``(n, 3)``), into ``out``.

    Inverse-CDF sampling with the uniform ``u[i]``: action ``a`` where ``u`` falls in
    ``[p_0 + .. + p_{a-1}, p_0 + .. + p_a)``, the two partial sums added as
    ``p_0`` and ``p_0 + p_1`` (:func:`nature_game.policies.tabular.sample_actions`).

    Raises:
        IndexError: for a row outside the table.
    """
    for i in range(rows.size):
        out[i] = _sample(table, rows[i], u[i])


@njit("int64(float64[:, ::1], float64)", cache=True, nogil=True)
def check_table(table: np.ndarray, tolerance: float) -> int:
    """What is wrong with a policy's table of action probabilities (float ``(n, 3)``), in one pass.

    0: nothing; 1: a probability that is not finite or is negative; 2: a row whose sum
    ``p_0 + p_1 + p_2`` is farther than ``tolerance`` from 1.
    """
    status = 0
    for row in range(table.shape[0]):
        total = 0.0
        for action in range(table.shape[1]):
            p = table[row, action]
            if not (np.isfinite(p) and p >= 0):
                return 1
            total += p
        if not abs(total - 1.0) <= tolerance:
            status = 2
    return status


# the step's arrays are C-contiguous (a third faster to index than any strides)
_STEP = (
    "void(boolean, F2, I1, int64, I1, int64, int64, int64, F1, I1, F1, I1, I1, F2, I1, I2, I1, I1,"
    " I1, I1, I2, I1,"
    " I1, I1, I1, I1, int64, F3, boolean, F4, I1, float64, float64, float64, float64, I1, I1,"
    " I2, B1, B1, F1)"
)
for _code, _type in {
    "F1": "float64[::1]",
    "F2": "float64[:, ::1]",
    "F3": "float64[:, :, ::1]",
    "F4": "float64[:, :, :, ::1]",
    "I1": "int64[::1]",
    "I2": "int64[:, ::1]",
    "B1": "boolean[::1]",
}.items():
    _STEP = _STEP.replace(_code, _type)


@njit(_STEP, cache=True, nogil=True)
def step(
    tabular,
    table,
    which,
    n_states,
    strides,
    offset,
    cap,
    region_length,
    u_driver,
    kinds,
    p,
    rows,
    pick,
    u_nature,
    lane_count,
    lane_nth,
    paved_at_spawn,
    out_state,
    row,
    lane,
    distance,
    driver,
    spawn,
    next_lane,
    next_row,
    closer,
    horizon,
    navigability,
    per_game,
    terrain_table,
    terrain,
    threshold,
    paved_reward,
    unpaved_reward,
    collision_reward,
    out_row,
    out_lane,
    out_distance,
    out_paved,
    out_collision,
    out_reward,
):
    """One time step of every game: the rules in :mod:`nature_game.game.engine`'s docstring.

    With ``tabular``, the two players act first, game by game: the driver's state index
    (the ``index`` of :meth:`nature_game.game.engine.Engine.driver_observation` in a
    :class:`nature_game.policies.tabular.StateSpace` or MC control's groups: ``lane``,
    ``row % region_length`` and each distance, capped at ``cap``, weighted by
    ``strides``, less ``offset``) goes into ``out_state``; its action, drawn with
    ``u_driver`` (:func:`sample_rows`) from row ``which[game] * n_states + state`` of
    ``table``, a stack of tables made flat, into ``driver``; nature's spawn, from its draws
    (:func:`spawn_bits`: ``kinds``, ``p``, ``rows``, ``pick``, ``u_nature``, with
    ``lane_count`` and ``lane_nth`` of :func:`lane_tables`; the free
    lanes of :func:`free_lanes`, and the lanes paved at the spawn row of each row,
    ``paved_at_spawn``), into ``spawn``. The draws are made beforehand, as the
    policies make them, so the games are those the policies play step by step.
    Without ``tabular`` those arguments are not read, and ``driver`` and ``spawn``
    hold the actions.

    The step's arguments:
        row, lane: each game's row and lane.
        distance: each game's car distances, int ``(B, W)``.
        driver: the driver's actions (0 left, 1 stay, 2 right).
        spawn: the bitmask of the lanes nature puts a car in, per game.
        next_lane: the lane after each action, flat ``(W * 3,)``: ``lane * 3 + action``.
        next_row: the row after each row.
        closer: a car's distance after one step, by its distance (``H + 1`` for none).
        horizon: ``H``, the distance a new car appears at.
        navigability: each game's terrain, float ``(B, L, W)``, written where a game
            enters a region under terrain control; or the road's, ``(1, L, W)``.
        per_game: whether ``navigability`` is each game's.
        terrain_table: every region under every terrain choice, float
            ``(regions, choices, region_length, W)`` (terrain control only).
        terrain: nature's terrain choice per game; empty without terrain control.
        threshold: the navigability from which a cell is paved.
        paved_reward, unpaved_reward: the reward of a paved and of an unpaved cell.
        collision_reward: added on a collision.
        out_row, out_lane, out_distance: the new state, written (not the inputs).
        out_paved, out_collision, out_reward: whether each game's new cell is paved,
            whether it collided, and the driver's reward, written.
    """
    lanes = distance.shape[1]
    length = terrain_table.shape[2]  # a region's rows, under terrain control
    if tabular:
        for game in range(row.size):
            state = lane[game] * strides[0] + row[game] % region_length * strides[1] - offset
            for j in range(lanes):
                state += min(distance[game, j], cap) * strides[2 + j]
            out_state[game] = state
        # the table's rows in a loop of their own: a large table is read from memory, and
        # short independent iterations let the reads overlap
        for game in range(row.size):
            state = out_state[game]
            state += which[game] * n_states  # the stack of tables, flat: each game's own
            driver[game] = _sample(table, state, u_driver[game])
    for game in range(row.size):
        if tabular:
            c = pick[game]
            free = _free(distance, game, horizon)
            paved_lanes = paved_at_spawn[row[game]]
            spawn[game] = _spawn_one(
                kinds[c], p[c], u_nature, rows[c], game, free, paved_lanes, lane_count, lane_nth
            )
        # 1. the driver moves one lane (or stays) and one row; under terrain control the
        # region it enters becomes nature's choice of it
        new_lane = next_lane[lane[game] * 3 + driver[game]]
        new_row = next_row[row[game]]
        if terrain.size and new_row % length == 0:
            region = new_row // length
            for i in range(length):
                for j in range(lanes):
                    navigability[game, new_row + i, j] = terrain_table[region, terrain[game], i, j]
        # 2. cars come one row closer; one that reaches the driver's lane collides
        collision = distance[game, new_lane] == 1
        # 3. nature's new cars appear at the horizon
        bits = spawn[game]
        for j in range(lanes):
            out_distance[game, j] = horizon if bits >> j & 1 else closer[distance[game, j]]
        # 4. the reward of the cell moved into
        paved = navigability[game if per_game else 0, new_row, new_lane] >= threshold
        reward = paved_reward if paved else unpaved_reward
        out_reward[game] = reward + np.float64(collision) * collision_reward
        out_row[game] = new_row
        out_lane[game] = new_lane
        out_paved[game] = paved
        out_collision[game] = collision
