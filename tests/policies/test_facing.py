"""A nature that answers the driver it faces (``Policy.face``), in every harness (issue 15).

``best_response`` had to be given its driver (``driver=``): in ``play``, rollouts, meta-games,
assessment and composition it was refused ("answers one driver"), though the issue says it
plays "computing its response to the driver it faces". These tests guard the protocol: the
response answers the driver of its games, one answer per pairing, an explicit ``driver=``
wins, a driver without probabilities is refused in one line, composition in context plays
each primitive against the answer to it, and
a user's nature that uses the protocol (docs/nature_agents.md) plays as documented.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from support import ROOT, z_bound

import nature_game
import scenarios
from nature_game import Road, Rules, exact, nature_policy
from nature_game.base.errors import ParameterError
from nature_game.cli import main
from nature_game.learning.composition import Context, sample_payoffs
from nature_game.policies.episodes import Episodes
from nature_game.policies.expert import Expert
from nature_game.policies.metagame import estimate
from nature_game.policies.policy import DRIVER, Policy, RandomDriver, facing
from nature_game.policies.rollout import driver_policy
from nature_game.policies.stacked import faced
from nature_game.policies.tabular import StateSpace, TabularPolicy

GAMMA = 0.9
DOC = ROOT / "docs" / "nature_agents.md"


def _discounted(episodes: Episodes, steps: int) -> np.ndarray:
    """Each game's normalised discounted return ``(1 - gamma) sum_t gamma^t r_t``."""
    total, discount = np.zeros(episodes.engine.batch_size), 1.0
    for turn in episodes.play(steps):
        total += discount * turn.step.reward
        discount *= GAMMA
    return (1 - GAMMA) * total


def test_best_response_by_name_answers_the_driver_of_its_games():
    """Guards the facing in Episodes: by name, without driver=, it plays its exact response.

    2,000 games of 150 steps (gamma^150 < 2e-7) of the expert against
    ``best_response(budget=0.5)`` on R1 with horizon 2; the mean normalised discounted return
    is within ``z_bound(1)`` standard errors of ``best_response_nature(rules, expert).value``.
    """
    rules = Rules(scenarios.get("R1"), horizon=2)
    exact_value = exact.best_response_nature(rules, Expert(), budget=0.5).value
    nature = nature_policy("best_response(budget=0.5)")
    episodes = Episodes(rules, nature, Expert(), games=2000, seed=3)
    assert episodes.nature is not nature and episodes.nature.driver is episodes.driver
    sample = _discounted(episodes, 150)
    z = (sample.mean() - exact_value) / (sample.std(ddof=1) / np.sqrt(len(sample)))
    assert abs(z) < z_bound(1)


def test_play_takes_best_response_against_the_expert(capsys):
    """Guards ``nature-game play --nature best_response``: it was refused without driver=."""
    command = ["play", "R1", "--nature", "best_response(budget=0.5)", "--driver", "expert"]
    assert main([*command, "--steps", "5", "--seed", "0"]) == 0
    assert "expert driver against nature's best_response(budget=0.5)" in capsys.readouterr().out


def test_an_explicit_driver_wins_over_the_driver_faced():
    nature = exact.BestResponseNature("random", budget=0.5)
    assert facing(nature, Expert()) is nature


def test_each_pairing_gets_its_own_response():
    """Guards the per-pair answers of a meta-game: one solve never serves another driver.

    The estimated column of the response against each driver agrees with that driver's own
    exact response (the meta-game's units: reward per step, the estimate's standard error).
    """
    rules = Rules(scenarios.get("R1"), horizon=2)
    drivers = {"random": RandomDriver(), "expert": Expert()}
    natures = {"response": nature_policy("best_response")}
    answers = faced(list(natures.values()), list(drivers.values()), np.zeros(4), [0, 0, 1, 1])
    assert [a.driver for a in answers.policies] == list(drivers.values())
    game = estimate(drivers, natures, rules, games=512, steps=40, seed=1)
    for i, driver in enumerate(drivers.values()):
        response = exact.best_response_nature(rules, driver)
        truth = exact.meta_game({"d": driver}, {"n": response}, rules, steps=40).row_payoffs[0, 0]
        z = (game.row_payoffs[i, 0] - truth) / game.standard_errors[i, 0]
        assert abs(z) < z_bound(2)


class Opaque(Policy):
    """A driver that stays, whose action probabilities nobody can read."""

    agent = DRIVER

    def act_batch(self, observation, info):
        return np.ones(len(observation), dtype=np.int64)

    def __repr__(self) -> str:
        return "Opaque()"


