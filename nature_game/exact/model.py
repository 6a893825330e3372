r"""The exact model of the game against a stationary nature: a finite MDP (docs/game.md).

A lane holds at most one car within the horizon, so the state of a game, the
driver's row ``r``, its lane ``l`` and each lane's car distance (``1..H``, or
none), takes finitely many values. Against a *stationary* nature, one whose
spawn distribution depends only on the current state (every built-in car
strategy: ``random_lane``, ``random_paved_lane``, ``two_cars``, ``mixture``,
``none``), the driver faces a finite Markov decision process (Puterman 1994,
chapter 2), and this module builds it:

* the states, numbered compactly (:class:`ExactModel`, :func:`config_count`);
* one sparse transition matrix per driver action, ``P[a][s, s']`` (CSR);
* per state and action the reward, deviation and collision of the step, and
  the features ``phi`` of :mod:`nature_game.game.features` of the state it reaches;
* the start distribution: a given row (0), a uniform lane, no cars.

On the model, exactly and without sampling:

* :func:`evaluate`: a driver policy's expected reward, deviations and
  collisions per step over episodes of ``steps`` steps, lane use, and its
  state occupancy (the units of :func:`nature_game.policies.rollout.rollout` and
  :func:`nature_game.policies.metagame.estimate`);
* :func:`feature_expectations`: ``mu = E[sum_t gamma^t phi(s_t)]`` exactly as
  :func:`nature_game.policies.feature_rollouts.feature_expectations` estimates it (Syed &
  Schapire 2008);
* :func:`policy_values`: ``V^pi`` per state (Puterman 1994, sections 4.2 and 6.1);
* :func:`value_iteration`: the optimal discounted values and a greedy policy
  *on the full state* (Puterman 1994, section 6.3); :func:`backward_induction`
  the optimal expected total over a finite number of steps (section 4.5);
* :func:`observation_policy`: a full-state policy as a driver
  :class:`~nature_game.policies.tabular.TabularPolicy`. The driver's observation omits
  ``r div region_length``, so the two coincide only on a road of one region;
  on a longer road the projection mixes the states behind each observation
  by their occupancy and need not be optimal (see ``docs/exact.md``);
* :func:`meta_game`: the exact meta-game ``G[i, j]``, in the units of
  :func:`nature_game.policies.metagame.estimate`.

**The order of events** is the engine's (:mod:`nature_game.game.engine`): in state
``s = (r, l, d)`` nature draws a set of lanes from its distribution *at s*
(a lane is free when ``d_l > H``; "paved" is judged at
:meth:`~nature_game.game.rules.Rules.spawn_row` ``(r)``, as
:class:`~nature_game.policies.nature.Nature` does), the driver picks ``a`` from its
observation of ``s``; then the driver moves to ``l' = clip(l + a - 1)`` and
``r' = (r + 1) mod L``, every car comes one row closer, a car reaching 0 in
lane ``l'`` is a collision, cars at 0 leave, and nature's cars appear at ``H``.
The step's reward, deviation, collision and features depend on ``(s, a)``
only; nature's draw only moves the next state. All of it is computed by
stepping the engine itself (:class:`~nature_game.game.engine.Engine`) from every
state and every spawn, so the rules stay written in one place.

**Nature's probabilities** come from the strategies' ``probabilities`` methods
(:meth:`nature_game.policies.nature.CarStrategy.probabilities`), derived from their
sampling ``spawn`` methods, which remain the source of truth (tests check the
two agree). A user's nature is modelled when it is a
:class:`~nature_game.policies.policy.SpawnModel`, offering
``spawn_probabilities(observation)`` (as
:meth:`nature_game.policies.nature.Nature.spawn_probabilities` does).
A driver policy is evaluated when it is a
:class:`~nature_game.policies.policy.DriverModel`, offering
``probabilities(observation, info)`` (as
:class:`~nature_game.policies.tabular.TabularPolicy`,
:class:`~nature_game.policies.expert.Expert` and
:class:`~nature_game.policies.policy.RandomDriver` do), or is given as a table over
the model's states.

Example:
    >>> import scenarios
    >>> from nature_game import Rules
    >>> from nature_game.policies.tabular import StateSpace, TabularPolicy
    >>> rules = Rules(scenarios.get("R1"), horizon=2)
    >>> model = build_model(rules, "random_lane")
    >>> model.n_states  # 5 rows * 5 lanes * 31 car configurations
    775
    >>> driver = TabularPolicy.uniform(StateSpace.of(rules))
    >>> round(evaluate(model, driver, steps=200).reward_per_step, 3)
    -0.499
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from nature_game.base import checks
from nature_game.base.errors import ParameterError
from nature_game.base.matrix_game import MatrixGame
from nature_game.game.engine import Engine, Step
from nature_game.game.features import FeatureExpectations, FeatureMap, feature_map, truncation_steps
from nature_game.game.rules import Rules
from nature_game.policies.nature import CarStrategy, Nature, nature_policy, spawn_sets
from nature_game.policies.policy import (
    DRIVER,
    NATURE,
    DriverModel,
    Policy,
    SeedLike,
    SpawnModel,
)
from nature_game.policies.tabular import N_ACTIONS, StateSpace, TabularPolicy, sample_actions

__all__ = [
    "DEFAULT_MAX_STATES",
    "Evaluation",
    "ExactModel",
    "FullStatePolicy",
    "ModelTooLargeError",
    "ValueIterationResult",
    "action_table",
    "backward_induction",
    "build_model",
    "check_model",
    "config_count",
    "evaluate",
    "feature_expectations",
    "greedy_table",
    "meta_game",
    "model_size",
    "observation_policy",
    "policy_matrix",
    "policy_values",
    "start_features",
    "value_iteration",
]

#: The most states :func:`build_model` enumerates unless told otherwise.
DEFAULT_MAX_STATES = 2_000_000
_CHUNK = 1 << 16  # states per chunk while building the transitions
_BYTES_PER_ENTRY = 12  # a CSR entry: a float64 value and an int32 column


class ModelTooLargeError(ParameterError):
    """A game whose exact model has more states than the limit allows.

    Attributes:
        states: how many states the model would have.
        limit: the limit in force.
        bytes: an estimate of the model's memory.
    """

    def __init__(self, message: str, *, states: int, limit: int, nbytes: int) -> None:
        super().__init__(message)
        self.states = states
        self.limit = limit
        self.bytes = nbytes


# -- the state space ------------------------------------------------------------


def config_count(lanes: int, horizon: int, cap: int) -> int:
    """How many car configurations there are with at most ``cap`` cars at each distance.

    A configuration gives every lane a car distance in ``1..H`` or none. The
    cars at distance ``h`` all appeared in the same step, so there are at most
    ``cap`` of them, nature's largest spawn. The count is
    ``N(W, H) = sum_{k=0}^{min(cap, W)} C(W, k) N(W - k, H - 1)``, ``N(w, 0) = 1``:
    choose the lanes at distance ``H``, then place the rest closer.
    """
    counts = [1] * (lanes + 1)  # N(w, 0) for w = 0..W
    for _ in range(horizon):
        counts = [
            sum(math.comb(w, k) * counts[w - k] for k in range(min(cap, w) + 1))
            for w in range(lanes + 1)
        ]
    return counts[lanes]


def model_size(rules: Rules, cap: int) -> tuple[int, int]:
    """The states ``L * W * config_count(W, H, cap)`` and an estimate of the model's bytes."""
    states = rules.road.length * rules.lanes * config_count(rules.lanes, rules.horizon, cap)
    outcomes = len(spawn_sets(rules.lanes, cap))
    per_state = N_ACTIONS * outcomes * _BYTES_PER_ENTRY + 8 * (rules.lanes + 12)
    return states, states * per_state


