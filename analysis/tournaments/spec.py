"""Tournaments between learners: every driver learner against every nature learner.

A :class:`Tournament` lists driver entrants, nature entrants, scenarios and
repetitions (``seeds``); each match is a repeated game of ``iterations``
rounds between one driver entrant (the row player) and one nature entrant
(the column player) on one scenario (:mod:`analysis.selfplay`). Axelrod's
tournament design (round robin, repetitions, one master seed), with results
as tidy tables instead of nested lists.

**Entrants** are written as text, as on the command line:

* ``hedge``, ``regret_matching_plus`` ...: a learner of :mod:`agents` by name;
* ``hedge(eta=0.1)``: with hyperparameters (Python literals);
* ``mypkg.mod:MyLearner`` (and ``...(param=value)``): a user's learner class;
* a strategy of the scenario's game on that side (``two_cars``, ``expert`` ...):
  the fixed pure strategy, played every round.

**Game sources** (:class:`GameSource`; a tournament's tables, manifest and messages call
each one a *scenario*, a game to play on, which is not a road of the :mod:`scenarios`
package, though a road scenario plays one):

* ``payoffs``: a payoff file (:func:`nature_game.base.matrix_game.read_payoffs`);
* ``metagame``: a road's meta-game, estimated on the engine
  (:func:`nature_game.policies.metagame.estimate`): the drivers ``random``, ``expert``
  and the primitives of a library (``primitives=DIR``) against nature's car
  strategies;
* ``env``: play in the environment itself: the same strategies, but every
  round's payoffs are the rewards of that round's own episodes
  (:func:`nature_game.policies.metagame.sample_rounds`); the meta-game is the game in
  which NashConv is measured.

**A road's meta-game** (:attr:`GameSource.metagame`) is ``"estimate"`` (the
default: rollouts, with standard errors), ``"exact"`` (:func:`exact_game`: the
finite MDP of :mod:`nature_game.exact` against each of nature's stationary
strategies, no standard errors; refused with the model's own
:class:`~nature_game.exact.ModelTooLargeError` when a model would exceed
:data:`~nature_game.exact.DEFAULT_MAX_STATES` states) or ``"auto"`` (exact
when every model fits, else the estimate). ``"auto"`` is settled when the
scenario is made, so the manifest and the fingerprint record what was done,
``"exact"`` or ``"estimate"``. In ``env`` the rounds are episodes either way;
only the game NashConv is measured in is exact.

**Seeds.** Everything is drawn from ``SeedSequence(seed)``'s spawn tree: match
``i`` (in the order of :meth:`Tournament.plan`) is seeded by child ``(0, i)``,
scenario ``s``'s estimate by ``(1, s, 0)`` (an exact game draws nothing) and
its episodes for repetition ``r`` by ``(1, s, 1, r)``. Matches are played in
units of at most ``batch`` matches of one scenario, vectorised across matches
(:func:`analysis.selfplay.play_matches`); the units are fixed by the
tournament, not by how or where they run, so results are the same serial, on
processes or on a Dask cluster (:mod:`analysis.tournaments.run`).
"""

from __future__ import annotations

import hashlib
import inspect
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import scenarios
from agents import Learner
from agents import names as learner_names
from agents.registry import learner_class, make
from analysis.selfplay import PAYOFFS, Match, Played, play_matches
from nature_game import exact
from nature_game.base import checks, plugins
from nature_game.base.errors import NatureGameError, ParameterError, UnknownNameError
from nature_game.base.matrix_game import MatrixGame, check_payoff_file, read_payoffs
from nature_game.base.seeding import child
from nature_game.game.rules import Rules
from nature_game.learning.primitives import load_library
from nature_game.policies.metagame import estimate, sample_rounds
from nature_game.policies.nature import CAR_STRATEGIES, NATURE_ENTRY_POINTS, nature_policy
from nature_game.policies.policy import Policy, faces_its_driver, facing
from nature_game.policies.rollout import driver_policy

