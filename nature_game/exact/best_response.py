r"""Nature's exact best response to a known driver, and a driver's exploitability.

Against a driver whose action probabilities are known in every state (anything
:func:`~nature_game.exact.model.action_table` accepts: the expert, a tabular
policy, a composite in either mode, the random driver, a full-state table),
nature faces a finite Markov decision process of its own: the states of the exact
model (:mod:`nature_game.exact.model`), its actions the lane sets it may spawn,
and its aim to *minimise* the driver's normalised discounted value

    V = (1 - gamma) E[sum_{t >= 0} gamma^t r_t]

from the start distribution (row 0, a uniform lane, no cars). Two classes of
nature, by the ``budget``:

* ``budget = 1``: any legal spawn set at every step: at most ``max_spawn`` cars,
  in free lanes only, the engine's action mask (a lane holding a car, even at
  distance 1, is not free);
* ``budget = p < 1``: cars come with probability at most ``p`` in each step and
  nature chooses where: in each state a distribution ``q`` over the legal sets
  with ``q(no car) >= 1 - p``. The paper's strategies spawn with ``p = 0.5`` (and
  never when no lane is free), so ``random_lane``, ``random_paved_lane``,
  ``two_cars`` and the paper's ``mixture`` at that ``p`` are all in the class.

The classes grow with the budget, so budget 1 is at least as harsh as any smaller
one. In state ``s``, with ``C(s, k) = sum_a pi(a | s) V(s'(s, a, k))`` the driver's
expected value after nature spawns set ``k``, the best ``q`` puts ``1 - p`` on no
car and ``p`` on ``argmin_k C(s, k)`` (a linear objective over the class is least at
a vertex), so the optimality equation is

    V(s) = r_pi(s) + gamma ((1 - p) C(s, {}) + p min_k C(s, k)),

a ``gamma``-contraction (Puterman 1994, section 6.2, with nature minimising). It
is solved by Gauss-Seidel value iteration (Puterman 1994, section 6.3.3), the rows
updated from the last to the first, so that each row reads the values of the row
it moves to, already updated in the same sweep; the iteration stops when one
full Jacobi backup ``T`` changes the values by ``rho = ||T v - v||`` with
``2 rho <= tolerance``. Then, for the greedy nature ``q`` of ``v`` (ties to the
lowest set, no car first), ``||V^q - v|| <= rho / (1 - gamma)`` and ``||v - V*||
<= rho / (1 - gamma)``, so ``q``'s normalised value is within ``residual = 2 rho``
of the optimum. Its value itself is computed by the project's exact evaluation
(:func:`~nature_game.exact.model.policy_values` on the model of the response).

Nature observes the whole state (row, lane, distances: docs/game.md), on a road
of any number of regions, so the response is a policy on nature's own
observation; unlike :class:`~nature_game.exact.model.FullStatePolicy` for the
driver, it needs no ``info``.

Example:
    >>> import scenarios
    >>> from nature_game import Rules
    >>> from nature_game.policies.policy import RandomDriver
    >>> rules = Rules(scenarios.get("R1"), horizon=2)
    >>> nature = best_response_nature(rules, RandomDriver(), budget=0.5)
    >>> round(nature.value, 3), nature.residual < 1e-6
    (-0.591, True)
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numba import njit

from nature_game.base import checks
from nature_game.base.errors import ParameterError
from nature_game.exact.model import (
    DEFAULT_MAX_STATES,
    DriverSpec,
    ExactModel,
    action_table,
    build_model,
    policy_values,
)
from nature_game.game.rules import Rules
from nature_game.policies.policy import NATURE, DriverModel, Policy, SeedLike
from nature_game.policies.rollout import driver_policy
from nature_game.policies.tabular import N_ACTIONS

__all__ = [
    "AnySpawnSet",
    "BestResponseNature",
    "Exploitability",
    "best_response_nature",
    "exploitability",
    "normalised_value",
]

#: How close to optimal the response is, by default, in units of the normalised value.
DEFAULT_TOLERANCE = 1e-6

#: The backups of :func:`_sweep`: nature's best set, a given set, a given distribution.
BEST, CHOSEN, SPREAD = 0, 1, 2
_NO_SPREAD = np.zeros((1, 1))


class AnySpawnSet:
    """The states of a nature that may spawn any legal lane set: the best response's model.

    A :class:`~nature_game.policies.policy.SpawnModel` that is no built-in strategy is
    modelled with up to ``rules.max_spawn`` cars a step, so :func:`build_model` of it
    enumerates every state a nature of either class can reach. It spawns nothing (its
    own transitions are those of no cars, cheap): the best response reads only the
    model's states, its step outcomes and :meth:`ExactModel.successors`.
    """

    def __init__(self, rules: Rules) -> None:
        self.rules = rules

    def spawn_probabilities(self, observation: np.ndarray) -> np.ndarray:
        """No car in any state, float ``(B, n_lane_sets)``."""
        out = np.zeros((len(np.atleast_2d(observation)), self.rules.n_lane_sets))
        out[:, 0] = 1.0
        return out


def _driver(driver: DriverSpec | str) -> DriverSpec:
    """A driver given by name (``expert``, ``random``, a ``.npz`` file, ``module:Name``) made."""
    return driver_policy(driver, seed=0) if isinstance(driver, str) else driver


def _budget(budget: object) -> float:
    return checks.probability("the best response's budget", budget)


def _gamma(gamma: object) -> float:
    gamma = checks.probability("gamma", gamma)
    if gamma >= 1:
        raise ParameterError(f"the best response needs gamma in [0, 1), not {gamma}")
    return gamma


def normalised_value(model: ExactModel, driver: DriverSpec, *, gamma: float = 0.9) -> float:
    """The driver's ``(1 - gamma) E[sum_t gamma^t r_t]`` from the model's start distribution.

    Exactly, by :func:`~nature_game.exact.model.policy_values` (discounted
    infinite-horizon evaluation, Puterman 1994, section 6.1) against the model's nature.
    """
    values = policy_values(model, driver, gamma=_gamma(gamma))
    return float((1 - gamma) * model.start() @ values)


@dataclass(frozen=True)
class _Solution:
    """What :meth:`_NatureMDP.solve` found: the greedy set per state, values, ``rho``, sweeps."""

    choice: np.ndarray
    values: np.ndarray
    rho: float
    sweeps: int


@njit(cache=True, nogil=True)
def _sweep(
    source: np.ndarray,
    target: np.ndarray,
    order: np.ndarray,
    next_cell: np.ndarray,
    successors: np.ndarray,
    pi: np.ndarray,
    r_pi: np.ndarray,
    budget: float,
    gamma: float,
    choice: np.ndarray,
    mode: int,
    spawn: np.ndarray,
) -> float:
    """One backup of every state, cell by cell in ``order``; the largest change of a value.

    State ``c * n + j`` (cell ``c``, configuration ``j`` of ``n``) gets, with
    ``C(k) = sum_a pi[s, a] source[next_cell[c, a] * n + successors[j, k]]`` over the
    legal sets (``successors >= 0``), by ``mode``:

    * ``BEST`` (0): ``r_pi + gamma ((1 - budget) C(no car) + budget min_k C(k))``, its argmin
      written to ``choice`` (ties to the lowest ``k``): the optimality equation's backup;
    * ``CHOSEN`` (1): ``r_pi + gamma ((1 - budget) C(no car) + budget C(choice[s]))``: the
      backup of the nature that spawns ``choice[s]`` when cars come (policy evaluation);
    * ``SPREAD`` (2): ``r_pi + gamma sum_k spawn[s % m, k] C(k)`` (``m = len(spawn)``): the
      backup of a nature with spawn distribution ``spawn`` per state.

    The value is written to ``target``; ``target is source`` is Gauss-Seidel, updating in
    place.
    """
    n, sets = successors.shape
    m = len(spawn)
    largest = 0.0
    for c in order:
        for j in range(n):
            s = c * n + j
            best, best_k, stay, spread = np.inf, 0, 0.0, 0.0
            for k in range(sets):
                after = successors[j, k]
                if after < 0:
                    continue
                if mode == CHOSEN and k != 0 and k != choice[s]:
                    continue
                if mode == SPREAD and spawn[s % m, k] == 0.0:
                    continue
                total = 0.0
                for a in range(N_ACTIONS):
                    total += pi[s, a] * source[next_cell[c, a] * n + after]
                if k == 0:
                    stay = total
                if mode == BEST:
                    if total < best:
                        best, best_k = total, k
                elif mode == CHOSEN:
                    if k == choice[s]:
                        best = total
                else:
                    spread += spawn[s % m, k] * total
            if mode == SPREAD:
                new = r_pi[s] + gamma * spread
            else:
                new = r_pi[s] + gamma * ((1 - budget) * stay + budget * best)
            largest = max(largest, abs(new - source[s]))
            target[s] = new
            if mode == BEST:
                choice[s] = best_k
    return largest


class _NatureMDP:
    """Nature's MDP against one driver on ``model``'s states (see the module docstring).

    Cell ``c = row * W + lane`` and configuration ``j`` index state ``c * n_configs + j``;
    the step moves cell ``c`` with driver action ``a`` to ``next_cell[c, a]`` (read off the
    model's transitions, which are the engine's) and configuration ``j`` with spawn ``k``
    to ``successors[j, k]`` (:meth:`ExactModel.successors`).
    """

    def __init__(self, model: ExactModel, table: np.ndarray, budget: float, gamma: float) -> None:
        n_configs = model.n_configs
        cells = model.n_states // n_configs
        # the next state of each state and action when nothing spawns: its cell is the step's
        after = np.stack([model.transitions[a].indices for a in range(N_ACTIONS)], axis=1)
        next_cell = after // n_configs
        self.next_cell = np.ascontiguousarray(next_cell[::n_configs], dtype=np.int64)
        if np.any(next_cell.reshape(cells, n_configs, N_ACTIONS) != self.next_cell[:, None]):
            raise AssertionError("the driver's next cell depends on the cars")  # pragma: no cover
        self.successors = np.ascontiguousarray(model.successors(), dtype=np.int64)
        self.pi = np.ascontiguousarray(table, dtype=np.float64)
        self.r_pi = np.sum(table * model.reward, axis=1)
        # Gauss-Seidel order: each row after the row it moves to (the last row first)
        cell_row = model.row[::n_configs]
        self.order = np.argsort(-cell_row, kind="stable").astype(np.int64)
        self.groups = [self.order]  # the cells a sweep backs up, group by group
        self.budget, self.gamma = budget, gamma

    def settle(self, values: np.ndarray, group: int) -> None:
        """What a sweep does to ``values`` after backing up group ``group``: nothing here."""

    def sweep(
        self,
        source: np.ndarray,
        target: np.ndarray,
        choice: np.ndarray,
        mode: int = BEST,
        spawn: np.ndarray = _NO_SPREAD,
    ) -> float:
        """:func:`_sweep` of this MDP over each of :attr:`groups` in turn, then :meth:`settle`."""
        largest = 0.0
        for group, order in enumerate(self.groups):
            change = _sweep(
                source,
                target,
                order,
                self.next_cell,
                self.successors,
                self.pi,
                self.r_pi,
                self.budget,
                self.gamma,
                choice,
                mode,
                spawn,
            )
            largest = max(largest, change)
            self.settle(target, group)
        return largest

    def solve(
        self,
        tolerance: float,
        max_sweeps: int,
        *,
        choice: np.ndarray | None = None,
        spawn: np.ndarray | None = None,
    ) -> _Solution:
        """Gauss-Seidel sweeps until a Jacobi backup moves ``v`` by ``rho <= tolerance / 2``.

        Nature's optimum by default; with ``choice`` (the set spawned when cars come, per
        state) or ``spawn`` (a spawn distribution per state, :func:`_sweep`'s ``SPREAD``) the
        values of that nature instead (policy evaluation by the same iteration, Puterman
        1994, section 6.3.3): then ``||v - V|| <= rho / (1 - gamma)``.
        """
        values = np.zeros_like(self.r_pi)
        backed = np.empty_like(values)
        mode = BEST if choice is None and spawn is None else CHOSEN if spawn is None else SPREAD
        if choice is None:
            choice = np.zeros(len(values), dtype=np.int64)
        spawn = _NO_SPREAD if spawn is None else spawn
        sweeps = 0
        while True:
            change = self.sweep(values, values, choice, mode, spawn)
            sweeps += 1
            if change <= tolerance / 2 or sweeps >= max_sweeps:
                rho = self.sweep(values, backed, choice, mode, spawn)
                sweeps += 1
                if 2 * rho <= tolerance or sweeps >= max_sweeps:
                    return _Solution(choice, values, rho, sweeps)
                values, backed = backed, values


class BestResponseNature(Policy):
    """Nature's exact best response to ``driver``, a per-step nature (``best_response``).

    Computed when bound to a game (once per game and driver): nature's MDP against the
    driver's action probabilities, solved as the module docstring says. Without a
    ``driver`` it answers the driver it faces: every harness of the project that pairs
    it with a driver policy (``play``, rollouts, meta-games, tournaments, assessment,
    composition) tells it the driver through :meth:`face`, which gives a fresh response
    to that driver. The environments alone tell it nothing (their driver is the agent
    outside); there, and bound without a driver, it is refused in one line.

    Args:
        driver: the driver it answers, which wins over the one it faces: a
            :class:`~nature_game.policies.policy.DriverModel` (the expert, a
            :class:`~nature_game.policies.tabular.TabularPolicy`, a composite,
            :class:`~nature_game.policies.policy.RandomDriver`), a full-state
            table ``(S, 3)`` over the response's model, or a driver's name (``expert``,
            ``random``, a policy's ``.npz`` file, ``module:Name``).
        budget: the class: 1 for any legal spawn set at every step, ``p`` for cars with
            probability at most ``p`` a step.
        gamma: the discount of the value it minimises, in ``[0, 1)``.
        tolerance: how far from the optimum its value may be (``residual`` is at most this).
        max_states: refuse a model with more states
            (:class:`~nature_game.exact.model.ModelTooLargeError`).
        max_sweeps: stop after this many sweeps regardless (``residual`` says how far).
        seed: seeds the draw of whether cars come (``budget < 1``).

    Attributes (once bound):
        model: the exact model whose states it acts on.
        choice: the lane set (nature's action) it spawns when cars come, per state.
        values: ``V`` of the driver per state (unnormalised), from the iteration.
        residual: a bound on :attr:`value` minus the optimum, ``2 rho``.
        sweeps: the sweeps made.
    """

    agent = NATURE

    def __init__(
        self,
        driver: DriverSpec | str | None = None,
        *,
        budget: float = 1.0,
        gamma: float = 0.9,
        tolerance: float = DEFAULT_TOLERANCE,
        max_states: int = DEFAULT_MAX_STATES,
        max_sweeps: int = 10_000,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(seed=seed)
        self.driver = driver
        self.budget = _budget(budget)
        self.gamma = _gamma(gamma)
        self.tolerance = checks.positive("the best response's tolerance", tolerance)
        self.max_states = checks.positive_integer("max_states", max_states)
        self.max_sweeps = checks.positive_integer("max_sweeps", max_sweeps)
        self.model: ExactModel | None = None

    def face(self, driver: Policy) -> BestResponseNature:
        """A fresh best response to ``driver``, or this one when it was given its driver.

        :meth:`nature_game.policies.policy.Policy.face`: the response answers the driver
        it faces unless ``driver=`` was given, which wins. Each call gives a new response
        (same budget, discount, tolerance, limits and seed), solved when it is bound, so
        no pairing's solve serves another's.

        Raises:
            ParameterError: for a driver without known action probabilities (a learner's
                hidden state, an opaque policy: no ``probabilities(observation, info)``),
                naming it.
        """
        if self.driver is not None:
            return self
        if not isinstance(driver, DriverModel):
            raise ParameterError(
                f"the best_response nature cannot answer the driver {driver!r}: its action "
                "probabilities are not known (it has no probabilities(observation, info)); "
                "give the driver it answers as driver="
            )
        return BestResponseNature(
            driver,
            budget=self.budget,
            gamma=self.gamma,
            tolerance=self.tolerance,
            max_states=self.max_states,
            max_sweeps=self.max_sweeps,
            seed=self.seed,
        )

    def _bind(self, rules: Rules) -> None:
        solved = self.model is not None and self._solved_for[1] is self.driver
        if solved and self._solved_for[0] == rules:
            return
        if self.driver is None:
            raise ParameterError(
                "the best_response nature answers one driver: give it as driver= (a driver "
                "policy, or its name: expert, random, FILE.npz)"
            )
        model = build_model(rules, AnySpawnSet(rules), max_states=self.max_states)
        self._driver = _driver(self.driver)
        table = action_table(model, self._driver)
        solution = _NatureMDP(model, table, self.budget, self.gamma).solve(
            self.tolerance, self.max_sweeps
        )
        self.model, self._solved_for = model, (rules, self.driver)
        self.choice = solution.choice
        self.values = solution.values
        self.residual = 2 * solution.rho
        self.sweeps = solution.sweeps
        self.__dict__.pop("value", None)

    def _states(self, observation: np.ndarray) -> np.ndarray:
        if self.model is None:
            raise RuntimeError("bind the best_response nature to a game first")
        state = np.atleast_2d(np.asarray(observation, dtype=np.int64))
        return self.model.index(state[:, 0], state[:, 1], state[:, 2:])

    def act_batch(
        self, observation: dict[str, np.ndarray], info: dict[str, np.ndarray]
    ) -> np.ndarray:
        """Each game's spawn: its state's set with probability ``budget``, else no car."""
        aim = self.choice[self._states(observation["observation"])]
        return np.where(self.rng.random(len(aim)) < self.budget, aim, 0)

    def spawn_probabilities(self, observation: np.ndarray) -> np.ndarray:
        """``1 - budget`` on no car and ``budget`` on the state's set, ``(B, n_lane_sets)``.

        The :class:`~nature_game.policies.policy.SpawnModel` protocol, so the response
        is modelled, evaluated and put in meta-games like any stationary nature.
        """
        aim = self.choice[self._states(observation)]
        out = np.zeros((len(aim), self.model.rules.n_lane_sets))
        out[:, 0] = 1 - self.budget
        out[np.arange(len(aim)), aim] += self.budget
        return out

    @functools.cached_property
    def value(self) -> float:
        """The driver's exact normalised discounted value against this nature, from the start.

        Evaluated on the model of this nature (:func:`normalised_value`); the optimum
        is in ``[value - residual, value]``.
        """
        if self.model is None:
            raise RuntimeError("bind the best_response nature to a game first")
        model = build_model(self.model.rules, self, max_states=self.max_states)
        return normalised_value(model, self._driver, gamma=self.gamma)

    def __repr__(self) -> str:
        return (
            f"BestResponseNature(driver={self.driver!r}, budget={self.budget}, "
            f"gamma={self.gamma}, seed={self.seed!r})"
        )


def best_response_nature(
    rules: Rules,
    driver: DriverSpec | str,
    *,
    budget: float = 1.0,
    gamma: float = 0.9,
    tolerance: float = DEFAULT_TOLERANCE,
    max_states: int = DEFAULT_MAX_STATES,
    seed: SeedLike = None,
) -> BestResponseNature:
    """Nature's optimal per-step policy against ``driver``, bound to ``rules``.

    The arguments are :class:`BestResponseNature`'s. Its ``value`` is the driver's
    exact normalised discounted value against it, ``residual`` bounds how far that is
    above the optimum of the class.

    Raises:
        ParameterError: a game the exact model cannot build (terrain control), a driver
            without probabilities, a budget out of ``[0, 1]`` or ``gamma`` out of ``[0, 1)``.
        ModelTooLargeError: where the model has more than ``max_states`` states.
    """
    nature = BestResponseNature(
        driver,
        budget=budget,
        gamma=gamma,
        tolerance=tolerance,
        max_states=max_states,
        seed=seed,
    )
    return nature.bind(rules)


@dataclass(frozen=True)
class Exploitability:
    """How much nature's best response takes from a driver beyond the paper's nature.

    Attributes:
        budget: the class (and the reference's spawn probability ``p``).
        gamma: the discount.
        value_reference: the driver's normalised discounted value against the paper's
            ``mixture`` at ``p = budget``, exactly.
        value_best_response: the same against the best response in the class.
        exploitability: ``value_reference - value_best_response``, at least
            ``-residual`` (the mixture is in the class).
        residual: how far the best response's value may be above the optimum.
    """

    budget: float
    gamma: float
    value_reference: float
    value_best_response: float
    exploitability: float
    residual: float

    def as_dict(self) -> dict[str, Any]:
        """The fields by name (what ``nature-game exploit`` prints)."""
        return asdict(self)


def exploitability(
    rules: Rules, driver: DriverSpec | str, *, budget: float = 1.0, **options: Any
) -> Exploitability:
    """The driver's value against the paper's nature and against the best response.

    The reference is the ``mixture`` with ``p = budget`` (its components'
    probabilities), the response :func:`best_response_nature` in the class of
    ``budget``; both values are exact normalised discounted values from the start.
    ``options`` are :func:`best_response_nature`'s (``gamma``, ``tolerance``,
    ``max_states``), the discount and the state limit holding for the reference too.

    Raises:
        ParameterError: as :func:`best_response_nature`; and where the game allows fewer
            than the two cars the mixture spawns.
        ModelTooLargeError: where either model has more than ``max_states`` states.
    """
    driver = _driver(driver)
    response = best_response_nature(rules, driver, budget=budget, **options)
    reference_model = build_model(
        rules, "mixture", p=response.budget, max_states=response.max_states
    )
    reference = normalised_value(reference_model, driver, gamma=response.gamma)
    value = response.value
    return Exploitability(
        response.budget, response.gamma, reference, value, reference - value, response.residual
    )