def _configs(lanes: int, horizon: int, cap: int) -> np.ndarray:
    """The codes of the configurations of :func:`config_count`, sorted, int64.

    A configuration's code is ``sum_l (d_l - 1) (H + 1)^l`` with ``d_l = H + 1``
    for none, as :class:`~nature_game.policies.tabular.StateSpace` numbers them.
    Built level by level: the lanes at distance ``h`` are any set of at most
    ``cap`` lanes still empty.
    """
    base = horizon + 1
    weights = base ** np.arange(lanes, dtype=np.int64)
    sets = spawn_sets(lanes, cap)
    bits = np.array([sum(1 << lane for lane in s) for s in sets], dtype=np.int64)
    lane_weight = np.array([sum(int(weights[lane]) for lane in s) for s in sets], dtype=np.int64)
    codes = np.array([horizon * int(weights.sum())], dtype=np.int64)
    occupied = np.zeros(1, dtype=np.int64)
    for h in range(1, horizon + 1):
        ok = (occupied[:, None] & bits[None, :]) == 0
        config, choice = np.nonzero(ok)
        codes = codes[config] + (h - 1 - horizon) * lane_weight[choice]
        occupied = occupied[config] | bits[choice]
    return np.sort(codes)


def _digits(codes: np.ndarray, lanes: int, horizon: int) -> np.ndarray:
    """The distances ``(n, W)`` of configuration codes."""
    out = np.empty((len(codes), lanes), dtype=np.int64)
    rest = codes.copy()
    for lane in range(lanes):
        rest, digit = np.divmod(rest, horizon + 1)
        out[:, lane] = digit + 1
    return out


# -- nature's side ----------------------------------------------------------------

SpawnProbabilities = Callable[[np.ndarray], np.ndarray]
#: A nature the exact model takes: a built-in car strategy's name, a car strategy, or a
#: :class:`~nature_game.policies.policy.SpawnModel` (a :class:`Nature` policy is one).
NatureSpec = str | CarStrategy | SpawnModel
#: A driver the exact model takes: a table ``(S, 3)`` over the model's states, or a
#: :class:`~nature_game.policies.policy.DriverModel`.
DriverSpec = np.ndarray | DriverModel


def _nature_side(nature: NatureSpec, rules: Rules, p: float) -> tuple[str, SpawnProbabilities, int]:
    """Nature's name, its spawn distribution per state observation, and its largest spawn."""
    if isinstance(nature, str):
        nature = nature_policy(nature, p=p)
    if isinstance(nature, CarStrategy):
        nature = Nature(nature)
    if isinstance(nature, Nature):
        nature.bind(rules)
        return (
            nature.cars.name,
            nature.spawn_probabilities,
            min(nature.cars.needs_spawn, rules.max_spawn),
        )
    if not isinstance(nature, SpawnModel):
        raise ParameterError(
            f"an exact model needs nature's spawn probabilities: {nature!r} is not a built-in "
            "strategy and has no spawn_probabilities(observation) method (see docs/exact.md)"
        )
    _bind(nature, NATURE, rules)
    return type(nature).__name__, nature.spawn_probabilities, rules.max_spawn


