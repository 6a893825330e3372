"""The exact model's evaluation: its defaults and refusals, the cases mutation testing found open.

docs/testing.md lists the mutants of ``nature_game/exact/model.py`` these kill and explains
those left. The road is ``.#.`` (one row, horizon 2, no cars): a uniform driver deviates in
2 of 3 steps (``test_exact.py::test_hand_worked_none_and_random_driver``).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from nature_game import Road, Rules, exact
from nature_game.base.errors import ParameterError
from nature_game.game.features import truncation_steps
from nature_game.policies.tabular import StateSpace, TabularPolicy

RULES = Rules(Road.from_text(".#.", region_length=1), horizon=2)


@pytest.fixture
def model() -> exact.ExactModel:
    return exact.build_model(RULES, "none")


@pytest.fixture
def uniform() -> TabularPolicy:
    return TabularPolicy.uniform(StateSpace.of(RULES))


def test_feature_expectations_are_of_the_lanes_at_gamma_0_9_by_default_and_sample_nothing(
    model, uniform
):
    """The documented defaults (lane features, gamma 0.9, its truncation); no se, no games."""
    got = exact.feature_expectations(model, uniform)
    named = exact.feature_expectations(
        model, uniform, "lanes", gamma=0.9, steps=truncation_steps(0.9)
    )
    assert got.names == named.names
    np.testing.assert_array_equal(got.mean, named.mean)
    np.testing.assert_array_equal(got.se, np.zeros(len(got.mean)))
    assert got.games == 0
    assert got.gamma == 0.9


@pytest.mark.parametrize("what", ["feature_expectations", "evaluate", "policy_values"])
def test_the_evaluations_name_the_steps_they_refuse(model, uniform, what):
    with pytest.raises(ParameterError, match=r"^steps must be a positive integer, not 0$"):
        getattr(exact, what)(model, uniform, steps=0)


def test_an_evaluation_is_of_200_steps_by_default(model, uniform):
    """A uniform driver on ``.#.`` loses 2/3 a step: -400/3 over the default 200 steps."""
    result = exact.evaluate(model, uniform)
    assert result.steps == 200
    assert result.total_reward == pytest.approx(-2 / 3 * 200)


def test_backward_induction_sums_200_rewards_by_default(model):
    """A reward of -1 for every state and action: ``V*_steps = -steps`` exactly."""
    values, _ = exact.backward_induction(model, -np.ones((model.n_states, 3)))
    np.testing.assert_array_equal(values, np.full(model.n_states, -200.0))


def test_backward_induction_names_the_steps_it_refuses(model):
    with pytest.raises(ParameterError, match=r"^steps must be a positive integer, not 0$"):
        exact.backward_induction(model, steps=0)


def test_backward_induction_steps_onto_the_paved_lane_first(model):
    """On ``.#.`` the paved lane is the middle one: right from lane 0, stay, left from lane 2."""
    _, first = exact.backward_induction(model)
    assert model.n_states == 3  # one state a lane
    np.testing.assert_array_equal(first, [2, 1, 0])


#: on ``.#.`` the driver that steps onto the paved middle lane: right, stay, left
CENTRE = np.array([2, 1, 0])


def test_the_occupancy_discounts_each_step_by_gamma(model):
    """From the uniform start the centring driver is in the middle lane from the first step on.

    ``x_0 = (1, 1, 1) / 3`` and ``x_1 = x_2 = (0, 1, 0)``: over 3 steps at ``gamma = 0.5`` the
    occupancy is ``x_0 + x_1 / 2 + x_2 / 4 = (1/3, 1/3 + 3/4, 1/3)``.
    """
    result = exact.evaluate(model, exact.greedy_table(CENTRE), steps=3, gamma=0.5)
    np.testing.assert_allclose(result.occupancy, [1 / 3, 1 / 3 + 3 / 4, 1 / 3])
    assert result.gamma == 0.5
    np.testing.assert_allclose(result.lane_use, [0.0, 1.0, 0.0])


def test_the_occupancy_counts_the_expected_visits_by_default(model):
    """``gamma = 1`` by default: over 3 steps the middle lane is visited ``1/3 + 2`` times."""
    result = exact.evaluate(model, exact.greedy_table(CENTRE), steps=3)
    np.testing.assert_allclose(result.occupancy, [1 / 3, 1 / 3 + 2, 1 / 3])
    assert result.gamma == 1.0


