"""The switch composite's exploitability, bracketed (nature_game.exact.switching)."""

from __future__ import annotations

import numpy as np
import pytest
from support import rollout_z, z_bound

import scenarios
from nature_game import Rules, exact
from nature_game.base.errors import ParameterError
from nature_game.learning.assessment import exploitabilities
from nature_game.learning.composition import CompositePolicy
from nature_game.policies.tabular import StateSpace, TabularPolicy

GAMMA = 0.9
#: How far two exact evaluations may differ: each iteration stops within 1e-9 (normalised).
EVALUATED = 1e-8


def _primitives(rules: Rules, count: int, seed: int) -> list[TabularPolicy]:
    """``count`` random tabular drivers, each with its own action distribution per state."""
    space = StateSpace.of(rules)
    rng = np.random.default_rng(seed)
    tables = rng.dirichlet(np.ones(3) * 0.5, size=(count, space.n_states))
    return [TabularPolicy(table, space) for table in tables]


def _informed_by_brute_force(rules, primitives, weights, budget):
    """Nature that sees the draw, by plain Jacobi value iteration on the augmented states.

    Independent of the module's sweep: every state, action and legal set at once in numpy,
    the draw renewed on entering a region's first row from that region's weights.
    """
    model = exact.build_model(rules, exact.AnySpawnSet(rules))
    n = model.n_configs
    successors = model.successors()
    config = np.arange(model.n_states) % n
    tables = np.stack([exact.action_table(model, p) for p in primitives])  # (N, S, 3)
    region_length = rules.road.region_length
    # next state per (state, action, set): the cell of the no-car step, the set's configuration
    cell = np.stack([model.transitions[a].indices // n for a in range(3)], axis=1)
    legal = successors[config] >= 0  # (S, K)
    after = cell[:, :, None] * n + np.where(legal, successors[config], 0)[:, None, :]
    entry = model.row[after] % region_length == 0  # (S, 3, K)
    renewal = weights[model.row[after] // region_length]  # (S, 3, K, N)
    reward = np.einsum("isa,sa->is", tables, model.reward)
    values = np.zeros((len(primitives), model.n_states))
    for _ in range(5000):
        pooled = np.einsum("sakj,jsak->sak", renewal, values[:, after])
        then = np.where(entry[None], pooled[None], values[:, after])  # (N, S, 3, K)
        c = np.einsum("isa,isak->isk", tables, then)
        best = np.where(legal[None], c, np.inf).min(axis=2)
        new = reward + GAMMA * ((1 - budget) * c[:, :, 0] + budget * best)
        change = np.abs(new - values).max()
        values = new
        if change < 1e-13:
            break
    start = model.start()
    first = weights[0] @ values
    return (1 - GAMMA) * start @ first


def test_one_primitive_on_one_region_is_that_primitives_exploitability():
    """Guards the chain's construction: with nothing to draw, the bracket closes on the plain
    exploitability (reference, best response and bracket) of the primitive."""
    rules = Rules(scenarios.get("R3"), horizon=2)
    (driver,) = _primitives(rules, 1, seed=1)
    for budget in (0.5, 1.0):
        plain = exact.exploitability(rules, driver, budget=budget)
        found = exact.switch_exploitability(rules, [driver], np.array([[1.0]]), budget=budget)
        assert found.value_reference == pytest.approx(plain.value_reference, abs=EVALUATED)
        assert found.value_informed == pytest.approx(plain.value_best_response, abs=EVALUATED)
        assert found.value_blind == pytest.approx(plain.value_best_response, abs=EVALUATED)
        assert found.exploitability_low == pytest.approx(plain.exploitability, abs=EVALUATED)
        assert found.exploitability_high == pytest.approx(plain.exploitability, abs=EVALUATED)


@pytest.mark.parametrize(("road", "horizon"), [("R3", 2), ("fig4", 2)])
@pytest.mark.parametrize("budget", [0.5, 1.0])
def test_the_informed_value_is_brute_forces_and_brackets_the_blind(road, horizon, budget):
    """Guards the augmented MDP (the draw's renewal at each region's first row, pooled in
    the sweep): its value is an independent value iteration's, on one region and on three;
    and the blind nature found is no better for nature than the informed one."""
    rules = Rules(scenarios.get(road), horizon=horizon)
    primitives = _primitives(rules, 2, seed=2)
    rng = np.random.default_rng(3)
    weights = rng.dirichlet(np.ones(2), size=rules.road.n_regions)
    found = exact.switch_exploitability(rules, primitives, weights, budget=budget)
    brute = _informed_by_brute_force(rules, primitives, weights, budget)
    assert found.value_informed - found.residual - EVALUATED <= brute
    assert brute <= found.value_informed + EVALUATED
    assert found.exploitability_low <= found.exploitability_high + found.residual
    assert found.value_blind >= found.value_informed - found.residual


@pytest.mark.parametrize("budget", [0.5, 1.0])
def test_the_blind_value_is_that_of_rollouts_of_the_switch_composite(budget):
    """Guards the blind bracket against the composite as it plays: 4,000 games of 150 steps
    of the switch composite (drawing its primitives as it enters the regions) against the
    blind nature; the mean normalised discounted return is within ``z_bound(2)`` standard
    errors of ``value_blind``. Three regions, two primitives that differ."""
    rules = Rules(scenarios.get("fig4"), horizon=2)
    primitives = _primitives(rules, 2, seed=4)
    weights = np.array([[0.3, 0.7], [0.8, 0.2], [0.5, 0.5]])
    found = exact.switch_exploitability(rules, primitives, weights, budget=budget)
    composite = CompositePolicy(primitives, weights, mode="switch", seed=5)
    assert abs(rollout_z(rules, found.nature, composite, found.value_blind)) < z_bound(2)


def test_the_posterior_rounds_only_improve_the_blind_nature():
    """Guards the choice of the best blind nature: more rounds never give a higher value."""
    rules = Rules(scenarios.get("fig4"), horizon=2)
    primitives = _primitives(rules, 2, seed=6)
    weights = np.array([[0.5, 0.5], [0.1, 0.9], [0.9, 0.1]])
    values = [
        exact.switch_exploitability(rules, primitives, weights, rounds=r).value_blind
        for r in (0, 2)
    ]
    assert values[1] <= values[0]


def test_the_assessment_brackets_the_switch_composite_and_closes_the_others():
    """Guards the switch composite's row in exploitability.parquet: the bracket of
    switch_exploitability (its blind nature tried from the mixture composite of the same
    weights too), and ``exploitability_low == exploitability_high == exploitability`` for
    a composite with probabilities."""
    rules = Rules(scenarios.get("fig4"), horizon=2)
    primitives = _primitives(rules, 2, seed=8)
    weights = np.array([[0.3, 0.7], [0.8, 0.2], [0.5, 0.5]])
    occupancy = np.random.default_rng(9).random((3, 2, primitives[0].space.n_states))
    policies = {
        "composite (mixture)": CompositePolicy(
            primitives, weights, mode="mixture", occupancy=occupancy
        ),
        "composite (switch)": CompositePolicy(primitives, weights, mode="switch"),
    }
    table = exploitabilities(policies, rules, road="fig4", budgets=(0.5,)).set_index("policy")
    mixture, switch = table.loc["composite (mixture)"], table.loc["composite (switch)"]
    assert mixture.exploitability_low == mixture.exploitability == mixture.exploitability_high
    found = exact.switch_exploitability(
        rules, primitives, weights, budget=0.5, start_from=[policies["composite (mixture)"]]
    )
    assert switch.exploitability_low == switch.exploitability == found.exploitability_low
    assert switch.exploitability_high == found.exploitability_high
    assert switch.value_best_response == found.value_blind
    assert switch.exploitability_low <= switch.exploitability_high + switch.residual


def test_weights_that_do_not_fit_are_refused():
    rules = Rules(scenarios.get("R3"), horizon=2)
    primitives = _primitives(rules, 2, seed=1)
    with pytest.raises(ParameterError, match="for each of the road's 1 regions"):
        exact.switch_exploitability(rules, primitives, np.array([[0.5, 0.5], [0.5, 0.5]]))
