"""The expert driver: documented if-then rules with random effects (docs/game.md).

Rosman & Ramamoorthy's expert "navigates the road using a set of if-then rules
with some additional random effects" (section III.A). Ours, in every game and
at every step:

1. with probability ``epsilon`` (default 0.1) it takes a uniformly random
   action;
2. otherwise it scores its three actions by where each would take it, lane
   ``l'`` of the next row ``r' = r + 1``, and takes the best, comparing in
   this order:

   a. **dodge**: an action into a lane whose car is at distance 1 (about to
      hit) is the worst;
   b. **stay on the road**: an action into an unpaved cell of the next row
      comes next;
   c. **keep clear**: then an action into a lane whose car is at distance 2
      (it would have to dodge next step);
   d. **steer**: then the distance from ``l'`` to the nearest paved lane of
      the row after, ``r' + 1`` (the road's shape ahead);
   e. **keep still**: on a tie, staying beats moving, and a tie between left
      and right is broken at random.

So it dodges a car that is about to hit it, preferring a free, paved lane,
and otherwise steers toward the paved lanes ahead. It is the only driver that
sees the terrain: it reads the road, and its own row from the driver's
``info["row"]`` (which the environment and the engine give), while learned
primitives see only their observation.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from nature_game.base import checks
from nature_game.base.errors import ParameterError
from nature_game.game.rules import Rules
from nature_game.policies.policy import DRIVER, Policy, SeedLike

__all__ = ["Expert"]

# The weights of the comparisons a-e: each outweighs everything after it.
_HIT, _UNPAVED, _CLOSE, _STEER, _MOVE = 10_000, 1_000, 100, 10, 1
_MOVES = np.array([-1, 0, 1])


class Expert(Policy):
    """The expert's if-then rules (see the module docstring).

    Args:
        epsilon: the probability of a uniformly random action.
        seed: seeds the policy's generator.
    """

    agent = DRIVER

    def __init__(self, *, epsilon: float = 0.1, seed: SeedLike = None) -> None:
        super().__init__(seed=seed)
        self.epsilon = checks.probability("epsilon", epsilon)

    def _bind(self, rules: Rules) -> None:
        road = rules.road
        lanes = np.arange(road.lanes)
        # steer[r, l]: distance from lane l to the nearest paved lane of row r (W if none)
        gaps = np.abs(lanes[None, :, None] - lanes[None, None, :])  # (1, l, j)
        far = np.where(road.paved[:, None, :], gaps, road.lanes)  # (rows, l, j)
        self._steer = far.min(axis=2)
        self._paved = road.paved
        self._length = road.length

    def _scores(
        self, observation: np.ndarray, info: Mapping[str, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Comparisons a-d of each game's three actions, int ``(B, 3)``, and which ones move."""
        if "row" not in info:
            raise ParameterError(
                "the expert sees the terrain: give it the driver's info, with the row "
                "(env.last() and engine.driver_info() have it)"
            )
        observation = np.asarray(observation)
        lane = observation[:, 0]
        distance = observation[:, 2:]
        row = np.asarray(info["row"], dtype=np.int64)
        target = np.clip(lane[:, None] + _MOVES[None, :], 0, self.rules.lanes - 1)  # (B, 3)
        next_row = (row + 1) % self._length
        after = (row + 2) % self._length
        ahead = np.take_along_axis(distance, target, axis=1)
        base = (
            _HIT * (ahead == 1)
            + _UNPAVED * ~self._paved[next_row[:, None], target]
            + _CLOSE * (ahead == 2)
            + _STEER * self._steer[after[:, None], target]
        )
        return base, target != lane[:, None]

    def act_batch(self, observation: np.ndarray, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """The expert's action in each game (it needs ``info["row"]``)."""
        base, moves = self._scores(observation, info)
        games = len(base)
        score = base + (_MOVE + 0.5 * self.rng.random((games, 3))) * moves
        best = score.argmin(axis=1)
        explore = self.rng.random(games) < self.epsilon
        random_action = self.rng.integers(0, 3, size=games)
        return np.where(explore, random_action, best)

    def probabilities(self, observation: np.ndarray, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """The distribution of :meth:`act_batch`'s action in each game, float ``(B, 3)``.

        The :class:`~nature_game.policies.policy.DriverModel` protocol, for exact models
        (:mod:`nature_game.exact`, which passes the row in ``info``).
        With ``epsilon``, uniform; otherwise the action of the best comparisons a-d, and
        among equals (rule e), the first staying action (``argmin`` takes the first, and a
        move clipped at the road's edge stays), else left and right with 1/2 each (the
        random tie-break, whose draws are uniform and independent).
        """
        base, moves = self._scores(observation, info)
        key = 2 * base + moves  # the comparisons first (whole numbers), then staying
        best = key == key.min(axis=1, keepdims=True)
        stays = best & ~moves
        first_stay = np.zeros_like(best)
        first_stay[np.arange(len(best)), stays.argmax(axis=1)] = True
        greedy = np.where(stays.any(axis=1)[:, None], first_stay, best).astype(np.float64)
        greedy /= greedy.sum(axis=1, keepdims=True)
        return self.epsilon / 3 + (1 - self.epsilon) * greedy

    def __repr__(self) -> str:
        return f"Expert(epsilon={self.epsilon}, seed={self.seed!r})"
