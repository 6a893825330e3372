"""The rules engine: ``B`` independent driving games stepped at once (docs/game.md).

The rules of a time step are written once, in :func:`nature_game.game.kernels.world_step`
(compiled, game by game): :meth:`Engine.step` checks the actions and plays it
(:func:`~nature_game.game.kernels.step`), :meth:`Engine.step_unchecked` plays it on actions
checked before, and :meth:`Engine.step_tabular` after a tabular driver and a compiled nature
have acted (:func:`~nature_game.game.kernels.step_tabular`).
The PettingZoo environment (:mod:`nature_game.envs.multilane`) is this engine with
``B = 1``, and rollouts, the Gymnasium view and every later stage run on it,
so no two parts of the project can disagree about the game.

State, per game ``b``: the driver's row ``row[b]`` and lane ``lane[b]``, and
for every lane the distance ``distance[b, l]`` in ``1..H`` to the one car in
that lane, or ``H + 1`` for none. One step, given nature's action (a set of
lanes, see :class:`~nature_game.game.rules.Rules`) and the driver's action
(``0`` left, ``1`` stay, ``2`` right):

1. the driver moves to lane ``l' = clip(l + a - 1, 0, W - 1)`` and to row
   ``r' = (r + 1) mod L``; if ``r'`` starts a region and nature controls the
   terrain, that region becomes the road as given with nature's terrain
   choice applied;
2. every car's distance drops by one; a car that reaches 0 in lane ``l'`` is
   a *collision*; every car at distance 0 is removed;
3. nature's new cars appear at distance ``H`` in the lanes it chose (its
   action mask only allows lanes that held no car);
4. the driver's reward is ``paved_reward`` or ``unpaved_reward`` for the cell
   ``(r', l')`` it moved into, plus ``collision_reward`` on a collision;
   nature's reward is minus the driver's (the game is zero-sum).

The engine's only randomness is the start lane drawn at :meth:`Engine.reset`;
everything else follows from the actions.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import NamedTuple

import numpy as np

from nature_game.base import checks
from nature_game.base.errors import IllegalActionError, ParameterError
from nature_game.game import kernels
from nature_game.game.road import PAVED_THRESHOLD
from nature_game.game.rules import LANE_BITS, Rules
from nature_game.game.terrain import AS_GIVEN

__all__ = ["Engine", "Step", "TabularStep"]

_LEFT, _STAY, _RIGHT = 0, 1, 2
#: The largest table of legal spawn actions per occupancy the engine keeps (entries).
_MAX_MASK_TABLE = 1 << 22


class Step(NamedTuple):
    """What one step of ``B`` games produced; every array has ``B`` rows.

    Attributes:
        row: the driver's new row, int ``(B,)``.
        lane: the driver's new lane, int ``(B,)``.
        reward: the driver's reward, float ``(B,)``.
        deviation: whether the driver moved into an unpaved cell, bool ``(B,)``.
        collision: whether a car reached the driver, bool ``(B,)``.
        spawned: the lanes that received a car, bool ``(B, W)``.
        truncated: whether the episode reached ``max_steps`` with this step.
    """

    row: np.ndarray
    lane: np.ndarray
    reward: np.ndarray
    deviation: np.ndarray
    collision: np.ndarray
    spawned: np.ndarray
    truncated: bool

    @property
    def nature_reward(self) -> np.ndarray:
        """Nature's reward, minus the driver's (the game is zero-sum)."""
        return -self.reward

    def driver_info(self, game: int = 0) -> dict[str, int]:
        """The driver's ``info`` of a game (docs/interface.md): row, lane, deviation, collision."""
        return {
            "row": self.row.item(game),
            "lane": self.lane.item(game),
            "deviation": int(self.deviation.item(game)),
            "collision": int(self.collision.item(game)),
        }

    def spawned_lanes(self, game: int = 0) -> tuple[int, ...]:
        """The lanes that received a car in one game, in order."""
        return tuple(int(lane) for lane in np.flatnonzero(self.spawned[game]))


