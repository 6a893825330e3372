"""Per-step policies: what one agent does at each step, for one game or many.

A :class:`Policy` acts for one agent (``nature_0`` or ``driver_0``). The same
object serves a single PettingZoo environment and the batched engine:

* on the AEC environment, ``policy.act(observation, info)`` takes what
  ``env.last()`` returned for its agent and gives one action;
* on :class:`~nature_game.game.engine.Engine` it takes the observations of all
  ``B`` games (arrays with a leading batch axis) and gives ``B`` actions.

A single observation is handled as a batch of one, so a seeded policy makes
the same draws either way. Every random draw comes from the policy's own
``numpy.random.Generator``, set by ``seed`` and by :meth:`Policy.reset`.

A policy is *bound* to the rules of the game it plays
(:meth:`Policy.bind`) before it acts; the runners (``rollout``, the Gymnasium
view, the command line) bind the policies they are given.

Two protocols say what the exact model (:mod:`nature_game.exact`) reads of a
policy beside its draws: a :class:`SpawnModel` gives nature's spawn distribution
per state, a :class:`DriverModel` the driver's action distribution per
observation. Both are structural (``typing.Protocol``, checked at run time by
``isinstance``): any object with the method qualifies, a :class:`Policy` or not.

Example:
    >>> import nature_game
    >>> env = nature_game.env(road="R3")
    >>> env.reset(seed=1)
    >>> nature = nature_game.nature_policy("mixture", seed=2).bind(env.unwrapped.rules)
    >>> obs, *_ = env.last()
    >>> env.step(nature.act(obs))
"""

from __future__ import annotations

import abc
import inspect
from collections.abc import Mapping
from typing import Any, ClassVar, Protocol, Self, runtime_checkable

import numpy as np

from nature_game.base import plugins
from nature_game.base.errors import NatureGameError, ParameterError
from nature_game.game.rules import Rules

__all__ = [
    "DRIVER",
    "NATURE",
    "DriverModel",
    "Policy",
    "RandomDriver",
    "SpawnModel",
    "faces_its_driver",
    "facing",
    "load_policy",
]

#: The agent ids of docs/game.md, "One time step"; nature acts first in every cycle.
NATURE, DRIVER = "nature_0", "driver_0"

SeedLike = int | np.random.SeedSequence | None