__all__ = [
    "DEFAULT_BATCH",
    "DEFAULT_BUDGET",
    "DEFAULT_LEARNERS",
    "KINDS",
    "METAGAME_METHODS",
    "SUMMARY_MEASURES",
    "Entrant",
    "GameSource",
    "Prepared",
    "Tournament",
    "TournamentError",
    "Unit",
    "exact_game",
    "exact_refusal",
    "parse_entrant",
    "parse_entrants",
    "play_unit",
]

#: The scenario kinds (see the module docstring).
KINDS = ("payoffs", "metagame", "env")
#: How a road scenario's meta-game is found (:attr:`GameSource.metagame`).
METAGAME_METHODS = ("estimate", "exact", "auto")
#: The default entrants on both sides: eight learners of :mod:`agents`.
DEFAULT_LEARNERS = (
    "hedge",
    "mw",
    "optimistic_hedge",
    "regret_matching",
    "regret_matching_plus",
    "fictitious_play",
    "best_response",
    "exp3",
)
#: The most matches of a scenario played at once. A round of a unit costs nearly the same
#: whatever its size, so large units are fast (benchmarks/README.md); a unit is also the
#: grain of ``--resume`` (a kill loses at most the one being played: about a second for
#: 1,024 matches of 1,000 rounds on an 8x6 game) and what ``--jobs`` and a cluster share.
DEFAULT_BATCH = 1024
#: The leaderboard's exploitability budget by default: the paper's spawn probability ``p``.
DEFAULT_BUDGET = 0.5
_SEED_MATCHES, _SEED_SCENARIOS = 0, 1


class TournamentError(NatureGameError, ValueError):
    """A tournament that cannot be set up or run as asked; the message says why."""


# -- entrants ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Entrant:
    """One entrant: a learner with hyperparameters, or a name that may be a fixed strategy.

    Attributes:
        label: the entrant as written (its name in every table).
        name: the learner's name or ``module:Class``, or a strategy's name.
        params: the hyperparameters.
    """

    label: str
    name: str
    params: Mapping[str, Any] = field(default_factory=dict)

    @property
    def is_learner(self) -> bool:
        """Whether the entrant is a learner: a learner's name, or ``module:Class`` of a learner.

        A ``module:Class`` that cannot be imported counts as one (making it says what is
        wrong); one that names a nature policy does not.
        """
        if ":" not in self.name:
            return self._learner_name()
        try:
            found = plugins.load(self.name, "learner")
        except plugins.PluginError:
            return True
        return inspect.isclass(found) and issubclass(found, Learner)

    def _learner_name(self) -> bool:
        """Whether the name is a registered or installed learner's (it wins over a strategy's)."""
        if ":" in self.name:
            return False
        try:
            learner_class(self.name)
        except UnknownNameError:
            return False
        return True

    @property
    def is_nature_policy(self) -> bool:
        """Whether the entrant is a per-step nature, not a learner or a built-in column.

        A user's nature policy (``module:Class``, an installed nature's name, a nature's
        policy file ``PATH.npz``) or a built-in car strategy with keyword arguments
        (``two_cars(p=1.0)``), with or without arguments: on a road scenario it is a
        column of the meta-game of its own (:meth:`GameSource.prepare`). Only a spec that
        names a nature is one; whether it can be made is for
        :func:`~nature_game.policies.nature.nature_policy` to say.
        """
        if self._learner_name() or self.label in CAR_STRATEGIES:
            return False
        if self.name in CAR_STRATEGIES or _is_file(self.name):
            return True
        if plugins.is_import_path(self.name):
            return not self.is_learner
        return plugins.entry_point(NATURE_ENTRY_POINTS, self.name, "nature policy") is not None

    def strategy_in(self, strategies: Sequence[str]) -> str | None:
        """The strategy of ``strategies`` this entrant plays as a fixed strategy, or None.

        None for a learner's name (it wins over a strategy's); else the entrant's label as
        written, or its name without arguments, where it is one of ``strategies``.
        """
        if self._learner_name():
            return None
        if self.label in strategies:
            return self.label
        return self.name if self.name in strategies and not self.params else None

    def make(self, strategies: Sequence[str], side: str) -> Learner:
        """A fresh learner for a game whose strategies on this side are ``strategies``.

        A learner's name wins over a strategy's; a strategy's label (as written, with
        its arguments) wins over ``module:Class``, so the labels of a payoff file that
        ``metagame --out`` wrote name its strategies back (``docs/tournaments.md``).
        """
        if self._learner_name():
            try:
                return make(self.name, self.params, entrant=self.label)
            except NatureGameError as err:
                shadowed = side == "nature" and plugins.entry_point_value(
                    NATURE_ENTRY_POINTS, self.name
                )
                if not shadowed:
                    raise
                raise TournamentError(
                    f"{err}: {self.name!r} names the learner here (rule 1 of "
                    f"docs/tournaments.md); the per-step nature of that name is spelled "
                    f"{shadowed}, with its keyword arguments"
                ) from err
        name = self.strategy_in(strategies)
        if name is not None:
            pure = [float(s == name) for s in strategies]
            return make("fixed", {"strategy": pure}, entrant=self.label)
        _refuse_a_position(self.label, strategies, side)
        if ":" in self.name and not (side == "nature" and self.is_nature_policy):
            return make(self.name, self.params, entrant=self.label)
        if self.is_nature_policy and side == "nature":
            raise TournamentError(
                f"nature entrant {self.label!r} is a per-step nature, which plays as a column "
                "of a road's meta-game (--road); this game's columns are "
                f"{', '.join(strategies)}"
            )
        raise UnknownNameError(
            f"{side} entrant (a learner, or a {side} strategy of the game)",
            self.label,
            [*learner_names(), *strategies],
        )