class TabularStep(NamedTuple):
    """One step of :meth:`Engine.step_tabular`, of every game.

    Attributes:
        state: the driver's state index before it acted (``StateSpace.index`` of its
            observation).
        action: the driver's action.
        lane: its lane after the step.
        paved: whether the cell it moved into is paved.
        collision: whether it collided.
        reward: its reward.
    """

    state: np.ndarray
    action: np.ndarray
    lane: np.ndarray
    paved: np.ndarray
    collision: np.ndarray
    reward: np.ndarray


class Engine:
    """``batch_size`` games under the same rules, stepped in lockstep.

    Args:
        rules: the game's parameters.
        batch_size: ``B``, how many independent games to play at once.
        max_steps: truncate every game after this many steps (``None``: never).

    Example:
        >>> import scenarios
        >>> from nature_game import Rules
        >>> engine = Engine(Rules(scenarios.get("R2")), batch_size=3)
        >>> engine.reset(seed=0, lane=2)
        >>> step = engine.step(nature=[1, 0, 0], driver=[1, 0, 2])
        >>> step.lane.tolist(), step.spawned[0].tolist()
        ([2, 1, 3], [True, False, False, False, False])
    """

    def __init__(self, rules: Rules, batch_size: int = 1, *, max_steps: int | None = None) -> None:
        self.rules = rules
        self.batch_size = checks.positive_integer("batch_size", batch_size)
        self.max_steps = (
            None
            if max_steps is None
            else checks.integer("max_steps", max_steps, low=1, what="a positive integer or None")
        )
        road = rules.road
        self._lanes = road.lanes
        self._length = road.length
        self._region_length = road.region_length
        self._horizon = rules.horizon
        self._no_car = rules.no_car
        self._set_lanes = rules.set_lanes()
        self._lane_bits = LANE_BITS[: self._lanes]
        self._set_bits = self._set_lanes @ self._lane_bits
        # the legal spawn actions for every bitmask of occupied lanes
        self._legal_sets = (
            (self._set_bits[None, :] & np.arange(1 << self._lanes)[:, None]) == 0
            if (1 << self._lanes) * len(self._set_bits) <= _MAX_MASK_TABLE
            else None
        )
        self._occupied: np.ndarray | None = None
        # The rules of a step read lookup tables: the lane after each action, the next
        # row, and a car's distance after one step (a car at distance 1 leaves).
        next_lane = np.clip(
            np.arange(self._lanes)[:, None] + np.array([_LEFT, _STAY, _RIGHT]) - _STAY,
            0,
            self._lanes - 1,
        ).ravel()  # flat: lane * 3 + action
        self._next_row = (np.arange(self._length) + 1) % self._length
        closer = np.arange(-1, self._no_car, dtype=np.int64)
        closer[1] = self._no_car
        closer[self._no_car] = self._no_car
        self._tables = kernels.Tables(
            next_lane=next_lane,
            next_row=self._next_row,
            closer=closer,
            horizon=int(self._horizon),
            threshold=float(PAVED_THRESHOLD),
            paved_reward=float(rules.paved_reward),
            unpaved_reward=float(rules.unpaved_reward),
            collision_reward=float(rules.collision_reward),
        )
        self._terrain_table = rules.terrain.table(road) if rules.terrain is not None else None
        # what the step reads without terrain control: the road's cells, and no choices
        self._as_given = kernels.Terrain(
            navigability=np.array(road.navigability, dtype=np.float64)[None],
            table=np.zeros((0, 0, 1, self._lanes)),
            choice=np.zeros(0, dtype=np.int64),
        )
        self._lane_tables = kernels.lane_tables(self._lanes)  # nature's lane choices
        self._np_random: np.random.Generator | None = None
        self._row = np.zeros(self.batch_size, dtype=np.int64)
        self._lane = np.zeros(self.batch_size, dtype=np.int64)
        self._distance = np.full((self.batch_size, self._lanes), self._no_car, dtype=np.int64)
        self._navigability: np.ndarray | None = None
        self.steps = 0
        self._started = False

    # -- episode -------------------------------------------------------------

    @property
    def np_random(self) -> np.random.Generator:
        """The generator for start lanes; seeded by :meth:`reset`, else from the OS."""
        if self._np_random is None:
            self._np_random = np.random.default_rng()
        return self._np_random

    def reset(
        self,
        seed: int | np.random.SeedSequence | None = None,
        *,
        row: int | np.ndarray = 0,
        lane: int | np.ndarray | None = None,
    ) -> None:
        """Start every game afresh: no cars, the driver at ``row`` in ``lane``.

        Args:
            seed: re-seed the start-lane generator (else it continues).
            row: the start row (or one per game).
            lane: the start lane (or one per game); drawn uniformly from the
                ``W`` lanes when ``None``, as docs/game.md says.
        """
        if seed is not None:
            self._np_random = np.random.default_rng(seed)
        if lane is None:
            lane = self.np_random.integers(0, self._lanes, size=self.batch_size)
        self._row = self._per_game("row", row, self._length)
        self._lane = self._per_game("lane", lane, self._lanes)
        self._distance = np.full((self.batch_size, self._lanes), self._no_car, dtype=np.int64)
        self._occupied = None
        if self._terrain_table is not None:
            self._navigability = np.repeat(
                self.rules.road.navigability[None], self.batch_size, axis=0
            )
        self.steps = 0
        self._started = True

    def set_state(
        self,
        *,
        row: int | np.ndarray,
        lane: int | np.ndarray,
        distance: np.ndarray,
        navigability: np.ndarray | None = None,
    ) -> None:
        """Put every game in a given state (for scripted episodes and exact models).

        Args:
            row: the driver's row, one value or one per game.
            lane: the driver's lane, one value or one per game.
            distance: int ``(W,)`` or ``(B, W)``: the car distance per lane,
                ``1..H``, or ``H + 1`` for no car.
            navigability: with terrain control, each game's terrain, float ``(B, L, W)``
                (as :attr:`navigability` gives it); ``None`` leaves the terrain as it is.
        """
        dist = np.array(distance, dtype=np.int64)
        if dist.ndim == 1:
            dist = np.repeat(dist[None], self.batch_size, axis=0)
        if dist.shape != (self.batch_size, self._lanes):
            raise ParameterError(
                f"distance must have shape ({self._lanes},) or ({self.batch_size}, {self._lanes}), "
                f"not {dist.shape}"
            )
        if dist.min() < 1 or dist.max() > self._no_car:
            raise ParameterError(
                f"car distances must be in 1..{self._horizon}, or {self._no_car} for no car"
            )
        if not self._started:
            self.reset(row=row, lane=lane)
        terrain = None
        if navigability is not None:
            shape = (self.batch_size, self._length, self._lanes)
            terrain = np.array(navigability, dtype=np.float64)
            if self._terrain_table is None or terrain.shape != shape:
                raise ParameterError(
                    f"navigability is each game's terrain, shape {shape}, under terrain "
                    "control only"
                )
        self._row = self._per_game("row", row, self._length)
        self._lane = self._per_game("lane", lane, self._lanes)
        self._distance = dist
        self._occupied = None
        if terrain is not None:
            self._navigability = terrain

    def _per_game(self, name: str, value: int | np.ndarray, bound: int) -> np.ndarray:
        arr = np.array(value)
        if arr.dtype.kind not in "iu" or arr.ndim > 1:
            raise ParameterError(f"{name} must be an integer or a 1-D integer array, not {value!r}")
        arr = np.broadcast_to(arr.astype(np.int64), (self.batch_size,)).copy()
        if arr.min() < 0 or arr.max() >= bound:
            raise ParameterError(f"{name} must be in 0..{bound - 1}, got {value!r}")
        return arr

    # -- what the agents see ---------------------------------------------------

    @property
    def row(self) -> np.ndarray:
        """The driver's row in each game (a copy), int ``(B,)``."""
        return self._row.copy()

    def rows_ahead(self, steps: int) -> np.ndarray:
        """The rows each game acts in at its next ``steps`` steps, int ``(steps, B)``.

        A game moves one row a step whatever the actions (the next row wraps to 0 at the
        end of the road), so its rows are known in advance: row 0 is :attr:`row`.
        """
        rows = np.empty((steps, self.batch_size), dtype=np.int64)
        if steps:
            rows[0] = self._row
        for t in range(1, steps):
            self._next_row.take(rows[t - 1], out=rows[t])
        return rows

    @property
    def lane(self) -> np.ndarray:
        """The driver's lane in each game (a copy), int ``(B,)``."""
        return self._lane.copy()

    @property
    def distance(self) -> np.ndarray:
        """The car distance per lane (a copy), int ``(B, W)``; ``H + 1`` means none."""
        return self._distance.copy()

    @property
    def navigability(self) -> np.ndarray:
        """Each game's current terrain, float ``(B, L, W)`` (a copy).

        It is the road as given unless nature controls the terrain.
        """
        if self._navigability is None:
            return np.repeat(self.rules.road.navigability[None], self.batch_size, axis=0)
        return self._navigability.copy()

    def nature_observation(self) -> np.ndarray:
        """Nature's view of the whole state, int ``(B, 2 + W)``: row, lane, distance per lane."""
        obs = np.empty((self.batch_size, 2 + self._lanes), dtype=np.int64)
        obs[:, 0] = self._row
        obs[:, 1] = self._lane
        obs[:, 2:] = self._distance
        return obs

    def driver_observation(self) -> np.ndarray:
        """The driver's view, int ``(B, 2 + W)``: lane, row within the region, distance per lane."""
        obs = np.empty((self.batch_size, 2 + self._lanes), dtype=np.int64)
        obs[:, 0] = self._lane
        obs[:, 1] = self._row % self._region_length
        obs[:, 2:] = self._distance
        return obs

    def nature_view(self, game: int | None = None) -> Mapping[str, object]:
        """Nature's observation in the environment's format: of every game, or of one.

        Args:
            game: ``None`` for the batch (arrays with a leading axis of ``B``),
                or the index of one game.

        Returns:
            ``{"observation": int (B, 2 + W), "action_mask": int8 (B, n_lane_sets)}``;
            with terrain control, ``action_mask`` is the pair
            ``(spawn mask (B, n_lane_sets), terrain mask (B, n_terrain))``. Without
            the batch axis for one game. The batch's view is a read-only mapping that
            makes the mask when it is first read (nature's built-in strategies never
            read it: they keep to free lanes by themselves).
        """
        if game is None:
            return _NatureView(self)
        return {"observation": self.nature_observation()[game], "action_mask": self._mask(game)}

    def _mask(self, game: int | slice) -> object:
        mask: object = self.nature_mask()[game].view(np.int8)  # bool and int8 share a layout
        if self.rules.terrain_control:
            mask = (mask, self.terrain_mask()[game].view(np.int8))
        return mask

    def driver_info(self) -> dict[str, np.ndarray]:
        """Where each driver is: ``{"row": (B,), "lane": (B,)}`` (copies)."""
        return {"row": self._row.copy(), "lane": self._lane.copy()}

    def _occupied_bits(self) -> np.ndarray:
        """Per game, the bitmask of lanes that hold a car (computed once per state)."""
        if self._occupied is None:
            free = np.empty(self.batch_size, dtype=np.int64)
            kernels.free_lanes(self._distance, self._horizon, free)
            self._occupied = free ^ ((1 << self._lanes) - 1)
        return self._occupied

    def nature_mask(self) -> np.ndarray:
        """Which spawn actions are legal, bool ``(B, n_lane_sets)``: sets of free lanes only."""
        return self._spawn_mask(self._occupied_bits())

    def _spawn_mask(self, occupied: np.ndarray) -> np.ndarray:
        if self._legal_sets is None:  # too many lanes for a table
            return (self._set_bits[None, :] & occupied[:, None]) == 0
        return self._legal_sets[occupied]

    def entering_region(self) -> np.ndarray:
        """Whether the driver's next row starts a region, bool ``(B,)``."""
        return (self._row + 1) % self._length % self._region_length == 0

    def terrain_mask(self) -> np.ndarray:
        """Which terrain actions are legal, bool ``(B, n_terrain)``.

        Every catalogue entry where the driver is about to enter a region;
        elsewhere only ``as_given`` (0), since there is nothing to choose.
        """
        mask = np.zeros((self.batch_size, self.rules.n_terrain), dtype=bool)
        mask[:, AS_GIVEN] = True
        if self.rules.terrain_control:
            mask[self.entering_region()] = True
        return mask

    # -- checking actions --------------------------------------------------------

    def _where(self, game: int) -> str:
        return f" (game {game} of {self.batch_size})" if self.batch_size > 1 else ""

    def _as_actions(self, who: str, actions: object, n: int) -> np.ndarray:
        if self.batch_size == 1 and checks.is_integer(actions):
            # the environment's case: one game, one integer
            if not 0 <= actions < n:
                raise IllegalActionError(f"{who}'s action {int(actions)} is not in 0..{n - 1}")
            return np.array([actions], dtype=np.int64)
        else:
            arr = np.asarray(actions)
            if arr.ndim == 0 and self.batch_size == 1:
                arr = arr.reshape(1)
            if arr.shape != (self.batch_size,):
                raise IllegalActionError(
                    f"{who} needs one action per game, shape ({self.batch_size},); "
                    f"got shape {arr.shape}"
                )
            if arr.dtype.kind not in "iu":
                raise IllegalActionError(f"{who}'s actions must be integers, not {arr.dtype}")
        if arr.min() < 0 or arr.max() >= n:
            g = int(np.flatnonzero((arr < 0) | (arr >= n))[0])
            raise IllegalActionError(
                f"{who}'s action {int(arr[g])}{self._where(g)} is not in 0..{n - 1}"
            )
        return arr

    def check_nature_action(self, nature: object) -> tuple[np.ndarray, np.ndarray | None]:
        """Validate nature's actions against its masks; split them into spawn and terrain.

        Args:
            nature: int ``(B,)`` spawn actions, or with terrain control int
                ``(B, 2)`` rows ``[spawn, terrain]`` (the action space's format).

        Returns:
            The spawn actions ``(B,)`` and the terrain actions ``(B,)`` (``None``
            without terrain control).

        Raises:
            IllegalActionError: for a spawn in a lane that holds a car, a
                terrain choice where none is open, or a malformed action.
        """
        arr = nature
        terrain_arr = None
        if self.rules.terrain_control:
            arr = np.asarray(nature)
            if arr.shape == (2,) and self.batch_size == 1:
                arr = arr[None]
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise IllegalActionError(
                    "with terrain control nature's action is [spawn, terrain] per game, "
                    f"shape ({self.batch_size}, 2); got shape {arr.shape}"
                )
            arr, terrain_arr = arr[:, 0], arr[:, 1]
        spawn_arr = self._as_actions("nature", arr, self.rules.n_lane_sets)
        clash = self._set_bits[spawn_arr] & self._occupied_bits()
        if np.count_nonzero(clash):
            g = int(np.flatnonzero(clash)[0])
            lanes = [l for l in range(self._lanes) if clash[g] >> l & 1]  # noqa: E741
            raise IllegalActionError(
                f"nature's action {int(spawn_arr[g])} (cars in lanes "
                f"{self.rules.lanes_of(int(spawn_arr[g]))}){self._where(g)} is ruled out by "
                f"its action_mask: lane {lanes[0]} already holds a car "
                f"(distance {int(self._distance[g, lanes[0]])})"
            )
        if terrain_arr is None:
            return spawn_arr, None
        terrain_arr = self._as_actions("nature's terrain", terrain_arr, self.rules.n_terrain)
        bad = (terrain_arr != AS_GIVEN) & ~self.entering_region()
        if np.count_nonzero(bad):
            g = int(np.flatnonzero(bad)[0])
            name = self.rules.terrain.names[int(terrain_arr[g])]
            raise IllegalActionError(
                f"nature's terrain action {int(terrain_arr[g])} ({name}){self._where(g)} is ruled "
                f"out by its action_mask: the driver is at row {int(self._row[g])} and does not "
                f"enter a new region this step, so only {AS_GIVEN} (as_given) is allowed"
            )
        return spawn_arr, terrain_arr

    def check_driver_action(self, driver: object) -> np.ndarray:
        """Validate the driver's actions (0 left, 1 stay, 2 right); return them as an array."""
        return self._as_actions("driver", driver, 3)

    # -- the rules of one step -------------------------------------------------

    def step(self, nature: object, driver: object) -> Step:
        """Check both players' actions, then play one step of every game.

        The rules of the module docstring, played by
        :func:`nature_game.game.kernels.step`.

        Args:
            nature: nature's action per game: int ``(B,)`` spawn actions, or
                ``(B, 2)`` rows ``[spawn, terrain]`` with terrain control.
            driver: the driver's action per game, int ``(B,)``.

        Raises:
            IllegalActionError: for an action the rules or masks rule out.
            RuntimeError: before :meth:`reset`, or after truncation.
        """
        self._check_can_step()
        spawn, terrain = self.check_nature_action(nature)
        return self._play(spawn, self.check_driver_action(driver), terrain)

    def step_unchecked(
        self, spawn: np.ndarray, driver: np.ndarray, *, terrain: np.ndarray | None = None
    ) -> Step:
        """Play one step of every game on actions checked before, as :meth:`step` plays it.

        For the environment, which checks each agent's action as it is taken, and for
        exact models, which step from every state with the legal actions only: the
        actions are those :meth:`check_nature_action` and :meth:`check_driver_action`
        return, and they are not checked again.

        Args:
            spawn: nature's spawn action per game (an index of ``rules.lane_sets``),
                int ``(B,)``.
            driver: the driver's action per game, int ``(B,)``.
            terrain: nature's terrain action per game, int ``(B,)``: with terrain
                control only, where it is needed.

        Raises:
            ParameterError: without ``terrain`` under terrain control.
            RuntimeError: before :meth:`reset`, or after truncation.
        """
        self._check_can_step()
        if terrain is None and self._navigability is not None:
            raise ParameterError(
                "with terrain control step_unchecked needs nature's terrain actions"
            )
        return self._play(spawn, driver, terrain)

    def _play(self, spawn: np.ndarray, driver: object, terrain: np.ndarray | None) -> Step:
        """One step of every game on checked actions (:meth:`step`, :meth:`step_unchecked`)."""
        out = self._outcome()
        kernels.step(
            self._state(),
            kernels.Actions(
                driver=np.ascontiguousarray(driver, dtype=np.int64),
                spawn=self._set_bits.take(spawn),
            ),
            self._tables,
            self._terrain(terrain),
            out,
        )
        self._advance(out)
        truncated = self.max_steps is not None and self.steps >= self.max_steps
        spawned = self._set_lanes.take(spawn, axis=0)
        return Step(out.row, out.lane, out.reward, ~out.paved, out.collision, spawned, truncated)

    def _check_can_step(self) -> None:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self.max_steps is not None and self.steps >= self.max_steps:
            raise RuntimeError(
                f"the episode was truncated after max_steps={self.max_steps} steps; call reset()"
            )

    def _state(self) -> kernels.State:
        """The games' state, as the step kernels read it."""
        return kernels.State(row=self._row, lane=self._lane, distance=self._distance)

    def _terrain(self, choice: np.ndarray | None) -> kernels.Terrain:
        """The navigability the step kernels read, and nature's terrain choices (if it has any)."""
        if self._navigability is None:
            return self._as_given
        return kernels.Terrain(
            navigability=self._navigability,
            table=self._terrain_table,
            choice=np.ascontiguousarray(choice, dtype=np.int64),
        )

    def _outcome(self) -> kernels.Outcome:
        """Fresh arrays for a step's results: row, lane, distance, paved, collision, reward."""
        n = self.batch_size
        return kernels.Outcome(
            row=np.empty(n, dtype=np.int64),
            lane=np.empty(n, dtype=np.int64),
            distance=np.empty((n, self._lanes), dtype=np.int64),
            paved=np.empty(n, dtype=bool),
            collision=np.empty(n, dtype=bool),
            reward=np.empty(n),
        )

    def _advance(self, out: kernels.Outcome) -> None:
        """Make a step's new state the games' state, and count the step."""
        self._row, self._lane, self._distance = out.row, out.lane, out.distance
        self._occupied = None
        self.steps += 1

    def step_tabular(
        self,
        table: np.ndarray,
        space: object,
        u_driver: np.ndarray,
        nature: object,
        paved_at_spawn: np.ndarray,
        which: np.ndarray,
    ) -> TabularStep:
        """One step of a tabular driver against a compiled nature strategy, in one kernel.

        What :meth:`driver_observation`, the driver's ``act``, nature's ``act`` and
        :meth:`step` do one after another, in one kernel
        (:func:`nature_game.game.kernels.step_tabular`), with the policies' draws made
        beforehand (:meth:`nature_game.policies.episodes.Episodes.play_states` makes them).
        Without terrain control only.

        Args:
            table: the driver's tables of action probabilities, float
                ``(N, n_states, 3)``.
            space: what the table indexes: a :class:`~nature_game.policies.tabular.StateSpace`, or
                anything with its ``kernel_index`` (MC control's groups).
            u_driver: the driver's uniform per game.
            nature: nature's :class:`~nature_game.policies.nature.KernelDraws`.
            paved_at_spawn: per road row, the bitmask of the lanes paved where a car
                spawned from that row appears.
            which: each game's table among them.
        """
        self._check_can_step()
        if self._navigability is not None:
            raise ParameterError("step_tabular plays games without terrain control only")
        strides, offset, cap, region_length = space.kernel_index()
        chosen = kernels.Chosen(
            state=np.empty(self.batch_size, dtype=np.int64),
            action=np.empty(self.batch_size, dtype=np.int64),
        )
        out = self._outcome()
        kernels.step_tabular(
            kernels.TabularDriver(
                table=table.reshape(-1, table.shape[-1]),
                which=np.ascontiguousarray(which, dtype=np.int64),
                n_states=int(space.n_states),
                strides=strides,
                offset=int(offset),
                cap=int(cap),
                region_length=int(region_length),
                u=u_driver,
            ),
            kernels.NatureDraws(
                kinds=nature.kinds,
                p=nature.p,
                rows=nature.rows,
                pick=nature.pick,
                u=nature.u,
                lane_count=self._lane_tables[0],
                lane_nth=self._lane_tables[1],
                paved_at_spawn=paved_at_spawn,
            ),
            self._state(),
            self._tables,
            self._as_given,
            chosen,
            out,
        )
        self._advance(out)
        return TabularStep(
            chosen.state, chosen.action, out.lane, out.paved, out.collision, out.reward
        )


class _NatureView(Mapping):
    """The batch's nature observation (:meth:`Engine.nature_view`), of the state it was made in.

    Without terrain control the spawn mask is made from that state's occupied lanes when it
    is first read; with terrain control both masks are made at once.
    """

    def __init__(self, engine: Engine) -> None:
        self._engine = engine
        self._items: dict[str, object] = {"observation": engine.nature_observation()}
        if engine.rules.terrain_control:
            self._items["action_mask"] = engine._mask(slice(None))
        else:
            self._occupied = engine._occupied_bits()

    def __getitem__(self, key: str) -> object:
        if key == "action_mask" and key not in self._items:
            self._items[key] = self._engine._spawn_mask(self._occupied).view(np.int8)
        return self._items[key]

    def __iter__(self) -> Iterator[str]:
        return iter(("observation", "action_mask"))

    def __len__(self) -> int:
        return 2
