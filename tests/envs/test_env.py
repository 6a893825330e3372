"""The PettingZoo environment: PettingZoo's own test suite, then what the suite cannot see."""

from __future__ import annotations

import pickle
import re
import warnings

import numpy as np
import pettingzoo
import pytest
from gymnasium import spaces
from pettingzoo.test import api_test, parallel_api_test, render_test, seed_test
from pettingzoo.utils.wrappers import BaseWrapper

import nature_game
import scenarios
from nature_game import Engine, IllegalActionError, ParameterError, nature_policy
from nature_game.envs.multilane import raw_env

# PettingZoo's suite asserts what is an API problem (an observation outside its space, a
# dtype other than its space's, a wrong key) and *warns* about the rest. Some of its
# warnings still report a real problem in the data: those fail the tests. The others are
# advice for environments whose agents are alike; ours are not by design (nature observes a
# Dict with its action mask, the driver a Box; nature's action is a lane set, or a
# MultiDiscrete with terrain control, the driver's one of three moves), so the suite advises
# on the difference, and each release may phrase or add such advice ("Agents have different
# action space sizes" came with 1.28). Advice is recorded, never a failure.
PROBLEMS = re.compile(
    r"NaN|infinity|not a numeric dtype|all zeros|not boolean|more than 1 dimension"
    r"|can not be|was not given|dead last turn|No agents present|Reward should be"
    r"|does not have .* defined|has not defined",
    re.IGNORECASE,
)


def run_quietly(check, capsys):
    """Run a PettingZoo check; fail on a warning that reports a real problem."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check()
    capsys.readouterr()
    messages = {str(w.message) for w in caught}
    problems = sorted(m for m in messages if PROBLEMS.search(m))
    assert not problems, problems


@pytest.mark.parametrize("road", scenarios.names())
def test_pettingzoo_suite_on_every_builtin_road(road, capsys):
    run_quietly(lambda: api_test(nature_game.env(road=road), num_cycles=1000), capsys)
    run_quietly(
        lambda: parallel_api_test(nature_game.parallel_env(road=road), num_cycles=1000), capsys
    )
    run_quietly(lambda: seed_test(lambda: nature_game.env(road=road)), capsys)


@pytest.mark.parametrize("road", ["R3", "fig4", "k"])
def test_pettingzoo_suite_with_terrain_control(road, capsys):
    run_quietly(
        lambda: api_test(nature_game.env(road=road, terrain_control=True), num_cycles=1000),
        capsys,
    )
    run_quietly(
        lambda: parallel_api_test(nature_game.parallel_env(road=road, terrain_control=True)),
        capsys,
    )
    run_quietly(lambda: seed_test(lambda: nature_game.env(road=road, terrain_control=True)), capsys)


class _Broken(BaseWrapper):
    """The environment with one fault injected into the driver's observation."""

    def __init__(self, env, fault):
        super().__init__(env)
        self.fault = fault

    def observe(self, agent):
        observation = super().observe(agent)
        if agent != "driver_0":
            return observation
        if self.fault == "dtype":
            return observation.astype(np.float32)
        if self.fault == "outside":
            return observation + 100
        return np.full(observation.shape, np.nan)


@pytest.mark.parametrize("fault", ["dtype", "outside", "nan"])
def test_the_suite_still_fails_on_a_real_problem(fault, capsys):
    """Tolerating advice must not tolerate a broken environment."""
    with pytest.raises(AssertionError):
        run_quietly(lambda: api_test(_Broken(nature_game.env(road="R3"), fault)), capsys)


@pytest.mark.parametrize("road", ["R1", "fig5"])
def test_render_suite(road, capsys):
    run_quietly(
        lambda: render_test(
            lambda render_mode: nature_game.env(road=road, render_mode=render_mode)
        ),
        capsys,
    )


def test_registered_with_pettingzoo():
    env = pettingzoo.make("aec", "nature_game/multilane-v0", road="R2")
    assert isinstance(env.unwrapped, raw_env) and env.unwrapped.rules.road == scenarios.get("R2")
    par = pettingzoo.make("parallel", "nature_game/multilane-v0", road="R2")
    assert isinstance(par, pettingzoo.ParallelEnv)


