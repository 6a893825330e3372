"""The inner solver of MWAL: on-policy first-visit Monte Carlo control, batched.

Rosman & Ramamoorthy find each MWAL iteration's policy "using an on-policy
Monte Carlo control algorithm" (section II.A). This is Sutton & Barto's
*on-policy first-visit MC control (for epsilon-soft policies)* (Reinforcement
Learning: An Introduction, 2nd ed., section 5.4), with its episodes played
``games`` at a time on the batched engine:

1. play ``games`` episodes with the current epsilon-soft policy;
2. for the first visit of each state-action pair in each episode, take the
   discounted return that follows it, and average it into ``Q(s, a)``;
3. make the policy epsilon-greedy in ``Q`` (uniform where a state was never
   seen); repeat for ``sweeps`` rounds.

The road repeats and episodes never end, so each episode is played for
``credit + tail`` steps: returns are credited to the first ``credit`` steps
only, and the ``tail`` steps after them bring the discounted rest of every
return below 1% of its largest value.

Rewards are ``w . phi(s)`` for a feature map ``phi``. The solver keeps the
returns of every feature apart, so that ``Q_w = (sum of feature returns) . w / n``
for any ``w``: a solve for new weights starts from what earlier solves saw
(``warm`` start), their statistics scaled by ``carry`` so that the current
policy's own returns soon dominate.

Any object with a ``solve(weights) -> TabularPolicy`` method is a
:class:`Solver` and plugs into MWAL in place of this one.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numba import njit

from nature_game.base.errors import ParameterError
from nature_game.game.features import FeatureMap, check_lane, feature, feature_map
from nature_game.game.rules import Rules
from nature_game.policies.episodes import Episodes
from nature_game.policies.policy import NATURE, Policy
from nature_game.policies.tabular import N_ACTIONS, StateSpace, TabularPolicy

__all__ = ["MonteCarloControl", "Solver", "reward_weights"]


class Solver(Protocol):
    """What MWAL needs of its inner solver: a good policy for the reward ``w . phi``."""

    def solve(self, weights: np.ndarray) -> TabularPolicy:
        """A policy (near-)optimal for the reward ``weights . phi(s)``."""
        ...


def reward_weights(weights: np.ndarray, n_features: int) -> np.ndarray:
    """A solver's reward ``weights`` as float ``(n_features,)``; another shape is refused."""
    weights = np.asarray(weights, dtype=np.float64)
    if weights.shape != (n_features,):
        raise ParameterError(f"need {n_features} reward weights, got shape {weights.shape}")
    return weights


class _Aggregation:
    """Observations grouped by near traffic: distances above ``resolution`` are one class.

    The learner estimates ``Q`` per group (state aggregation, Sutton & Barto section
    9.3) and the policy it returns repeats each group's row for every observation in it.
    """

    def __init__(self, space: StateSpace, resolution: int) -> None:
        self.space = space
        self.classes = min(resolution, space.horizon) + 1
        self.n_groups = space.lanes * space.region_length * self.classes**space.lanes
        self._cap = self.classes  # a distance above resolution (or no car) is the last class
        self._strides = np.concatenate(
            (
                [space.region_length * self.classes**space.lanes, self.classes**space.lanes],
                self.classes ** np.arange(space.lanes, dtype=np.int64),
            )
        )
        self._of_state: np.ndarray | None = None
        offset = int(self._strides[2:].sum())
        self._kernel_index = (self._strides, offset, self._cap, space.region_length)

    def _group(self, observation: np.ndarray) -> np.ndarray:
        grouped = np.asarray(observation, dtype=np.int64).copy()
        np.minimum(grouped[:, 2:], self._cap, out=grouped[:, 2:])
        grouped[:, 2:] -= 1
        return grouped @ self._strides

    @property
    def of_state(self) -> np.ndarray:
        """The group of every observation, by its state index (computed once)."""
        if self._of_state is None:
            self._of_state = self._group(self.space.observation(np.arange(self.space.n_states)))
        return self._of_state

    def index(self, observation: np.ndarray) -> np.ndarray:
        """The group of each observation, int ``(B,)``."""
        return self.of_state.take(self.space.index(observation))

    # what a tabular policy over the groups needs of them (see TabularPolicy's ``space``)
    @property
    def n_states(self) -> int:
        """The groups count as the states of a policy over them."""
        return self.n_groups

    def check(self, rules: Rules, what: str = "this policy") -> None:
        """Refuse a game of another state space (:meth:`StateSpace.check`)."""
        self.space.check(rules, what)

    def kernel_index(self) -> tuple[np.ndarray, int, int, int]:
        """:meth:`index` as :func:`nature_game.game.kernels.step_tabular` computes it.

        As :meth:`StateSpace.kernel_index`, with the distances capped at the last class.
        """
        return self._kernel_index

    def expand(self, table: np.ndarray) -> np.ndarray:
        """A table over the groups as one over every observation."""
        return table.take(self.of_state, axis=0)