def _refuse_a_position(label: str, strategies: Sequence[str], side: str) -> None:
    """Refuse ``row_K`` / ``col_K`` for a game whose strategies on ``side`` are labelled.

    ``row_K`` and ``col_K`` are the names a game without labels gives its strategies
    (:class:`~nature_game.base.matrix_game.MatrixGame`); a labelled game's strategies are
    named by their labels only, so the line says what they are.
    """
    prefix = "row_" if side == "driver" else "col_"
    found = re.fullmatch(rf"{prefix}(\d+)", label)
    if found is None or list(strategies) == [f"{prefix}{k}" for k in range(len(strategies))]:
        return
    what = "rows" if side == "driver" else "columns"
    raise TournamentError(
        f"{side} entrant {label!r}: {prefix}K names the {what} of a game without labels; "
        f"this game labels its {what} {', '.join(strategies)}: name one by its label"
    )


def parse_entrant(text: str) -> Entrant:
    """``name`` or ``name(key=value, ...)`` (Python literals) as an :class:`Entrant`.

    The grammar is :func:`nature_game.base.plugins.parse_spec`'s, shared with nature specs;
    a nature's policy file, ``PATH.npz`` (:func:`~nature_game.policies.nature.load_nature_file`),
    is its own name, without arguments.
    """
    if _is_file(text):
        return Entrant(text.strip(), text.strip(), {})
    name, params = plugins.parse_spec(text)
    return Entrant(text.strip(), name, params)


def _is_file(text: str) -> bool:
    """Whether an entrant is written as a policy file's path (``PATH.npz``)."""
    return text.strip().lower().endswith(".npz")


def parse_entrants(text: str) -> list[str]:
    """Split a comma-separated list of entrants, keeping commas inside parentheses.

    :func:`nature_game.base.plugins.split_specs`, empty items dropped.
    """
    items = plugins.split_specs(text)
    entrants = [item for item in items or () if item]
    if not entrants:
        raise ParameterError(f"cannot read the entrants {text!r}: give name,name(key=value),...")
    return entrants


