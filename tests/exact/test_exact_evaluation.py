"""The exact model's evaluation: its defaults and refusals, the cases mutation testing found open.

docs/testing.md lists the mutants of ``nature_game/exact/model.py`` these kill and explains
those left. The road is ``.#.`` (one row, horizon 2, no cars): a uniform driver deviates in
2 of 3 steps (``test_exact.py::test_hand_worked_none_and_random_driver``).
"""

from __future__ import annotations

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


@pytest.mark.parametrize("what", ["feature_expectations", "evaluate"])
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
