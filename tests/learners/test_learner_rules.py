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


def test_paper_beta_takes_one_strategy_and_one_round():
    """The bounds of the refusal are 1: ``n = 1`` gives ``beta = 1``, ``T = 1`` is a horizon."""
    assert paper_beta(1, 1) == 1.0
    assert paper_beta(2, 1) == pytest.approx(1 / (1 + math.sqrt(2 * math.log(2))))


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


def _softmax(x) -> np.ndarray:
    weights = np.exp(np.asarray(x, dtype=float) - np.max(x))
    return weights / weights.sum()


G1, G2 = [1.0, 0.25, 0.5], [0.0, 1.0, 1.0]  # the sums differ, for n = 2 too


def test_mw_multiplies_each_weight_by_beta_to_the_loss():
    """``W(i) <- W(i) beta^(1 - g(i))``: after two rounds, ``beta^(2 - G(i))`` normalised."""
    player = learner("mw", beta=0.5).reset(3)
    _strategies_played(player, [G1, G2])
    weights = 0.5 ** (2 - np.add(G1, G2))
    np.testing.assert_allclose(player.strategy(), weights / weights.sum(), atol=1e-12)


def test_hedge_with_a_fixed_eta_plays_the_softmax_of_eta_times_the_gains_so_far():
    player = learner("hedge", eta=0.5).reset(3)
    _strategies_played(player, [G1, G2])
    np.testing.assert_allclose(player.strategy(), _softmax(0.5 * (np.add(G1, G2))), atol=1e-12)


@pytest.mark.parametrize("n", [2, 3])
def test_anytime_hedge_plays_with_eta_t_the_root_of_8_ln_n_over_t(n):
    """After two rounds, ``eta_3 = sqrt(8 ln n / 3)`` (Cesa-Bianchi & Lugosi, theorem 2.3)."""
    player = learner("hedge").reset(n)
    first = _strategies_played(player, [G1[:n], G2[:n]])[0]
    np.testing.assert_allclose(first, np.full(n, 1 / n), atol=1e-12)
    eta = math.sqrt(8 * math.log(n) / 3)
    expected = _softmax(eta * np.add(G1[:n], G2[:n]))
    np.testing.assert_allclose(player.strategy(), expected, atol=1e-12)


@pytest.mark.parametrize("eta", [0.5, "anytime", None])
def test_optimistic_hedge_counts_the_last_gains_twice(eta):
    """``p ∝ exp(eta (G + g_last))``; by default ``eta = 1`` (fixed)."""
    player = learner("optimistic_hedge", **({} if eta is None else {"eta": eta})).reset(3)
    _strategies_played(player, [G1, G2])
    rate = {0.5: 0.5, None: 1.0}.get(eta) or math.sqrt(8 * math.log(3) / 3)
    expected = _softmax(rate * (np.add(G1, G2) + G2))
    np.testing.assert_allclose(player.strategy(), expected, atol=1e-12)


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        # regrets (2/3, -1/3, -1/3), then + (0, 1, 1/2): (2/3, 2/3, 1/6)
        ("regret_matching", [4 / 9, 4 / 9, 1 / 9]),
        # floored after round 1 to (2/3, 0, 0), then (2/3, 1, 1/2)
        ("regret_matching_plus", [4 / 13, 6 / 13, 3 / 13]),
    ],
)
def test_regret_matching_plays_the_positive_regrets_normalised(name, expected):
    """Gains (1, 0, 0) against the uniform strategy, then (0, 1, 1/2) against (1, 0, 0)."""
    player = learner(name).reset(3)
    played = _strategies_played(player, [[1, 0, 0], [0, 1, 0.5]])
    np.testing.assert_allclose(played, [[1 / 3] * 3, [1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(player.strategy(), expected, atol=1e-12)


def test_exp3_weighs_the_gain_of_the_action_played_by_its_probability():
    """``w(a) <- w(a) exp(gamma x / (n p(a)))`` and ``p = (1 - gamma) w / sum w + gamma / n``."""
    gamma, n = 0.3, 3
    player = learner("exp3", gamma=gamma).reset(n)
    log_w = np.zeros(n)
    for action, reward in [(0, 1.0), (1, 0.5), (1, 0.25)]:
        p = (1 - gamma) * _softmax(log_w) + gamma / n
        np.testing.assert_allclose(player.strategy(), p, atol=1e-12)
        log_w[action] += gamma * reward / (n * p[action])
        player.update(action=action, reward=reward)
    np.testing.assert_allclose(player.strategy(), (1 - gamma) * _softmax(log_w) + gamma / n)


def test_the_anytime_and_the_bandit_regret_bounds_are_their_theorems():
    """Hedge's and optimistic Hedge's anytime bounds, and EXP3's, at ``t = 100``, ``n = 4``."""
    log_n = math.log(4)
    hedge = learner("hedge").reset(4)
    assert hedge.regret_bound(100) == pytest.approx(
        2 * math.sqrt(100 * log_n / 2) + math.sqrt(log_n / 8)
    )
    optimistic = learner("optimistic_hedge", eta="anytime").reset(4)
    assert optimistic.regret_bound(100) == pytest.approx(
        math.sqrt(100 * log_n / 8) + math.sqrt(2 * log_n) * (2 * 10 - 1)
    )
    # one strategy: the bounds take n = 2 (ln 1 = 0 would make them vanish)
    assert learner("hedge").reset(1).regret_bound(100) == pytest.approx(
        2 * math.sqrt(100 * math.log(2) / 2) + math.sqrt(math.log(2) / 8)
    )
    assert learner("optimistic_hedge", eta=0.5).reset(1).regret_bound(10) == pytest.approx(
        math.log(2) / 0.5 + 0.5 * 10 / 2
    )
    exp3 = learner("exp3", gamma=0.2).reset(4)
    assert exp3.regret_bound(100) == pytest.approx((math.e - 1) * 0.2 * 100 + 4 * log_n / 0.2)
    assert learner("exp3", gamma=0.2).reset(1).regret_bound(100) == pytest.approx(
        (math.e - 1) * 0.2 * 100 + 2 * math.log(2) / 0.2
    )


def test_exp3_names_gamma_when_it_refuses_it_and_takes_gamma_one():
    with pytest.raises(ParameterError, match=r"^gamma must be positive, not 0$"):
        learner("exp3", gamma=0).reset(2)
    np.testing.assert_allclose(learner("exp3", gamma=1.0).reset(2).strategy(), [0.5, 0.5])


def test_uniform_is_uniform_on_each_copys_own_strategies():
    batch = Batch(learner("uniform"), [2, 3])
    np.testing.assert_allclose(batch.current, [[1 / 2, 1 / 2, 0], [1 / 3, 1 / 3, 1 / 3]])