# -- scenarios ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class GameSource:
    """Where the matches are played: a game source, a *scenario* in the tables (module docstring).

    Attributes:
        kind: ``"payoffs"``, ``"metagame"`` or ``"env"``.
        source: the payoff file, or the road (a built-in name or a road file).
        primitives: roads: a primitive library's directory, whose primitives join
            the drivers ``random`` and ``expert``.
        games: roads: the games per pair that estimate the meta-game.
        steps: roads: the steps of each game (and of each round's episodes).
        name: the scenario's name in the tables (default: the file's stem or the road).
        metagame: roads: ``"estimate"`` (the default), ``"exact"`` or ``"auto"`` (see the
            module docstring); ``"auto"`` becomes ``"exact"`` or ``"estimate"`` here. A
            payoff file's game is read: None. An exact game too big to enumerate is
            refused by :meth:`check` (and so by :meth:`prepare`), with the model's own
            :class:`~nature_game.exact.ModelTooLargeError`.
    """

    kind: str
    source: str
    primitives: str | None = None
    games: int = 256
    steps: int = 200
    name: str = ""
    metagame: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(
                f"scenario kind must be one of {', '.join(KINDS)}, not {self.kind!r}"
            )
        if self.kind == "payoffs" and self.primitives is not None:
            raise ParameterError("a payoff-file scenario takes no primitives")
        if self.games < 1 or self.steps < 1:
            raise ParameterError(
                f"games and steps must be positive, not {self.games}, {self.steps}"
            )
        if not self.name:
            object.__setattr__(self, "name", Path(self.source).stem)
        if self.kind == "payoffs":
            if self.metagame is not None:
                raise ParameterError(
                    "a payoff-file scenario's game is read from the file: it takes no metagame "
                    f"(estimate, exact or auto), not {self.metagame!r}"
                )
            return
        method = "estimate" if self.metagame is None else self.metagame
        if method not in METAGAME_METHODS:
            raise ParameterError(
                f"metagame must be one of {', '.join(METAGAME_METHODS)}, not {self.metagame!r}"
            )
        if method == "auto":  # settled now, so the manifest records what is done
            method = "exact" if exact_refusal(self.rules()) is None else "estimate"
        object.__setattr__(self, "metagame", method)

    def check(self, natures: Sequence[str] = ()) -> None:
        """Refuse, before anything is computed, an exact meta-game that cannot be built.

        Args:
            natures: the per-step nature entrants that join nature's car strategies as
                columns (:meth:`prepare`).

        Raises:
            ModelTooLargeError: the model's own error (the strategy, states, memory, limit).
            TournamentError: for a per-step nature entrant the exact model cannot take
                (one without ``spawn_probabilities``, say), naming it.
        """
        if self.metagame == "exact":
            refusal = exact_refusal(self.rules(), natures)
            if refusal is not None:
                raise refusal

    def rules(self):
        """The road's game (:class:`~nature_game.game.rules.Rules`, its defaults)."""
        if self.kind == "payoffs":
            raise ParameterError("a payoff-file scenario has no road")
        return Rules(scenarios.resolve(self.source))

    def identity(self) -> dict[str, Any]:
        """The scenario as the fingerprint hashes it: its fields, but the default metagame left out.

        So a tournament of estimated games has the fingerprint it had before the
        field existed, and an exact one another.
        """
        data = json.loads(json.dumps(asdict(self)))
        if data["metagame"] in (None, "estimate"):
            del data["metagame"]
        return data

    def digest(self) -> str:
        """A hash of what the scenario reads (file contents, road, primitives)."""
        sha = hashlib.sha256()
        if self.kind == "payoffs":
            sha.update(_read_bytes(check_payoff_file(self.source), "payoff file"))
        else:
            sha.update(scenarios.resolve(self.source).to_text().encode())
            if self.primitives is not None:
                directory = Path(self.primitives)
                if not directory.is_dir():
                    raise TournamentError(f"primitives {directory} is not a directory")
                for path in sorted(p for p in directory.rglob("*") if p.is_file()):
                    sha.update(path.relative_to(directory).as_posix().encode())
                    sha.update(_read_bytes(path, "primitive library file"))
        return sha.hexdigest()

    def drivers(self, rules: Rules) -> dict[str, Policy]:
        """Roads: the driver strategies, the rows of the meta-game, by name.

        ``random``, ``expert`` and the primitives of the library (``primitives``), checked
        to fit ``rules``.
        """
        drivers: dict[str, Policy] = {
            name: driver_policy(name, seed=0) for name in ("random", "expert")
        }
        if self.primitives is not None:
            library = load_library(self.primitives)
            library.check_fits(rules, self.name)
            drivers.update(library.primitives)
        return drivers

    def prepare(self, seed: np.random.SeedSequence, natures: Sequence[str] = ()) -> Prepared:
        """Read, estimate or compute the scenario's game (``seed``: its branch of the spawn tree).

        Args:
            seed: the scenario's branch of the tournament's spawn tree.
            natures: roads: per-step nature entrants (``mymod:Blocker(p=0.5)``,
                ``two_cars(p=1.0)``; :attr:`Entrant.is_nature_policy`), each a column of the
                road's meta-game after nature's car strategies, named by the entrant's
                label: estimated by rollouts, exact on an exact scenario, and played in
                the environment in ``env``. A payoff file's game is read as it is.
        """
        if self.kind == "payoffs":
            return Prepared(self.name, read_payoffs(self.source))
        self.check(natures)

        rules = self.rules()
        drivers = self.drivers(rules)
        columns = {name: nature_policy(name) for name in (*CAR_STRATEGIES, *natures)}
        if self.metagame == "exact":
            game = exact_game(drivers, columns, rules, steps=self.steps)
        else:
            game = estimate(
                drivers, columns, rules, games=self.games, steps=self.steps, seed=child(seed, 0)
            )
        if self.kind == "metagame":
            return Prepared(self.name, game)
        return Prepared(self.name, game, rules, drivers, columns, self.steps, child(seed, 1))


