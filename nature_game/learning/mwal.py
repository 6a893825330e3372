"""MWAL, the paper's Algorithm 1.

Syed & Schapire, "A Game-Theoretic Approach to Apprenticeship Learning" (NIPS 2007).

Line for line, as Rosman & Ramamoorthy give it::

    beta <- (1 + sqrt(2 ln k / T))^-1
    W(1)(i) <- 1                                   for i = 1..k
    G(i, mu) <- ((1 - gamma)(mu(i) - mu_E(i)) + 2) / 4
    for t = 1..T:
        w(t)(i) <- W(t)(i) / sum_j W(t)(j)
        pi(t) <- a policy for the reward R(s) = w(t) . phi(s)      (the inner solver)
        mu(t) <- an estimate of mu(pi(t))
        W(t+1)(i) <- W(t)(i) beta^G(i, mu(t))
    return psi = {pi(t)}, each with probability 1/T

The weights are a learner of :mod:`agents` (by default ``mw``, the paper's
multiplicative weights) playing the reward's side: its payoff for feature ``i``
is the apprentice's shortfall ``-(1 - gamma)(mu(i) - mu_E(i))``, in ``[-2, 2]``,
so that ``mw``'s loss ``1 - g(i)`` is exactly ``G(i, mu)``. Where the apprentice
is ahead of the expert, that feature's weight shrinks, so the reward keeps
pointing at what the apprentice does worse. Any other learner plays instead
with ``learner=``.

``psi`` is a mixture of ``T`` policies: play one of them, drawn uniformly, for
a whole episode. Its feature expectations are the mean of the ``mu(t)``.
:attr:`MWALResult.policy` is the stationary policy with the same state-action
occupancy (Syed & Schapire, section 6: in each state, the policies' action
distributions averaged with weights their discounted state occupancies), which
composition needs, since it mixes primitives state by state. In a state that
none of the ``pi(t)`` visits, any action distribution gives the same feature
expectations; there it is the plain average of the ``pi(t)``, so that what the
solver learned for similar states carries over to new roads.

Each ``mu(t)`` and the occupancy behind :attr:`MWALResult.policy` are by default
estimated from ``games`` rollouts against ``nature``. Given an ``evaluator``
(an :class:`Evaluator`, such as :class:`nature_game.learning.exact_solver.ExactSolver`),
they are its values instead: exact, where the evaluator is.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pandas as pd
from numba import njit

from agents import Learner, learn_from
from agents import learner as make_learner
from nature_game.base.errors import ParameterError
from nature_game.game.features import FeatureExpectations, FeatureMap, feature_map, truncation_steps
from nature_game.game.rules import Rules
from nature_game.learning.mc_control import Solver
from nature_game.policies.feature_rollouts import discounted_rollout
from nature_game.policies.policy import Policy
from nature_game.policies.tabular import N_ACTIONS, StateSpace, TabularPolicy

__all__ = ["Evaluator", "MWALResult", "PolicyEvaluation", "game_matrix_entry", "mwal"]


@dataclass(frozen=True)
class PolicyEvaluation:
    """What MWAL needs to know of each iteration's policy.

    Attributes:
        mu: its discounted feature expectations, float ``(k,)``.
        occupancy: its discounted occupancy ``sum_t gamma^t Pr(o_t = o)`` of each
            driver observation ``o`` (:class:`~nature_game.policies.tabular.StateSpace`),
            float ``(n_states,)``; any positive multiple will do (MWAL mixes
            the policies by the ratios of their occupancies).
    """

    mu: np.ndarray
    occupancy: np.ndarray


class Evaluator(Protocol):
    """An evaluator of MWAL's policies in place of its rollouts (e.g. an exact one)."""

    def evaluate(self, policy: TabularPolicy) -> PolicyEvaluation:
        """``mu`` and the occupancy of ``policy`` (against the solver's nature)."""
        ...