def _bind(model: SpawnModel | DriverModel, agent: str, rules: Rules) -> None:
    """Bind ``model`` to ``rules`` if it is a :class:`~nature_game.policies.policy.Policy`.

    Such a policy must act for ``agent``; a model that is no policy is used as it is.
    """
    if isinstance(model, Policy):
        if model.agent != agent:
            raise ParameterError(f"{model!r} acts for {model.agent}, not for {agent}")
        model.bind(rules)


# -- the model --------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ExactModel:
    """The finite MDP of the driver against one stationary nature (see the module docstring).

    State ``s`` is numbered ``(row * W + lane) * n_configs + c``, where ``c``
    ranks the car configuration among :attr:`codes`.

    Attributes:
        rules: the game.
        nature: nature's name.
        cap: the most cars nature spawns in a step (at most this many share a distance).
        codes: the car configurations' codes, sorted, int64 ``(n_configs,)``.
        row: each state's driver row, int ``(S,)``.
        lane: each state's driver lane, int ``(S,)``.
        transitions: ``P[a]``, CSR ``(S, S)`` per driver action ``a = 0, 1, 2``.
        next_lane: the lane the step moves into, int ``(S, 3)``.
        paved: whether the cell moved into is paved, bool ``(S, 3)``.
        collision: whether the step is a collision, bool ``(S, 3)``.
        reward: the driver's reward of the step (docs/game.md, step 4), float ``(S, 3)``.

    The step's outcomes and the successor configurations are the engine's
    (:class:`~nature_game.game.engine.Engine`, stepped from every state), so the model
    and the game cannot disagree.
    """

    rules: Rules
    nature: str
    cap: int
    codes: np.ndarray
    row: np.ndarray
    lane: np.ndarray
    transitions: tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]
    next_lane: np.ndarray
    paved: np.ndarray
    collision: np.ndarray
    reward: np.ndarray

    @property
    def n_states(self) -> int:
        """``S = L * W * n_configs``."""
        return len(self.row)

    @property
    def n_configs(self) -> int:
        """The car configurations, :func:`config_count` ``(W, H, cap)``."""
        return len(self.codes)

    @property
    def observation_is_state(self) -> bool:
        """Whether the driver's observation identifies the state: a road of one region.

        Then every full-state policy (value iteration's too) is an observation
        policy, exactly (:func:`observation_policy`); on a longer road the
        observation omits ``row div region_length`` and it need not be.
        """
        return self.rules.road.length == self.rules.road.region_length

    @property
    def distance(self) -> np.ndarray:
        """Each state's car distance per lane (``H + 1`` for none), int ``(S, W)``."""
        return np.tile(_digits(self.codes, self.rules.lanes, self.rules.horizon), (self._cells, 1))

    @property
    def _cells(self) -> int:
        return self.rules.road.length * self.rules.lanes

    @property
    def deviation(self) -> np.ndarray:
        """Whether each step moves into an unpaved cell, float ``(S, 3)``."""
        return (~self.paved).astype(np.float64)

    def features(self, features: str | FeatureMap) -> np.ndarray:
        """``phi`` of the state each step reaches, float ``(S, 3, k)``.

        As :func:`nature_game.policies.feature_rollouts.discounted_rollout` computes it from the
        step: :meth:`FeatureMap.values` of the new lane, whether its cell is
        paved and whether the step was a collision.
        """
        fmap = feature_map(features)
        values = fmap.values(
            self.next_lane.ravel(), self.paved.ravel(), self.collision.ravel(), self.rules.lanes
        )
        return values.reshape(self.n_states, N_ACTIONS, -1)

    def feature_reward(self, weights: np.ndarray, features: str | FeatureMap) -> np.ndarray:
        """The reward ``w . phi`` of each step, float ``(S, 3)``."""
        phi = self.features(features)
        weights = np.asarray(weights, dtype=np.float64)
        if weights.shape != (phi.shape[2],):
            raise ParameterError(f"need {phi.shape[2]} reward weights, got shape {weights.shape}")
        return phi @ weights

    def index(self, row: np.ndarray, lane: np.ndarray, distance: np.ndarray) -> np.ndarray:
        """The states of ``(row, lane, distance)``, int ``(B,)``.

        Raises:
            ParameterError: for a configuration outside the model (more than
                :attr:`cap` cars at one distance).
        """
        rules = self.rules
        dist = np.atleast_2d(np.asarray(distance, dtype=np.int64))
        code = (dist - 1) @ ((rules.horizon + 1) ** np.arange(rules.lanes, dtype=np.int64))
        rank = np.searchsorted(self.codes, code)
        rank = np.minimum(rank, self.n_configs - 1)
        if np.any(self.codes[rank] != code):
            raise ParameterError(
                f"a car configuration outside the model: at most {self.cap} cars may share "
                "a distance"
            )
        return (np.asarray(row) * rules.lanes + np.asarray(lane)) * self.n_configs + rank

    def observations(self) -> np.ndarray:
        """The driver's observation of every state (docs/game.md), int ``(S, 2 + W)``."""
        out = np.empty((self.n_states, 2 + self.rules.lanes), dtype=np.int64)
        out[:, 0] = self.lane
        out[:, 1] = self.row % self.rules.road.region_length
        out[:, 2:] = self.distance
        return out

    def nature_observations(self) -> np.ndarray:
        """Nature's observation of every state: row, lane, distances, int ``(S, 2 + W)``."""
        out = np.empty((self.n_states, 2 + self.rules.lanes), dtype=np.int64)
        out[:, 0] = self.row
        out[:, 1] = self.lane
        out[:, 2:] = self.distance
        return out

    def successors(self) -> np.ndarray:
        """The configuration after a step from each configuration and spawn, int ``(n_configs, K)``.

        Column ``k`` is the lane set ``spawn_sets(W, cap)[k]`` (the first ``K`` of
        ``rules.lane_sets``): the rank of the car configuration the engine's step leaves
        when nature spawns it, or -1 where the set touches a lane that holds a car (the
        engine's action mask). Cheap: one engine step per configuration and set.
        """
        lanes, horizon = self.rules.lanes, self.rules.horizon
        distance = _digits(self.codes, lanes, horizon)
        return _successors(self.rules, self.codes, distance, len(spawn_sets(lanes, self.cap)))

    def start(self, row: int = 0) -> np.ndarray:
        """The start distribution (docs/game.md): ``row``, a uniform lane, no cars, ``(S,)``."""
        rules = self.rules
        if not 0 <= row < rules.road.length:
            raise ParameterError(f"the start row must be in 0..{rules.road.length - 1}, not {row}")
        lanes = np.arange(rules.lanes)
        empty = np.full((rules.lanes, rules.lanes), rules.no_car)
        out = np.zeros(self.n_states)
        out[self.index(np.full(rules.lanes, row), lanes, empty)] = 1 / rules.lanes
        return out


