r"""An exact inner solver for MWAL: value iteration on the exact model (issue 6).

MWAL (:mod:`nature_game.learning.mwal`, the paper's Algorithm 1) needs, at every
iteration, a policy that is (near) optimal for the reward ``w(t) . phi``, and the
feature expectations ``mu`` of that policy. The paper finds the policy by
on-policy Monte Carlo control (:class:`~nature_game.learning.mc_control.MonteCarloControl`)
and estimates ``mu`` by rollouts; Syed & Schapire's own MWAL code solves the
MDP by value iteration. Against a stationary nature the game *is* a finite MDP
(:mod:`nature_game.exact`), so :class:`ExactSolver` does the latter:

* it builds the model once for ``(rules, nature)``;
* :meth:`ExactSolver.solve` runs value iteration for the reward ``w . phi`` of
  each step (:meth:`~nature_game.exact.ExactModel.feature_reward`), warm-started
  from the previous solve's values, and returns the policy as a
  :class:`~nature_game.policies.tabular.TabularPolicy` over the driver's observations;
* :meth:`ExactSolver.evaluate` gives a policy's exact ``mu`` and its discounted
  state occupancy (what MWAL otherwise estimates from ``games`` rollouts), for
  :func:`~nature_game.learning.mwal.mwal`'s ``evaluator=``.

**Epsilon-softness.** MC control returns epsilon-soft policies: it converges to
the best policy among those that take a uniformly random action with
probability ``epsilon`` (Sutton & Barto, *Reinforcement Learning*, 2nd ed.,
section 5.4). With ``epsilon > 0`` the exact solver solves *that* problem
exactly: value iteration with the epsilon-soft backup

    V(s) <- (1 - epsilon) max_a Q(s, a) + epsilon mean_a Q(s, a),
    Q(s, a) = w . phi(s, a) + gamma sum_s' P[a](s, s') V(s'),

the Bellman optimality equation of the MDP in which the environment replaces
the chosen action by a random one with probability ``epsilon`` (the argument of
Sutton & Barto's section 5.4); its greedy policy, made epsilon-soft, is the
optimal epsilon-soft policy. With ``epsilon = 0`` it is plain value iteration
and the policy is greedy. The pipeline passes its ``epsilon`` (0.1, as MC
control's), so the two solvers aim at the same policy class and their primitives
are comparable; the expert (:class:`~nature_game.policies.expert.Expert`, ``epsilon`` 0.1)
belongs to that class too, so MWAL's guarantee (Syed & Schapire 2007, Theorem 2)
still holds against it.

Iteration stops when a sweep changes ``V`` by less than
``tolerance (1 - gamma) / (2 gamma)``: the policy is then ``tolerance``-optimal
in its class (Puterman 1994, Theorem 6.3.1), from any starting values, so the
warm start changes the work, not the guarantee.

**Observation policies.** The driver observes ``row mod region_length``, not the
row. On a road of one region (every basis road ``R1`` .. ``R8``;
:attr:`~nature_game.exact.ExactModel.observation_is_state`) the observation is
the state, and the policy returned is exactly the optimal one. On a road of
several regions the full-state policy is projected by
:func:`~nature_game.exact.observation_policy`, each observation mixing the
states behind it by the policy's own discounted occupancy from the start (the
plain mean where none is reached): that policy is **not** optimal in general
(the best observation policy is a memoryless POMDP problem, which is not
solved here), and :attr:`ExactSolver.optimal` is ``False``.

Example:
    >>> import numpy as np, scenarios
    >>> from nature_game import Rules
    >>> solver = ExactSolver(Rules(scenarios.get("R1"), horizon=2), "random_lane")
    >>> policy = solver.solve(np.full(6, 1 / 6))
    >>> result = solver.evaluate(policy)
    >>> result.mu.shape, solver.optimal
    ((6,), True)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from nature_game import exact
from nature_game.base.errors import ParameterError
from nature_game.game.features import FeatureExpectations, FeatureMap, feature_map, truncation_steps
from nature_game.game.rules import Rules
from nature_game.learning.mc_control import reward_weights
from nature_game.learning.mwal import PolicyEvaluation
from nature_game.policies.policy import Policy
from nature_game.policies.tabular import N_ACTIONS, StateSpace, TabularPolicy

__all__ = ["SOLVERS", "ExactSolver"]

#: MWAL's inner solvers by name: Monte Carlo control (the paper's) and value iteration.
SOLVERS = ("mc", "exact")


class ExactSolver:
    """MWAL's inner solver by value iteration on the exact model (see the module docstring).

    Satisfies :class:`~nature_game.learning.mc_control.Solver` (``solve(weights) ->
    TabularPolicy``) and :class:`~nature_game.learning.mwal.Evaluator` (``evaluate(policy)``).

    Args:
        rules: the game (terrain control off).
        nature: nature, as :func:`~nature_game.exact.build_model` takes it (a
            built-in strategy's name, a :class:`~nature_game.policies.nature.Nature`, or a
            nature policy with ``spawn_probabilities``).
        features: the feature map of the reward ``w . phi``.
        gamma: the discount, in ``[0, 1)``.
        epsilon: the returned policies' exploration: ``0`` for greedy policies,
            else the optimal epsilon-soft policy (as MC control aims at).
        tolerance: how far from optimal (in discounted reward ``w . phi``) a
            solve's policy may be.
        p: the spawn probability of a strategy given by name.
        max_states: refuse larger models (:class:`~nature_game.exact.ModelTooLargeError`).
        model: an already built model of ``(rules, nature)`` to use instead.

    Raises:
        ParameterError: when the model cannot be built (terrain control, a
            nature without probabilities, too many states): the model's own error.

    Attributes:
        model: the exact model.
        optimal: whether the returned policies are optimal (a road of one region).
        sweeps_: the value-iteration sweeps of each solve so far.
    """

    def __init__(
        self,
        rules: Rules,
        nature: str | Policy | Any = "mixture",
        features: str | FeatureMap = "lanes",
        *,
        gamma: float = 0.9,
        epsilon: float = 0.0,
        tolerance: float = 1e-6,
        p: float = 0.5,
        max_states: int = exact.DEFAULT_MAX_STATES,
        model: exact.ExactModel | None = None,
    ) -> None:
        if not 0 <= gamma < 1:
            raise ParameterError(f"gamma must be in [0, 1), not {gamma}")
        if not 0 <= epsilon <= 1:
            raise ParameterError(f"epsilon must be in [0, 1], not {epsilon}")
        if not tolerance > 0:
            raise ParameterError(f"the tolerance must be positive, not {tolerance}")
        self.model = (
            model
            if model is not None
            else exact.build_model(rules, nature, p=p, max_states=max_states)
        )
        if self.model.rules != rules:
            raise ParameterError("the model given is of another game")
        self.rules = rules
        self.features = feature_map(features)
        self.gamma, self.epsilon, self.tolerance = float(gamma), float(epsilon), float(tolerance)
        self.phi = self.model.features(self.features)  # (S, 3, k)
        self.n_features = self.phi.shape[2]
        self.steps = truncation_steps(self.gamma)
        self.space = StateSpace.of(rules)
        self._observation = self.space.index(self.model.observations())
        # P[0]; P[1]; P[2] stacked: one product per sweep gives every action's expectation
        self._stacked = sp.vstack(self.model.transitions, format="csr")
        self._values = np.zeros(self.model.n_states)
        self.sweeps_: list[int] = []

    @property
    def optimal(self) -> bool:
        """Whether :meth:`solve`'s policies are optimal in their class: one region."""
        return self.model.observation_is_state

    # -- solving ----------------------------------------------------------------------

    def _q(self, reward_t: np.ndarray, values: np.ndarray) -> np.ndarray:
        """``Q(s, a)`` as ``(3, S)``: the reward plus the discounted expected next value."""
        n = self.model.n_states
        return reward_t + self.gamma * (self._stacked @ values).reshape(N_ACTIONS, n)

    def _backup(self, q: np.ndarray) -> np.ndarray:
        best = q.max(axis=0)
        if self.epsilon == 0:
            return best
        return (1 - self.epsilon) * best + self.epsilon * q.mean(axis=0)

    def q_values(self, weights: np.ndarray, *, max_sweeps: int = 100_000) -> np.ndarray:
        """``Q`` of the reward ``weights . phi`` for the solver's policy class, ``(S, 3)``.

        Value iteration from the previous solve's values (Puterman 1994, section
        6.3.2, with the epsilon-soft backup of the module docstring), until a
        sweep changes ``V`` by less than ``tolerance (1 - gamma) / (2 gamma)``.
        """
        weights = reward_weights(weights, self.n_features)
        reward_t = np.ascontiguousarray((self.phi @ weights).T)  # (3, S)
        threshold = (
            self.tolerance * (1 - self.gamma) / (2 * self.gamma) if self.gamma > 0 else np.inf
        )
        values = self._values
        sweeps = 0
        while sweeps < max_sweeps:
            sweeps += 1
            new = self._backup(self._q(reward_t, values))
            change = np.max(np.abs(new - values))
            values = new
            if change < threshold:
                break
        self._values = values
        self.sweeps_.append(sweeps)
        return self._q(reward_t, values).T

    def table(self, weights: np.ndarray) -> np.ndarray:
        """The solver's policy for ``weights`` on the model's full state, ``(S, 3)``.

        Greedy in :meth:`q_values` (ties to the lowest action), made epsilon-soft.
        """
        q = self.q_values(weights)
        table = np.full(q.shape, self.epsilon / N_ACTIONS)
        table[np.arange(len(q)), q.argmax(axis=1)] += 1 - self.epsilon
        return table

    def observation_policy(self, table: np.ndarray) -> TabularPolicy:
        """A full-state table as a driver policy over observations (see the module docstring)."""
        if self.optimal:
            policy = exact.observation_policy(self.model, table)
        else:
            occupancy = self._propagate(table)[1]
            weighted = exact.observation_policy(self.model, table, occupancy)
            plain = exact.observation_policy(self.model, table)
            reached = np.bincount(
                self._observation, weights=occupancy, minlength=self.space.n_states
            )
            out = np.where((reached > 0)[:, None], weighted.table, plain.table)
            policy = TabularPolicy(out, self.space)
        policy.metadata.update(
            {
                "source": "nature_game.learning.exact_solver",
                "solver": "exact",
                "epsilon": self.epsilon,
                "optimal": bool(self.optimal),
            }
        )
        return policy

    def solve(self, weights: np.ndarray) -> TabularPolicy:
        """The policy for the reward ``weights . phi``: optimal on a road of one region."""
        return self.observation_policy(self.table(weights))

    # -- evaluating ---------------------------------------------------------------------

    def _propagate(self, table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``mu`` and the discounted occupancy of the states acted in, over ``steps`` steps.

        The computation of :func:`nature_game.exact.feature_expectations` (and of
        :func:`~nature_game.exact.evaluate`'s occupancy), in one propagation.
        """
        model = self.model
        backward = exact.policy_matrix(model, table).T.tocsr()
        phi_pi = np.einsum("sa,sak->sk", table, self.phi)
        x = model.start()
        mu = exact.start_features(model, self.features, x)
        occupancy = np.zeros(model.n_states)
        discount = 1.0
        for _ in range(self.steps):
            occupancy += discount * x
            discount *= self.gamma
            x = backward @ x
        # sum_{t < n} gamma^{t+1} E[phi(step t)] = gamma (occupancy . phi_pi): one product
        return mu + self.gamma * (occupancy @ phi_pi), occupancy

    def evaluate(self, policy: Policy | TabularPolicy | np.ndarray) -> PolicyEvaluation:
        """A policy's exact ``mu`` and its discounted occupancy of the driver's observations.

        ``mu = E[phi(s_0)] + sum_{t=1}^{n} gamma^t E[phi(s_t)]`` over ``n =
        truncation_steps(gamma)`` steps, as :func:`nature_game.exact.feature_expectations`
        (and MWAL's rollouts) compute it; the occupancy is
        ``sum_{t < n} gamma^t Pr(o_t = o)`` per observation ``o`` of
        :class:`~nature_game.policies.tabular.StateSpace`, the expectation of what MWAL's
        rollouts count (per game).
        """
        mu, occupancy = self._propagate(exact.action_table(self.model, policy))
        observed = np.bincount(self._observation, weights=occupancy, minlength=self.space.n_states)
        return PolicyEvaluation(mu, observed)

    def feature_expectations(
        self, policy: Policy | TabularPolicy | np.ndarray
    ) -> FeatureExpectations:
        """:meth:`evaluate`'s ``mu`` as ``FeatureExpectations`` (``se`` 0, ``games`` 0)."""
        mu = self.evaluate(policy).mu
        names = self.features.names(self.rules.lanes)
        return FeatureExpectations(names, mu, np.zeros_like(mu), 0, self.gamma)

    def value(self, policy: Policy | TabularPolicy | np.ndarray, weights: np.ndarray) -> float:
        """``w . mu(policy)``: the policy's discounted reward ``w . phi`` from the start."""
        return float(reward_weights(weights, self.n_features) @ self.evaluate(policy).mu)