def game_matrix_entry(mu: np.ndarray, mu_expert: np.ndarray, gamma: float) -> np.ndarray:
    """``G(i, mu) = ((1 - gamma)(mu(i) - mu_E(i)) + 2) / 4``, in [0, 1] for ``phi`` in [-1, 1]."""
    return ((1 - gamma) * (np.asarray(mu) - np.asarray(mu_expert)) + 2) / 4


@dataclass
class MWALResult:
    """What MWAL returns.

    Attributes:
        policy: the stationary policy equivalent to the mixture ``psi``.
        policies: ``pi(1) .. pi(T)`` when kept (``keep_policies=True``), else empty.
        mu: ``mu(t)`` of each iteration, float ``(T, k)``.
        mu_expert: ``mu_E``.
        weights: ``w(t)`` of each iteration, float ``(T, k)``.
        log: one row per iteration and feature (the module's tidy log).
    """

    policy: TabularPolicy
    policies: list[TabularPolicy]
    mu: np.ndarray
    mu_expert: FeatureExpectations
    weights: np.ndarray
    log: pd.DataFrame

    @property
    def mixture_mu(self) -> np.ndarray:
        """The feature expectations of ``psi``: the mean of the ``mu(t)``."""
        return self.mu.mean(axis=0)


def _estimate(
    policy: TabularPolicy,
    nature: Policy,
    rules: Rules,
    fmap: FeatureMap,
    space: StateSpace,
    gamma: float,
    games: int,
    steps: int,
    seed: np.random.SeedSequence,
) -> tuple[np.ndarray, np.ndarray]:
    """``mu`` and the discounted visit counts of ``policy``, from ``games`` rollouts.

    The occupancy of state ``s`` is ``sum_t gamma^t n_t(s)``, ``n_t(s)`` the games in ``s``
    at step ``t``, summed in step order (:func:`_add_visits`, step by step).
    """
    occupancy = np.zeros(space.n_states)
    counts = np.zeros(space.n_states, dtype=np.int64)  # a step's, zero between steps

    def visit(state: np.ndarray, discount: float) -> None:
        _add_visits(occupancy, counts, np.ascontiguousarray(state, dtype=np.int64), discount)

    totals = discounted_rollout(
        policy,
        nature,
        rules,
        fmap,
        gamma=gamma,
        games=games,
        steps=steps,
        seed=seed,
        on_state=visit,
    )
    return totals.mean(axis=0), occupancy


@njit("void(float64[::1], int64[::1], int64[::1], float64)", cache=True, nogil=True)
def _add_visits(occupancy, counts, state, discount):
    """``occupancy[s] += n(s) * discount`` for each state ``s`` the games are in.

    ``n(s)`` is the number of games in ``s`` (counted in ``counts``, which is zero again
    after). One addition per state and step, in step order: the sums of ``np.bincount``
    of the step's counts weighted by the discount, step after step.

    Raises:
        IndexError: for a state outside the space.
    """
    for game in range(state.size):
        if state[game] < 0 or state[game] >= counts.size:
            raise IndexError("a state outside the space")
        counts[state[game]] += 1
    for game in range(state.size):
        s = state[game]
        if counts[s]:
            occupancy[s] += counts[s] * discount
            counts[s] = 0