def test_a_driver_without_probabilities_is_refused_in_one_line():
    with pytest.raises(ParameterError) as caught:
        nature_game.rollout(Opaque(), "best_response", "R1", games=2, steps=3)
    message = str(caught.value)
    assert message.startswith("the best_response nature cannot answer the driver Opaque()")
    assert "action probabilities are not known" in message and "\n" not in message


def _primitives(rules: Rules) -> list[TabularPolicy]:
    """Two primitives of ``rules``' state space: the uniform one and one that stays."""
    space = StateSpace.of(rules)
    stay = np.zeros((space.n_states, 3))
    stay[:, 1] = 1.0
    return [TabularPolicy.uniform(space), TabularPolicy(stay, space)]


def test_composition_answers_each_primitive_isolated():
    """Guards composition's games on a region alone: each primitive against its own response."""
    rules = Rules(scenarios.get("R1"), horizon=2)
    primitives = _primitives(rules)
    payoffs = sample_payoffs(
        primitives,
        rules,
        nature_policy("best_response"),
        iterations=1,
        games=8,
        steps=10,
        seed=np.random.SeedSequence(0),
    )
    assert payoffs.rewards.shape == (1, 2)


def test_in_context_each_primitive_plays_against_natures_answer_to_it():
    """In context (the default), primitive i's games face the best response to primitive i.

    A road of two regions of two rows, three lanes; the composite of the region before is
    the uniform primitive alone. Region 1's payoffs against ``best_response`` (each game's
    answer found by ``Policy.face``) equal, within sampling, those against
    ``BestResponseNature(driver=primitive i)`` given explicitly, for each ``i``; and the two
    answers differ enough that games answering the wrong primitive would fail. A payoff is
    a mean of ``G`` games' scaled rewards in ``[0, 1]``, so its standard error is at most
    ``0.5 / sqrt(G)``.
    """
    road = Road(np.array([[1, 1, 0], [1, 1, 0], [0, 1, 1], [0, 1, 1]], dtype=float), 2)
    rules = Rules(road, horizon=2)
    primitives = _primitives(rules)
    context = Context(1, np.array([[1.0, 0.0]]))
    games = 16000

    def region_1(nature, seed):
        return sample_payoffs(
            primitives,
            rules,
            nature,
            iterations=1,
            games=games,
            steps=2,
            seed=np.random.SeedSequence(seed),
            context=context,
        ).rewards[0]

    faced_each = region_1(nature_policy("best_response"), 1)
    answering = [
        region_1(exact.BestResponseNature(driver=p), 2 + i) for i, p in enumerate(primitives)
    ]
    tolerance = z_bound(2) * np.sqrt(2) * 0.5 / np.sqrt(games)
    for i in range(2):
        assert abs(faced_each[i] - answering[i][i]) <= tolerance, (i, faced_each, answering)
    # the wrong answer is told apart: the staying primitive against the answer to the other
    assert abs(answering[0][1] - answering[1][1]) > 2 * tolerance, answering
    assert abs(answering[1][0] - answering[0][0]) > 2 * tolerance, answering


# -- docs/nature_agents.md's nature that uses the protocol -----------------------------------


@pytest.fixture
def anticipating(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    (tmp_path / "anticipating_nature.py").write_text(
        next(b for b in blocks if "class Anticipating" in b)
    )
    monkeypatch.syspath_prepend(str(tmp_path))


def test_a_users_nature_that_answers_its_driver_plays_as_documented(anticipating):
    """Guards the protocol for a user's nature: the doc's block runs; each driver is answered."""
    found = re.search(r"<!-- tested: facing -->\n```python\n(.*?)```", DOC.read_text(), re.S)
    assert found, "docs/nature_agents.md has no block marked 'tested: facing'"
    scope: dict = {}
    exec(found[1], scope)  # the documentation's own example
    assert len(scope["frame"]) == 64
    game = scope["game"]
    random, expert = game.row_payoffs[:, 0]
    assert expert < 0 and random < 0
    nature = nature_policy("anticipating_nature:Anticipating")
    drivers = [driver_policy("random"), driver_policy("expert")]
    answers = faced([nature], drivers, np.zeros(2), [0, 1])
    assert [a.driver for a in answers.policies] == drivers
    with pytest.raises(ParameterError, match="answers its driver: play it against one"):
        nature.bind(Rules(scenarios.get("R3")))
