"""The gymnasium environment: spaces, one episode of a simple policy, the
checker of gymnasium."""

import numpy as np
import gymnasium
from gymnasium.utils.env_checker import check_env

import wmr_mpc.gym  # registers wmr_mpc/Tracking-v0

env = gymnasium.make("wmr_mpc/Tracking-v0", preview=5)
print("observation:", env.observation_space.shape, "action:", env.action_space,
      "steps per episode:", env.unwrapped.steps)
check_env(env.unwrapped)

def episode(policy, seed=0):
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total, steps = total + reward, steps + 1
        if terminated or truncated:
            return total, steps, terminated, info["error"]

# No torque: the reference runs away, the episode ends when the error passes max_error.
print("zero torque: return %.1f after %d steps, terminated %s, error %.3f m" % episode(lambda o: np.zeros(2, np.float32)))
