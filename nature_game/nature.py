"""Nature's built-in strategies (SPEC section 3), as seeded per-step policies.

Nature's policy has a *car* part and, when nature controls the terrain, a
*terrain* part. Car strategies, each spawning with probability ``p`` (default
0.5) per step and game:

* ``random_lane``: one car in a uniformly chosen free lane;
* ``random_paved_lane``: one car in a uniformly chosen free lane that is paved
  at the row where the car appears (on the road as given), or in any free
  lane where no such lane is free;
* ``two_cars``: two cars in two distinct free lanes (one where only one lane
  is free); it needs ``max_spawn >= 2``;
* ``mixture``: the paper's nature (Rosman & Ramamoorthy 2010, section III.B):
  at every step and in every game, one of the three above, chosen uniformly
  at random;
* ``none``: no cars.

A lane is *free* when it holds no car, so every strategy keeps to nature's
action mask. Terrain strategies (see :mod:`nature_game.terrain` for the
catalogue), consulted only when the driver is about to enter a region:

* ``fixed``: always ``as_given``;
* ``pothole``: a uniformly random pothole of the region;
* ``narrowing``: always ``narrowing``.

Example:
    >>> import scenarios
    >>> from nature_game import Engine, Rules
    >>> engine = Engine(Rules(scenarios.get("R2")), batch_size=4)
    >>> engine.reset(seed=0)
    >>> nature = nature_policy("two_cars", p=1.0, seed=0).bind(engine.rules)
    >>> [len(engine.rules.lanes_of(a)) for a in nature.act(engine.nature_view())]
    [2, 2, 2, 2]
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from nature_game.errors import ParameterError, UnknownNameError
from nature_game.policy import NATURE, Policy, SeedLike, load_policy
from nature_game.rules import Rules
from nature_game.terrain import AS_GIVEN, TerrainCatalogue

__all__ = [
    "CAR_STRATEGIES",
    "NATURE_ENTRY_POINTS",
    "PAPER_STRATEGIES",
    "TERRAIN_STRATEGIES",
    "CarStrategy",
    "FixedTerrain",
    "Mixture",
    "Narrowing",
    "Nature",
    "NoCars",
    "Pothole",
    "RandomLane",
    "RandomPavedLane",
    "TerrainStrategy",
    "TwoCars",
    "nature_policy",
]


def choose_one(candidates: np.ndarray, u: np.ndarray) -> np.ndarray:
    """One of each row's candidate lanes, uniformly, by the uniform draws ``u``.

    Args:
        candidates: bool ``(B, W)``, the lanes to choose from.
        u: float ``(B,)`` in ``[0, 1)``.

    Returns:
        bool ``(B, W)`` with one lane set per row, none where a row had no candidate.
    """
    counts = candidates.sum(axis=1)
    k = (u * counts).astype(np.int64) + 1
    return candidates & (np.cumsum(candidates, axis=1) == k[:, None])


# -- car strategies -------------------------------------------------------------


class CarStrategy(abc.ABC):
    """How nature generates cars in ``B`` games at once."""

    #: The strategy's built-in name.
    name: ClassVar[str]
    #: The ``max_spawn`` it needs.
    needs_spawn: ClassVar[int] = 1

    @abc.abstractmethod
    def spawn(self, free: np.ndarray, paved: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The lanes to spawn in, bool ``(B, W)``.

        Args:
            free: bool ``(B, W)``, the lanes that hold no car.
            paved: bool ``(B, W)``, whether each lane is paved at the spawn row.
            rng: the nature policy's generator.
        """

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class _Spawning(CarStrategy):
    """A car strategy that spawns with probability ``p`` per step."""

    def __init__(self, p: float = 0.5) -> None:
        if isinstance(p, bool) or not isinstance(p, int | float) or not 0 <= p <= 1:
            raise ParameterError(f"the spawn probability p must be in [0, 1], not {p!r}")
        self.p = float(p)

    def _on(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.random(n) < self.p

    def __repr__(self) -> str:
        return f"{type(self).__name__}(p={self.p})"


class NoCars(CarStrategy):
    """``none``: nature spawns no car."""

    name = "none"
    needs_spawn = 0

    def spawn(self, free: np.ndarray, paved: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """No lane, in every game."""
        return np.zeros_like(free)


class RandomLane(_Spawning):
    """``random_lane``: with probability ``p``, one car in a uniformly chosen free lane."""

    name = "random_lane"

    def spawn(self, free: np.ndarray, paved: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """See the class docstring."""
        on = self._on(rng, len(free))
        return choose_one(free, rng.random(len(free))) & on[:, None]


class RandomPavedLane(_Spawning):
    """``random_paved_lane``: one car in a free paved lane, else in any free lane."""

    name = "random_paved_lane"

    def spawn(self, free: np.ndarray, paved: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """See the class docstring."""
        on = self._on(rng, len(free))
        candidates = free & paved
        candidates[~candidates.any(axis=1)] = free[~candidates.any(axis=1)]
        return choose_one(candidates, rng.random(len(free))) & on[:, None]


class TwoCars(_Spawning):
    """``two_cars``: two cars in two distinct free lanes (one if only one is free)."""

    name = "two_cars"
    needs_spawn = 2

    def spawn(self, free: np.ndarray, paved: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """See the class docstring."""
        on = self._on(rng, len(free))
        first = choose_one(free, rng.random(len(free)))
        second = choose_one(free & ~first, rng.random(len(free)))
        return (first | second) & on[:, None]


class Mixture(CarStrategy):
    """``mixture``: each step and game, one of ``components`` chosen uniformly.

    Args:
        components: the strategies to mix; by default the paper's three,
            ``random_lane``, ``random_paved_lane`` and ``two_cars``, with ``p``.
        p: the spawn probability of the default components.
    """

    name = "mixture"

    def __init__(self, components: Sequence[CarStrategy] | None = None, *, p: float = 0.5) -> None:
        if components is None:
            components = (RandomLane(p), RandomPavedLane(p), TwoCars(p))
        self.components = tuple(components)
        if not self.components:
            raise ParameterError("a mixture needs at least one component strategy")
        for c in self.components:
            if not isinstance(c, CarStrategy):
                raise ParameterError(f"a mixture's components must be car strategies, not {c!r}")

    @property
    def needs_spawn(self) -> int:  # type: ignore[override]
        """The largest ``max_spawn`` any component needs."""
        return max(c.needs_spawn for c in self.components)

    def spawn(self, free: np.ndarray, paved: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Every component draws; each game keeps the one picked for it."""
        options = np.stack([c.spawn(free, paved, rng) for c in self.components])
        pick = rng.integers(0, len(self.components), size=len(free))
        return options[pick, np.arange(len(free))]

    def __repr__(self) -> str:
        return f"Mixture({list(self.components)!r})"


# -- terrain strategies ---------------------------------------------------------


class TerrainStrategy(abc.ABC):
    """How nature picks the terrain of a region the driver is about to enter."""

    name: ClassVar[str]

    @abc.abstractmethod
    def choose(
        self, entering: np.ndarray, catalogue: TerrainCatalogue, rng: np.random.Generator
    ) -> np.ndarray:
        """The catalogue entry per game, int ``(B,)``; ``as_given`` where not ``entering``."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class FixedTerrain(TerrainStrategy):
    """``fixed``: the terrain is always as given."""

    name = "fixed"

    def choose(
        self, entering: np.ndarray, catalogue: TerrainCatalogue, rng: np.random.Generator
    ) -> np.ndarray:
        """``as_given`` in every game."""
        return np.full(len(entering), AS_GIVEN, dtype=np.int64)


class Pothole(TerrainStrategy):
    """``pothole``: a uniformly random pothole in each region the driver enters."""

    name = "pothole"

    def choose(
        self, entering: np.ndarray, catalogue: TerrainCatalogue, rng: np.random.Generator
    ) -> np.ndarray:
        """A random pothole where the driver enters a region, else ``as_given``."""
        cells = catalogue.region_length * catalogue.lanes
        holes = 1 + rng.integers(0, cells, size=len(entering))
        return np.where(entering, holes, AS_GIVEN)


class Narrowing(TerrainStrategy):
    """``narrowing``: every region the driver enters is narrowed."""

    name = "narrowing"

    def choose(
        self, entering: np.ndarray, catalogue: TerrainCatalogue, rng: np.random.Generator
    ) -> np.ndarray:
        """``narrowing`` where the driver enters a region, else ``as_given``."""
        return np.where(entering, catalogue.narrowing, AS_GIVEN)


#: The built-in car strategies by name.
CAR_STRATEGIES: dict[str, type[CarStrategy]] = {
    cls.name: cls for cls in (RandomLane, RandomPavedLane, TwoCars, Mixture, NoCars)
}
#: The pure strategies the paper's nature mixes (its ``mixture``), in order.
PAPER_STRATEGIES = ("random_lane", "random_paved_lane", "two_cars")
#: The built-in terrain strategies by name.
TERRAIN_STRATEGIES: dict[str, type[TerrainStrategy]] = {
    cls.name: cls for cls in (FixedTerrain, Pothole, Narrowing)
}


# -- the policy -----------------------------------------------------------------


class Nature(Policy):
    """Nature's per-step policy: a car strategy, plus a terrain strategy.

    Args:
        cars: a car strategy, or its built-in name.
        terrain: a terrain strategy, or its built-in name; anything but
            ``fixed`` needs a game with terrain control on.
        p: the spawn probability, for a car strategy given by name.
        seed: seeds the policy's generator.
    """

    agent = NATURE

    def __init__(
        self,
        cars: CarStrategy | str = "mixture",
        terrain: TerrainStrategy | str = "fixed",
        *,
        p: float = 0.5,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(seed=seed)
        self.cars = _car_strategy(cars, p)
        self.terrain = _terrain_strategy(terrain)

    def _bind(self, rules: Rules) -> None:
        if self.cars.needs_spawn > rules.max_spawn:
            raise ParameterError(
                f"nature's {self.cars.name} strategy spawns up to {self.cars.needs_spawn} "
                f"cars a step, but the game allows max_spawn={rules.max_spawn}"
            )
        if not rules.terrain_control and not isinstance(self.terrain, FixedTerrain):
            raise ParameterError(
                f"the {self.terrain.name} terrain strategy needs a game with terrain control "
                "on (terrain_control=True)"
            )
        self._lane_bits = 1 << np.arange(rules.lanes, dtype=np.int64)
        self._set_index = rules.set_index()

    def act_batch(
        self, observation: Mapping[str, Any], info: Mapping[str, np.ndarray]
    ) -> np.ndarray:
        """Spawn actions ``(B,)``, or ``(B, 2)`` spawn and terrain actions with terrain control."""
        rules = self.rules
        state = np.asarray(observation["observation"])
        free = state[:, 2:] > rules.horizon
        paved = rules.road.paved[rules.spawn_row(state[:, 0])]
        lanes = self.cars.spawn(free, paved, self.rng)
        spawn = self._set_index[lanes @ self._lane_bits]
        if not rules.terrain_control:
            return spawn
        terrain_mask = np.asarray(observation["action_mask"][1])
        entering = terrain_mask[:, AS_GIVEN + 1 :].any(axis=1)
        terrain = self.terrain.choose(entering, rules.terrain, self.rng)
        return np.stack([spawn, terrain], axis=1)

    def __repr__(self) -> str:
        return f"Nature(cars={self.cars!r}, terrain={self.terrain!r}, seed={self.seed!r})"


def _car_strategy(cars: CarStrategy | str, p: float) -> CarStrategy:
    if isinstance(cars, CarStrategy):
        return cars
    if cars not in CAR_STRATEGIES:
        raise UnknownNameError("nature strategy", str(cars), CAR_STRATEGIES)
    cls = CAR_STRATEGIES[cars]
    if cls is NoCars:
        return NoCars()
    if cls is Mixture:
        return Mixture(p=p)
    return cls(p)


def _terrain_strategy(terrain: TerrainStrategy | str) -> TerrainStrategy:
    if isinstance(terrain, TerrainStrategy):
        return terrain
    if terrain not in TERRAIN_STRATEGIES:
        raise UnknownNameError("terrain strategy", str(terrain), TERRAIN_STRATEGIES)
    return TERRAIN_STRATEGIES[terrain]()


#: The entry-point group where installed packages offer nature policies.
NATURE_ENTRY_POINTS = "nature_game.natures"


def nature_policy(
    name: str = "mixture", *, terrain: str = "fixed", p: float = 0.5, seed: SeedLike = None
) -> Policy:
    """Nature's policy by name: ``nature_policy("mixture", seed=0)``, or a user's.

    Args:
        name: a car strategy, one of :data:`CAR_STRATEGIES`; or a user's nature
            policy, ``"package.module:Name"`` (see :func:`nature_game.policy.load_policy`
            and ``docs/nature_agents.md``), or an installed plugin's name
            (entry-point group ``"nature_game.natures"``).
        terrain: a terrain strategy, one of :data:`TERRAIN_STRATEGIES` (built-in natures).
        p: the spawn probability per step (built-in natures).
        seed: seeds the policy's generator.
    """
    if name not in CAR_STRATEGIES:
        user = load_policy(name, NATURE, seed=seed, group=NATURE_ENTRY_POINTS)
        if user is not None:
            if terrain != "fixed" or p != 0.5:
                raise ParameterError(
                    f"terrain and p set the built-in natures; {name} is a user's nature policy"
                )
            return user
    return Nature(name, terrain, p=p, seed=seed)
