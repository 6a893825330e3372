"""The game's compiled kernels (numba): the step, free lanes, nature's strategies, draws.

:func:`world_step` is the rule of a time step (docs/game.md, "One time step"), stated once,
for every game; :func:`step` plays it on the players' actions given
(:meth:`nature_game.game.engine.Engine.step` checks the actions and calls it), and
:func:`step_tabular` after a tabular driver and a compiled nature strategy have acted in the
kernel (:meth:`nature_game.game.engine.Engine.step_tabular`). Their arguments
come in named groups (:class:`State`, :class:`Actions`, :class:`Tables`, :class:`Terrain`,
:class:`Outcome`, :class:`TabularDriver`, :class:`NatureDraws`, :class:`Chosen`).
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
these replace (``tests/policies/test_policies.py`` checks them against a plain-numpy
statement of the rules with ``array_equal``).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from numba import njit, types

__all__ = [
    "DRAWS",
    "NO_CARS",
    "RANDOM_LANE",
    "RANDOM_PAVED_LANE",
    "TWO_CARS",
    "Actions",
    "Chosen",
    "NatureDraws",
    "Outcome",
    "State",
    "Tables",
    "TabularDriver",
    "Terrain",
    "check_table",
    "choose_lane",
    "free_lanes",
    "lane_tables",
    "sample_rows",
    "spawn_bits",
    "step",
    "step_tabular",
    "world_step",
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


# -- a time step ----------------------------------------------------------------------------
#
# The step's arguments come in named groups (namedtuples, which numba reads by field name):
# two arrays of the same type can no longer be swapped without a word, since a group put in
# another's place has another type, and the compiled signatures below refuse it. Their
# arrays are C-contiguous (a third faster to index than any strides).


class State(NamedTuple):
    """Each game's state, read by a step.

    Attributes:
        row: the driver's row, int ``(B,)``.
        lane: the driver's lane, int ``(B,)``.
        distance: the distance of the car in each lane, int ``(B, W)`` (``H + 1`` for none).
    """

    row: np.ndarray
    lane: np.ndarray
    distance: np.ndarray


class Actions(NamedTuple):
    """The two players' actions in each game, for :func:`step`.

    Attributes:
        driver: the driver's action, int ``(B,)`` (0 left, 1 stay, 2 right).
        spawn: the bitmask of the lanes nature puts a car in, int ``(B,)``.
    """

    driver: np.ndarray
    spawn: np.ndarray


class Tables(NamedTuple):
    """What a step reads that does not change while a game is played: lookups and rewards.

    Attributes:
        next_lane: the lane after each action, flat int ``(W * 3,)``: ``lane * 3 + action``.
        next_row: the row after each row, int ``(L,)``.
        closer: a car's distance after one step, by its distance, int ``(H + 2,)``
            (``H + 1`` for none, and for a car that leaves).
        horizon: ``H``, the distance a new car appears at.
        threshold: the navigability from which a cell is paved.
        paved_reward: the reward of a paved cell.
        unpaved_reward: the reward of an unpaved cell.
        collision_reward: added on a collision.
    """

    next_lane: np.ndarray
    next_row: np.ndarray
    closer: np.ndarray
    horizon: int
    threshold: float
    paved_reward: float
    unpaved_reward: float
    collision_reward: float


class Terrain(NamedTuple):
    """The cells' navigability, and nature's terrain choices under terrain control.

    Attributes:
        navigability: float ``(B, L, W)``, each game's terrain under terrain control,
            written where a game enters a region; else the road's, ``(1, L, W)``.
        table: every region under every terrain choice, float
            ``(regions, choices, region_length, W)`` (terrain control only; else
            ``(0, 0, 1, W)``).
        choice: nature's terrain choice in each game, int ``(B,)``; empty without
            terrain control.
    """

    navigability: np.ndarray
    table: np.ndarray
    choice: np.ndarray


class Outcome(NamedTuple):
    """A step's results, written by it (arrays apart from the :class:`State` it read).

    Attributes:
        row: the driver's new row, int ``(B,)``.
        lane: the driver's new lane, int ``(B,)``.
        distance: the new car distances, int ``(B, W)``.
        paved: whether the cell the driver moved into is paved, bool ``(B,)``.
        collision: whether a car reached the driver, bool ``(B,)``.
        reward: the driver's reward, float ``(B,)``.
    """

    row: np.ndarray
    lane: np.ndarray
    distance: np.ndarray
    paved: np.ndarray
    collision: np.ndarray
    reward: np.ndarray


class TabularDriver(NamedTuple):
    """A tabular driver, for :func:`step_tabular`: its tables, its state index and its draws.

    The state index is the ``index`` of
    :meth:`nature_game.game.engine.Engine.driver_observation` in a
    :class:`nature_game.policies.tabular.StateSpace` or MC control's groups (their
    ``kernel_index``): ``lane``, ``row % region_length`` and each distance, capped at
    ``cap``, weighted by ``strides``, less ``offset``.

    Attributes:
        table: a stack of tables of action probabilities made flat, float
            ``(N * n_states, 3)``.
        which: each game's table in the stack, int ``(B,)``.
        n_states: the rows of one table.
        strides: the weights of the lane, the row in the region and each distance,
            int ``(2 + W,)``.
        offset: subtracted from the weighted sum.
        cap: the largest distance told apart.
        region_length: the rows of a region.
        u: the driver's uniform in each game, float ``(B,)`` (:func:`sample_rows`).
    """

    table: np.ndarray
    which: np.ndarray
    n_states: int
    strides: np.ndarray
    offset: int
    cap: int
    region_length: int
    u: np.ndarray


class NatureDraws(NamedTuple):
    """A compiled nature strategy's draws for one step, for :func:`step_tabular`.

    The fields ``kinds`` to ``u`` are :func:`spawn_bits`' (and those of
    :class:`nature_game.policies.nature.KernelDraws`); the free lanes are those of
    :func:`free_lanes`.

    Attributes:
        kinds: each component's kind.
        p: each component's spawn probability.
        rows: each component's first row of ``u``.
        pick: the component each game plays, int ``(B,)``.
        u: the uniforms, float ``(sum of the components' DRAWS, B)``.
        lane_count: :func:`lane_tables`' lane counts of the road's width.
        lane_nth: :func:`lane_tables`' lanes of each mask.
        paved_at_spawn: per road row, the bitmask of the lanes paved where a car spawned
            from that row appears, int ``(L,)``.
    """

    kinds: np.ndarray
    p: np.ndarray
    rows: np.ndarray
    pick: np.ndarray
    u: np.ndarray
    lane_count: np.ndarray
    lane_nth: np.ndarray
    paved_at_spawn: np.ndarray


class Chosen(NamedTuple):
    """What a tabular driver chose in each game, written by :func:`step_tabular`.

    Attributes:
        state: its state index before it acted, int ``(B,)``.
        action: its action, int ``(B,)``.
    """

    state: np.ndarray
    action: np.ndarray


# The groups cross into the compiled steps as plain tuples and are named again inside by
# their own classes: numba's dispatcher types a plain tuple in C, a namedtuple in Python
# (some 5 us a group, a call: the engine's step of one game took 2.4 times as long). Inside,
# a group goes whole only to a pass over every game, which takes its fields into local
# names before its loop: an array taken from a group in the loop, or a group handed to a
# function for each game, has its reference count kept at every game (the tabular step of
# 2,048 games took 1.2 and 3.7 times as long).
def _fields(*types_: types.Type) -> types.Type:
    """Numba's type of a plain tuple of ``types_``: a group as it crosses into a kernel."""
    return types.BaseTuple.from_types(types_)


_I1, _I2 = types.int64[::1], types.int64[:, ::1]
_F1, _F2 = types.float64[::1], types.float64[:, ::1]
_B1 = types.boolean[::1]
_STATE = _fields(_I1, _I1, _I2)
_TABLES = _fields(_I1, _I1, _I1, types.int64, *(types.float64,) * 4)
_TERRAIN = _fields(types.float64[:, :, ::1], types.float64[:, :, :, ::1], _I1)
_OUTCOME = _fields(_I1, _I1, _I2, _B1, _B1, _F1)


@njit(cache=True, nogil=True)
def world_step(
    state: State, actions: Actions, tables: Tables, terrain: Terrain, out: Outcome
) -> None:
    """One time step of every game (docs/game.md, "One time step"): the rules, stated once.

    :func:`step` plays it on the players' actions given, :func:`step_tabular` after the
    players have acted in the kernel.

    Args:
        state: each game's state.
        actions: each game's driver action and spawn bitmask.
        tables: the road's tables and the rewards.
        terrain: the navigability and nature's terrain choices (written where a game
            enters a region under terrain control).
        out: the new state and the results, written.
    """
    row, lane, distance = state.row, state.lane, state.distance
    driver, spawn = actions.driver, actions.spawn
    next_lane, next_row, closer = tables.next_lane, tables.next_row, tables.closer
    navigability, regions, choice = terrain.navigability, terrain.table, terrain.choice
    new_rows, new_lanes, new_distance = out.row, out.lane, out.distance
    paved_cells, collisions, rewards = out.paved, out.collision, out.reward
    lanes = distance.shape[1]
    controlled = choice.size > 0  # each game has its own terrain
    length = regions.shape[2]  # a region's rows, under terrain control
    for game in range(row.size):
        # 1. the driver moves one lane (or stays) and one row; under terrain control the
        # region it enters becomes nature's choice of it
        new_lane = next_lane[lane[game] * 3 + driver[game]]
        new_row = next_row[row[game]]
        if controlled and new_row % length == 0:
            region = new_row // length
            for i in range(length):
                for j in range(lanes):
                    navigability[game, new_row + i, j] = regions[region, choice[game], i, j]
        # 2. cars come one row closer; one that reaches the driver's lane collides
        collision = distance[game, new_lane] == 1
        # 3. nature's new cars appear at the horizon
        bits = spawn[game]
        for j in range(lanes):
            new_distance[game, j] = tables.horizon if bits >> j & 1 else closer[distance[game, j]]
        # 4. the reward of the cell moved into (the road's, without terrain control)
        paved = navigability[game if controlled else 0, new_row, new_lane] >= tables.threshold
        reward = tables.paved_reward if paved else tables.unpaved_reward
        rewards[game] = reward + np.float64(collision) * tables.collision_reward
        new_rows[game] = new_row
        new_lanes[game] = new_lane
        paved_cells[game] = paved
        collisions[game] = collision


def step(state: State, actions: Actions, tables: Tables, terrain: Terrain, out: Outcome) -> None:
    """One time step of every game, the two players' actions given (:func:`world_step`).

    :meth:`nature_game.game.engine.Engine.step` checks the actions and calls it.

    Args:
        state: each game's state.
        actions: each game's driver action and spawn bitmask.
        tables: the road's tables and the rewards.
        terrain: the navigability and nature's terrain choices.
        out: the new state and the results, written.

    Raises:
        TypeError: for a group in another's place, or an array of another type or layout.
    """
    _step(tuple(state), tuple(actions), tuple(tables), tuple(terrain), tuple(out))


@njit(
    types.void(_STATE, _fields(_I1, _I1), _TABLES, _TERRAIN, _OUTCOME),
    cache=True,
    nogil=True,
)
def _step(state_fields, action_fields, table_fields, terrain_fields, out_fields) -> None:
    """:func:`step` on its groups' fields."""
    world_step(
        State(*state_fields),
        Actions(*action_fields),
        Tables(*table_fields),
        Terrain(*terrain_fields),
        Outcome(*out_fields),
    )


@njit(cache=True, nogil=True)
def _state_indices(driver: TabularDriver, state: State, out: np.ndarray) -> None:
    """Each game's state index in the driver's table (see :class:`TabularDriver`), into ``out``."""
    strides, length, offset = driver.strides, driver.region_length, driver.offset
    row, lane, distance = state.row, state.lane, state.distance
    for game in range(row.size):
        index = lane[game] * strides[0] + row[game] % length * strides[1] - offset
        for j in range(distance.shape[1]):
            index += min(distance[game, j], driver.cap) * strides[2 + j]
        out[game] = index


@njit(cache=True, nogil=True)
def _driver_actions(driver: TabularDriver, states: np.ndarray, out: np.ndarray) -> None:
    """Each game's action, drawn from row ``which * n_states + state`` of the tables, into ``out``.

    In a loop of its own: a large table is read from memory, and short independent
    iterations let the reads overlap.
    """
    table, which, n_states, u = driver.table, driver.which, driver.n_states, driver.u
    for game in range(states.size):
        row = states[game] + which[game] * n_states  # each game's own table
        out[game] = _sample(table, row, u[game])


@njit(cache=True, nogil=True)
def _nature_spawns(nature: NatureDraws, state: State, horizon: int, out: np.ndarray) -> None:
    """Each game's spawn bitmask from nature's draws, into ``out`` (as :func:`spawn_bits`)."""
    kinds, p, rows, pick, u = nature.kinds, nature.p, nature.rows, nature.pick, nature.u
    count, nth, paved_at_spawn = nature.lane_count, nature.lane_nth, nature.paved_at_spawn
    row, distance = state.row, state.distance
    for game in range(row.size):
        c = pick[game]
        free = _free(distance, game, horizon)
        paved = paved_at_spawn[row[game]]
        out[game] = _spawn_one(kinds[c], p[c], u, rows[c], game, free, paved, count, nth)


def step_tabular(
    driver: TabularDriver,
    nature: NatureDraws,
    state: State,
    tables: Tables,
    terrain: Terrain,
    chosen: Chosen,
    out: Outcome,
) -> None:
    """One time step of every game in which the two players act first, in the kernel.

    The driver's state index and its action, drawn with its uniform (:func:`sample_rows`)
    from row ``which[game] * n_states + state`` of its stack of tables, go into
    ``chosen``; nature's spawn is made from its draws as :func:`spawn_bits` makes it, on
    the free lanes of :func:`free_lanes`; then :func:`world_step` plays the step. The draws
    are made beforehand, as the policies make them, so the games are those the policies
    play step by step (:meth:`nature_game.game.engine.Engine.step_tabular`).

    Args:
        driver: the tabular driver and its draws.
        nature: nature's draws.
        state: each game's state.
        tables: the road's tables and the rewards.
        terrain: the navigability (nature's terrain choices are not drawn here).
        chosen: the driver's state indices and actions, written.
        out: the new state and the results, written.

    Raises:
        TypeError: for a group in another's place, or an array of another type or layout.
        IndexError: for a state index outside the driver's tables.
    """
    _step_tabular(
        *(tuple(driver), tuple(nature), tuple(state), tuple(tables)),
        *(tuple(terrain), tuple(chosen), tuple(out)),
    )


@njit(
    types.void(
        _fields(_F2, _I1, types.int64, _I1, *(types.int64,) * 3, _F1),
        _fields(_I1, _F1, _I1, _I1, _F2, _I1, _I2, _I1),
        _STATE,
        _TABLES,
        _TERRAIN,
        _fields(_I1, _I1),
        _OUTCOME,
    ),
    cache=True,
    nogil=True,
)
def _step_tabular(
    driver_fields,
    nature_fields,
    state_fields,
    table_fields,
    terrain_fields,
    chosen_fields,
    out_fields,
) -> None:
    """:func:`step_tabular` on its groups' fields."""
    driver, state, chosen = (
        TabularDriver(*driver_fields),
        State(*state_fields),
        Chosen(*chosen_fields),
    )
    tables = Tables(*table_fields)
    _state_indices(driver, state, chosen.state)
    _driver_actions(driver, chosen.state, chosen.action)
    spawn = np.empty(state.row.size, dtype=np.int64)
    _nature_spawns(NatureDraws(*nature_fields), state, tables.horizon, spawn)
    world_step(
        state, Actions(chosen.action, spawn), tables, Terrain(*terrain_fields), Outcome(*out_fields)
    )