# -- spaces, the part api_test cannot check (it compares spaces with themselves) ---------


def test_spaces_are_what_the_docstring_says():
    env = nature_game.env(road="fig4", horizon=4)
    nature_obs = env.observation_space("nature_0")
    assert isinstance(nature_obs, spaces.Dict)
    state = nature_obs["observation"]
    assert state.dtype == np.int64
    assert state.low.tolist() == [0, 0, 1, 1, 1, 1, 1]
    assert state.high.tolist() == [14, 4, 5, 5, 5, 5, 5]
    assert nature_obs["action_mask"] == spaces.Box(0, 1, (16,), np.int8)
    driver_obs = env.observation_space("driver_0")
    assert driver_obs.low.tolist() == [0, 0, 1, 1, 1, 1, 1]
    assert driver_obs.high.tolist() == [4, 4, 5, 5, 5, 5, 5]
    assert env.action_space("nature_0") == spaces.Discrete(16)
    assert env.action_space("driver_0") == spaces.Discrete(3)
    terrain = nature_game.env(road="fig4", terrain_control=True)
    assert terrain.action_space("nature_0") == spaces.MultiDiscrete([16, 27])
    mask = terrain.observation_space("nature_0")["action_mask"]
    assert mask == spaces.Tuple(
        (spaces.Box(0, 1, (16,), np.int8), spaces.Box(0, 1, (27,), np.int8))
    )


def test_the_decoding_table_of_the_docstring_is_the_rules():
    doc = nature_game.envs.multilane.__doc__
    rules = nature_game.env(road="R1").unwrapped.rules
    table = {
        "0": [()],
        "1 .. 5": [(0,), (1,), (2,), (3,), (4,)],
        "6, 7, 8, 9": [(0, 1), (0, 2), (0, 3), (0, 4)],
        "10, 11, 12": [(1, 2), (1, 3), (1, 4)],
        "13, 14": [(2, 3), (2, 4)],
        "15": [(3, 4)],
    }
    start = 0
    for label, lane_sets in table.items():
        assert f"| {label} |" in doc
        assert [rules.lanes_of(start + k) for k in range(len(lane_sets))] == lane_sets
        start += len(lane_sets)
    assert start == rules.n_lane_sets


# -- one cycle, infos and rewards -----------------------------------------------------------


def test_infos_rewards_and_turn_order():
    env = nature_game.env(road="R3", horizon=2)
    env.reset(seed=0)
    assert env.agent_selection == "nature_0"
    start = env.infos["driver_0"]
    assert set(start) == {"row", "lane"} and start["row"] == 0
    assert env.infos["nature_0"] == {"spawned": ()}
    obs, *_ = env.last()
    assert obs["observation"].tolist() == [0, start["lane"], 3, 3, 3, 3, 3]
    rules = env.unwrapped.rules
    free = 0 if start["lane"] != 0 else 1
    env.step(rules.action_of((free,)))
    assert env.agent_selection == "driver_0"
    # the world has not advanced yet: the driver sees no car
    assert env.last()[0][2:].tolist() == [3, 3, 3, 3, 3]
    env.step(1)
    info = env.infos["driver_0"]
    assert info["row"] == 1 and info["lane"] == start["lane"]
    assert info["deviation"] == int(start["lane"] not in (1, 3))
    assert info["collision"] == 0
    assert env.infos["nature_0"] == {"spawned": (free,)}
    assert env.rewards == {
        "nature_0": float(info["deviation"]),
        "driver_0": -float(info["deviation"]),
    }
    # nature sees the cycle's reward at its next turn
    assert env.agent_selection == "nature_0"
    assert env.last()[1] == float(info["deviation"])


