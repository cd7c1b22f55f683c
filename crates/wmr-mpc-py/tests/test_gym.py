"""``wmr_mpc.gym.TrackingEnv``: gymnasium's own checker, seeding, and the
observation, action and reward the module documents."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import wmr_mpc
from conftest import require

gymnasium = require("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from wmr_mpc.gym import TrackingEnv  # noqa: E402


def test_passes_the_env_checker_without_warnings():
    env = gymnasium.make("wmr_mpc/Tracking-v0", disable_env_checker=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    noisy = wmr_mpc.Scenario()
    noisy.update({"plant.noise.x": 0.01, "plant.noise.omega": 0.1})
    env = gymnasium.make("wmr_mpc/Tracking-v0", scenario=noisy, initial_offset_std=(0.1, 0.1, 0.05), disable_env_checker=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return np.array(out)


def test_reset_seeds_the_noise_and_the_initial_pose():
    s = wmr_mpc.Scenario()
    s.update({"plant.noise.x": 0.05, "plant.noise.phi": 0.02})
    env = TrackingEnv(s, initial_offset_std=(0.2, 0.2, 0.1))
    actions = np.random.default_rng(0).uniform(-1, 1, size=(10, 2))
    a = rollout(env, 5, actions)
    assert np.array_equal(a, rollout(env, 5, actions))
    assert not np.array_equal(a[0], rollout(env, 6, actions)[0])


def test_observation_action_and_reward_as_documented():
    s = wmr_mpc.Scenario()
    env = TrackingEnv(s, preview=3, effort_weight=0.5)
    assert env.observation_space.shape == (5 + 2 * 3,)
    assert env.action_space.low.tolist() == [-1, -1] and env.action_space.high.tolist() == [1, 1]
    obs, info = env.reset(seed=0)
    # The start of paper-circle: centre of mass (2.5, 0), heading pi/2, the
    # output point 0.2 m ahead at (2.5, 0.2); the reference at (2, 0),
    # moving along +y. In the body frame the error (0.5, 0.2) is (0.2, -0.5).
    assert obs[:2] == pytest.approx([0.2, -0.5], abs=1e-6)
    assert obs[2] == pytest.approx(0.0, abs=1e-6)
    assert obs[3:5].tolist() == [0.0, 0.0]
    ahead = 2.0 * np.array([[math.cos(t), math.sin(t)] for t in 0.05 * np.arange(1, 4)]) - [2.5, 0.2]
    body = ahead @ np.array([[0.0, 1.0], [-1.0, 0.0]]).T  # rotate by -pi/2
    assert obs[5:] == pytest.approx(body.ravel(), abs=1e-6)
    assert info["error"] == pytest.approx(math.hypot(0.5, 0.2))

    action = np.array([0.5, -0.25], dtype=np.float32)
    obs, reward, terminated, truncated, info = env.step(action)
    assert info["torque"] == pytest.approx(action * s.plant.torque_limit)
    # Reward: minus the squared true error after the step and the effort.
    plant = wmr_mpc.Plant(s)
    plant.step(action.astype(float) * s.plant.torque_limit)
    ref = wmr_mpc.Reference(s).sample(s.controller.mpc.dt)[0]
    error = np.hypot(*(plant.output_point - ref))
    assert info["error"] == pytest.approx(error, rel=1e-12)
    assert reward == pytest.approx(-(error**2 + 0.5 * float(action @ action)), rel=1e-6)
    assert not terminated and not truncated


def test_episodes_end_by_truncation_or_with_a_penalty():
    s = wmr_mpc.Scenario()
    s.duration = 0.5
    env = TrackingEnv(s)
    env.reset(seed=0)
    for k in range(10):
        _, _, terminated, truncated, _ = env.step([0.0, 0.0])
        assert not terminated
        assert truncated == (k == 9)
    # Full torque one way: the error grows past max_error; the last reward
    # pays for every step left.
    s.duration = 30.0
    env = TrackingEnv(s, max_error=0.8)
    env.reset(seed=0)
    for k in range(600):
        _, reward, terminated, truncated, info = env.step([1.0, -1.0])
        if terminated:
            break
    assert terminated and not truncated and info["error"] > 0.8
    left = 600 - (k + 1)
    assert reward <= -(0.8**2) * (1 + env.effort_weight) * left


def test_refuses_what_it_cannot_drive():
    s = wmr_mpc.Scenario()
    s.controller.output = "twist"
    with pytest.raises(ValueError, match='controller.output = "twist"'):
        TrackingEnv(s)
    s = wmr_mpc.Scenario()
    s.plant.torque_limit = math.inf
    with pytest.raises(ValueError, match="plant.torque_limit = inf"):
        TrackingEnv(s)
    with pytest.raises(ValueError, match="preview = -1"):
        TrackingEnv(preview=-1)
    env = TrackingEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action = "):
        env.step([math.nan, 0.0])
