r"""A basis that grows: the double oracle over the primitives and nature's strategies.

McMahan, Gordon & Blum's double oracle (ICML 2003), on the exact model
(:mod:`nature_game.exact`) of one road, for the criterion of nature's best response:
the driver's normalised discounted value ``(1 - gamma) E[sum_t gamma^t r_t]`` from the
start, nature's class by the ``budget`` (:mod:`nature_game.exact.best_response`).
It starts from a primitive library and nature's strategies (by default the paper's
three car strategies at ``p = budget``, all in the class) and repeats:

1. the restricted game (:func:`~nature_game.exact.minimax.restricted_game`): the
   stochastic game in which, in every state, the driver mixes its primitives' action
   distributions and nature its strategies' spawn distributions, solved exactly by
   Shapley's value iteration. Its optimal driver is the round's **composite**, a
   state-weighted mixture of the primitives as the paper's is (``sum_i w_i(s) p^i(s)``,
   here with the weights that are optimal in each state); its optimal nature, nature's
   strategies mixed state by state, is one stationary nature of the class (the class is
   convex state by state);
2. the two oracles: the driver's exact best response to that nature
   (:func:`~nature_game.exact.model.value_iteration`), whose value ``upper`` bounds the
   game's value from above, and nature's exact best response to the composite
   (:func:`~nature_game.exact.best_response.best_response_nature`), whose value
   (``value``) is what the composite secures against every nature of the class;
3. ``exploitability = minimax - value``, how far the composite's guarantee falls short
   of the game's value (:func:`~nature_game.exact.minimax.minimax`, solved once): at
   most ``epsilon`` and the growth stops, else the driver's best response joins the
   primitives (as an observation policy,
   :func:`~nature_game.exact.model.observation_policy`) and nature's joins its
   strategies.

``upper >= minimax >= value`` in every round (within the solvers' residuals), and the
restricted game's value ``restricted_value`` lies between them. Once both best
responses are in the bases, ``upper`` is at most and ``value`` at least the restricted
value, so all three equal the game's value: each round adds a deterministic stationary
policy not yet in a basis (or stops), and there are finitely many, so the growth
converges.

Why the restricted game and not the meta-game of whole strategies (the paper's matrix
game, each primitive played against each nature strategy from the start, solved as an
LP): the composite is one stationary policy, which the meta-game does not model (its
mixtures are drawn at the start). The meta-game's composite (the state-weighted mixture
with the LP's weights) is kept as the **paper's composite** (:attr:`Growth.paper`), the
baseline the report draws; growing with it did not converge (on ``NARROW`` and
``WIDEN`` at budget 0.5 eight rounds left its exploitability between 0.16 and 0.26).

On a road of one region the driver's observation is the state and the minimax value
is the game's. On a road of several regions it is a full-state driver's (an upper
bound for any driver of the game): the restricted game is solved over the full
states, the composite and the primitive added are the occupancy-weighted projections of
its full-state policies onto the observations, and the exploitability then says how far
the composite got against the full-state bound.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import linprog

from nature_game import exact
from nature_game.base import checks
from nature_game.base.errors import ParameterError
from nature_game.game.rules import Rules
from nature_game.learning.composition import mixture_table
from nature_game.learning.primitives import Library
from nature_game.policies.nature import nature_policy
from nature_game.policies.tabular import TabularPolicy

__all__ = ["GROWTH_COLUMNS", "PAPER_NATURES", "Growth", "grow", "solve_zero_sum"]

#: The car strategies nature starts with: the paper's three, at ``p = budget``.
PAPER_NATURES = ("random_lane", "random_paved_lane", "two_cars")
#: The columns of :attr:`Growth.table` (``growth.parquet``).
GROWTH_COLUMNS = (
    "round",
    "primitives",
    "nature_strategies",
    "value",
    "exploitability",
    "added_driver",
    "added_nature",
    "restricted_value",
    "upper",
    "minimax",
    "seconds",
)


def solve_zero_sum(payoff: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """The value and optimal strategies of a zero-sum matrix game (the row player maximises).

    The row player's LP ``max v`` s.t. ``G^T x >= v``, ``x`` in the simplex, and the
    column player's from its duals (HiGHS returns both).

    Returns:
        The value, the row player's strategy and the column player's.
    """
    payoff = np.asarray(payoff, dtype=np.float64)
    rows, columns = payoff.shape
    result = linprog(
        np.r_[np.zeros(rows), -1.0],
        A_ub=np.c_[-payoff.T, np.ones(columns)],
        b_ub=np.zeros(columns),
        A_eq=np.r_[np.ones(rows), 0.0][None, :],
        b_eq=[1.0],
        bounds=[(0, None)] * rows + [(None, None)],
        method="highs",
    )
    if result.status != 0:  # pragma: no cover - a bounded, feasible LP
        raise ArithmeticError(f"the meta-game's LP failed: {result.message}")
    x = np.clip(result.x[:rows], 0, None)
    y = np.clip(-result.ineqlin.marginals, 0, None)
    return float(-result.fun), x / x.sum(), y / y.sum()


@dataclass
class Growth:
    """What :func:`grow` did.

    Attributes:
        library: the grown library (the given primitives, then those added).
        natures: nature's strategies by name, each a spawn table over the states of the
            road's model of every legal spawn set
            (:class:`~nature_game.exact.minimax.TableNature`).
        table: a row per round, :data:`GROWTH_COLUMNS`.
        weights: how much the last round's composite uses each primitive: its state
            weights averaged over its discounted visits against the restricted game's
            nature.
        nature_weights: the same of nature's strategies in the restricted game's nature.
        composite: the last round's composite, an observation policy.
        converged: whether the exploitability fell to ``epsilon``.
        paper: the paper's composite of the given primitives against the starting
            natures (the module docstring): ``meta_value`` (the meta-game's LP value),
            ``value`` (its exact value against nature's best response),
            ``exploitability`` (``minimax - value``) and ``weights`` (the LP's, by
            primitive).
        settings: the growth's ``budget, gamma, epsilon, rounds``.
    """

    library: Library
    natures: dict[str, exact.TableNature]
    table: pd.DataFrame
    weights: dict[str, float]
    nature_weights: dict[str, float]
    composite: TabularPolicy
    converged: bool
    paper: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)


def _discounted_occupancy(model: exact.ExactModel, policy: object, gamma: float) -> np.ndarray:
    """The driver's discounted visits of each of the model's states from the start, ``(S,)``."""
    steps = max(1, int(np.ceil(np.log(1e-8) / np.log(gamma)))) if gamma > 0 else 1
    return exact.evaluate(model, policy, steps=steps, gamma=gamma).occupancy


def _paper_composite(
    rules: Rules,
    library: Library,
    strategies: dict[str, exact.TableNature],
    *,
    budget: float,
    gamma: float,
    max_states: int,
) -> dict[str, Any]:
    """The paper's composite of ``library`` against ``strategies`` (see :attr:`Growth.paper`).

    The meta-game ``G[i, j]``, primitive ``i``'s exact value against strategy ``j``,
    solved as an LP: the driver's weights ``x``; the composite is the state-weighted
    mixture (:func:`~nature_game.learning.composition.mixture_table`) with weights ``x``,
    each primitive's state weights its discounted occupancy against nature's optimal
    mixture (drawn at the start).
    """
    space = library.space
    models = {j: exact.build_model(rules, n, max_states=max_states) for j, n in strategies.items()}
    primitives = library.primitives
    # one evaluation a pair: its discounted visits, and from them its normalised value
    # (truncated where gamma^t < 1e-8, as the occupancy is)
    visits = {
        (i, j): _discounted_occupancy(models[j], p, gamma)
        for i, p in primitives.items()
        for j in strategies
    }
    payoff = np.array(
        [
            [
                (1 - gamma)
                * visits[i, j]
                @ np.sum(exact.action_table(models[j], p) * models[j].reward, axis=1)
                for j in strategies
            ]
            for i, p in primitives.items()
        ]
    )
    meta_value, x, y = solve_zero_sum(payoff)
    index = space.index(models[next(iter(strategies))].observations())
    occupancy = []
    for i in primitives:
        mixed = sum(w * visits[i, j] for w, j in zip(y, strategies, strict=True))
        occupancy.append(np.bincount(index, weights=mixed, minlength=space.n_states))
    tables = np.stack([p.table for p in primitives.values()])
    composite = TabularPolicy(mixture_table(tables, x, np.stack(occupancy)), space)
    response = exact.best_response_nature(
        rules, composite, budget=budget, gamma=gamma, max_states=max_states
    )
    return {
        "meta_value": meta_value,
        "value": response.value,
        "weights": dict(zip(primitives, map(float, x), strict=True)),
    }


def _projection_weights(visits: np.ndarray) -> np.ndarray:
    """Discounted visits as the weights of a projection onto the observations.

    Floored at ``1e-12`` of the largest, so that an observation none of whose states is
    visited gets the plain average of its states' actions, not
    :func:`~nature_game.exact.model.observation_policy`'s uniform one: nature's best
    response steers the driver into exactly those states (on ``NARROW`` the uniform
    fallback cost the composite 0.15 of value against it).
    """
    return np.maximum(visits, 1e-12 * visits.max())


def _usage(weights: np.ndarray, visits: np.ndarray, names: list[str]) -> dict[str, float]:
    """Per-state weights ``(S, N)`` averaged over the discounted visits ``(S,)``, by name."""
    mean = visits @ weights / visits.sum()
    return dict(zip(names, map(float, mean), strict=True))


def grow(
    rules: Rules,
    library: Library,
    *,
    budget: float = 1.0,
    gamma: float = 0.9,
    epsilon: float = 1e-3,
    rounds: int = 10,
    natures: tuple[str, ...] = PAPER_NATURES,
    max_states: int = exact.DEFAULT_MAX_STATES,
) -> Growth:
    """Grow ``library`` on ``rules``' road by the double oracle (see the module docstring).

    Args:
        rules: the road's game; terrain control off.
        library: the primitives to start from (they must fit the game).
        budget: nature's class (as :func:`~nature_game.exact.best_response.best_response_nature`).
        gamma: the discount of the value.
        epsilon: stop once the exploitability is at most this.
        rounds: the most rounds (each adds at most one primitive and one nature strategy).
        natures: nature's built-in car strategies to start from, at ``p = budget``.
        max_states: refuse a larger model.

    Raises:
        ParameterError: bad arguments, or a game the exact model cannot build.
        ModelTooLargeError: where the model has more than ``max_states`` states.
    """
    epsilon = checks.positive("the growth's epsilon", epsilon)
    rounds = checks.positive_integer("rounds", rounds)
    budget = checks.probability("the growth's budget", budget)
    if not natures:
        raise ParameterError("the growth needs at least one nature strategy to start from")
    library.check_fits(rules, "the growth's road")
    game = exact.minimax(rules, budget=budget, gamma=gamma, max_states=max_states)
    model = game.model
    observed = model.nature_observations()
    index = library.space.index(model.observations())

    def table_nature(table: np.ndarray) -> exact.TableNature:
        return exact.TableNature(table, budget=budget, model=model)

    def table_of(nature: object) -> np.ndarray:
        return np.asarray(nature.spawn_probabilities(observed), dtype=np.float64)

    strategies = {
        name: table_nature(table_of(nature_policy(name, p=budget).bind(rules))) for name in natures
    }
    paper = _paper_composite(
        rules, library, strategies, budget=budget, gamma=gamma, max_states=max_states
    )
    paper["exploitability"] = game.value - paper["value"]
    primitives = dict(library.primitives)
    rows = []
    converged = False
    for round_index in range(rounds + 1):
        began = time.perf_counter()
        restricted = exact.restricted_game(
            model,
            np.stack([p.table[index] for p in primitives.values()]),
            np.stack([n.table for n in strategies.values()]),
            gamma=gamma,
        )
        mixed = table_nature(restricted.nature)
        mixed_model = exact.build_model(rules, mixed, max_states=max_states)
        visits = _discounted_occupancy(mixed_model, restricted.driver, gamma)
        composite = exact.observation_policy(model, restricted.driver, _projection_weights(visits))
        best = exact.value_iteration(mixed_model, gamma=gamma, tolerance=1e-9)
        upper = float((1 - gamma) * mixed_model.start() @ best.values)
        response = exact.best_response_nature(
            rules, composite, budget=budget, gamma=gamma, max_states=max_states
        )
        gap = game.value - response.value
        done = gap <= epsilon or round_index == rounds
        added_driver = added_nature = ""
        weights = _usage(restricted.driver_weights, visits, list(primitives))
        nature_weights = _usage(restricted.nature_weights, visits, list(strategies))
        if not done:
            added_driver, added_nature = f"grown{round_index + 1}", f"nature{round_index + 1}"
            reach = _discounted_occupancy(mixed_model, best.table, gamma)
            primitives[added_driver] = exact.observation_policy(
                model, best.table, _projection_weights(reach)
            )
            primitives[added_driver].metadata.update({"source": "nature_game.learning.growth"})
            strategies[added_nature] = table_nature(table_of(response))
        rows.append(
            (
                round_index,
                len(primitives) - (1 if added_driver else 0),
                len(strategies) - (1 if added_nature else 0),
                response.value,
                gap,
                added_driver,
                added_nature,
                restricted.value,
                upper,
                game.value,
                time.perf_counter() - began,
            )
        )
        if done:
            converged = gap <= epsilon
            break
    settings = {"budget": budget, "gamma": gamma, "epsilon": epsilon, "rounds": rounds}
    grown = Library(
        primitives,
        {**library.settings, "growth": {**settings}},
        dict(library.signature),
        dict(library.tables),
    )
    return Growth(
        grown,
        strategies,
        pd.DataFrame(rows, columns=list(GROWTH_COLUMNS)),
        weights,
        nature_weights,
        composite,
        converged,
        paper,
        settings,
    )