def test_the_env_is_zero_sum_over_an_episode():
    env = nature_game.env(road="fig5", max_steps=300)
    env.reset(seed=4)
    nature = nature_policy("mixture", seed=5).bind(env.unwrapped.rules)
    totals = dict.fromkeys(env.possible_agents, 0.0)
    for agent in env.agent_iter():
        obs, reward, term, trunc, info = env.last()
        totals[agent] += reward
        if term or trunc:
            env.step(None)
        else:
            env.step(nature.act(obs) if agent == "nature_0" else 1)
    assert totals["driver_0"] == -totals["nature_0"] < 0


def test_max_steps_truncates_both_agents():
    env = nature_game.env(road="R1", max_steps=3)
    env.reset(seed=0)
    cycles = 0
    for agent in env.agent_iter():
        obs, reward, term, trunc, info = env.last()
        if trunc:
            assert cycles == 3 and not term
            env.step(None)
            continue
        env.step(0 if agent == "nature_0" else 1)
        cycles += agent == "driver_0"
    assert env.agents == []


def test_an_action_the_mask_rules_out_raises():
    env = nature_game.raw_env(road="R2", horizon=3)
    env.reset(seed=0)
    rules = env.rules
    env.step(rules.action_of((2,)))
    env.step(1)
    obs, *_ = env.last()
    illegal = rules.action_of((1, 2))
    assert obs["action_mask"][illegal] == 0
    with pytest.raises(
        IllegalActionError,
        match=r"action 10 \(cars in lanes \(1, 2\)\) is ruled out.*lane 2 already holds a car",
    ):
        env.step(illegal)
    assert env.agent_selection == "nature_0"  # nothing happened
    with pytest.raises(IllegalActionError, match="nature_0 must act"):
        env.step(None)
    env.step(0)
    with pytest.raises(IllegalActionError, match=r"driver's action 3 is not in 0\.\.2"):
        env.step(3)


def test_the_wrapped_env_also_refuses_out_of_space_actions():
    env = nature_game.env(road="R2")
    env.reset(seed=0)
    with pytest.raises(AssertionError, match="not in action space"):
        env.step(16)


def test_terrain_mask_in_the_observation():
    env = nature_game.env(road="R2", terrain_control=True)
    env.reset(seed=0)
    rules = env.unwrapped.rules
    for _ in range(4):
        spawn_mask, terrain_mask = env.last()[0]["action_mask"]
        assert terrain_mask.tolist() == [1] + [0] * 26
        env.step(np.array([0, 0]))
        env.step(1)
    spawn_mask, terrain_mask = env.last()[0]["action_mask"]
    assert terrain_mask.all() and spawn_mask.all()
    lane = env.unwrapped.engine.lane[0]
    env.step(np.array([0, rules.terrain.pothole(0, lane)]))
    env.step(1)
    assert env.infos["driver_0"]["deviation"] == 1


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"road": "nowhere"}, "unknown road"),
        ({"render_mode": "video"}, "render_mode must be one of"),
        ({"start_row": 5}, r"start_row must be a row of the road, 0\.\.4"),
        ({"max_steps": 0}, "max_steps must be a positive integer"),
        ({"horizon": -1}, "horizon must be in"),
    ],
)
def test_bad_options_are_refused(kwargs, words):
    with pytest.raises((ParameterError, nature_game.UnknownNameError), match=words):
        nature_game.env(**{"road": "R1", **kwargs})


# -- one engine: the AEC environment is the engine with B = 1 ---------------------------------