def exact_refusal(rules: Any, natures: Sequence[str] = ()) -> NatureGameError | None:
    """Why the exact meta-game of ``rules`` cannot be built, or None when every model fits.

    :func:`nature_game.exact.check_model`'s own error for the first of nature's car
    strategies whose model it refuses (over :data:`~nature_game.exact.DEFAULT_MAX_STATES`
    states, say); then, for the per-step nature entrants ``natures``, its error naming the
    entrant (a nature without ``spawn_probabilities`` has no exact model). Nothing is built.
    """
    for name in (*CAR_STRATEGIES, *natures):
        try:
            nature = nature_policy(name)
            if faces_its_driver(nature):  # its model is of its answer: to a driver it can read
                nature = facing(nature, driver_policy("random", seed=0))
            exact.check_model(rules, nature)
        except exact.ModelTooLargeError as err:
            return err
        except NatureGameError as err:
            if name in CAR_STRATEGIES:
                return err
            return TournamentError(
                f"nature entrant {name!r} cannot play on an exact meta-game: {err}; "
                "estimate the meta-game instead (--metagame estimate)"
            )
    return None


def exact_game(
    drivers: Mapping[str, Policy],
    natures: Mapping[str, Policy],
    rules: Any,
    *,
    steps: int = 200,
) -> MatrixGame:
    """The exact meta-game of a road scenario, in the units of the estimated meta-game.

    :func:`nature_game.exact.meta_game`: one model per nature, every driver (the expert too,
    by :meth:`~nature_game.policies.expert.Expert.probabilities`) evaluated on it: the mean reward
    per
    step of episodes of ``steps`` steps from row 0, a uniform lane and no cars.

    A nature that answers its driver (:meth:`~nature_game.policies.policy.Policy.face`,
    ``best_response``) is, in each row, its answer to that row's driver: the column of
    the exact best-response values.

    Returns:
        The zero-sum game, without standard errors.
    """
    if not any(faces_its_driver(nature) for nature in natures.values()):
        return exact.meta_game(drivers, natures, rules, steps=steps)
    payoff = np.empty((len(drivers), len(natures)))
    for j, (label, nature) in enumerate(natures.items()):
        if not faces_its_driver(nature):
            payoff[:, j] = exact.meta_game(
                drivers, {label: nature}, rules, steps=steps
            ).row_payoffs[:, 0]
            continue
        for i, (name, driver) in enumerate(drivers.items()):
            answer = {label: facing(nature, driver)}
            payoff[i, j] = exact.meta_game({name: driver}, answer, rules, steps=steps).row_payoffs[
                0, 0
            ]
    return MatrixGame.zero_sum(payoff, list(drivers), list(natures))


