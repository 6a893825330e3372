"""The mixture composite on the exact model: its values, and nature's best response to it."""

from __future__ import annotations

import numpy as np
import pytest
from support import z_bound

import scenarios
from nature_game import ParameterError, RandomDriver, Rules, exact, nature_policy
from nature_game.cli import main
from nature_game.learning.assessment import EXPLOITABILITY_COLUMNS, exploitabilities
from nature_game.learning.composition import CompositePolicy
from nature_game.policies.episodes import Episodes
from nature_game.policies.tabular import StateSpace, TabularPolicy

GAMMA = 0.9


def _composite(rules: Rules, mode: str, seed: int = 0) -> CompositePolicy:
    """Three primitives (mostly left, stay, right), each region leaning on another one."""
    space = StateSpace.of(rules)
    rng = np.random.default_rng(seed)
    regions, n = rules.road.n_regions, 3
    primitives = [
        TabularPolicy(np.tile(np.roll([0.8, 0.1, 0.1], k), (space.n_states, 1)), space)
        for k in range(n)
    ]
    weights = np.full((regions, n), 0.05)
    weights[np.arange(regions), np.arange(regions) % n] = 0.9
    occupancy = rng.random((regions, n, space.n_states))
    return CompositePolicy(
        primitives, weights, mode=mode, occupancy=occupancy if mode == "mixture" else None
    )


def test_the_mixture_composites_exact_value_is_that_of_its_rollouts():
    # guards probabilities against act_batch: the exact model must play what the engine plays
    rules = Rules(scenarios.get("fig4"), horizon=2)
    composite = _composite(rules, "mixture")
    value = exact.normalised_value(exact.build_model(rules, "mixture"), composite, gamma=GAMMA)
    games, steps = 4000, 150  # gamma^150 < 2e-7, far below the error
    episodes = Episodes(rules, nature_policy("mixture"), composite, games=games, seed=3)
    total, discount = np.zeros(games), 1.0
    for step in episodes.play_states(steps):
        total += discount * step.reward
        discount *= GAMMA
    sample = (1 - GAMMA) * total
    z = (sample.mean() - value) / (sample.std(ddof=1) / np.sqrt(games))
    assert abs(z) < z_bound(1)


def test_nature_answers_the_mixture_composite_at_least_as_harshly_as_the_paper():
    rules = Rules(scenarios.get("fig4"), horizon=2)
    found = exact.exploitability(rules, _composite(rules, "mixture"), budget=0.5)
    assert found.exploitability > -found.residual
    assert found.value_best_response <= found.value_reference


def test_the_switch_composite_has_no_exact_best_response_and_says_why():
    rules = Rules(scenarios.get("fig4"), horizon=2)
    with pytest.raises(ParameterError, match=r"follows the primitive it drew.*mode 'mixture'"):
        exact.exploitability(rules, _composite(rules, "switch"), budget=0.5)


def test_the_assessments_exploitabilities_are_the_exact_ones_per_policy_and_budget():
    rules = Rules(scenarios.get("fig4"), horizon=2)
    policies = {"mixture composite": _composite(rules, "mixture"), "random": RandomDriver()}
    table = exploitabilities(policies, rules, road="fig4", budgets=(0.5, 1.0))
    assert list(table.columns) == list(EXPLOITABILITY_COLUMNS)
    assert list(zip(table["policy"], table["budget"], strict=True)) == [
        ("mixture composite", 0.5),
        ("mixture composite", 1.0),
        ("random", 0.5),
        ("random", 1.0),
    ]
    for row in table.itertuples():
        found = exact.exploitability(rules, policies[row.policy], budget=row.budget)
        assert row.exploitability == pytest.approx(found.exploitability, abs=1e-12)
        assert row.value_reference == pytest.approx(found.value_reference, abs=1e-12)
    # a harsher class takes at least as much (up to the residuals)
    by = table.set_index(["policy", "budget"])["value_best_response"]
    assert by["random", 1.0] <= by["random", 0.5] + 1e-6


def test_assess_refuses_a_budget_that_is_no_probability(capsys):
    for budgets, line in (
        ("0.5,2", "must be in [0, 1], not 2"),
        ("0.5,0.5", "names 0.5 more than once"),
    ):
        with pytest.raises(SystemExit) as stop:
            main(["assess", "--primitives", "x", "--exploitability", budgets])
        assert stop.value.code == 2
        assert f"argument --exploitability: {line}" in capsys.readouterr().err
