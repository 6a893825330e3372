r"""The game's exact value: Shapley's value iteration of the zero-sum stochastic game.

On the exact model (:mod:`nature_game.exact.model`) the driving task is a zero-sum
stochastic game (Shapley 1953): in every state ``s`` nature picks a lane set ``k`` and
the driver an action ``a``, independently given ``s`` (nature's cars appear after the
driver's move, so the driver does not see them before it acts), the driver gets
``r(s, a)`` and the state moves to ``s'(s, a, k)``. The criterion is the best
response's (:mod:`nature_game.exact.best_response`): the normalised discounted value
``(1 - gamma) E[sum_t gamma^t r_t]`` from the start distribution, and nature's class by
the ``budget``:

* ``budget = 1``: any legal spawn set at every step (the engine's action mask);
* ``budget = p``: in each state a distribution ``q`` over the legal sets with
  ``q(no car) >= 1 - p``. Every such ``q`` is ``(1 - p) e_{} + p q'`` with ``q'`` any
  distribution over the legal sets, so with ``W(a, k) = V(s'(s, a, k))`` the state's
  game is the plain matrix game

      M_s[a, k] = r(s, a) + gamma ((1 - p) W(a, {}) + p W(a, k)),

  the driver's 3 actions against nature's legal sets (its mixed strategies are the
  ``q'``).

Shapley's operator ``(T V)(s) = val(M_s(V))`` is a ``gamma``-contraction whose fixed
point is the game's value ``V*``; stationary strategies optimal in every ``M_s(V*)``
are optimal in the stochastic game (Shapley 1953; Filar & Vrieze 1997, section 4.3).
It is iterated Gauss-Seidel (the rows from the last to the first, as the best
response's sweep is), until a Jacobi backup ``T`` moves the values by
``rho = ||T v - v|| <= tolerance / 2``. Then ``||v - V*|| <= rho / (1 - gamma)``; the
driver that plays a maxmin strategy of every ``M_s(v)`` guarantees ``V^x = T_x V^x``
with ``T_x v = T v``, so ``||V^x - V*|| <= 2 rho / (1 - gamma)``, and likewise for the
nature that plays a minmax strategy of every ``M_s(v)``. In normalised units
``residual = 2 rho`` bounds the value's error and how far either policy is from
optimal.

Each ``M_s`` is solved exactly by a compiled simplex (3 constraints: a state's game
costs a few pivots of a 4-row tableau), and where rounding defeats it by HiGHS, certified
(:mod:`nature_game.exact.matrix_game`): the sweep stops at that state, the state's game
is solved in Python, and the sweep resumes after it.

**The driver's information.** The model's state holds the driver's row, so the
minimax driver is a full-state policy (:class:`~nature_game.exact.model.FullStatePolicy`).
On a road of one region that is the driver's observation and the value is the game's.
On a road of several regions the driver of the game observes only
``row mod region_length``: the value solved here is that of a driver that sees more
than the game's, an upper bound for any driver of the game against the class.

Example:
    >>> import scenarios
    >>> from nature_game import Rules
    >>> rules = Rules(scenarios.get("NARROW"), horizon=2)
    >>> game = minimax(rules, budget=0.5)
    >>> round(game.value, 3), game.residual < 1e-6
    (-0.089, True)
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
from numba import njit

from nature_game.base import checks
from nature_game.base.errors import ParameterError, SolverError
from nature_game.exact.best_response import (
    DEFAULT_TOLERANCE,
    AnySpawnSet,
    _budget,
    _gamma,
    _NatureMDP,
)
from nature_game.exact.matrix_game import _solve_state, _unique_lines, lp_game
from nature_game.exact.model import (
    DEFAULT_MAX_STATES,
    ExactModel,
    FullStatePolicy,
    build_model,
    evaluate,
    observation_policy,
)
from nature_game.game.rules import Rules
from nature_game.policies.policy import NATURE, Policy, SeedLike
from nature_game.policies.tabular import N_ACTIONS, PolicyFileError, TabularPolicy

__all__ = [
    "MinimaxResult",
    "RestrictedGame",
    "TableNature",
    "minimax",
    "restricted_game",
]


@njit(cache=True, nogil=True)
def _shapley_game(
    s: int,
    source: np.ndarray,
    next_cell: np.ndarray,
    successors: np.ndarray,
    reward: np.ndarray,
    budget: float,
    gamma: float,
    payoff: np.ndarray,
    legal: np.ndarray,
) -> int:
    """State ``s``'s game ``M_s`` of the module docstring into ``payoff[:, :columns]``.

    ``W(a, k) = source[next_cell[c, a] * n + successors[j, k]]`` (``s = c * n + j``)
    over the legal sets (``successors[j] >= 0``), whose indices go to ``legal``;
    returns how many there are.
    """
    n, sets = successors.shape
    c, j = s // n, s % n
    columns = 0
    for k in range(sets):
        if successors[j, k] >= 0:
            legal[columns] = k
            columns += 1
    for a in range(N_ACTIONS):
        base = next_cell[c, a] * n
        stay = source[base + successors[j, 0]]
        for i in range(columns):
            after = source[base + successors[j, legal[i]]]
            payoff[a, i] = reward[s, a] + gamma * ((1 - budget) * stay + budget * after)
    return columns


@njit(cache=True, nogil=True)
def _shapley_sweep(
    source: np.ndarray,
    target: np.ndarray,
    order: np.ndarray,
    next_cell: np.ndarray,
    successors: np.ndarray,
    reward: np.ndarray,
    budget: float,
    gamma: float,
    record: bool,
    driver: np.ndarray,
    nature: np.ndarray,
    start: int,
) -> tuple[float, int]:
    """One Shapley backup of the states, cell by cell in ``order``, from position ``start``.

    Position ``p`` is state ``order[p // n] * n + p % n``; it gets ``val(M_s)``
    (:func:`_shapley_game`), written to ``target`` (``target is source``:
    Gauss-Seidel). With ``record`` the driver's optimal strategy goes to ``driver[s]`` and
    nature's (``q'``, over the lane sets) to ``nature[s]``. Returns the largest change and
    ``-1``, or, where the simplex failed, the change so far and the failing position (its
    state left as it was: :func:`_resumed` solves it and resumes).
    """
    n, sets = successors.shape
    payoff = np.empty((N_ACTIONS, sets))
    tableau = np.empty((N_ACTIONS + 1, sets + N_ACTIONS + 1))
    basis = np.empty(N_ACTIONS, dtype=np.int64)
    x = np.empty(N_ACTIONS)
    y = np.empty(sets)
    legal = np.empty(sets, dtype=np.int64)
    largest = 0.0
    for p in range(start, len(order) * n):
        s = order[p // n] * n + p % n
        columns = _shapley_game(
            s, source, next_cell, successors, reward, budget, gamma, payoff, legal
        )
        new = _solve_state(payoff, N_ACTIONS, columns, tableau, basis, x, y, record)
        if np.isnan(new):
            return largest, p
        if record:
            _store_shapley(s, x, y, legal[:columns], driver, nature)
        largest = max(largest, abs(new - source[s]))
        target[s] = new
    return largest, -1


@njit(cache=True, nogil=True)
def _store_shapley(
    s: int, x: np.ndarray, y: np.ndarray, legal: np.ndarray, driver: np.ndarray, nature: np.ndarray
) -> None:
    """State ``s``'s strategies: ``x`` over the actions, ``y`` over its ``legal`` sets."""
    for a in range(N_ACTIONS):
        driver[s, a] = x[a]
    for k in range(nature.shape[1]):
        nature[s, k] = 0.0
    for i in range(len(legal)):
        nature[s, legal[i]] = y[i]


