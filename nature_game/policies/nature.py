"""Nature's built-in strategies (docs/game.md, "Nature's strategies"), as seeded per-step policies.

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
action mask. Terrain strategies (see :mod:`nature_game.game.terrain` for the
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
import functools
import itertools
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import numpy as np

from nature_game.base import checks, plugins
from nature_game.base.errors import ParameterError, UnknownNameError
from nature_game.base.inputs import load_arrays
from nature_game.game import kernels
from nature_game.game.rules import LANE_BITS, Rules
from nature_game.game.terrain import AS_GIVEN, TerrainCatalogue
from nature_game.policies.policy import NATURE, Policy, SeedLike, load_policy
from nature_game.policies.tabular import FILE_FORMAT, PolicyFileError

__all__ = [
    "BUILT_IN_PARAMS",
    "CAR_STRATEGIES",
    "NATURE_ENTRY_POINTS",
    "NATURE_FILE_ENTRY_POINTS",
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
    "TerrainMixture",
    "TerrainStrategy",
    "TwoCars",
    "load_nature_file",
    "nature_policy",
    "parse_nature",
    "spawn_sets",
    "strategy_set",
    "terrain_of",
]


def pack_lanes(lanes: np.ndarray) -> np.ndarray:
    """Bool ``(B, W)`` lanes as bitmasks, int ``(B,)``."""
    lanes = np.asarray(lanes, dtype=bool)
    return lanes @ LANE_BITS[: lanes.shape[1]]


def unpack_lanes(bits: np.ndarray, lanes: int) -> np.ndarray:
    """Bitmasks int ``(B,)`` as bool ``(B, W)`` lanes (the inverse of :func:`pack_lanes`)."""
    return (np.asarray(bits)[:, None] & LANE_BITS[:lanes]) != 0


def spawn_sets(lanes: int, size: int) -> tuple[tuple[int, ...], ...]:
    """The lane sets of at most ``size`` lanes, in nature's action order.

    Sets by size, and sets of one size in lexicographic order: the first
    entries of :attr:`nature_game.game.rules.Rules.lane_sets` whenever
    ``size <= max_spawn``. The columns of :meth:`CarStrategy.probabilities`.
    """
    return tuple(
        combo for k in range(size + 1) for combo in itertools.combinations(range(lanes), k)
    )


def _one_lane(candidates: np.ndarray, p: float, size: int) -> np.ndarray:
    """``p`` spread uniformly over each row's candidate lanes, the rest on "no car"."""
    batch, lanes = candidates.shape
    out = np.zeros((batch, len(spawn_sets(lanes, size))))
    counts = candidates.sum(axis=1)
    share = np.divide(p, counts, out=np.zeros(batch), where=counts > 0)
    out[:, 1 : 1 + lanes] = candidates * share[:, None]
    out[:, 0] = 1.0 - out[:, 1 : 1 + lanes].sum(axis=1)
    return out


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

    def spawn_bits(
        self, free: np.ndarray, paved: np.ndarray, lanes: int, rng: np.random.Generator
    ) -> np.ndarray:
        """:meth:`spawn` on lane bitmasks: int ``(B,)`` in, int ``(B,)`` out (what nature plays).

        The built-in strategies define this, and their :meth:`spawn` is it on bool
        arrays; a user's strategy need only define :meth:`spawn`, which this calls.

        Args:
            free: int ``(B,)``, the bitmask of the lanes that hold no car.
            paved: int ``(B,)``, the bitmask of the lanes paved at the spawn row.
            lanes: ``W``.
            rng: the nature policy's generator.
        """
        chosen = self.spawn(unpack_lanes(free, lanes), unpack_lanes(paved, lanes), rng)
        return pack_lanes(chosen)

    def probabilities(self, free: np.ndarray, paved: np.ndarray) -> np.ndarray:
        """The distribution of :meth:`spawn`'s lane set, float ``(B, len(spawn_sets(W, n)))``.

        Column ``k`` is the probability that :meth:`spawn` puts cars in exactly
        the lanes of ``spawn_sets(W, needs_spawn)[k]`` (nature's action order,
        see :func:`spawn_sets`). :meth:`spawn` is the source of truth, the rule
        the game plays by; this is derived from it by hand, for exact models
        (:mod:`nature_game.exact`), and tests check the two agree.

        Args:
            free: bool ``(B, W)``, the lanes that hold no car.
            paved: bool ``(B, W)``, whether each lane is paved at the spawn row.

        Raises:
            NotImplementedError: for a user's strategy that does not say.
        """
        raise NotImplementedError(
            f"{type(self).__name__} does not give its spawn probabilities; define "
            "probabilities(free, paved) for an exact model"
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class KernelDraws(NamedTuple):
    """One step's draws of a compiled strategy (what the step kernel's ``spawn_bits`` reads).

    The components' kinds, spawn probabilities and first rows of ``u``; each game's
    component; the uniforms ``(rows, B)``.
    """

    kinds: np.ndarray
    p: np.ndarray
    rows: np.ndarray
    pick: np.ndarray
    u: np.ndarray


class _Bitwise(CarStrategy):
    """A built-in strategy: its rule is compiled in :mod:`nature_game.game.kernels`.

    :meth:`spawn_bits` draws the uniforms the rule needs (one ``Generator.random``
    call of ``(draws, B)``) and runs the kernel; :meth:`spawn` wraps it for bool lanes.
    """

    #: The kernel's kind (:data:`nature_game.game.kernels.RANDOM_LANE`, ...).
    kind: ClassVar[int]
    #: The spawn probability (0 for a strategy that spawns nothing).
    p: float = 0.0

    def _components(self) -> tuple[tuple[int, float], ...]:
        """The kernel's components: each one's kind and spawn probability."""
        return ((self.kind, self.p),)

    def _pick(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """The component each of ``n`` games plays (after the uniforms are drawn)."""
        return np.zeros(n, dtype=np.int64)

    def draw(self, rng: np.random.Generator, n: int) -> KernelDraws:
        """One step's draws for ``n`` games, and the components they are for (see the class)."""
        kinds, p, rows, draws = _kernel_rows(self._components())
        u = rng.random((draws, n))
        return KernelDraws(kinds, p, rows, self._pick(rng, n), u)

    def spawn_bits(
        self, free: np.ndarray, paved: np.ndarray, lanes: int, rng: np.random.Generator
    ) -> np.ndarray:
        """See :meth:`CarStrategy.spawn_bits` and the class docstring."""
        draws = self.draw(rng, len(free))
        out = np.empty(len(free), dtype=np.int64)
        free, paved = np.asarray(free, dtype=np.int64), np.asarray(paved, dtype=np.int64)
        kernels.spawn_bits(*draws, free, paved, *kernels.lane_tables(lanes), out)
        return out

    def spawn(self, free: np.ndarray, paved: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """:meth:`spawn_bits` on bool ``(B, W)`` lanes (see :meth:`CarStrategy.spawn`)."""
        lanes = np.shape(free)[1]
        return unpack_lanes(self.spawn_bits(pack_lanes(free), pack_lanes(paved), lanes, rng), lanes)


@functools.lru_cache(maxsize=256)
def _kernel_rows(
    components: tuple[tuple[int, float], ...],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The kernel's arguments for ``components`` (kind and ``p`` of each, in order).

    Kinds, probabilities, each one's first row of draws; and the rows in all
    (:func:`nature_game.game.kernels.spawn_bits`).
    """
    kinds = np.array([kind for kind, _ in components], dtype=np.int64)
    draws = np.array([kernels.DRAWS[kind] for kind in kinds], dtype=np.int64)
    p = np.array([p for _, p in components], dtype=np.float64)
    return kinds, p, np.cumsum(draws) - draws, int(draws.sum())


class _Spawning(_Bitwise):
    """A car strategy that spawns with probability ``p`` per step."""

    def __init__(self, p: float = 0.5) -> None:
        self.p = checks.probability("the spawn probability p", p)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(p={self.p})"


class NoCars(_Bitwise):
    """``none``: nature spawns no car."""

    name = "none"
    kind = kernels.NO_CARS
    needs_spawn = 0

    def probabilities(self, free: np.ndarray, paved: np.ndarray) -> np.ndarray:
        """No car, with probability 1 (see :meth:`CarStrategy.probabilities`)."""
        return np.ones((len(free), 1))


class RandomLane(_Spawning):
    """``random_lane``: with probability ``p``, one car in a uniformly chosen free lane."""

    name = "random_lane"
    kind = kernels.RANDOM_LANE

    def probabilities(self, free: np.ndarray, paved: np.ndarray) -> np.ndarray:
        """``p / n`` on each of the ``n`` free lanes; no car with ``1 - p`` (or 1 if none is free).

        Derived from :meth:`spawn` (the source of truth); see
        :meth:`CarStrategy.probabilities`.
        """
        return _one_lane(np.asarray(free, dtype=bool), self.p, self.needs_spawn)


class RandomPavedLane(_Spawning):
    """``random_paved_lane``: one car in a free paved lane, else in any free lane."""

    name = "random_paved_lane"
    kind = kernels.RANDOM_PAVED_LANE

    def probabilities(self, free: np.ndarray, paved: np.ndarray) -> np.ndarray:
        """``p / n`` on each of the ``n`` free paved lanes, or on the free lanes if none is paved.

        Derived from :meth:`spawn` (the source of truth); see
        :meth:`CarStrategy.probabilities`.
        """
        free = np.asarray(free, dtype=bool)
        candidates = free & np.asarray(paved, dtype=bool)
        none = ~candidates.any(axis=1)
        candidates[none] = free[none]
        return _one_lane(candidates, self.p, self.needs_spawn)


class TwoCars(_Spawning):
    """``two_cars``: two cars in two distinct free lanes (one if only one is free)."""

    name = "two_cars"
    kind = kernels.TWO_CARS
    needs_spawn = 2

    def probabilities(self, free: np.ndarray, paved: np.ndarray) -> np.ndarray:
        """``p`` spread evenly over the pairs of free lanes (on the lane, if one is free).

        The first lane is uniform over the ``n`` free lanes and the second
        uniform over the other ``n - 1``, so each unordered pair has
        ``2 / (n (n - 1))`` of ``p``. Derived from :meth:`spawn` (the source
        of truth); see :meth:`CarStrategy.probabilities`.
        """
        free = np.asarray(free, dtype=bool)
        batch, lanes = free.shape
        sets = spawn_sets(lanes, self.needs_spawn)
        out = _one_lane(free & (free.sum(axis=1) == 1)[:, None], self.p, self.needs_spawn)
        pairs = np.array([s for s in sets if len(s) == 2], dtype=np.int64).reshape(-1, 2)
        counts = free.sum(axis=1)
        share = np.divide(2 * self.p, counts * (counts - 1), out=np.zeros(batch), where=counts > 1)
        both = free[:, pairs[:, 0]] & free[:, pairs[:, 1]]
        out[:, 1 + lanes :] = both * share[:, None]
        out[:, 0] = 1.0 - out[:, 1:].sum(axis=1)
        return out


class Mixture(_Bitwise):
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

    def _components(self) -> tuple[tuple[int, float], ...]:
        """The components' kinds and probabilities, in order (see :class:`_Bitwise`)."""
        return tuple((c.kind, c.p) for c in self.components)

    def _pick(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.integers(0, len(self.components), size=n)

    def spawn_bits(
        self, free: np.ndarray, paved: np.ndarray, lanes: int, rng: np.random.Generator
    ) -> np.ndarray:
        """Every component draws, in order; then each game keeps the one picked for it.

        Built-in components (of exactly the built-in classes) are played by the
        kernel, each game only its picked one; others by their own ``spawn_bits``.
        """
        if _compiled(self):
            return super().spawn_bits(free, paved, lanes, rng)
        options = np.stack([c.spawn_bits(free, paved, lanes, rng) for c in self.components])
        pick = self._pick(rng, len(free))
        return options[pick, np.arange(len(free))]

    def probabilities(self, free: np.ndarray, paved: np.ndarray) -> np.ndarray:
        """The mean of the components' distributions (the pick is uniform and independent).

        Derived from :meth:`spawn` (the source of truth); see
        :meth:`CarStrategy.probabilities`.
        """
        size = self.needs_spawn
        out = np.zeros((len(free), len(spawn_sets(np.shape(free)[1], size))))
        for component in self.components:
            part = component.probabilities(free, paved)
            out[:, : part.shape[1]] += part
        return out / len(self.components)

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


class TerrainMixture(TerrainStrategy):
    """``mixture``: at each region the driver enters, one of ``components`` chosen uniformly.

    Args:
        components: the terrain strategies to mix; by default every other built-in one
            (``fixed``, ``pothole``, ``narrowing``).
    """

    name = "mixture"

    def __init__(self, components: Sequence[TerrainStrategy] | None = None) -> None:
        if components is None:
            components = (FixedTerrain(), Pothole(), Narrowing())
        self.components = tuple(components)
        if not self.components:
            raise ParameterError("a terrain mixture needs at least one component strategy")
        for c in self.components:
            if not isinstance(c, TerrainStrategy):
                raise ParameterError(
                    f"a terrain mixture's components must be terrain strategies, not {c!r}"
                )

    def choose(
        self, entering: np.ndarray, catalogue: TerrainCatalogue, rng: np.random.Generator
    ) -> np.ndarray:
        """Every component chooses, in order; then each game keeps the one picked for it."""
        options = np.stack([c.choose(entering, catalogue, rng) for c in self.components])
        pick = rng.integers(0, len(self.components), size=len(entering))
        return options[pick, np.arange(len(entering))]

    def __repr__(self) -> str:
        return f"TerrainMixture({list(self.components)!r})"


#: The strategies a mixture's kernel plays (exactly these classes: a subclass may change the rule).
_KERNEL_STRATEGIES = (RandomLane, RandomPavedLane, TwoCars, NoCars)


def _compiled(cars: CarStrategy) -> bool:
    """Whether the kernel plays ``cars``: a kernel strategy, or a mixture of them only."""
    parts = cars.components if type(cars) is Mixture else (cars,)
    return all(type(c) in _KERNEL_STRATEGIES for c in parts)


#: The built-in car strategies by name.
CAR_STRATEGIES: dict[str, type[CarStrategy]] = {
    cls.name: cls for cls in (RandomLane, RandomPavedLane, TwoCars, Mixture, NoCars)
}
#: The pure strategies the paper's nature mixes (its ``mixture``), in order.
PAPER_STRATEGIES = ("random_lane", "random_paved_lane", "two_cars")
#: The built-in terrain strategies by name.
TERRAIN_STRATEGIES: dict[str, type[TerrainStrategy]] = {
    cls.name: cls for cls in (FixedTerrain, Pothole, Narrowing, TerrainMixture)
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
        # no more cars can be spawned than there are lanes: two_cars on one lane spawns one
        if min(self.cars.needs_spawn, rules.lanes) > rules.max_spawn:
            raise ParameterError(
                f"nature's {self.cars.name} strategy spawns up to {self.cars.needs_spawn} "
                f"cars a step, but the game allows max_spawn={rules.max_spawn}"
            )
        if not rules.terrain_control and not isinstance(self.terrain, FixedTerrain):
            raise ParameterError(
                f"the {self.terrain.name} terrain strategy needs a game with terrain control "
                "on (terrain_control=True)"
            )
        self._paved_bits = pack_lanes(rules.road.paved)  # per road row
        self._set_index = rules.set_index()

    def act_batch(
        self, observation: Mapping[str, Any], info: Mapping[str, np.ndarray]
    ) -> np.ndarray:
        """Spawn actions ``(B,)``, or ``(B, 2)`` spawn and terrain actions with terrain control."""
        rules = self.rules
        state = np.asarray(observation["observation"], dtype=np.int64)
        free = np.empty(len(state), dtype=np.int64)
        kernels.free_lanes(state[:, 2:], rules.horizon, free)
        paved = self._paved_bits[rules.spawn_row(state[:, 0])]
        spawn = self._set_index[self.cars.spawn_bits(free, paved, rules.lanes, self.rng)]
        if not rules.terrain_control:
            return spawn
        terrain_mask = np.asarray(observation["action_mask"][1])
        entering = terrain_mask[:, AS_GIVEN + 1 :].any(axis=1)
        terrain = self.terrain.choose(entering, rules.terrain, self.rng)
        return np.stack([spawn, terrain], axis=1)

    @property
    def compiled(self) -> bool:
        """Whether the kernels of :mod:`nature_game.game.kernels` play this nature.

        They do for built-in cars of exactly the built-in classes, or a mixture of them,
        with fixed terrain.
        """
        return type(self.terrain) is FixedTerrain and _compiled(self.cars)

    @property
    def markov(self) -> bool:  # type: ignore[override]
        """Whether this nature is Markov (:attr:`Policy.markov`).

        It is with built-in car and terrain strategies of exactly the built-in classes
        (a subclass, of this class or of a strategy, may keep a memory).
        """
        terrain = self.terrain
        parts = terrain.components if type(terrain) is TerrainMixture else (terrain,)
        return (
            type(self) is Nature
            and _compiled(self.cars)
            and all(type(t) in (FixedTerrain, Pothole, Narrowing) for t in parts)
        )

    def paved_at_spawn(self) -> np.ndarray:
        """Per road row, the bitmask of the lanes paved where a car spawned from it appears."""
        rules = self.rules
        if rules is None:
            raise RuntimeError("bind the nature policy to a game first")
        return self._paved_bits.take(rules.spawn_row(np.arange(rules.road.length)))

    def spawn_probabilities(self, observation: np.ndarray) -> np.ndarray:
        """The distribution of :meth:`act_batch`'s spawn action, float ``(B, n_lane_sets)``.

        The protocol of exact models (:mod:`nature_game.exact`): a bound nature
        policy that defines ``spawn_probabilities(observation)``, taking
        nature's state observation (int ``(B, 2 + W)``: row, lane, distance per
        lane, without the mask) and giving a distribution over ``rules.lane_sets``
        per row, can be modelled exactly. Here it is the car strategy's
        :meth:`CarStrategy.probabilities`, judged as :meth:`act_batch` judges:
        free lanes before the world advances, paved at :meth:`Rules.spawn_row`.
        """
        rules = self.rules
        if rules is None:
            raise RuntimeError("bind the nature policy to a game first")
        state = np.atleast_2d(np.asarray(observation))
        free = state[:, 2:] > rules.horizon
        paved = rules.road.paved[rules.spawn_row(state[:, 0])]
        part = self.cars.probabilities(free, paved)
        out = np.zeros((len(state), rules.n_lane_sets))
        out[:, : part.shape[1]] = part
        return out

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


#: The entry-point group where nature's policy files are read, by the ``kind`` their header
#: names (``nature_table``: :meth:`nature_game.exact.minimax.TableNature.load`).
NATURE_FILE_ENTRY_POINTS = "nature_game.nature_files"


def load_nature_file(path: str | Path, *, seed: SeedLike = None) -> Policy:
    """A nature policy read from its ``.npz`` file: ``nature_policy("DIR/nature.npz")``.

    ``nature-game minimax ROAD --out DIR`` writes the worst-case nature as
    ``DIR/nature.npz`` (a table nature). The file's header names its ``kind``, and the
    reader of that kind is the one installed under :data:`NATURE_FILE_ENTRY_POINTS` (the
    table nature's lives in :mod:`nature_game.exact`, above this layer).

    Raises:
        PolicyFileError: in one line naming the file, for a missing, damaged or foreign
            file, or a driver's policy file.
    """
    path = Path(path)
    if not path.is_file():
        raise PolicyFileError(f"{path}: no such nature policy file")
    arrays = load_arrays(path, PolicyFileError, "a nature policy file")
    try:
        header = json.loads(str(arrays["header"]))
    except (KeyError, ValueError, RecursionError):
        header = None
    if not isinstance(header, dict):
        raise PolicyFileError(f"{path}: not a nature policy file (no header naming its kind)")
    if header.get("format") == FILE_FORMAT:
        raise PolicyFileError(
            f"{path}: a driver's policy file, not a nature's: give it as a driver "
            "(minimax --out DIR writes nature's as DIR/nature.npz)"
        )
    kind = header.get("kind")
    reader = None
    if isinstance(kind, str):
        reader = plugins.entry_point(NATURE_FILE_ENTRY_POINTS, kind, "nature file reader")
    if reader is None:
        raise PolicyFileError(f"{path}: not a nature policy file (no reader of kind {kind!r})")
    policy = reader(path, seed=seed)
    if not isinstance(policy, Policy) or policy.agent != NATURE:
        raise PolicyFileError(f"{path}: its reader gave {policy!r}, not a nature policy")
    return policy


#: The keyword arguments a built-in nature's spec takes (``"random_lane(p=0.8)"``).
BUILT_IN_PARAMS = {"p": 0.5, "terrain": "fixed"}


def parse_nature(spec: str) -> tuple[str, dict[str, Any]]:
    """A nature spec's name and keyword arguments: ``"mod:Blocker(p=0.5)"``, ``"two_cars"``.

    The grammar of :func:`nature_game.base.plugins.parse_spec`, the learners' own; a
    spec without parentheses is a name as it stands (an entry point's name may hold
    any character).

    Raises:
        ParameterError: for malformed keyword arguments, in one line naming the spec.
    """
    if "(" not in spec:
        return spec, {}
    return plugins.parse_spec(
        spec, "nature", kind="a nature", example="random_lane(p=0.8) or mymod:Blocker(p=0.5)"
    )


def nature_policy(
    name: str = "mixture",
    *,
    terrain: str | TerrainStrategy | None = None,
    p: float | None = None,
    seed: SeedLike = None,
) -> Policy:
    """Nature's policy by its spec: ``nature_policy("mixture", seed=0)``, or a user's.

    The one reading of a nature spec, wherever one is asked for (the environments,
    rollouts, ``play``, ``metagame``, tournaments, the pipeline).

    Args:
        name: a nature spec (:func:`parse_nature`): a car strategy, one of
            :data:`CAR_STRATEGIES`; a user's nature policy, ``"package.module:Name"``
            (see :func:`nature_game.policies.policy.load_policy` and
            ``docs/nature_agents.md``); or an installed plugin's name (entry-point group
            ``"nature_game.natures"``); a nature's policy file, ``PATH.npz``
            (:func:`load_nature_file`: ``minimax --out DIR`` writes ``DIR/nature.npz``);
            any but the file with keyword arguments,
            ``"two_cars(p=0.8)"``, ``"mymod:Blocker(p=0.5)"``. A built-in one takes
            :data:`BUILT_IN_PARAMS`; a user's, what its class or function takes.
        terrain: a terrain strategy, one of :data:`TERRAIN_STRATEGIES` or a
            :class:`TerrainStrategy` (built-in natures; default ``fixed``).
        p: the spawn probability per step (built-in natures; default 0.5).
        seed: seeds the policy's generator.

    Raises:
        UnknownNameError: for a name that is none of these, listing the built-in ones.
        ParameterError: for a keyword argument the nature does not take, or one given
            both in the spec and as an argument, differently.
        nature_game.base.plugins.PluginError: for a user's nature that cannot be
            imported or made, or is not a nature policy.
    """
    spec = name
    if spec.lower().endswith(".npz"):
        _no_built_in_options(spec, terrain, p)
        return load_nature_file(spec, seed=seed)
    name, params = parse_nature(spec)
    if name not in CAR_STRATEGIES:
        user = load_policy(
            name, NATURE, seed=seed, group=NATURE_ENTRY_POINTS, params=params, label=spec
        )
        if user is not None:
            _no_built_in_options(name, terrain, p)
            return user
        return Nature(name)  # refuses the unknown name, listing the built-in ones
    unknown = sorted(set(params) - set(BUILT_IN_PARAMS))
    if unknown:
        raise ParameterError(
            f"nature {spec!r}: the built-in natures take {', '.join(BUILT_IN_PARAMS)}; "
            f"not {', '.join(unknown)}"
        )
    given = {"p": p, "terrain": terrain}
    for key, default in BUILT_IN_PARAMS.items():
        if key in params and given[key] not in (None, default, params[key]):
            raise ParameterError(
                f"nature {spec!r} sets {key}={params[key]!r}, and {key}={given[key]!r} is "
                "given beside it: give it once"
            )
        if given[key] is None or key in params:
            given[key] = params.get(key, default)
    terrain, p = given["terrain"], given["p"]
    return Nature(name, terrain, p=p, seed=seed)


def _no_built_in_options(name: str, terrain: object, p: object) -> None:
    """Refuse ``terrain`` and ``p``, which set the built-in natures only, for ``name``."""
    if terrain not in (None, "fixed") or p not in (None, 0.5):
        raise ParameterError(
            f"terrain and p set the built-in natures; {name} is a user's nature policy"
        )


def terrain_of(names: Sequence[str]) -> TerrainStrategy:
    """The terrain strategy of a set of built-in ones: the one, or their :class:`TerrainMixture`.

    Raises:
        ParameterError: for an empty set, or a name not in :data:`TERRAIN_STRATEGIES`.
    """
    if not names:
        raise ParameterError("the terrain strategies are empty: name at least one (fixed)")
    parts = [_terrain_strategy(name) for name in names]
    return parts[0] if len(parts) == 1 else TerrainMixture(parts)


def strategy_set(
    cars: Sequence[str] = PAPER_STRATEGIES, terrain: Sequence[str] = ("fixed",)
) -> dict[str, Callable[[], Nature]]:
    """Nature's pure strategies in the game against nature: every car strategy with every terrain.

    The product of ``cars`` and ``terrain`` (built-in names), in that order, each named
    ``"CARS+TERRAIN"``, or ``"CARS"`` alone when the terrain is only ``fixed`` (the
    paper's car-only set, :data:`PAPER_STRATEGIES` by default). Each value makes the
    strategy's :class:`Nature` (with ``p = 0.5``, the paper's). A car strategy may also be
    a nature's policy file, ``PATH.npz`` (:func:`load_nature_file`: minimax's worst-case
    nature), named by its path, with the terrain as given only.

    Raises:
        ParameterError: for an empty set, a repeated name or an unknown one, or a nature
            file with terrain strategies.
        PolicyFileError: for a nature file that cannot be read (naming it).
    """
    files = [name for name in cars if str(name).lower().endswith(".npz")]
    if files and tuple(terrain) != ("fixed",):
        raise ParameterError(
            f"the nature file {files[0]} plays with the terrain as given: its strategies "
            "take no terrain strategies (fixed only)"
        )
    for what, names, known in (
        ("car", cars, CAR_STRATEGIES),
        ("terrain", terrain, TERRAIN_STRATEGIES),
    ):
        if not names:
            raise ParameterError(f"nature's {what} strategies are empty: name at least one")
        if len(set(names)) != len(names):
            raise ParameterError(f"nature's {what} strategies repeat a name: {', '.join(names)}")
        for name in names:
            if name not in known and name not in files:
                raise UnknownNameError(f"{what} strategy", name, known)
    for path in files:
        load_nature_file(path)  # refused now, naming the file, not when first played
    car_only = tuple(terrain) == ("fixed",)
    return {
        (car if car_only else f"{car}+{ground}"): (
            functools.partial(load_nature_file, car)
            if car in files
            else functools.partial(Nature, car, ground)
        )
        for car in cars
        for ground in terrain
    }