def check_model(
    rules: Rules,
    nature: NatureSpec = "mixture",
    *,
    p: float = 0.5,
    max_states: int = DEFAULT_MAX_STATES,
) -> int:
    """What :func:`build_model` would refuse, refused without building anything.

    The same arguments and errors as :func:`build_model` (but the checks of nature's
    probabilities, which need the states); cheap, for asking first.

    Returns:
        The model's number of states.
    """
    _, _, cap = _checked(rules, nature, p, max_states)
    return model_size(rules, cap)[0]


def _checked(
    rules: Rules, nature: NatureSpec, p: float, max_states: int
) -> tuple[str, SpawnProbabilities, int]:
    """Nature's side (:func:`_nature_side`) of a model that can be built, else the error."""
    if not isinstance(rules, Rules):
        raise ParameterError(f"build_model needs Rules, not {type(rules).__name__}")
    if rules.terrain_control:
        raise ParameterError(
            "the exact model covers games with terrain control off: with terrain control "
            "nature's terrain choices make the road part of the state (terrain_control=False)"
        )
    name, spawn_probabilities, cap = _nature_side(nature, rules, p)
    states, nbytes = model_size(rules, cap)
    if states > max_states:
        raise ModelTooLargeError(
            f"the exact model of a road of {rules.road.length} rows and {rules.lanes} lanes with "
            f"horizon {rules.horizon} against {name} (up to {cap} cars a step) has {states:,} "
            f"states (at most about {nbytes / 2**30:.2f} GiB); the limit is "
            f"max_states={max_states:,}",
            states=states,
            limit=max_states,
            nbytes=nbytes,
        )
    if (rules.horizon + 1) ** rules.lanes >= 2**62:
        raise ParameterError(
            f"{rules.lanes} lanes with horizon {rules.horizon} are too many to number the states"
        )
    return name, spawn_probabilities, cap


def build_model(
    rules: Rules,
    nature: NatureSpec = "mixture",
    *,
    p: float = 0.5,
    max_states: int = DEFAULT_MAX_STATES,
) -> ExactModel:
    """The exact model of the driver's game against a stationary ``nature``.

    Args:
        rules: the game; terrain control must be off.
        nature: a built-in car strategy's name (with spawn probability ``p``),
            a :class:`~nature_game.policies.nature.CarStrategy`, a
            :class:`~nature_game.policies.nature.Nature` policy, or any
            :class:`~nature_game.policies.policy.SpawnModel`: an object with
            ``spawn_probabilities(observation)``, as
            :meth:`nature_game.policies.nature.Nature.spawn_probabilities`.
        p: the spawn probability of a strategy given by name.
        max_states: refuse models with more states than this.

    Raises:
        ParameterError: with terrain control on, or for a nature without
            probabilities, or whose probabilities break the rules.
        ModelTooLargeError: when the model would have more than ``max_states``
            states; the message gives the count and a memory estimate.
    """
    name, spawn_probabilities, cap = _checked(rules, nature, p, max_states)
    lanes, horizon, length = rules.lanes, rules.horizon, rules.road.length
    codes = _configs(lanes, horizon, cap)
    n_configs = len(codes)
    cells = length * lanes
    state = np.arange(cells * n_configs, dtype=np.int64)
    cell, config = np.divmod(state, n_configs)
    row, lane = np.divmod(cell, lanes)
    distance = _digits(codes, lanes, horizon)
    # the step itself is the engine's (the one place its rules are written): what each
    # driver action does from each state (nature's cars come after the collision and the
    # cell), and what each lane set nature may spawn makes of each car configuration
    next_row = np.empty(len(state), dtype=np.int64)
    next_lane = np.empty((len(state), N_ACTIONS), dtype=np.int64)
    paved = np.empty((len(state), N_ACTIONS), dtype=bool)
    collision = np.empty((len(state), N_ACTIONS), dtype=bool)
    reward = np.empty((len(state), N_ACTIONS))
    for start in range(0, len(state), _CHUNK):
        chunk = state[start : start + _CHUNK]
        for a in range(N_ACTIONS):
            step, _ = _engine_step(rules, row[chunk], lane[chunk], distance[config[chunk]], 0, a)
            next_row[chunk] = step.row
            next_lane[chunk, a], paved[chunk, a] = step.lane, ~step.deviation
            collision[chunk, a], reward[chunk, a] = step.collision, step.reward
    set_lanes = rules.set_lanes()
    set_size = set_lanes.sum(axis=1)
    successor = _successors(rules, codes, distance, len(spawn_sets(lanes, cap)))
    pieces: list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = [[] for _ in range(N_ACTIONS)]
    for start in range(0, len(state), _CHUNK):
        chunk = state[start : start + _CHUNK]
        nature_obs = np.empty((len(chunk), 2 + lanes), dtype=np.int64)
        nature_obs[:, 0] = row[chunk]
        nature_obs[:, 1] = lane[chunk]
        nature_obs[:, 2:] = distance[config[chunk]]
        try:
            probs = np.asarray(spawn_probabilities(nature_obs), dtype=np.float64)
        except NotImplementedError as err:
            raise ParameterError(
                f"an exact model of {name} needs its probabilities: {err}"
            ) from None
        _check_probabilities(probs, nature_obs, rules, set_lanes, set_size, cap, name)
        where, k = np.nonzero(probs > 0)
        s = chunk[where]
        rank = successor[config[s], k]
        for a in range(N_ACTIONS):
            column = (next_row[s] * lanes + next_lane[s, a]) * n_configs + rank
            pieces[a].append((s, column, probs[where, k]))
    n = len(state)
    transitions = tuple(
        sp.csr_matrix(
            (
                np.concatenate([x[2] for x in part]),
                (np.concatenate([x[0] for x in part]), np.concatenate([x[1] for x in part])),
            ),
            shape=(n, n),
        )
        for part in pieces
    )
    return ExactModel(
        rules,
        name,
        cap,
        codes,
        row,
        lane,
        transitions,  # type: ignore[arg-type]
        next_lane,
        paved,
        collision,
        reward,
    )