def _resumed(run, game_of, store, order: np.ndarray, n: int):
    """A compiled sweep that resumes past each state whose game its simplex could not solve.

    Such a state is solved in Python by :func:`~nature_game.exact.matrix_game.lp_game`
    (HiGHS, certified). ``run(source, target, record, start)`` is the compiled sweep (its
    largest change and the failing position, or ``-1``); ``game_of(s, source)`` the
    state's game and whatever ``store(s, x, y, extra)`` needs to keep its strategies.
    The sweep it makes, ``sweep(source, target, record)``, is :func:`_iterate`'s.
    """

    def sweep(source: np.ndarray, target: np.ndarray, record: bool) -> float:
        largest, start = 0.0, 0
        while True:
            change, failed = run(source, target, record, start)
            largest = max(largest, change)
            if failed < 0:
                return largest
            s = int(order[failed // n]) * n + failed % n
            payoff, extra = game_of(s, source)
            value, x, y = lp_game(payoff)
            if record:
                store(s, x, y, extra)
            largest = max(largest, abs(value - source[s]))
            target[s] = value
            start = failed + 1

    return sweep


@dataclass(frozen=True, eq=False)
class MinimaxResult:
    """What :func:`minimax` found.

    Attributes:
        model: the exact model whose states the policies cover (every legal spawn set).
        budget: nature's class.
        gamma: the discount.
        values: ``V`` per state (unnormalised), within ``rho / (1 - gamma)`` of the game's.
        driver: the minimax driver's action distribution per state, float ``(S, 3)``.
        nature: the worst-case nature's spawn distribution per state, float ``(S, K)``
            over ``rules.lane_sets`` (``1 - budget`` on no car plus ``budget q'``).
        value: the game's normalised value from the start, within ``residual / 2``.
        residual: ``2 rho``: bounds the value's error and how far either policy's
            guaranteed value is from the game's.
        iterations: the sweeps made.
        seconds: the solve's wall time.
    """

    model: ExactModel
    budget: float
    gamma: float
    values: np.ndarray
    driver: np.ndarray
    nature: np.ndarray
    value: float
    residual: float
    iterations: int
    seconds: float

    def driver_policy(self, *, seed: SeedLike = None) -> FullStatePolicy:
        """The minimax driver as a full-state policy, to play in the engine or environment."""
        return FullStatePolicy(self.model, self.driver, seed=seed)

    def observation_driver(self) -> TabularPolicy:
        """The minimax driver as a driver observation policy (a learned policy file's kind).

        On a road of one region it acts exactly as :meth:`driver_policy`. On a road of
        several regions it is :func:`~nature_game.exact.model.observation_policy`'s
        projection, weighted by the minimax driver's discounted occupancy against the
        worst-case nature: a driver of the game, whose value is at most :attr:`value`.
        """
        weights = None
        if not self.model.observation_is_state:
            nature_model = build_model(
                self.model.rules, self.nature_policy(), max_states=self.model.n_states
            )
            weights = evaluate(
                nature_model, self.driver, steps=_occupancy_steps(self.gamma), gamma=self.gamma
            ).occupancy
        policy = observation_policy(self.model, self.driver, weights)
        policy.metadata.update(
            {
                "source": "nature_game.exact.minimax",
                "budget": self.budget,
                "gamma": self.gamma,
                "value": self.value,
                "residual": self.residual,
                "exact_projection": bool(self.model.observation_is_state),
            }
        )
        return policy

    def nature_policy(self, *, seed: SeedLike = None) -> TableNature:
        """The worst-case nature as a per-step nature policy."""
        return TableNature(
            self.nature,
            budget=self.budget,
            metadata={"gamma": self.gamma, "value": self.value, "residual": self.residual},
            model=self.model,
            seed=seed,
        ).bind(self.model.rules)

    def as_dict(self) -> dict[str, float | int]:
        """``budget, gamma, value, residual, iterations, seconds`` (what ``minimax`` prints)."""
        return {
            "budget": self.budget,
            "gamma": self.gamma,
            "value": self.value,
            "residual": self.residual,
            "iterations": self.iterations,
            "seconds": self.seconds,
        }


def _occupancy_steps(gamma: float) -> int:
    """Steps after which ``gamma^t`` is below ``1e-6`` of the occupancy's total."""
    return max(1, int(np.ceil(np.log(1e-6) / np.log(gamma)))) if gamma > 0 else 1


def _structure(model: ExactModel) -> _NatureMDP:
    """The step's structure (cells, configurations, successors), as the best response reads it."""
    uniform = np.full((model.n_states, N_ACTIONS), 1 / N_ACTIONS)
    return _NatureMDP(model, uniform, 1.0, 0.0)


def _iterate(
    sweep, n_states: int, tolerance: float, max_sweeps: int
) -> tuple[np.ndarray, float, int]:
    """Gauss-Seidel sweeps until a Jacobi backup moves the values by ``rho <= tolerance / 2``.

    ``sweep(source, target, record)`` is one backup of every state (``record``: keep the
    strategies, done on the Jacobi backups). Returns the values, ``rho`` and the sweeps.
    """
    values = np.zeros(n_states)
    backed = np.empty_like(values)
    sweeps = 0

    def checked(source: np.ndarray, target: np.ndarray, record: bool) -> float:
        try:
            return sweep(source, target, record)
        except ArithmeticError as err:  # lp_game's: HiGHS too gave no certified answer
            raise SolverError(
                f"the exact solver stopped in sweep {sweeps + 1}: {err}; a state's matrix "
                "game defeated both the simplex and HiGHS, and no answer is given"
            ) from err

    while True:
        change = checked(values, values, False)
        sweeps += 1
        if change <= tolerance / 2 or sweeps >= max_sweeps:
            rho = checked(values, backed, True)
            sweeps += 1
            if 2 * rho <= tolerance or sweeps >= max_sweeps:
                return values, rho, sweeps
            values, backed = backed, values


def minimax(
    rules: Rules,
    *,
    budget: float = 1.0,
    gamma: float = 0.9,
    tolerance: float = DEFAULT_TOLERANCE,
    max_states: int = DEFAULT_MAX_STATES,
    max_sweeps: int = 100_000,
) -> MinimaxResult:
    """The zero-sum stochastic game's value and optimal stationary policies (Shapley 1953).

    Gauss-Seidel value iteration of Shapley's operator, each state's 3 x K matrix game
    solved exactly (see the module docstring).

    Args:
        rules: the game; terrain control must be off.
        budget: nature's class: 1 for any legal spawn set at every step, ``p`` for cars
            with probability at most ``p`` a step.
        gamma: the discount, in ``[0, 1)``.
        tolerance: the bound on ``residual`` to reach.
        max_states: refuse a model with more states
            (:class:`~nature_game.exact.model.ModelTooLargeError`).
        max_sweeps: stop after this many sweeps regardless (``residual`` says how far).

    Raises:
        ParameterError: terrain control on, a budget out of ``[0, 1]``, ``gamma`` out of
            ``[0, 1)``.
        ModelTooLargeError: where the model has more than ``max_states`` states.
        SolverError: where a state's matrix game defeats both the simplex and HiGHS.
    """
    budget, gamma = _budget(budget), _gamma(gamma)
    tolerance = checks.positive("the minimax tolerance", tolerance)
    max_sweeps = checks.positive_integer("max_sweeps", max_sweeps)
    began = time.perf_counter()
    model = build_model(rules, AnySpawnSet(rules), max_states=max_states)
    structure = _structure(model)
    reward = np.ascontiguousarray(model.reward, dtype=np.float64)
    sets = structure.successors.shape[1]
    driver = np.zeros((model.n_states, N_ACTIONS))
    nature = np.zeros((model.n_states, sets))

    steps = structure.next_cell, structure.successors, reward, budget, gamma

    def run(source: np.ndarray, target: np.ndarray, record: bool, start: int):
        return _shapley_sweep(
            source, target, structure.order, *steps, record, driver, nature, start
        )

    def game_of(s: int, source: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        payoff, legal = np.empty((N_ACTIONS, sets)), np.empty(sets, dtype=np.int64)
        columns = _shapley_game(s, source, *steps, payoff, legal)
        return payoff[:, :columns], legal[:columns]

    def store(s: int, x: np.ndarray, y: np.ndarray, legal: np.ndarray) -> None:
        _store_shapley(s, x, y, legal, driver, nature)

    sweep = _resumed(run, game_of, store, structure.order, len(structure.successors))
    values, rho, sweeps = _iterate(sweep, model.n_states, tolerance, max_sweeps)
    spawn = np.zeros((model.n_states, rules.n_lane_sets))
    spawn[:, :sets] = budget * nature
    spawn[:, 0] += 1 - budget
    value = float((1 - gamma) * model.start() @ values)
    return MinimaxResult(
        model,
        budget,
        gamma,
        values,
        driver,
        spawn,
        value,
        2 * rho,
        sweeps,
        time.perf_counter() - began,
    )


@njit(cache=True, nogil=True)
def _restricted_state_game(
    s: int,
    source: np.ndarray,
    next_cell: np.ndarray,
    successors: np.ndarray,
    reward: np.ndarray,
    drivers: np.ndarray,
    natures: np.ndarray,
    gamma: float,
    after: np.ndarray,
    payoff: np.ndarray,
) -> None:
    """State ``s``'s game of the game restricted to a basis into ``payoff`` ``(N, M)``.

    With ``s = c * n + j``: ``M_s[i, m] = sum_a drivers[i, s, a] (reward[s, a] + gamma
    sum_k natures[m, s, k] source[next_cell[c, a] * n + successors[j, k]])``; ``after``
    ``(3, M)`` is scratch.
    """
    n, sets = successors.shape
    c, j = s // n, s % n
    rows, columns = drivers.shape[0], natures.shape[0]
    for a in range(N_ACTIONS):
        base = next_cell[c, a] * n
        for m in range(columns):
            total = 0.0
            for k in range(sets):
                q = natures[m, s, k]
                if q != 0.0:
                    total += q * source[base + successors[j, k]]
            after[a, m] = reward[s, a] + gamma * total
    for i in range(rows):
        for m in range(columns):
            total = 0.0
            for a in range(N_ACTIONS):
                total += drivers[i, s, a] * after[a, m]
            payoff[i, m] = total


@njit(cache=True, nogil=True)
def _restricted_sweep(
    source: np.ndarray,
    target: np.ndarray,
    order: np.ndarray,
    next_cell: np.ndarray,
    successors: np.ndarray,
    reward: np.ndarray,
    drivers: np.ndarray,
    natures: np.ndarray,
    gamma: float,
    record: bool,
    driver_weights: np.ndarray,
    nature_weights: np.ndarray,
    start: int,
) -> tuple[float, int]:
    """One backup of the states of the game restricted to a basis (:func:`restricted_game`).

    As :func:`_shapley_sweep`, from position ``start``, with each state's game
    :func:`_restricted_state_game` (its alike rows and columns merged first,
    :func:`~nature_game.exact.matrix_game._unique_lines`); with ``record`` the two
    players' optimal weights go to ``driver_weights[s]`` and ``nature_weights[s]``.
    """
    n = successors.shape[0]
    rows, columns = drivers.shape[0], natures.shape[0]
    after = np.empty((N_ACTIONS, columns))
    payoff = np.empty((rows, columns))
    tableau = np.empty((rows + 1, columns + rows + 1))
    basis = np.empty(rows, dtype=np.int64)
    kept_rows = np.empty(rows, dtype=np.int64)
    kept_columns = np.empty(columns, dtype=np.int64)
    x = np.empty(rows)
    y = np.empty(columns)
    largest = 0.0
    for p in range(start, len(order) * n):
        s = order[p // n] * n + p % n
        _restricted_state_game(
            s, source, next_cell, successors, reward, drivers, natures, gamma, after, payoff
        )
        unique = _unique_lines(payoff, rows, columns, kept_rows, True)
        distinct = _unique_lines(payoff, unique, columns, kept_columns, False)
        new = _solve_state(payoff, unique, distinct, tableau, basis, x, y, record)
        if np.isnan(new):
            return largest, p
        if record:
            for i in range(rows):
                driver_weights[s, i] = 0.0
            for t in range(unique):
                driver_weights[s, kept_rows[t]] = x[t]
            for m in range(columns):
                nature_weights[s, m] = 0.0
            for t in range(distinct):
                nature_weights[s, kept_columns[t]] = y[t]
        largest = max(largest, abs(new - source[s]))
        target[s] = new
    return largest, -1


@dataclass(frozen=True, eq=False)
class RestrictedGame:
    """What :func:`restricted_game` found.

    Attributes:
        values: ``V`` per state (unnormalised), within ``rho / (1 - gamma)`` of the
            restricted game's.
        driver_weights: the driver's optimal weights of the basis's drivers per state,
            float ``(S, N)``.
        nature_weights: nature's of its strategies per state, float ``(S, M)``.
        driver: the driver it makes, ``sum_i driver_weights[s, i] drivers[i, s]``, ``(S, 3)``.
        nature: the nature it makes, ``sum_m nature_weights[s, m] natures[m, s]``,
            ``(S, n_lane_sets)``.
        value: the restricted game's normalised value from the start.
        residual: ``2 rho``, as :attr:`MinimaxResult.residual`.
        iterations: the sweeps made.
    """

    values: np.ndarray
    driver_weights: np.ndarray
    nature_weights: np.ndarray
    driver: np.ndarray
    nature: np.ndarray
    value: float
    residual: float
    iterations: int


def restricted_game(
    model: ExactModel,
    drivers: np.ndarray,
    natures: np.ndarray,
    *,
    gamma: float = 0.9,
    tolerance: float = DEFAULT_TOLERANCE,
    max_sweeps: int = 100_000,
) -> RestrictedGame:
    """Shapley's value iteration of the stochastic game restricted to a basis, state by state.

    In every state the driver chooses one of its basis's action distributions
    ``drivers[i, s]`` and nature one of its strategies' spawn distributions
    ``natures[m, s]``, each mixing them as it likes state by state: the zero-sum
    stochastic game whose state games are ``N x M`` (:func:`_restricted_sweep`). Its
    value lies between what the basis's best composite guarantees and what nature's
    best mixture of its strategies concedes; it is the game's value once each side's
    best response to the other's optimal mixture is already in its basis (the double
    oracle's stopping point, McMahan, Gordon & Blum 2003; :mod:`nature_game.learning.growth`).
    Iterated as :func:`minimax` is, with the same residual.

    Args:
        model: an exact model of every legal spawn set (:func:`minimax`'s ``model``).
        drivers: float ``(N, S, 3)``, each basis driver's action distribution per state.
        natures: float ``(M, S, n_lane_sets)``, each nature strategy's spawn distribution
            per state, nothing on a set the state does not allow.
        gamma: the discount, in ``[0, 1)``.
        tolerance: the bound on ``residual`` to reach.
        max_sweeps: stop after this many sweeps regardless.

    Raises:
        ParameterError: tables of the wrong shape, not distributions, or a nature
            strategy that spawns a set its state does not allow.
        SolverError: where a state's matrix game defeats both the simplex and HiGHS.
    """
    gamma = _gamma(gamma)
    tolerance = checks.positive("the restricted game's tolerance", tolerance)
    max_sweeps = checks.positive_integer("max_sweeps", max_sweeps)
    structure = _structure(model)
    n_configs, sets = structure.successors.shape
    drivers = np.ascontiguousarray(drivers, dtype=np.float64)
    natures = np.ascontiguousarray(natures, dtype=np.float64)
    lane_sets = model.rules.n_lane_sets
    for what, table, shape in [
        ("drivers", drivers, (model.n_states, N_ACTIONS)),
        ("natures", natures, (model.n_states, lane_sets)),
    ]:
        if table.ndim != 3 or table.shape[1:] != shape or len(table) < 1:
            raise ParameterError(
                f"the restricted game's {what} are a table (count, {shape[0]}, {shape[1]}), "
                f"not shape {table.shape}"
            )
        if np.any(table < -1e-12) or not np.allclose(table.sum(axis=2), 1, atol=1e-9):
            raise ParameterError(f"the restricted game's {what} are not distributions per state")
    illegal = np.ones((model.n_states, lane_sets), dtype=bool)
    illegal[:, :sets] = np.tile(structure.successors < 0, (model.n_states // n_configs, 1))
    if np.any(natures[:, illegal] > 1e-12):
        raise ParameterError(
            "a nature strategy of the restricted game spawns a set its state forbids"
        )
    reward = np.ascontiguousarray(model.reward, dtype=np.float64)
    legal = np.ascontiguousarray(np.where(illegal[None, :, :sets], 0.0, natures[:, :, :sets]))
    driver_weights = np.zeros((model.n_states, len(drivers)))
    nature_weights = np.zeros((model.n_states, len(natures)))

    steps = structure.next_cell, structure.successors, reward, drivers, legal, gamma

    def run(source: np.ndarray, target: np.ndarray, record: bool, start: int):
        return _restricted_sweep(
            source, target, structure.order, *steps, record, driver_weights, nature_weights, start
        )

    def game_of(s: int, source: np.ndarray) -> tuple[np.ndarray, None]:
        payoff = np.empty((len(drivers), len(natures)))
        _restricted_state_game(s, source, *steps, np.empty((N_ACTIONS, len(natures))), payoff)
        return payoff, None

    def store(s: int, x: np.ndarray, y: np.ndarray, _: None) -> None:
        driver_weights[s], nature_weights[s] = x, y

    sweep = _resumed(run, game_of, store, structure.order, n_configs)
    values, rho, sweeps = _iterate(sweep, model.n_states, tolerance, max_sweeps)
    return RestrictedGame(
        values,
        driver_weights,
        nature_weights,
        np.einsum("si,isa->sa", driver_weights, drivers),
        np.einsum("sm,msk->sk", nature_weights, natures),
        float((1 - gamma) * model.start() @ values),
        2 * rho,
        sweeps,
    )


class TableNature(Policy):
    """A nature that spawns from a table of distributions over the states of a road's model.

    The states are those of :func:`~nature_game.exact.model.build_model` with every legal
    spawn set (:class:`~nature_game.exact.best_response.AnySpawnSet`); the worst-case
    nature of :func:`minimax` is one. It is a
    :class:`~nature_game.policies.policy.SpawnModel`, so the exact model takes it too.

    Args:
        table: float ``(S, n_lane_sets)``, a spawn distribution per state.
        budget: the class it was computed for (kept in its file).
        metadata: anything JSON-serialisable kept with it.
        model: the model whose states ``table`` covers, if built already (else it is
            built when the nature is bound).
        max_states: refuse a model with more states when building it.
        seed: seeds its draws.
    """

    agent = NATURE

    def __init__(
        self,
        table: np.ndarray,
        *,
        budget: float = 1.0,
        metadata: dict | None = None,
        model: ExactModel | None = None,
        max_states: int = DEFAULT_MAX_STATES,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(seed=seed)
        self.table = np.asarray(table, dtype=np.float64)
        self.budget = float(budget)
        self.metadata = dict(metadata or {})
        self.model = model
        self.max_states = checks.positive_integer("max_states", max_states)

    def _bind(self, rules: Rules) -> None:
        if self.model is None or self.model.rules != rules:
            self.model = build_model(rules, AnySpawnSet(rules), max_states=self.max_states)
        if self.table.shape != (self.model.n_states, rules.n_lane_sets):
            raise ParameterError(
                f"a nature table for this game has shape ({self.model.n_states}, "
                f"{rules.n_lane_sets}), not {self.table.shape}"
            )

    def _states(self, observation: np.ndarray) -> np.ndarray:
        if self.model is None:
            raise RuntimeError("bind the table nature to a game first")
        state = np.atleast_2d(np.asarray(observation, dtype=np.int64))
        return self.model.index(state[:, 0], state[:, 1], state[:, 2:])

    def spawn_probabilities(self, observation: np.ndarray) -> np.ndarray:
        """The table's distribution at each observed state, ``(B, n_lane_sets)``."""
        return self.table[self._states(observation)]

    def act_batch(
        self, observation: dict[str, np.ndarray], info: dict[str, np.ndarray]
    ) -> np.ndarray:
        """Each game's lane set, drawn from its state's distribution."""
        probs = self.table[self._states(observation["observation"])]
        cumulative = np.cumsum(probs, axis=1)
        draw = self.rng.random(len(probs))[:, None] * cumulative[:, -1:]
        return np.minimum((cumulative <= draw).sum(axis=1), probs.shape[1] - 1)

    def save(self, path: str | PathLike[str]) -> Path:
        """Write the table and its metadata to ``path`` (an ``.npz`` file); return the path."""
        path = Path(path)
        header = {"kind": "nature_table", "budget": self.budget, "metadata": self.metadata}
        np.savez_compressed(path, table=self.table, header=np.array(json.dumps(header)))
        return path

    @classmethod
    def load(cls, path: str | PathLike[str], *, seed: SeedLike = None) -> TableNature:
        """A table nature from the file :meth:`save` wrote."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                table, header = data["table"], json.loads(str(data["header"]))
        except (OSError, KeyError, ValueError) as err:
            raise PolicyFileError(f"{path}: not a nature table file ({err})") from None
        if header.get("kind") != "nature_table":
            raise PolicyFileError(f"{path}: not a nature table file")
        return cls(table, budget=header["budget"], metadata=header.get("metadata"), seed=seed)

    def __repr__(self) -> str:
        return f"TableNature(states={len(self.table)}, budget={self.budget}, seed={self.seed!r})"