class Policy(abc.ABC):
    """A seeded, batched per-step policy for one agent (see the module docstring).

    Subclasses set :attr:`agent` and implement :meth:`act_batch`; they may
    override :meth:`_bind` to check the rules and precompute tables.

    Args:
        seed: seeds the policy's generator; ``None`` draws fresh entropy.
    """

    #: The agent this policy acts for, ``"nature_0"`` or ``"driver_0"``.
    agent: ClassVar[str]
    #: Whether each action depends on the current observation alone (and fresh draws
    #: from :attr:`rng`), not on the game's history: a game can then be played on by a
    #: fresh copy of the policy from any state without changing its distribution (the
    #: in-context composition forks games where a region begins). ``False`` unless a
    #: policy says so.
    markov: ClassVar[bool] = False

    def __init__(self, *, seed: SeedLike = None) -> None:
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.rules: Rules | None = None

    def bind(self, rules: Rules) -> Self:
        """Prepare to play the game of ``rules``; returns the policy itself."""
        if not isinstance(rules, Rules):
            raise ParameterError(f"a policy binds to Rules, not {type(rules).__name__}")
        self._bind(rules)
        self.rules = rules
        return self

    def _bind(self, rules: Rules) -> None:  # noqa: B027 - an optional hook, empty by default
        """Check that the policy can play these rules; precompute what it needs."""

    def face(self, driver: Policy) -> Policy:
        """The policy that plays against ``driver``: this one, unless it answers its driver.

        The protocol by which a nature learns the driver it faces
        (``docs/nature_agents.md``, "A nature that answers its driver"): every harness of
        the project that pairs a driver policy with a nature (``play``, the episodes of
        rollouts, meta-games, tournaments, assessment and composition) plays the policy
        this returns, through :func:`facing`, before binding either. A policy that
        answers its driver overrides it and returns a policy of its own for ``driver``,
        a fresh one for each driver (so that one pairing's answer never leaks into
        another's); one that does not ignores it, as here.

        Args:
            driver: the driver policy of the games (not yet bound).

        Returns:
            ``self`` by default.
        """
        return self

    def reset(self, seed: SeedLike = None) -> Self:
        """Restart the generator: from ``seed`` if given, else from the policy's seed."""
        if seed is not None:
            self.seed = seed
        self.rng = np.random.default_rng(self.seed)
        return self

    def act(self, observation: Any, info: Mapping[str, Any] | None = None) -> Any:
        """The action for one observation, or the actions for a batch of them.

        Args:
            observation: the agent's observation from ``env.last()``, or the
                batched observations of an engine.
            info: the agent's info (one game's dict, or a dict of arrays).

        Returns:
            One action for one observation (an ``int``, or an int array for a
            ``MultiDiscrete`` space); an array of ``B`` actions for a batch.
        """
        if self.rules is None:
            raise RuntimeError(
                f"{type(self).__name__} is not bound to a game: call "
                "policy.bind(env.unwrapped.rules) (or engine.rules) first"
            )
        single = _is_single(observation)
        if single:
            observation = _add_batch_axis(observation)
            info = {k: np.asarray([v]) for k, v in (info or {}).items()}
        actions = self.act_batch(observation, info or {})
        if not single:
            return actions
        first = actions[0]
        return int(first) if np.ndim(first) == 0 else first

    @abc.abstractmethod
    def act_batch(self, observation: Any, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """The actions for a batch of ``B`` observations: int ``(B,)`` or ``(B, k)``."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(seed={self.seed!r})"


def faces_its_driver(policy: Policy) -> bool:
    """Whether ``policy`` answers the driver it faces (overrides :meth:`Policy.face`)."""
    return type(policy).face is not Policy.face


def facing(nature: Policy, driver: Policy) -> Policy:
    """The nature that plays against ``driver``: ``nature.face(driver)``, checked.

    The one place where a harness tells a nature its driver (:meth:`Policy.face`); the
    result is bound and played in place of ``nature``.

    Raises:
        nature_game.base.plugins.PluginError: when ``face`` returns no policy for
            ``nature``'s agent.
    """
    faced = nature.face(driver)
    if not isinstance(faced, Policy) or faced.agent != nature.agent:
        raise plugins.PluginError(
            f"{nature!r} breaks the protocol: face(driver) returned {faced!r}, not a "
            f"nature_game.Policy for {nature.agent!r}"
        )
    return faced


def _is_single(observation: Any) -> bool:
    if isinstance(observation, Mapping):
        return np.ndim(observation["observation"]) == 1
    return np.ndim(observation) == 1


def _add_batch_axis(observation: Any) -> Any:
    if isinstance(observation, Mapping):
        return {key: _add_batch_axis(value) for key, value in observation.items()}
    if isinstance(observation, tuple):
        return tuple(_add_batch_axis(value) for value in observation)
    return np.asarray(observation)[None]


@runtime_checkable
class SpawnModel(Protocol):
    """A stationary nature whose spawn distribution can be read, state by state.

    What :func:`nature_game.exact.build_model` needs of a nature it is not given by name or
    as a car strategy (:meth:`nature_game.policies.nature.Nature.spawn_probabilities` is the
    built-in one). A :class:`Policy` among them is bound to the game first, and must act
    for ``nature_0``.
    """

    def spawn_probabilities(self, observation: np.ndarray) -> np.ndarray:
        """The distribution of the spawn action in each state, float ``(B, n_lane_sets)``.

        Args:
            observation: nature's state observations, int ``(B, 2 + W)``: row, lane and
                the car distance per lane (``H + 1`` for none), without the action mask.

        Returns:
            Per row a distribution over ``rules.lane_sets``, which keeps to the action
            mask (no car in a lane that holds one).
        """
        ...


@runtime_checkable
class DriverModel(Protocol):
    """A driver whose action distribution can be read, observation by observation.

    What the exact model (:func:`nature_game.exact.action_table`) needs of a driver it is
    not given as a table over its states: the built-in ones are
    :class:`~nature_game.policies.tabular.TabularPolicy`,
    :class:`~nature_game.policies.expert.Expert` and :class:`RandomDriver`. A
    :class:`Policy` among them is bound to the game first, and must act for ``driver_0``.
    """

    def probabilities(self, observation: np.ndarray, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """The distribution of the driver's action in each game, float ``(B, 3)``.

        Args:
            observation: the driver's observations, int ``(B, 2 + W)`` (docs/game.md).
            info: the driver's info, as :meth:`Policy.act_batch` takes it: ``row`` and
                ``lane``, int ``(B,)``; a driver that does not read its row ignores it.
        """
        ...


class RandomDriver(Policy):
    """A driver that moves left, stays or moves right uniformly at random."""

    agent = DRIVER

    def act_batch(self, observation: np.ndarray, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """One uniformly random action in ``{0, 1, 2}`` per game."""
        return self.rng.integers(0, 3, size=len(observation))

    def probabilities(
        self, observation: np.ndarray, info: Mapping[str, np.ndarray] | None = None
    ) -> np.ndarray:
        """The distribution of :meth:`act_batch`'s action: 1/3 each, float ``(B, 3)``.

        The :class:`DriverModel` protocol; ``info`` is not read.
        """
        return np.full((len(np.atleast_2d(observation)), 3), 1 / 3)


def load_policy(
    spec: str,
    agent: str,
    *,
    seed: SeedLike = None,
    group: str | None = None,
    params: Mapping[str, Any] | None = None,
    label: str | None = None,
) -> Policy | None:
    """A user's policy named ``"package.module:Name"``, or an installed plugin's; else ``None``.

    ``Name`` may be a :class:`Policy` subclass (made with ``seed=`` if it takes
    one, and ``params``), a ready policy (with no ``params``), or a function that
    returns one (called with ``params``). An installed package offers policies under
    the entry-point ``group``.

    Args:
        spec: the policy's ``"package.module:Name"`` or entry-point name.
        agent: the agent it must act for.
        seed: seeds the policy, when its class takes ``seed``.
        group: the entry-point group to look ``spec`` up in.
        params: keyword arguments for the class or the function (a spec's, see
            :func:`nature_game.base.plugins.parse_spec`).
        label: the policy as the user wrote it (its spec with the arguments), in errors.

    Raises:
        nature_game.base.plugins.PluginError: if it cannot be imported, is not a
            policy for ``agent``, or cannot be made (its constructor raised).
        ParameterError: for keyword arguments it does not take.
    """
    label = spec if label is None else label
    params = dict(params or {})
    if plugins.is_import_path(spec):
        found = plugins.load(spec, f"{agent} policy")
    elif group is not None:
        found = plugins.entry_point(group, spec, f"{agent} policy")
        if found is None:
            return None
    else:
        return None
    if isinstance(found, Policy):
        if params:
            raise ParameterError(f"{label}: {spec} is a ready policy; give it no parameters")
        policy = found
    elif callable(found) and (not inspect.isclass(found) or issubclass(found, Policy)):
        accepted = plugins.keywords(found)
        if inspect.isclass(found) and "seed" in inspect.signature(found).parameters:
            params.setdefault("seed", seed)
        unknown = [] if accepted is None else sorted(set(params) - set(accepted))
        if unknown:
            raise ParameterError(
                f"the {agent} policy {label!r}: {spec} takes "
                f"{', '.join(accepted) or 'no parameters'}; not {', '.join(unknown)}"
            )
        try:
            policy = found(**params)
        except NatureGameError:
            raise
        except Exception as err:  # a user's constructor can fail in any way it likes
            raise plugins.PluginError(
                f"{label} cannot be made: {type(err).__name__}: {err}"
            ) from None
    else:
        raise plugins.PluginError(
            f"{spec} is not a policy: give a nature_game.Policy subclass, a policy, or a "
            "function that returns one (see docs/nature_agents.md)"
        )
    if not isinstance(policy, Policy):
        raise plugins.PluginError(
            f"{spec} returned {type(policy).__name__}, not a nature_game.Policy"
        )
    if policy.agent != agent:
        raise plugins.PluginError(
            f"{spec} breaks the protocol: it acts for {policy.agent!r}, not {agent!r}"
        )
    return policy