def _engine_step(
    rules: Rules,
    row: int | np.ndarray,
    lane: int | np.ndarray,
    distance: np.ndarray,
    spawn: int | np.ndarray,
    action: int,
) -> tuple[Step, np.ndarray]:
    """One step of the engine from the given states: the step, and the car distances after it."""
    games = len(distance)
    engine = Engine(rules, batch_size=games)
    engine.set_state(row=row, lane=lane, distance=distance)
    spawns = np.broadcast_to(np.asarray(spawn, dtype=np.int64), (games,))
    step = engine.step_unchecked(spawns, np.full(games, action, dtype=np.int64))
    return step, engine.distance


def _successors(rules: Rules, codes: np.ndarray, distance: np.ndarray, outcomes: int) -> np.ndarray:
    """The configuration after a step from each configuration and spawn, int ``(n, outcomes)``.

    By the engine's step, for every lane set nature may spawn (the first ``outcomes`` of
    ``rules.lane_sets``) on the configuration's free lanes; -1 where a set touches a car.
    """
    n_configs, lanes = distance.shape
    weights = (rules.horizon + 1) ** np.arange(lanes, dtype=np.int64)
    config, spawn = np.divmod(np.arange(n_configs * outcomes), outcomes)
    legal = ~np.any(rules.set_lanes()[spawn] & (distance[config] <= rules.horizon), axis=1)
    _, after = _engine_step(rules, 0, 0, distance[config[legal]], spawn[legal], 1)
    target = (after - 1) @ weights
    rank = np.searchsorted(codes, target)
    if np.any(codes[np.minimum(rank, n_configs - 1)] != target):  # pragma: no cover
        raise AssertionError("a successor configuration outside the model")
    successor = np.full(n_configs * outcomes, -1, dtype=np.int64)
    successor[legal] = rank
    return successor.reshape(n_configs, outcomes)


def _check_probabilities(
    probs: np.ndarray,
    observation: np.ndarray,
    rules: Rules,
    set_lanes: np.ndarray,
    set_size: np.ndarray,
    cap: int,
    name: str,
) -> None:
    if probs.shape != (len(observation), rules.n_lane_sets):
        raise ParameterError(
            f"{name}'s spawn probabilities must have shape ({len(observation)}, "
            f"{rules.n_lane_sets}), not {probs.shape}"
        )
    if not np.all(np.isfinite(probs)) or probs.min() < -1e-12:
        raise ParameterError(f"{name}'s spawn probabilities must be finite and non-negative")
    bad = np.flatnonzero(np.abs(probs.sum(axis=1) - 1) > 1e-9)
    if bad.size:
        raise ParameterError(
            f"{name}'s spawn probabilities in state {observation[bad[0]].tolist()} sum to "
            f"{probs[bad[0]].sum()}, not 1"
        )
    occupied = observation[:, 2:] <= rules.horizon
    clash = (probs > 0) & ((occupied.astype(np.int64) @ set_lanes.T.astype(np.int64)) > 0)
    if np.any(clash):
        s, k = (int(i[0]) for i in np.nonzero(clash))
        raise ParameterError(
            f"{name} spawns in lanes {rules.lane_sets[k]} in state {observation[s].tolist()}, "
            "where its action mask rules them out"
        )
    if np.any((probs > 0) & (set_size[None, :] > cap)):
        raise ParameterError(f"{name} spawns more than the {cap} cars a step it was modelled with")


# -- policies on the model ---------------------------------------------------------