def _sweeps(gamma: float, tolerance: float) -> int:
    """The sweeps value iteration makes on a reward of -1 everywhere, worked by hand.

    ``V_n = -(1 + gamma + ... + gamma^(n-1))``, so sweep ``n`` changes ``V`` by
    ``gamma^(n-1)``; it stops at the first ``n`` with ``gamma^(n-1) < tolerance (1 - gamma)
    / (2 gamma)``.
    """
    threshold = tolerance * (1 - gamma) / (2 * gamma)
    return 1 + next(k for k in itertools.count() if gamma**k < threshold)


def test_value_iteration_discounts_at_0_9_by_default_and_stops_by_puterman_s_rule(model):
    """A reward of -1 everywhere: ``V* = -1 / (1 - 0.9) = -10``, after 204 sweeps at 1e-8."""
    result = exact.value_iteration(model, -np.ones((model.n_states, 3)))
    assert result.gamma == 0.9
    assert _sweeps(0.9, 1e-8) == 204
    assert result.iterations == 204
    np.testing.assert_allclose(result.values, -10.0, atol=1e-7)


@pytest.mark.parametrize(("gamma", "tolerance"), [(0.5, 1e-6), (0.8, 1e-3), (0.95, 1e-10)])
def test_value_iteration_sweeps_until_the_change_is_below_the_bound(model, gamma, tolerance):
    result = exact.value_iteration(
        model, -np.ones((model.n_states, 3)), gamma=gamma, tolerance=tolerance
    )
    assert result.iterations == _sweeps(gamma, tolerance)


def test_value_iteration_at_gamma_0_is_one_sweep_of_the_best_reward(model):
    """``gamma = 0``: ``V* = max_a r(., a)`` after one sweep; the paved lane's step pays 0."""
    result = exact.value_iteration(model, gamma=0.0)
    assert result.iterations == 1
    np.testing.assert_array_equal(result.q, model.reward)  # r + 0 * P V
    np.testing.assert_array_equal(result.values, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(result.policy, CENTRE)


def test_value_iteration_stops_after_max_iterations_sweeps(model):
    result = exact.value_iteration(
        model, -np.ones((model.n_states, 3)), gamma=0.9, max_iterations=5
    )
    assert result.iterations == 5
    np.testing.assert_allclose(result.values, -(1 - 0.9**6) / (1 - 0.9))  # the q of sweep 6


@pytest.mark.parametrize("gamma", [1.0, 1.5, -0.1])
def test_value_iteration_names_the_discount_it_refuses(model, gamma):
    with pytest.raises(
        ParameterError, match=rf"^value iteration needs gamma in \[0, 1\), not {gamma}$"
    ):
        exact.value_iteration(model, gamma=gamma)


def test_value_iteration_names_the_reward_shape_it_refuses(model):
    with pytest.raises(
        ParameterError, match=r"^the reward must have shape \(3, 3\), not \(3, 2\)$"
    ):
        exact.value_iteration(model, np.zeros((3, 2)))


def test_policy_values_discount_at_0_9_by_default(model, uniform):
    """The uniform driver loses 2/3 a step in every lane: ``V = -(2/3) / (1 - 0.9) = -20/3``."""
    np.testing.assert_allclose(exact.policy_values(model, uniform), -20 / 3, atol=1e-8)


def test_policy_values_over_a_horizon_sum_its_discounted_rewards(model, uniform):
    """Three steps of -1 at ``gamma = 0.5``: ``-(1 + 1/2 + 1/4)``, exactly."""
    values = exact.policy_values(model, uniform, -np.ones((3, 3)), gamma=0.5, steps=3)
    np.testing.assert_array_equal(values, np.full(3, -1.75))


@pytest.mark.parametrize("gamma", [1.0, 1.5, -0.5])
def test_policy_values_name_the_discount_they_refuse(model, uniform, gamma):
    """On a reward of 0 (so that an iteration let through would stop at once, at 0)."""
    with pytest.raises(
        ParameterError, match=rf"^an infinite-horizon value needs gamma in \[0, 1\), not {gamma}$"
    ):
        exact.policy_values(model, uniform, np.zeros((3, 3)), gamma=gamma)


def test_policy_values_at_gamma_0_are_the_expected_reward_of_a_step(model, uniform):
    np.testing.assert_array_equal(
        exact.policy_values(model, uniform, gamma=0.0), np.full(3, -2 / 3)
    )
