"""Each learner's rule worked by hand on a few rounds: the cases mutation testing found open.

Each test names the defect it guards; docs/testing.md lists the mutants of
``agents/learners.py`` these kill and explains those left.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from agents import learn_from, learner, paper_beta
from agents.base import Batch
from agents.learners import BestResponse, Fixed
from nature_game import ParameterError


def test_paper_beta_is_one_over_one_plus_the_root_of_two_ln_n_over_t():
    """The paper's ``beta = 1 / (1 + sqrt(2 ln n / T))``, and ``mw``'s by default (T = 1000)."""
    assert paper_beta(8, 1000) == pytest.approx(1 / (1 + math.sqrt(2 * math.log(8) / 1000)))
    assert paper_beta(3, 50) == pytest.approx(1 / (1 + math.sqrt(2 * math.log(3) / 50)))
    assert learner("mw").reset(8).beta_ == pytest.approx(paper_beta(8, 1000), rel=1e-12)
    assert learner("mw", rounds=50).reset(3).beta_ == pytest.approx(paper_beta(3, 50), rel=1e-12)


@pytest.mark.parametrize(("n", "rounds"), [(0, 10), (2, 0)])
def test_paper_beta_refuses_no_strategies_or_no_rounds(n, rounds):
    words = f"beta needs n >= 1 strategies and T >= 1 rounds, not {n}, {rounds}"
    with pytest.raises(ParameterError, match=f"^{words}$"):
        paper_beta(n, rounds)


@pytest.mark.parametrize(
    ("params", "words"),
    [
        ({"beta": 0.0}, "beta must be positive, not 0.0"),
        ({"rounds": 0}, "rounds must be a positive integer, not 0"),
    ],
)
def test_mw_names_the_parameter_it_refuses(params, words):
    with pytest.raises(ParameterError, match=f"^{words}$"):
        learner("mw", **params).reset(2)


@pytest.mark.parametrize("averaging", ["linear", "uniform"])
def test_regret_matching_plus_weighs_round_t_by_t_in_the_linear_average(averaging):
    """CFR+'s linear average: round ``t``'s strategy weighs ``t``; uniform: each weighs 1."""
    player = learner("regret_matching_plus", averaging=averaging).reset(3)
    played = _strategies_played(player, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]])
    weights = np.arange(1.0, 5.0) if averaging == "linear" else np.ones(4)
    assert not np.allclose(played[0], played[1])  # the rounds' strategies differ
    np.testing.assert_allclose(
        player.average_strategy(), weights @ np.array(played) / weights.sum(), atol=1e-12
    )


def test_fictitious_play_answers_the_cumulative_gains_not_the_last():
    """Gains (1, 0) then (0, 1/2): the cumulative (1, 1/2) leads with strategy 0."""
    player = learner("fictitious_play").reset(2)
    _strategies_played(player, [[1, 0], [0, 0.5]])
    np.testing.assert_array_equal(player.strategy(), [1.0, 0.0])


def test_best_response_never_plays_a_masked_strategy():
    """A copy of 2 strategies beside one of 3: its masked third (gain 0) is no best response."""
    batch = Batch(BestResponse(), [2, 3])
    batch.learn(np.array([[0.2, 0.9, 0.0], [0.1, 0.3, 0.7]]))
    np.testing.assert_array_equal(batch.current, [[0, 1, 0], [0, 0, 1]])


def test_fixed_plays_its_strategy_in_every_copy_of_a_batch():
    batch = Batch(Fixed(strategy=[0.25, 0.75]), [2, 2])
    np.testing.assert_array_equal(batch.current, [[0.25, 0.75], [0.25, 0.75]])


def test_fixed_takes_a_pure_strategy_and_normalises_what_it_is_given():
    """Zeros are probabilities; a sum off 1 by less than the tolerance is divided out."""
    np.testing.assert_array_equal(learner("fixed", strategy=[0, 1]).reset(2).strategy(), [0, 1])
    strategy = learner("fixed", strategy=[0.3, 0.7 + 5e-10]).reset(2).strategy()
    assert abs(strategy.sum() - 1) < 1e-15


def test_fixed_refuses_a_strategy_of_the_wrong_length():
    words = (
        "fixed: the strategy must be 3 non-negative probabilities summing to 1, "
        "not [np.float64(0.5), np.float64(0.5)]"
    )
    with pytest.raises(ParameterError, match=f"^{re.escape(words)}$"):
        learner("fixed", strategy=[0.5, 0.5]).reset(3)


def _strategies_played(player, payoffs) -> list[np.ndarray]:
    """Give ``player`` the rounds' ``payoffs`` in turn; the strategy it played in each."""
    played = []
    for u in payoffs:
        played.append(player.strategy().copy())
        learn_from(player, np.asarray(u, dtype=float))
    return played
