"""Batched rollouts: a tidy frame per game, reproducible from one seed."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import nature_game
import scenarios
from nature_game import NATURE, ParameterError, Policy, Rules, UnknownNameError, rollout
from nature_game.policies.policy import DRIVER


class StayDriver(Policy):
    """A user policy: never changes lane."""

    agent = DRIVER

    def act_batch(self, observation, info):
        return np.ones(len(observation), dtype=np.int64)


def test_the_frame_is_tidy_and_consistent():
    frame = rollout("random", "mixture", "fig4", games=32, steps=300, seed=1)
    assert list(frame.columns) == [
        "seed",
        "game",
        "steps",
        "deviations",
        "collisions",
        "reward",
        "lane_use_0",
        "lane_use_1",
        "lane_use_2",
        "lane_use_3",
        "lane_use_4",
    ]
    assert len(frame) == 32 and frame["game"].tolist() == list(range(32))
    assert (frame["steps"] == 300).all() and (frame["seed"] == 1).all()
    lane_use = frame.filter(like="lane_use_")
    np.testing.assert_allclose(lane_use.sum(axis=1), 1.0)
    # with the default rewards a step costs 1 per deviation and 1 per collision
    np.testing.assert_array_equal(frame["reward"], -(frame["deviations"] + frame["collisions"]))
    assert (frame["deviations"] <= 300).all() and (frame["collisions"] > 0).any()


def test_known_answer_all_paved_and_no_cars():
    frame = rollout("random", "none", "R2", games=16, steps=100, seed=0)
    assert (frame[["deviations", "collisions", "reward"]] == 0).all().all()


def test_known_answer_staying_on_the_one_lane_road():
    # R6: only lane 2 is paved; a driver that stays deviates every step off lane 2
    frame = rollout(StayDriver(), "none", "R6", games=200, steps=50, seed=0)
    on_lane_2 = frame["lane_use_2"] == 1.0
    assert set(frame.loc[on_lane_2, "deviations"]) == {0}
    assert set(frame.loc[~on_lane_2, "deviations"]) == {50}
    assert 20 < on_lane_2.sum() < 60  # start lanes are uniform: about 40 of 200


def test_same_seed_same_frame_and_other_seeds_differ():
    a = rollout("random", "mixture", "k", games=8, steps=200, seed=5)
    pd.testing.assert_frame_equal(a, rollout("random", "mixture", "k", games=8, steps=200, seed=5))
    b = rollout("random", "mixture", "k", games=8, steps=200, seed=6)
    assert not a[["deviations", "collisions"]].equals(b[["deviations", "collisions"]])


def test_rollout_is_the_aec_env_with_the_same_seeds():
    """Game 0 of a one-game rollout is an AEC episode seeded the documented way."""
    steps, seed = 120, 3
    frame = rollout("random", "two_cars", "fig5", games=1, steps=steps, seed=seed)
    start, nature_seed, driver_seed = np.random.SeedSequence(seed).spawn(3)
    env = nature_game.env(road="fig5", max_steps=steps)
    env.reset(seed=start)
    rules = env.unwrapped.rules
    nature = nature_game.nature_policy("two_cars", seed=nature_seed).bind(rules)
    driver = nature_game.RandomDriver(seed=driver_seed).bind(rules)
    totals = {"deviation": 0, "collision": 0}
    for agent in env.agent_iter():
        obs, _, term, trunc, info = env.last()
        if term or trunc:
            env.step(None)
            continue
        env.step((nature if agent == NATURE else driver).act(obs, info))
        if agent == DRIVER:
            for key in totals:
                totals[key] += env.infos[DRIVER][key]
    assert frame.loc[0, "deviations"] == totals["deviation"]
    assert frame.loc[0, "collisions"] == totals["collision"]


def test_rules_can_be_given_whole():
    rules = Rules(scenarios.get("R3"), horizon=3, collision_reward=-5.0)
    frame = rollout("random", "mixture", rules, games=4, steps=100, seed=0)
    np.testing.assert_array_equal(frame["reward"], -(frame["deviations"] + 5 * frame["collisions"]))
    with pytest.raises(ParameterError, match="not both"):
        rollout("random", "mixture", rules, horizon=2)


def test_the_frame_round_trips_through_parquet(tmp_path):
    frame = rollout("random", "mixture", "a", games=4, steps=50, seed=0)
    frame.to_parquet(tmp_path / "r.parquet")
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "r.parquet"), frame)


def test_bad_arguments_are_refused():
    with pytest.raises(UnknownNameError, match=r"unknown driver policy \(or policy file\) 'pilot'"):
        rollout("pilot", "mixture", "R1")
    with pytest.raises(UnknownNameError, match="unknown nature strategy"):
        rollout("random", "hail", "R1")
    with pytest.raises(ParameterError, match="acts for nature_0, not for driver_0"):
        rollout(nature_game.nature_policy("mixture"), "mixture", "R1")
    with pytest.raises(ParameterError, match="steps must be a positive integer"):
        rollout("random", "mixture", "R1", steps=0)
    with pytest.raises(ParameterError, match="expected a Policy"):
        rollout(42, "mixture", "R1")