class MonteCarloControl:
    """On-policy first-visit MC control with epsilon-soft policies (see the module docstring).

    Args:
        rules: the game to learn in.
        nature: nature's policy during learning.
        features: the feature map of the reward ``w . phi``.
        gamma: the discount.
        epsilon: the policies' exploration, kept in the result (epsilon-soft).
        games: episodes played at once per sweep.
        credit: the steps of each episode whose returns are credited.
        sweeps: rounds of play and improvement in the first solve.
        warm_sweeps: rounds in each later solve (warm-started).
        carry: the weight kept on earlier solves' statistics, in ``[0, 1]``.
        resolution: car distances up to this are told apart when learning;
            farther cars (and no car) are one class. ``H`` learns on the full
            observation.
        seed: the master seed.
    """

    def __init__(
        self,
        rules: Rules,
        nature: Policy,
        features: str | FeatureMap = "lanes",
        *,
        gamma: float = 0.9,
        epsilon: float = 0.1,
        games: int = 2048,
        credit: int = 20,
        sweeps: int = 8,
        warm_sweeps: int = 3,
        carry: float = 0.5,
        resolution: int = 2,
        seed: int | np.random.SeedSequence = 0,
    ) -> None:
        if nature.agent != NATURE:
            raise ParameterError(f"{nature!r} is not a nature policy")
        if not 0 <= gamma < 1:
            raise ParameterError(f"gamma must be in [0, 1), not {gamma}")
        if not 0 <= epsilon <= 1:
            raise ParameterError(f"epsilon must be in [0, 1], not {epsilon}")
        if not 0 <= carry <= 1:
            raise ParameterError(f"carry must be in [0, 1], not {carry}")
        for name, value in (("games", games), ("credit", credit), ("sweeps", sweeps)):
            if value < 1:
                raise ParameterError(f"{name} must be at least 1, not {value}")
        self.rules = rules
        self.nature = nature.bind(rules)
        self.features = feature_map(features)
        self.gamma, self.epsilon = float(gamma), float(epsilon)
        self.games, self.credit = int(games), int(credit)
        self.sweeps, self.warm_sweeps, self.carry = int(sweeps), int(warm_sweeps), float(carry)
        self.tail = 0 if gamma == 0 else math.ceil(math.log(0.01) / math.log(gamma))
        if resolution < 1:
            raise ParameterError(f"resolution must be at least 1, not {resolution}")
        self.space = StateSpace.of(rules)
        self.groups = _Aggregation(self.space, resolution)
        self.n_features = len(self.features.names(rules.lanes))
        n_pairs = self.groups.n_groups * N_ACTIONS
        self.return_sums_ = np.zeros((n_pairs, self.n_features))
        self.visits_ = np.zeros(n_pairs)
        self.solves_ = 0
        self._buffers: tuple[np.ndarray, ...] | None = None  # a sweep's pairs and states
        self._seeds = (
            seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        )

    def policy(self, weights: np.ndarray) -> TabularPolicy:
        """The epsilon-soft policy greedy in ``Q_w`` from the statistics so far."""
        return TabularPolicy(self.groups.expand(self._group_table(weights)), self.space)

    def _group_table(self, weights: np.ndarray) -> np.ndarray:
        """:meth:`policy`'s action probabilities per group, float ``(n_groups, 3)``."""
        weights = reward_weights(weights, self.n_features)
        seen = self.visits_ > 0
        q = np.where(
            seen, (self.return_sums_ @ weights) / np.maximum(self.visits_, 1e-300), -np.inf
        )
        q = q.reshape(-1, N_ACTIONS)
        known = seen.reshape(-1, N_ACTIONS).any(axis=1)
        # an action never tried in a state that was seen: as good as the state's best
        q = np.where(np.isneginf(q), np.max(q, axis=1, keepdims=True), q)
        q[~known] = 0.0
        best = q == q.max(axis=1, keepdims=True)
        table = (1 - self.epsilon) * best / best.sum(
            axis=1, keepdims=True
        ) + self.epsilon / N_ACTIONS
        table[~known] = 1 / N_ACTIONS
        return table

    def solve(self, weights: np.ndarray) -> TabularPolicy:
        """An epsilon-soft policy for the reward ``weights . phi`` (Sutton & Barto, section 5.4)."""
        weights = reward_weights(weights, self.n_features)
        if self.solves_:
            self.return_sums_ *= self.carry
            self.visits_ *= self.carry
        sweeps = self.sweeps if self.solves_ == 0 else self.warm_sweeps
        for seed in self._seeds.spawn(sweeps):
            # played on the groups' table: the same rows as the policy's, 32 times fewer
            self._sweep(TabularPolicy(self._group_table(weights), self.groups), seed)
        self.solves_ += 1
        return self.policy(weights)

    def _sweep(self, policy: TabularPolicy, seed: np.random.SeedSequence) -> None:
        """Play one round of episodes with ``policy`` and average their first-visit returns.

        ``policy`` is over the groups: its states are the pairs' groups.
        """
        rules, games = self.rules, self.games
        steps = self.credit + self.tail
        episodes = Episodes(rules, self.nature, policy, games=games, seed=seed)
        if self._buffers is None:  # made once: fresh pages cost more than the writes
            self._buffers = (
                np.empty((games, self.credit), dtype=np.int64),
                np.empty((steps, games), dtype=np.int64),
                np.empty((steps, games), dtype=bool),
                np.empty((steps, games), dtype=bool),
            )
        pairs, lane, paved, collision = self._buffers  # every entry is written before it is read
        for t, step in enumerate(episodes.play_states(steps)):
            if t < self.credit:
                pairs[:, t] = step.state * N_ACTIONS + step.action  # the state is the group
            lane[t], paved[t], collision[t] = step.lane, step.paved, step.collision
        counts = np.zeros(self.visits_.size, dtype=np.int64)
        sums = np.zeros_like(self.return_sums_)
        states = (lane, paved, collision, *self.features.kernel_arguments(rules.lanes))
        _first_visit_returns(pairs, *states, self.gamma, counts, sums)
        self.visits_ += counts
        self.return_sums_ += sums


