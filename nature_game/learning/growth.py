r"""A basis that grows: the double oracle over the primitives and nature's strategies.

McMahan, Gordon & Blum's double oracle (ICML 2003), on the exact model
(:mod:`nature_game.exact`) of one road, for the criterion of nature's best response:
the driver's normalised discounted value ``(1 - gamma) E[sum_t gamma^t r_t]`` from the
start, nature's class by the ``budget`` (:mod:`nature_game.exact.best_response`).
It starts from a primitive library and nature's strategies (by default the paper's
three car strategies at ``p = budget``, all in the class) and repeats:

1. the meta-game ``G[i, j]``, primitive ``i``'s exact value against strategy ``j``
   (:func:`~nature_game.exact.best_response.normalised_value`), solved exactly as a
   linear programme (scipy's HiGHS): the driver's weights ``x``, nature's ``y``, its
   value ``x G y``;
2. the composite: the paper's state-weighted action mixture of the primitives
   (:func:`~nature_game.learning.composition.mixture_table`) with weights ``x``, each
   primitive's state weights its discounted occupancy against nature's mixture ``y``
   (a strategy drawn at the start), so that against ``y`` it is worth ``x G y``;
3. nature's mixture as one stationary nature of the class, its strategies mixed state
   by state, each weighted by its discounted occupancy against the composite (so that
   against the composite it is worth what ``y`` is; the class is convex state by
   state); the driver's exact best response to it
   (:func:`~nature_game.exact.model.value_iteration`), whose value ``upper`` bounds the
   game's value from above; nature's exact best response to the composite
   (:func:`~nature_game.exact.best_response.best_response_nature`), whose value
   (``value``) is what the composite secures against every nature of the class;
4. ``exploitability = minimax - value``, how far the composite's guarantee falls short
   of the game's value (:func:`~nature_game.exact.minimax.minimax`, solved once): at
   most ``epsilon`` and the growth stops, else the driver's best response joins the
   primitives (as an observation policy,
   :func:`~nature_game.exact.model.observation_policy`) and nature's joins its
   strategies.

``upper >= minimax >= value`` in every round (within the solvers' residuals), and
``meta_value`` is the restricted meta-game's. The composite is a stationary policy,
so its guarantee need not rise round by round (nature's best response to a mixture
is no mixture of best responses): the growth keeps going until one round's composite
is within ``epsilon``, or the rounds are spent. It is not known to converge: on
``NARROW`` and ``WIDEN`` at budget 0.5 eight rounds leave the exploitability between
0.16 and 0.26 (``docs/exact.md``, "A basis that grows").

On a road of one region the driver's observation is the state and the minimax value
is the game's. On a road of several regions it is a full-state driver's (an upper
bound for any driver of the game), the primitive added is the occupancy-weighted
projection of the full-state best response, and the composite is one table over the
observations: the exploitability then says how far it got against the full-state
bound.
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
    "meta_value",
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
        weights: the driver's meta-game weights of the last round, by primitive.
        nature_weights: nature's, by strategy.
        composite: the last round's composite, an observation policy.
        converged: whether the exploitability fell to ``epsilon``.
        settings: the growth's ``budget, gamma, epsilon, rounds``.
    """

    library: Library
    natures: dict[str, exact.TableNature]
    table: pd.DataFrame
    weights: dict[str, float]
    nature_weights: dict[str, float]
    composite: TabularPolicy
    converged: bool
    settings: dict[str, Any] = field(default_factory=dict)


def _discounted_occupancy(
    model: exact.ExactModel, policy: TabularPolicy, gamma: float
) -> np.ndarray:
    """The policy's discounted visits of each of the model's states from the start, ``(S,)``."""
    steps = max(1, int(np.ceil(np.log(1e-8) / np.log(gamma)))) if gamma > 0 else 1
    return exact.evaluate(model, policy, steps=steps, gamma=gamma).occupancy