def action_table(model: ExactModel, driver: DriverSpec) -> np.ndarray:
    """The driver's action distribution in every state of the model, float ``(S, 3)``.

    Args:
        model: the model.
        driver: a table ``(S, 3)`` over the model's states (a full-state policy), or
            any :class:`~nature_game.policies.policy.DriverModel`: an object with
            ``probabilities(observation, info) -> (B, 3)`` over the driver's
            observations, given the driver's ``info`` (``row`` and ``lane``) too, which
            :class:`~nature_game.policies.expert.Expert` reads and
            :class:`~nature_game.policies.tabular.TabularPolicy` and
            :class:`~nature_game.policies.policy.RandomDriver` ignore.
    """
    if isinstance(driver, np.ndarray):
        table = np.asarray(driver, dtype=np.float64)
        if table.shape != (model.n_states, N_ACTIONS):
            raise ParameterError(
                f"a full-state policy table must have shape ({model.n_states}, 3), not "
                f"{table.shape}"
            )
    else:
        if not isinstance(driver, DriverModel):
            raise ParameterError(
                f"an exact evaluation needs the driver's action probabilities: {driver!r} has "
                "no probabilities(observation) method (see docs/exact.md)"
            )
        _bind(driver, DRIVER, model.rules)
        info = {"row": model.row, "lane": model.lane}
        try:
            table = driver.probabilities(model.observations(), info)
        except TypeError as err:  # most often a probabilities(observation) of one argument
            raise ParameterError(
                f"{driver!r}.probabilities(observation, info) raised TypeError: {err} (a driver "
                "model takes the observations and the driver's info; see docs/exact.md)"
            ) from err
        table = np.asarray(table, dtype=np.float64)
        if table.shape != (model.n_states, N_ACTIONS):
            raise ParameterError(
                f"{driver!r}.probabilities gave shape {table.shape}, not ({model.n_states}, 3)"
            )
    if not np.all(np.isfinite(table)) or table.min() < 0:
        raise ParameterError("a driver's action probabilities must be finite and non-negative")
    if not np.allclose(table.sum(axis=1), 1.0, atol=1e-9):
        raise ParameterError("a driver's action probabilities must sum to 1 in every state")
    return table


def greedy_table(actions: np.ndarray) -> np.ndarray:
    """The deterministic policy that takes ``actions[s]`` in state ``s``, as a table ``(S, 3)``."""
    actions = np.asarray(actions, dtype=np.int64)
    table = np.zeros((len(actions), N_ACTIONS))
    table[np.arange(len(actions)), actions] = 1.0
    return table


def start_features(model: ExactModel, fmap: FeatureMap, start: np.ndarray) -> np.ndarray:
    """``E[phi(s_0)]`` under the start distribution ``start``, the first term of ``mu``.

    Each start cell's features with no collision, as the rollouts count the start.
    """
    first = np.flatnonzero(start)
    rules = model.rules
    return start[first] @ fmap.values(
        model.lane[first],
        rules.road.paved[model.row[first], model.lane[first]],
        np.zeros(len(first), dtype=bool),
        rules.lanes,
    )


def policy_matrix(model: ExactModel, table: np.ndarray) -> sp.csr_matrix:
    """``P_pi = sum_a diag(pi(., a)) P[a]``, CSR ``(S, S)``."""
    total = sp.csr_matrix((model.n_states, model.n_states))
    for a, matrix in enumerate(model.transitions):
        total = total + sp.diags(table[:, a]) @ matrix
    return total.tocsr()


@dataclass(frozen=True)
class Evaluation:
    """A driver policy's exact performance over episodes of ``steps`` steps.

    Attributes:
        steps: the episode length.
        reward_per_step: the expected reward per step (``G[i, j]``'s units).
        deviation_per_step: the expected share of steps into an unpaved cell.
        collision_per_step: the expected collisions per step.
        lane_use: the expected share of steps that end in each lane, ``(W,)``.
        total_reward: the expected total reward of an episode.
        occupancy: ``sum_{t < steps} gamma^t Pr(s_t = s)`` over the states the
            driver acts in, ``(S,)`` (``gamma = 1``: expected visits).
        gamma: the occupancy's discount.
    """

    steps: int
    reward_per_step: float
    deviation_per_step: float
    collision_per_step: float
    lane_use: np.ndarray
    total_reward: float
    occupancy: np.ndarray
    gamma: float


def evaluate(
    model: ExactModel,
    driver: DriverSpec,
    *,
    steps: int = 200,
    start_row: int = 0,
    gamma: float = 1.0,
) -> Evaluation:
    """Exact finite-horizon policy evaluation (Puterman 1994, section 4.2) from the start.

    The expectations over episodes of ``steps`` steps from the start
    distribution, by propagating the state distribution ``x_{t+1} = P_pi^T x_t``:
    what :func:`nature_game.policies.rollout.rollout` and
    :func:`nature_game.policies.metagame.estimate`
    estimate (their per-step means over ``steps`` steps).
    """
    steps = checks.positive_integer("steps", steps)
    table = action_table(model, driver)
    backward = policy_matrix(model, table).T.tocsr()
    x = model.start(start_row)
    visits = np.zeros(model.n_states)
    occupancy = np.zeros(model.n_states)
    discount = 1.0
    for _ in range(steps):
        visits += x
        occupancy += discount * x
        discount *= gamma
        x = backward @ x
    weight = visits[:, None] * table  # expected (state, action) visits
    lane_use = np.bincount(
        model.next_lane.ravel(), weights=weight.ravel(), minlength=model.rules.lanes
    )
    total = float(np.sum(weight * model.reward))
    return Evaluation(
        steps,
        total / steps,
        float(np.sum(weight * model.deviation)) / steps,
        float(np.sum(weight * model.collision)) / steps,
        lane_use / steps,
        total,
        occupancy,
        float(gamma),
    )


