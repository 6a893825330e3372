"""The game's fixed parameters and nature's action table (docs/game.md, "One time step").

:class:`Rules` holds everything about a game that does not change while it is
played: the road, the horizon ``H``, nature's spawn limit, the rewards and
whether nature controls the terrain. It also owns the decoding of nature's
``Discrete`` action: index ``k`` stands for a set of lanes to spawn cars in,
in this order (shown for 5 lanes and ``max_spawn=2``)::

    0        no car
    1 .. 5   one car, in lane 0 .. 4
    6 .. 15  two cars, in lanes (0,1) (0,2) (0,3) (0,4) (1,2) ... (3,4)

that is, sets by size, and sets of one size in lexicographic order. The
rules of a time step themselves are stated in
:func:`nature_game.game.kernels.world_step`, and only there (the engine, the environments
and the exact model all play them).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from nature_game.base import checks
from nature_game.base.errors import ParameterError
from nature_game.game.road import Road
from nature_game.game.terrain import TerrainCatalogue

__all__ = ["DEFAULT_MAX_SPAWN", "LANE_BITS", "MAX_LANES", "Rules"]

#: Lanes a game may have: nature's action table has an entry per lane set.
MAX_LANES = 16
#: The most cars nature may spawn in one step, by default: two, or every lane of a narrower road.
DEFAULT_MAX_SPAWN = 2
#: Lane ``l``'s bit in a lane set's bitmask (:meth:`Rules.set_index`, the engine, nature).
LANE_BITS = 1 << np.arange(MAX_LANES, dtype=np.int64)
LANE_BITS.flags.writeable = False

_DRIVER_ACTIONS = ("left", "stay", "right")


@dataclass(frozen=True)
class Rules:
    """The fixed parameters of one driving game (docs/game.md, "One time step").

    Args:
        road: the road the driver drives, lap after lap.
        horizon: ``H``, how far ahead (in rows) cars are seen and spawned.
        max_spawn: the most cars nature may spawn in one step; by default
            ``min(DEFAULT_MAX_SPAWN, W)``: two, or one on a road of one lane (a
            lane holds one car, so no more can be spawned than there are lanes).
        paved_reward: the driver's reward for moving into a paved cell.
        unpaved_reward: its reward for moving into an unpaved cell.
        collision_reward: added to the reward on a collision.
        terrain_control: whether nature also picks each region's terrain
            (:mod:`nature_game.game.terrain`) as the driver enters it.

    Raises:
        ValueError: for a parameter out of range, naming it.
    """

    road: Road
    horizon: int = 5
    max_spawn: int | None = None
    paved_reward: float = 0.0
    unpaved_reward: float = -1.0
    collision_reward: float = -1.0
    terrain_control: bool = False

    lane_sets: tuple[tuple[int, ...], ...] = field(init=False, repr=False, compare=False)
    terrain: TerrainCatalogue | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.road, Road):
            raise TypeError(f"road must be a Road, not {type(self.road).__name__}")
        lanes = self.road.lanes
        if lanes > MAX_LANES:
            raise ParameterError(f"a game has at most {MAX_LANES} lanes; this road has {lanes}")
        horizon = checks.integer("horizon", self.horizon, low=1, high=100)
        object.__setattr__(self, "horizon", horizon)
        if self.max_spawn is None:
            object.__setattr__(self, "max_spawn", min(DEFAULT_MAX_SPAWN, lanes))
        max_spawn = checks.integer("max_spawn", self.max_spawn, low=0, high=lanes)
        object.__setattr__(self, "max_spawn", max_spawn)
        for name in ("paved_reward", "unpaved_reward", "collision_reward"):
            object.__setattr__(self, name, checks.finite(name, getattr(self, name)))
        terrain_control = checks.flag("terrain_control", self.terrain_control)
        object.__setattr__(self, "terrain_control", terrain_control)
        sets = tuple(
            combo
            for size in range(self.max_spawn + 1)
            for combo in itertools.combinations(range(lanes), size)
        )
        object.__setattr__(self, "lane_sets", sets)
        catalogue = (
            TerrainCatalogue(self.road.region_length, lanes) if self.terrain_control else None
        )
        object.__setattr__(self, "terrain", catalogue)

    # -- derived sizes -------------------------------------------------------

    @property
    def lanes(self) -> int:
        """``W``, the road's lanes."""
        return self.road.lanes

    @property
    def no_car(self) -> int:
        """The distance that stands for "no car in this lane": ``H + 1``."""
        return self.horizon + 1

    @property
    def n_lane_sets(self) -> int:
        """The size of nature's ``Discrete`` spawn action."""
        return len(self.lane_sets)

    @property
    def n_terrain(self) -> int:
        """The size of nature's terrain action (1 when terrain control is off)."""
        return len(self.terrain) if self.terrain is not None else 1

    # -- nature's action table -------------------------------------------------

    def lanes_of(self, action: int) -> tuple[int, ...]:
        """The lanes that nature's spawn action ``action`` puts cars in."""
        if not 0 <= action < self.n_lane_sets:
            raise IndexError(
                f"nature's spawn action must be in 0..{self.n_lane_sets - 1}, not {action}"
            )
        return self.lane_sets[action]

    def action_of(self, lanes: tuple[int, ...] | list[int]) -> int:
        """Nature's spawn action that puts cars in exactly ``lanes``."""
        key = tuple(sorted(set(int(l) for l in lanes)))  # noqa: E741
        try:
            return self.lane_sets.index(key)
        except ValueError:
            raise ParameterError(
                f"no spawn action puts cars in lanes {key}: at most {self.max_spawn} "
                f"of lanes 0..{self.lanes - 1}"
            ) from None

    def set_lanes(self) -> np.ndarray:
        """Bool array ``(n_lane_sets, lanes)``: row ``k`` marks the lanes of action ``k``."""
        table = np.zeros((self.n_lane_sets, self.lanes), dtype=bool)
        for k, lanes in enumerate(self.lane_sets):
            table[k, list(lanes)] = True
        return table

    def set_index(self) -> np.ndarray:
        """Int array ``(2**lanes,)``: the action whose lanes have bitmask ``b``, or -1."""
        index = np.full(1 << self.lanes, -1, dtype=np.int64)
        for k, lanes in enumerate(self.lane_sets):
            index[sum(1 << l for l in lanes)] = k  # noqa: E741
        return index

    @staticmethod
    def driver_action_names() -> tuple[str, ...]:
        """The driver's actions ``0, 1, 2``: move left, stay, move right."""
        return _DRIVER_ACTIONS

    # -- geometry --------------------------------------------------------------

    def spawn_row(self, row: int | np.ndarray) -> int | np.ndarray:
        """The road row where a car that nature spawns now appears.

        Nature acts while the driver is at ``row``; the driver then advances to
        ``row + 1`` and the car appears ``H`` rows ahead of it. Cars keep their
        road row (the gap to the driver shrinks by one each step).
        """
        return (row + 1 + self.horizon) % self.road.length