def mwal(
    solver: Solver,
    expert: FeatureExpectations,
    rules: Rules,
    nature: Policy,
    features: str | FeatureMap,
    *,
    iterations: int,
    gamma: float,
    games: int = 1024,
    seed: np.random.SeedSequence,
    learner: str | Learner = "mw",
    keep_policies: bool = False,
    on_iteration: Callable[[int], None] | None = None,
    evaluator: Evaluator | None = None,
) -> MWALResult:
    """Run Algorithm 1 for ``iterations`` (``T``) rounds.

    Args:
        solver: the inner solver (e.g. :class:`~nature_game.learning.mc_control.MonteCarloControl`).
        expert: ``mu_E``, the expert's feature expectations.
        rules: the game (for estimating each ``mu(t)``).
        nature: nature's policy while estimating ``mu(t)``.
        features: the feature map (as the solver's).
        iterations: ``T``.
        gamma: the discount (as the solver's and the expert's).
        games: rollouts per estimate of ``mu(t)`` (not used with an ``evaluator``).
        seed: seeds the estimates (and the learner).
        learner: the reward weights' learner, a name or a learner; ``"mw"`` is
            the paper's, with ``beta`` from ``k`` and ``T``.
        keep_policies: keep every ``pi(t)`` (they take memory) as well as the stationary one.
        on_iteration: called with ``t`` after each iteration (for progress bars).
        evaluator: gives each ``mu(t)`` and occupancy instead of the rollouts
            (:class:`Evaluator`; e.g. the exact
            :class:`~nature_game.learning.exact_solver.ExactSolver`). ``nature`` and
            ``games`` are then unused; the seeds are drawn as without it.
    """
    fmap = feature_map(features)
    names = fmap.names(rules.lanes)
    k = len(names)
    if tuple(expert.names) != names:
        raise ParameterError(f"the expert's features {expert.names} are not the solver's {names}")
    if not math.isclose(expert.gamma, gamma):
        raise ParameterError(f"the expert's mu was discounted with {expert.gamma}, not {gamma}")
    if iterations < 1:
        raise ParameterError(f"MWAL needs at least one iteration, not {iterations}")
    estimate_seeds = seed.spawn(iterations)
    player = make_learner(learner, rounds=iterations) if learner == "mw" else make_learner(learner)
    player.reset(k, payoff_range=(-2.0, 2.0), seed=seed.spawn(1)[0])  # mw: W(1)(i) = 1
    space = StateSpace.of(rules)
    action_mass = np.zeros((space.n_states, N_ACTIONS))
    state_mass = np.zeros(space.n_states)
    average = np.zeros((space.n_states, N_ACTIONS))
    scratch = np.empty((space.n_states, N_ACTIONS))  # the terms below, without fresh pages
    steps = truncation_steps(gamma)
    mus, weights, kept, rows = [], [], [], []
    for t, estimate_seed in enumerate(estimate_seeds, start=1):
        w = player.strategy()
        policy = solver.solve(w)
        if evaluator is not None:
            evaluation = evaluator.evaluate(policy)
            mu = np.asarray(evaluation.mu, dtype=np.float64)
            occupancy = np.asarray(evaluation.occupancy, dtype=np.float64)
            if mu.shape != (k,) or occupancy.shape != (space.n_states,):
                raise ParameterError(
                    f"the evaluator gave mu {mu.shape} and occupancy {occupancy.shape}, not "
                    f"({k},) and ({space.n_states},)"
                )
        else:
            mu, occupancy = _estimate(
                policy, nature, rules, fmap, space, gamma, games, steps, estimate_seed
            )
        game = game_matrix_entry(mu, expert.mean, gamma)
        # the apprentice's shortfall; for mw, W(t+1)(i) = W(t)(i) * beta ** G(i, mu(t))
        learn_from(player, -(1 - gamma) * (mu - expert.mean))
        action_mass += np.multiply(occupancy[:, None], policy.table, out=scratch)
        state_mass += occupancy
        average += np.divide(policy.table, iterations, out=scratch)
        mus.append(mu)
        weights.append(w)
        if keep_policies:
            kept.append(policy)
        value = float(w @ game)
        for i, name in enumerate(names):
            rows.append((t, name, w[i], mu[i], expert.mean[i], game[i], value))
        if on_iteration is not None:
            on_iteration(t)
    seen = state_mass > 0
    table = average
    table[seen] = action_mass[seen] / state_mass[seen, None]
    table /= table.sum(axis=1, keepdims=True)
    log = pd.DataFrame(
        rows, columns=["iteration", "feature", "weight", "mu", "mu_expert", "game", "value"]
    )
    return MWALResult(
        TabularPolicy(table, space), kept, np.array(mus), expert, np.array(weights), log
    )