@pytest.mark.parametrize("road", ["R3", "fig4", "k"])
def test_env_and_batched_engine_give_identical_trajectories(road):
    """The same start seed and the same actions give the same trajectory, step for step."""
    batch = 6
    rules = nature_game.env(road=road).unwrapped.rules
    engine = Engine(rules, batch_size=batch)
    seeds = np.random.SeedSequence(11).spawn(batch)
    rng = np.random.default_rng(3)
    envs = [nature_game.env(road=road, max_steps=10**6) for _ in range(batch)]
    for env, seed in zip(envs, seeds, strict=True):
        env.reset(seed=seed)
    engine.reset(lane=[env.unwrapped.engine.lane[0] for env in envs])
    for _ in range(400):
        masks = engine.nature_mask()
        nature = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        driver = rng.integers(0, 3, size=batch)
        step = engine.step(nature, driver)
        for b, env in enumerate(envs):
            obs, *_ = env.last()
            np.testing.assert_array_equal(obs["action_mask"], masks[b].astype(np.int8))
            env.step(int(nature[b]))
            env.step(int(driver[b]))
            assert env.infos["driver_0"] == step.driver_info(b)
            assert env.infos["nature_0"]["spawned"] == step.spawned_lanes(b)
            assert env.rewards["driver_0"] == step.reward[b]
            np.testing.assert_array_equal(env.unwrapped.state(), engine.nature_observation()[b])
            np.testing.assert_array_equal(env.observe("driver_0"), engine.driver_observation()[b])


def test_seeded_reset_draws_the_same_start_lane_as_the_engine():
    for seed in range(20):
        env = nature_game.env(road="R1")
        env.reset(seed=seed)
        engine = Engine(env.unwrapped.rules)
        engine.reset(seed=seed)
        assert env.infos["driver_0"]["lane"] == engine.lane[0]


# -- pickling, rendering -----------------------------------------------------------------------


def test_a_pickled_env_goes_on_exactly_where_it_was():
    env = nature_game.env(road="fig4")
    env.reset(seed=2)
    nature = nature_policy("two_cars", seed=1).bind(env.unwrapped.rules)
    for _ in range(30):
        env.step(nature.act(env.last()[0]))
        env.step(2)
    copy = pickle.loads(pickle.dumps(env))
    copy_nature = pickle.loads(pickle.dumps(nature))
    for _ in range(50):
        a, b = nature.act(env.last()[0]), copy_nature.act(copy.last()[0])
        assert a == b
        env.step(a)
        copy.step(b)
        env.step(0)
        copy.step(0)
        assert env.infos == copy.infos and env.rewards == copy.rewards
    np.testing.assert_array_equal(env.unwrapped.state(), copy.unwrapped.state())


def test_ansi_drawing_of_a_known_state():
    env = nature_game.env(road="R3", render_mode="ansi", horizon=3)
    env.reset(seed=0)
    env.unwrapped.engine.set_state(row=1, lane=0, distance=[4, 2, 4, 1, 4])
    text = env.render()
    assert text.splitlines()[:5] == [
        "   4 .#.#.",
        "   3 .X.#.",
        "   2 .#.X.",
        "   1 ^#.#.",
        "     ^ driver in lane 0, row 1;  X car",
    ]
    assert text.splitlines()[5] == "start"


def test_rgb_image_of_a_known_state():
    env = nature_game.env(road="R3", render_mode="rgb_array", horizon=3)
    env.reset(seed=0)
    env.unwrapped.engine.set_state(row=1, lane=0, distance=[4, 2, 4, 1, 4])
    img = env.render()
    cell = 24
    assert img.shape == (4 * cell, 5 * cell, 3) and img.dtype == np.uint8

    def centre(top_row, lane):
        return img[top_row * cell + cell // 2, lane * cell + cell // 2].tolist()

    assert centre(3, 0) == [40, 80, 220]  # the driver, bottom line
    assert centre(1, 1) == [210, 40, 40]  # a car two rows ahead in lane 1
    assert centre(2, 3) == [210, 40, 40]  # a car one row ahead in lane 3
    assert centre(0, 1) == [200, 200, 200]  # paved
    assert centre(0, 0) == [80, 140, 60]  # unpaved


def test_human_mode_prints_and_works_headless(capsys):
    env = nature_game.env(road="R1", render_mode="human")
    env.reset(seed=0)
    env.step(0)
    env.step(1)
    printed = capsys.readouterr().out
    assert "start" in printed and "step 1: reward" in printed
    assert env.render() is None


def test_render_without_a_mode_warns():
    env = nature_game.env(road="R1")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match=re.escape("without specifying any render mode")):
        assert env.render() is None
