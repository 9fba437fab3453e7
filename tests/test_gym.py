"""The gymnasium adapter tentarl/Navigation-v0 passes gymnasium's env checker."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tentarl.envs  # noqa: F401  (registers tentarl/Navigation-v0)
from tentarl.envs.gym_env import ENV_ID, NavigationGymEnv


def test_registered_and_checker_passes():
    assert ENV_ID in gym.registry
    env = gym.make(ENV_ID, map="t2d", max_steps=50)
    check_env(env.unwrapped, skip_render_check=True)


def test_episode_and_seeding():
    env = NavigationGymEnv(map="t0s", use_depth_camera=False)
    obs, info = env.reset(seed=4)
    assert env.observation_space.contains(obs)
    assert info["step_count"] == 0
    obs2, _ = env.reset(seed=4)
    for k in obs:
        np.testing.assert_array_equal(obs[k], obs2[k])
    obs, reward, terminated, truncated, info = env.step(0)
    assert env.observation_space.contains(obs) and isinstance(reward, float)
    assert info["step_count"] == 1
    with pytest.raises(ValueError, match="action"):
        env.step(10_000)
    env.close()


def test_render_mode_refused():
    with pytest.raises(ValueError, match="render_mode"):
        NavigationGymEnv(map="t0s", render_mode="human")