#: Episodes whose returns :func:`_first_visit_returns` computes side by side.
_GAMES = 64


@njit(
    "void(int64[:, ::1], int64[:, ::1], boolean[:, ::1], boolean[:, ::1], int64, boolean, boolean,"
    " float64, int64[::1], float64[:, ::1])",
    cache=True,
)
def _first_visit_returns(
    pairs, lane, paved, collision, lanes, with_lanes, with_paved, gamma, counts, sums
) -> None:
    """Each episode's first visits of its pairs, counted, and their returns summed.

    ``phi`` of step ``t`` of episode ``game`` is that of its state ``lane[t, game]``,
    ``paved[t, game]``, ``collision[t, game]`` (:func:`~nature_game.game.features.feature`,
    with ``lanes``, ``with_lanes``, ``with_paved`` of the feature map's
    :meth:`~nature_game.game.features.FeatureMap.kernel_arguments`). The discounted return of
    every feature from each credited step on (``credit = pairs.shape[1]`` steps, then the
    rest of the steps as the tail) is computed from the last step back as
    ``phi[t] + gamma * return``; then, episode by episode in time order, each pair's
    first visit adds 1 to ``counts[pair]`` and its returns to ``sums[pair]``. So every
    pair's sum adds the episodes' returns in episode order: the same floating-point sums
    as ``np.bincount`` of the first visits, in the order of ``np.unique`` of (episode,
    pair). The returns of :data:`_GAMES` episodes are computed side by side (their
    loop vectorises); the sums still go episode by episode.

    Raises:
        IndexError: for a lane outside the road.
    """
    games, credit = pairs.shape
    steps = lane.shape[0]
    features = sums.shape[1]
    for t in range(steps):
        for game in range(games):
            check_lane(lane[t, game], lanes)
    seen = np.full(counts.size, -1, dtype=np.int64)
    returns = np.empty((features, _GAMES))
    credited = np.empty((credit, features, _GAMES))
    for start in range(0, games, _GAMES):
        n = min(_GAMES, games - start)
        returns[:] = 0.0
        for t in range(steps - 1, -1, -1):
            for k in range(features):
                for i in range(n):
                    g = start + i
                    phi = feature(
                        k, lane[t, g], paved[t, g], collision[t, g], lanes, with_lanes, with_paved
                    )
                    returns[k, i] = phi + gamma * returns[k, i]
            if t < credit:
                credited[t] = returns
        for i in range(n):
            game = start + i
            for t in range(credit):
                pair = pairs[game, t]
                if seen[pair] != game:
                    seen[pair] = game
                    counts[pair] += 1
                    for k in range(features):
                        sums[pair, k] += credited[t, k, i]