def _read_bytes(path: Path, what: str) -> bytes:
    try:
        return path.read_bytes()
    except OSError as err:
        raise TournamentError(f"cannot read the {what} {path}: {err.strerror or err}") from err


@dataclass(frozen=True, eq=False)
class Prepared:
    """A scenario made ready to play: its game and, for play in the environment, the rest.

    Attributes:
        name: the scenario's name.
        game: the matrix game (for ``env``, the estimated meta-game).
        rules, drivers, natures, steps: ``env`` only: what each round's episodes play.
        episodes: ``env`` only: the seed of the episodes (repetition ``r``: child ``r``).
    """

    name: str
    game: MatrixGame
    rules: Any = None
    drivers: Mapping[str, Policy] | None = None
    natures: Mapping[str, Policy] | None = None
    steps: int = 0
    episodes: np.random.SeedSequence | None = None

    def rounds(self, repetition: int, iterations: int) -> np.ndarray | None:
        """``env``: the driver's payoffs of every round, ``(iterations, m, n)``; else None."""
        if self.episodes is None:
            return None
        return sample_rounds(
            self.drivers,
            self.natures,
            self.rules,
            rounds=iterations,
            steps=self.steps,
            seed=child(self.episodes, repetition),
        )


# -- the tournament ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Unit:
    """Matches played together: ``matches`` (consecutive ids) of scenario ``scenario``."""

    index: int
    scenario: int
    matches: tuple[int, ...]