def _weighted_natures(
    strategies: dict[str, exact.TableNature], weights: np.ndarray, reach: np.ndarray
) -> np.ndarray:
    """Nature's strategies mixed state by state, each weighted by how often it reaches the state.

    ``q(k | s) = sum_j w_j d_j(s) q_j(k | s) / sum_j w_j d_j(s)`` with ``reach[j] = w_j d_j``;
    the plain mixture ``sum_j w_j q_j`` where no strategy reaches ``s``.
    """
    tables = np.stack([s.table for s in strategies.values()])
    mass = np.einsum("js,jsk->sk", reach, tables)
    total = reach.sum(axis=0)[:, None]
    plain = np.einsum("j,jsk->sk", weights, tables)
    return np.where(total > 0, mass / np.where(total > 0, total, 1), plain)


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
    space = library.space
    game = exact.minimax(rules, budget=budget, gamma=gamma, max_states=max_states)
    model = game.model
    observed = model.nature_observations()

    def table_of(nature: object) -> np.ndarray:
        return np.asarray(nature.spawn_probabilities(observed), dtype=np.float64)

    strategies = {
        name: exact.TableNature(
            table_of(nature_policy(name, p=budget).bind(rules)), budget=budget, model=model
        )
        for name in natures
    }
    primitives = dict(library.primitives)
    values: dict[tuple[str, str], float] = {}
    visits: dict[tuple[str, str], np.ndarray] = {}
    index = space.index(model.observations())
    models: dict[str, exact.ExactModel] = {}
    rows = []
    converged = False
    for round_index in range(rounds + 1):
        began = time.perf_counter()
        for j, nature in strategies.items():
            if j not in models:
                models[j] = exact.build_model(rules, nature, max_states=max_states)
            for i, primitive in primitives.items():
                if (i, j) not in values:
                    values[i, j] = exact.normalised_value(models[j], primitive, gamma=gamma)
        payoff = np.array([[values[i, j] for j in strategies] for i in primitives])
        value, x, y = solve_zero_sum(payoff)
        # the composite: each primitive's states weighted by its occupancy against
        # nature's mixture (drawn at the start), so that against that mixture it is worth
        # x G y; nature's mixture as one stationary nature, weighted alike against the
        # composite, so that against the composite it is worth what y is
        for i, primitive in primitives.items():
            for j in strategies:
                if (i, j) not in visits:
                    visits[i, j] = _discounted_occupancy(models[j], primitive, gamma)
        occupancy = np.stack(
            [
                np.bincount(
                    index,
                    weights=sum(w * visits[i, j] for w, j in zip(y, strategies, strict=True)),
                    minlength=space.n_states,
                )
                for i in primitives
            ]
        )
        tables = np.stack([p.table for p in primitives.values()])
        composite = TabularPolicy(mixture_table(tables, x, occupancy), space)
        reach = np.stack(
            [
                w * _discounted_occupancy(models[j], composite, gamma)
                for w, j in zip(y, strategies, strict=True)
            ]
        )
        spawn = _weighted_natures(strategies, y, reach)
        mixed = exact.TableNature(spawn, budget=budget, model=model)
        mixed_model = exact.build_model(rules, mixed, max_states=max_states)
        best = exact.value_iteration(mixed_model, gamma=gamma, tolerance=1e-9)
        upper = float((1 - gamma) * mixed_model.start() @ best.values)
        response = exact.best_response_nature(
            rules, composite, budget=budget, gamma=gamma, max_states=max_states
        )
        gap = game.value - response.value
        done = gap <= epsilon or round_index == rounds
        added_driver = added_nature = ""
        if not done:
            added_driver, added_nature = f"grown{round_index + 1}", f"nature{round_index + 1}"
            weights = _discounted_occupancy(mixed_model, best.table, gamma)
            primitives[added_driver] = exact.observation_policy(model, best.table, weights)
            primitives[added_driver].metadata.update({"source": "nature_game.learning.growth"})
            strategies[added_nature] = exact.TableNature(
                table_of(response), budget=budget, model=model
            )
        rows.append(
            (
                round_index,
                len(primitives) - (1 if added_driver else 0),
                len(strategies) - (1 if added_nature else 0),
                response.value,
                gap,
                added_driver,
                added_nature,
                value,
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
        dict(zip(list(primitives)[: len(x)], map(float, x), strict=True)),
        dict(zip(list(strategies)[: len(y)], map(float, y), strict=True)),
        composite,
        converged,
        settings,
    )