def feature_expectations(
    model: ExactModel,
    driver: DriverSpec,
    features: str | FeatureMap = "lanes",
    *,
    gamma: float = 0.9,
    steps: int | None = None,
    start_row: int = 0,
) -> FeatureExpectations:
    """The exact discounted feature expectations ``mu`` (Syed & Schapire 2008).

    ``mu = E[phi(s_0)] + sum_{t=1}^{steps} gamma^t E[phi(s_t)]``, with
    ``phi(s_0)`` of the start cell and no collision, and ``phi(s_t)`` of the
    ``t``-th step, exactly what :func:`nature_game.policies.feature_rollouts.feature_expectations`
    estimates with the same ``steps`` (by default
    :func:`~nature_game.game.features.truncation_steps` of ``gamma``). The result's
    ``se`` is zero and ``games`` is 0: nothing is sampled.
    """
    fmap = feature_map(features)
    steps = truncation_steps(gamma) if steps is None else checks.positive_integer("steps", steps)
    table = action_table(model, driver)
    backward = policy_matrix(model, table).T.tocsr()
    phi = model.features(fmap)
    x = model.start(start_row)
    mu = start_features(model, fmap, x)
    discount = 1.0
    for _ in range(steps):
        discount *= gamma
        mu = mu + discount * np.einsum("sa,sak->k", x[:, None] * table, phi)
        x = backward @ x
    return FeatureExpectations(
        fmap.names(model.rules.lanes), mu, np.zeros_like(mu), 0, float(gamma)
    )


def policy_values(
    model: ExactModel,
    driver: DriverSpec,
    reward: np.ndarray | None = None,
    *,
    gamma: float = 0.9,
    steps: int | None = None,
    tolerance: float = 1e-10,
) -> np.ndarray:
    """``V^pi(s)``, the expected discounted reward from each state, ``(S,)``.

    With ``steps`` the sum of the first ``steps`` rewards (finite-horizon
    evaluation, Puterman 1994, section 4.2); without, the discounted
    infinite-horizon value, iterated ``V <- r_pi + gamma P_pi V`` until
    the change is below ``tolerance`` (section 6.1; ``gamma < 1``).

    Args:
        model: the model.
        driver: the policy (see :func:`action_table`).
        reward: per step ``(S, 3)``; by default the game's reward.
        gamma: the discount.
        steps: the horizon, or ``None`` for an infinite one.
        tolerance: the infinite-horizon iteration's stopping change.
    """
    reward = model.reward if reward is None else np.asarray(reward, dtype=np.float64)
    table = action_table(model, driver)
    matrix = policy_matrix(model, table)
    r_pi = np.sum(table * reward, axis=1)
    values = np.zeros(model.n_states)
    if steps is not None:
        for _ in range(checks.positive_integer("steps", steps)):
            values = r_pi + gamma * (matrix @ values)
        return values
    if not 0 <= gamma < 1:
        raise ParameterError(f"an infinite-horizon value needs gamma in [0, 1), not {gamma}")
    while True:
        new = r_pi + gamma * (matrix @ values)
        if np.max(np.abs(new - values)) < tolerance:
            return new
        values = new


@dataclass(frozen=True)
class ValueIterationResult:
    """What :func:`value_iteration` found.

    Attributes:
        values: ``V*``, float ``(S,)`` (within ``tolerance`` of the optimum).
        q: ``Q*(s, a)``, float ``(S, 3)``.
        policy: a greedy action per state, int ``(S,)`` (ties to the lowest action).
        iterations: the sweeps made.
        gamma: the discount.
    """

    values: np.ndarray
    q: np.ndarray
    policy: np.ndarray
    iterations: int
    gamma: float

    @property
    def table(self) -> np.ndarray:
        """The greedy policy as a table ``(S, 3)``, for :func:`evaluate`."""
        return greedy_table(self.policy)


def _backup(model: ExactModel, reward: np.ndarray, values: np.ndarray, gamma: float) -> np.ndarray:
    return np.stack(
        [reward[:, a] + gamma * (matrix @ values) for a, matrix in enumerate(model.transitions)],
        axis=1,
    )


def value_iteration(
    model: ExactModel,
    reward: np.ndarray | None = None,
    *,
    gamma: float = 0.9,
    tolerance: float = 1e-8,
    max_iterations: int = 100_000,
) -> ValueIterationResult:
    """Optimal discounted values on the full state (Puterman 1994, section 6.3.2).

    ``V <- max_a (r(., a) + gamma P[a] V)`` until ``||V_{n+1} - V_n|| <
    tolerance (1 - gamma) / (2 gamma)``, so the greedy policy is
    ``tolerance``-optimal (Puterman's Theorem 6.3.1).

    The policy acts on the full state, row included. The driver's observation
    omits ``row div region_length``, so on a road of more than one region it
    may not be an observation policy at all; :func:`observation_policy` gives
    the nearest one and says when it is exact.

    Args:
        model: the model.
        reward: per step ``(S, 3)``: the game's reward by default, or
            :meth:`ExactModel.feature_reward` for ``w . phi``.
        gamma: the discount, in ``[0, 1)``.
        tolerance: how far from optimal the greedy policy may be.
        max_iterations: stop after this many sweeps regardless.
    """
    if not 0 <= gamma < 1:
        raise ParameterError(f"value iteration needs gamma in [0, 1), not {gamma}")
    reward = model.reward if reward is None else np.asarray(reward, dtype=np.float64)
    if reward.shape != (model.n_states, N_ACTIONS):
        raise ParameterError(
            f"the reward must have shape ({model.n_states}, 3), not {reward.shape}"
        )
    threshold = tolerance * (1 - gamma) / (2 * gamma) if gamma > 0 else math.inf
    values = np.zeros(model.n_states)
    iteration = 0
    while iteration < max_iterations:
        iteration += 1
        new = _backup(model, reward, values, gamma).max(axis=1)
        change = np.max(np.abs(new - values))
        values = new
        if change < threshold:
            break
    q = _backup(model, reward, values, gamma)
    return ValueIterationResult(q.max(axis=1), q, q.argmax(axis=1), iteration, float(gamma))