@dataclass(frozen=True)
class Tournament:
    """Every driver entrant against every nature entrant, on every scenario, ``seeds`` times.

    Attributes:
        drivers: the row players' entrants (see the module docstring).
        natures: the column players' entrants.
        scenarios: where to play.
        iterations: ``T``, the rounds of each match.
        seeds: repetitions of every pairing (each match has its own seed).
        seed: the master seed.
        payoffs: ``"expected"`` or ``"sampled"`` feedback (:mod:`analysis.selfplay`).
        log_every: log every this many rounds (default ``max(1, T // 100)``) and the last.
        batch: at most this many matches of a scenario are played at once (vectorised);
            a scenario's matches are cut into as few units as that allows, of equal size
            (the last may be smaller).
        kind: ``"tournament"``, or ``"self-play"`` for one match.
        budget: nature's class in the leaderboard's ``exploitability`` of the driver
            entrants (:mod:`analysis.tournaments.exploitability`): cars with probability
            at most ``budget`` a step; 0.5 by default, the paper's ``p``.
    """

    drivers: tuple[str, ...] = DEFAULT_LEARNERS
    natures: tuple[str, ...] = DEFAULT_LEARNERS
    scenarios: tuple[GameSource, ...] = ()
    iterations: int = 1000
    seeds: int = 3
    seed: int = 0
    payoffs: str = "expected"
    log_every: int | None = None
    batch: int = DEFAULT_BATCH
    kind: str = "tournament"
    budget: float = DEFAULT_BUDGET

    def __post_init__(self) -> None:
        for side in ("drivers", "natures"):
            entrants = tuple(getattr(self, side))
            object.__setattr__(self, side, entrants)
            if not entrants:
                raise ParameterError(f"a tournament needs at least one entrant in {side}")
            repeated = sorted({e for e in entrants if entrants.count(e) > 1})
            if repeated:
                raise ParameterError(f"{side} lists {', '.join(repeated)} more than once")
            for text in entrants:
                parse_entrant(text)
        object.__setattr__(self, "scenarios", tuple(self.scenarios))
        if not self.scenarios:
            raise ParameterError("a tournament needs at least one scenario")
        names = [s.name for s in self.scenarios]
        if len(set(names)) != len(names):
            raise ParameterError(f"two scenarios share a name: {names}; give them names")
        for name, value in (
            ("iterations", self.iterations),
            ("seeds", self.seeds),
            ("batch", self.batch),
        ):
            object.__setattr__(self, name, checks.positive_integer(name, value))
        if self.log_every is None:
            object.__setattr__(self, "log_every", max(1, self.iterations // 100))
        if self.log_every < 1:
            raise ParameterError(f"log_every must be positive, not {self.log_every}")
        if self.payoffs not in PAYOFFS:
            raise ParameterError(
                f"payoffs must be one of {', '.join(PAYOFFS)}, not {self.payoffs!r}"
            )
        if self.kind not in ("tournament", "self-play"):
            raise ParameterError(f"kind must be 'tournament' or 'self-play', not {self.kind!r}")
        object.__setattr__(
            self, "budget", checks.probability("the exploitability's budget", self.budget)
        )

    # -- identity ------------------------------------------------------------------------------

    def as_dict(self) -> dict[str, Any]:
        """The tournament as JSON-ready data (:meth:`from_dict` reads it back)."""
        return json.loads(json.dumps(asdict(self)))  # JSON's own types: lists, not tuples

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Tournament:
        """The tournament :meth:`as_dict` wrote."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError(f"unknown tournament field(s) {', '.join(unknown)}")
        values = dict(data)
        values["drivers"] = tuple(values.get("drivers", DEFAULT_LEARNERS))
        values["natures"] = tuple(values.get("natures", DEFAULT_LEARNERS))
        values["scenarios"] = tuple(GameSource(**s) for s in values.get("scenarios", ()))
        return cls(**values)

    def fingerprint(self) -> str:
        """A hash of the tournament and of what its scenarios read: equal means the same results."""
        data = self.as_dict()
        if data["budget"] == DEFAULT_BUDGET:  # the fingerprint of a tournament made before it
            del data["budget"]
        data["scenarios"] = [s.identity() for s in self.scenarios]
        data["digests"] = [s.digest() for s in self.scenarios]
        files = [text for text in self.natures if _is_file(text)]
        if files:  # what a nature file entrant plays is the file's contents
            data["nature_files"] = [
                hashlib.sha256(_read_bytes(Path(text), "nature policy file")).hexdigest()
                for text in files
            ]
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()

    # -- the plan ------------------------------------------------------------------------------

    def plan(self) -> pd.DataFrame:
        """One row per match, in match order (by scenario, then seed, driver and nature).

        Columns: ``match``, ``scenario``, ``seed``, ``driver``, ``nature``.
        """
        rows = [
            (scenario.name, repetition, driver, nature)
            for scenario in self.scenarios
            for repetition in range(self.seeds)
            for driver in self.drivers
            for nature in self.natures
        ]
        frame = pd.DataFrame(rows, columns=["scenario", "seed", "driver", "nature"])
        frame.insert(0, "match", np.arange(len(frame), dtype=np.int64))
        return frame.astype({"seed": np.int64})

    def units(self) -> list[Unit]:
        """The units of play: each scenario's matches, in order, in as few equal units as can be.

        At most ``batch`` matches each, the last maybe fewer: 1,280 matches at
        ``batch = 1024`` are two units of 640.
        """
        per_scenario = self.seeds * len(self.drivers) * len(self.natures)
        size = math.ceil(per_scenario / math.ceil(per_scenario / self.batch))
        units = []
        for index in range(len(self.scenarios)):
            first = index * per_scenario
            for start in range(first, first + per_scenario, size):
                stop = min(start + size, first + per_scenario)
                units.append(Unit(len(units), index, tuple(range(start, stop))))
        return units

    def match_seed(self, match: int) -> np.random.SeedSequence:
        """Match ``match``'s seed: child ``(0, match)`` of ``SeedSequence(seed)``."""
        return np.random.SeedSequence(self.seed, spawn_key=(_SEED_MATCHES, match))

    def scenario_seed(self, index: int) -> np.random.SeedSequence:
        """The game source ``index``'s branch: child ``(1, index)`` of ``SeedSequence(seed)``."""
        return np.random.SeedSequence(self.seed, spawn_key=(_SEED_SCENARIOS, index))

    def nature_policies(self) -> tuple[str, ...]:
        """The nature entrants that are per-step natures (:attr:`Entrant.is_nature_policy`).

        On a road scenario each is a column of the meta-game; on a payoff file it must be
        the label of one of the file's columns.
        """
        return tuple(text for text in self.natures if parse_entrant(text).is_nature_policy)

    def prepare(self) -> list[Prepared]:
        """Every scenario made ready (games read, estimated or exact); entrants checked."""
        natures = self.nature_policies()
        for scenario in self.scenarios:
            scenario.check(natures)  # an exact game that cannot be built, before any is computed
        prepared = [s.prepare(self.scenario_seed(i), natures) for i, s in enumerate(self.scenarios)]
        for ready in prepared:
            for side, entrants, names in (
                ("driver", self.drivers, ready.game.row_names),
                ("nature", self.natures, ready.game.col_names),
            ):
                for text in entrants:
                    parse_entrant(text).make(names, side)
        return prepared


# -- playing a unit ----------------------------------------------------------------------------

#: A unit's summary columns beside its match number (the schema of ``summary.parquet``
#: puts the scenario, seed, driver and nature beside them).
SUMMARY_MEASURES = (
    "iterations",
    "value",
    "nature_value",
    "nash_conv",
    "exploitability",
    "driver_regret",
    "nature_regret",
)


def play_unit(tournament: Tournament, ready: Prepared, unit: Unit) -> dict[str, pd.DataFrame]:
    """Play one unit's matches at once; its ``summary``, ``log`` and ``strategies`` frames.

    A pure function of its arguments (it is what runs on processes and Dask workers).
    """
    plan = tournament.plan()
    game = ready.game
    entrants = {
        (side, text): parse_entrant(text)
        for side, column in (("driver", "driver"), ("nature", "nature"))
        for text in plan[column].unique()
    }
    worlds: dict[int, np.ndarray | None] = {}
    matches = []
    rows = plan.iloc[list(unit.matches)]
    for match_id, repetition, driver, nature in zip(
        rows["match"], rows["seed"], rows["driver"], rows["nature"], strict=True
    ):
        if repetition not in worlds:
            worlds[repetition] = ready.rounds(int(repetition), tournament.iterations)
        matches.append(
            Match(
                game,
                entrants["driver", driver].make(game.row_names, "driver"),
                entrants["nature", nature].make(game.col_names, "nature"),
                tournament.match_seed(int(match_id)),
                worlds[repetition],
            )
        )
    played = play_matches(
        matches,
        iterations=tournament.iterations,
        payoffs=tournament.payoffs,
        log_every=tournament.log_every,
    )
    return _frames(played, np.array(unit.matches, dtype=np.int64), tournament.iterations)


def _frames(played: Played, ids: np.ndarray, iterations: int) -> dict[str, pd.DataFrame]:
    last = played.t.size - 1
    summary = pd.DataFrame(
        {
            "match": ids,
            "iterations": np.int64(iterations),
            "value": played.mean_value[:, 0],
            "nature_value": played.mean_value[:, 1],
            "nash_conv": played.nash_conv[last],
            "exploitability": played.nash_conv[last] / 2,
            "driver_regret": played.regret[last, :, 0],
            "nature_regret": played.regret[last, :, 1],
        }
    )[["match", *SUMMARY_MEASURES]]
    log = played.log_frame()
    log["match"] = ids[log["match"].to_numpy()]
    log["t"] = log["t"].astype(np.int64)
    strategies = played.strategy_frame()
    strategies["match"] = ids[strategies["match"].to_numpy()]
    strategies["t"] = strategies["t"].astype(np.int64)
    return {"summary": summary, "log": log, "strategies": strategies}
