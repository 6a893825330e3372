"""The Gymnasium view: the driver alone against a fixed nature policy."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from nature_game import GYM_ENV_ID, DriverEnv, ParameterError, nature_policy


@pytest.mark.parametrize(
    ("road", "nature"), [("R3", "mixture"), ("fig5", "two_cars"), ("k", "none")]
)
def test_gymnasium_check_env_passes(road, nature):
    # pytest turns every warning into an error here, so check_env must not even warn
    check_env(
        gymnasium.make(GYM_ENV_ID, road=road, nature=nature).unwrapped, skip_render_check=False
    )


@pytest.mark.parametrize("mode", ["rgb_array", "ansi", "human"])
def test_render_modes_pass_check_env(mode, capsys):
    env = gymnasium.make(GYM_ENV_ID, road="R1", render_mode=mode)
    assert isinstance(env.unwrapped, DriverEnv)
    check_env(env.unwrapped, skip_render_check=False)
    env = DriverEnv(road="R1", render_mode="ansi")
    env.reset(seed=0)
    assert "driver in lane" in env.render()


def test_seeded_episodes_repeat():
    def episode(seed):
        env = DriverEnv(road="fig4", nature="mixture", max_steps=80)
        obs, info = env.reset(seed=seed)
        trace = [obs.tolist()]
        rng = np.random.default_rng(0)
        truncated = False
        while not truncated:
            obs, reward, terminated, truncated, info = env.step(int(rng.integers(3)))
            assert not terminated
            trace.append((obs.tolist(), reward, info))
        return trace

    first = episode(1)
    assert len(first) == 81
    assert first == episode(1)
    assert first != episode(2)


def test_step_reports_the_driver_info_and_reward():
    env = DriverEnv(road="R6", nature="none")
    obs, info = env.reset(seed=0)
    assert set(info) == {"row", "lane"}
    obs, reward, terminated, truncated, info = env.step(1)
    assert info["row"] == 1 and info["lane"] == obs[0]
    assert reward == -float(info["deviation"]) and info["deviation"] == int(obs[0] != 2)


def test_nature_can_be_a_policy_object():
    env = DriverEnv(road="R2", nature=nature_policy("two_cars", p=1.0), horizon=1)
    env.reset(seed=0)
    obs, *_ = env.step(1)
    assert (obs[2:] == 1).sum() == 2  # two cars one row ahead


def test_bad_options_are_refused():
    with pytest.raises(ParameterError, match="render_mode"):
        DriverEnv(road="R1", render_mode="window")
    with pytest.raises(ParameterError, match="horizon"):
        DriverEnv(road="R1", horizon=0)