def backward_induction(
    model: ExactModel, reward: np.ndarray | None = None, *, steps: int = 200
) -> tuple[np.ndarray, np.ndarray]:
    """The optimal expected total reward over ``steps`` steps (Puterman 1994, section 4.5).

    Returns:
        ``V*_steps(s)``, float ``(S,)``, the best expected total of any policy,
        even one that sees the full state and the time, from each state; and
        the optimal first action per state, int ``(S,)``. ``start @ V / steps``
        bounds every driver's ``G[i, j]`` from above.
    """
    reward = model.reward if reward is None else np.asarray(reward, dtype=np.float64)
    values = np.zeros(model.n_states)
    q = np.zeros_like(reward)
    for _ in range(checks.positive_integer("steps", steps)):
        q = _backup(model, reward, values, 1.0)
        values = q.max(axis=1)
    return values, q.argmax(axis=1)


def observation_policy(
    model: ExactModel, table: np.ndarray, weights: np.ndarray | None = None
) -> TabularPolicy:
    """A full-state policy as a driver observation policy (a :class:`TabularPolicy`).

    Each observation's action distribution is that of the states behind it,
    weighted by ``weights`` (e.g. :attr:`Evaluation.occupancy`; uniform by
    default); observations of no (weighted) state get the uniform one. On a
    road of one region every state has its own observation, so the result
    acts exactly as ``table`` does; on a longer road, states that differ only
    in ``row div region_length`` share an observation, the result is a
    compromise between them, and it need not be optimal among observation
    policies (that is a memoryless POMDP problem, which this module does not
    solve).
    """
    table = np.asarray(table, dtype=np.float64)
    if table.shape != (model.n_states, N_ACTIONS):
        raise ParameterError(f"the table must have shape ({model.n_states}, 3), not {table.shape}")
    weights = np.ones(model.n_states) if weights is None else np.asarray(weights, dtype=np.float64)
    space = StateSpace.of(model.rules)
    index = space.index(model.observations())
    mass = np.zeros((space.n_states, N_ACTIONS))
    for a in range(N_ACTIONS):
        mass[:, a] = np.bincount(index, weights=weights * table[:, a], minlength=space.n_states)
    total = mass.sum(axis=1)
    out = np.full((space.n_states, N_ACTIONS), 1 / N_ACTIONS)
    seen = total > 0
    out[seen] = mass[seen] / total[seen, None]
    return TabularPolicy(out, space, metadata={"source": "nature_game.exact"})


class FullStatePolicy(Policy):
    """A full-state table over a model's states as a driver policy that plays the game.

    It reads the driver's row from ``info["row"]`` (the engine and the
    environment give it, docs/interface.md) beside its observation, so it can
    play what :func:`value_iteration` finds on a road of several regions,
    where no observation policy may act the same.

    Args:
        model: the model whose states ``table`` covers.
        table: float ``(S, 3)``, an action distribution per state.
        seed: seeds the policy's generator.
    """

    agent = DRIVER

    def __init__(self, model: ExactModel, table: np.ndarray, *, seed: SeedLike = None) -> None:
        super().__init__(seed=seed)
        self.model = model
        self.table = action_table(model, np.asarray(table, dtype=np.float64))

    def _bind(self, rules: Rules) -> None:
        if rules != self.model.rules:
            raise ParameterError("a FullStatePolicy plays only the game of its model")

    def act_batch(self, observation: np.ndarray, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """Draw each game's action from its full state's distribution."""
        if "row" not in info:
            raise ParameterError("a FullStatePolicy needs the driver's row in info['row']")
        observation = np.asarray(observation)
        state = self.model.index(np.asarray(info["row"]), observation[:, 0], observation[:, 2:])
        return sample_actions(self.table[state], self.rng)


def meta_game(
    drivers: Mapping[str, DriverSpec],
    natures: Mapping[str, NatureSpec],
    rules: Rules,
    *,
    steps: int = 200,
    start_row: int = 0,
    p: float = 0.5,
    max_states: int = DEFAULT_MAX_STATES,
) -> MatrixGame:
    """The exact meta-game: ``G[i, j]``, driver ``i``'s expected reward per step against ``j``.

    In the units of :func:`nature_game.policies.metagame.estimate`: the mean reward per
    step of episodes of ``steps`` steps from row ``start_row`` (0, as there), a
    uniform lane and no cars. A driver given as a full-state table must fit
    every nature's model (all natures with the same largest spawn share a state
    numbering).

    Returns:
        The zero-sum :class:`~nature_game.base.matrix_game.MatrixGame`, without standard
        errors (nothing is sampled).
    """
    if not drivers or not natures:
        raise ParameterError("the meta-game needs at least one driver and one nature strategy")
    payoff = np.empty((len(drivers), len(natures)))
    for j, nature in enumerate(natures.values()):
        model = build_model(rules, nature, p=p, max_states=max_states)
        for i, driver in enumerate(drivers.values()):
            payoff[i, j] = evaluate(model, driver, steps=steps, start_row=start_row).reward_per_step
    return MatrixGame.zero_sum(payoff, list(drivers), list(natures))
