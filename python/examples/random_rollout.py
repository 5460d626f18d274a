"""A random policy in the Gymnasium environment, one episode.

    python python/examples/random_rollout.py
"""

import gymnasium as gym

import skyrelay  # noqa: F401  (registers skyrelay/Router-v0)

env = gym.make("skyrelay/Router-v0", scenario="scenarios/paper.toml")
obs, info = env.reset(seed=0)
total, steps, done = 0.0, 0, False
while not done:
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    total, steps, done = total + reward, steps + 1, terminated or truncated
print(f"{steps} steps, mean reward {total / steps:.3f}, ended at t = {info['t']:.2f} s")
