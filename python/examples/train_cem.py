"""Train a router with the cross-entropy method, in pure numpy, on the
batched environment, and compare it with the paper's potential router.

The policy is linear in three features per axis, clipped to the action box:
the offset from the router to the sensors' centroid (m), the team's mean
velocity relative to the router's (m/s), and the offset to the farthest
sensor (m). Each generation flies a population of candidate policies at
once, one per environment of a RouterVectorEnv stepped in Rust.

    python python/examples/train_cem.py [scenarios/paper.toml] [--generations 10]
"""

import argparse

import numpy as np

import skyrelay
from skyrelay.envs import RouterVectorEnv

OBS_ROUTER, PER_SENSOR = 3, 6


def features(obs):
    """(batch, 3, 2): centroid offset, relative team velocity, farthest offset."""
    vr = obs[:, 0:2]
    slots = obs[:, OBS_ROUTER:].reshape(obs.shape[0], -1, PER_SENSOR)
    present = slots[:, :, 5:6]
    count = present.sum(axis=1)
    rel = slots[:, :, 0:2]
    centroid = (rel * present).sum(axis=1) / count
    team_v = (slots[:, :, 2:4] * present).sum(axis=1) / count
    dist = np.where(present[:, :, 0] > 0, np.linalg.norm(rel, axis=2), -1.0)
    far = rel[np.arange(obs.shape[0]), dist.argmax(axis=1)]
    return np.stack([centroid, team_v - vr, far], axis=1)


def act(theta, obs):
    """theta: (batch, 3) weights; returns (batch, 2) actions in [-1, 1]."""
    return np.clip(np.einsum("bf,bfa->ba", theta, features(obs)), -1.0, 1.0).astype(np.float32)


def evaluate(scenario, thetas):
    """Each candidate's mean reward over one episode (one env each)."""
    env = RouterVectorEnv(len(thetas), scenario)
    obs, _ = env.reset(seed=0)
    total = np.zeros(len(thetas))
    alive = np.ones(len(thetas), dtype=bool)
    steps = 0
    while alive.any():
        obs, reward, term, trunc, _ = env.step(act(thetas, obs))
        total += np.where(alive, reward, 0.0)
        alive &= ~(term | trunc)
        steps += 1
    return total / steps


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenario", nargs="?", default="scenarios/paper.toml")
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--population", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    scenario = skyrelay.Scenario.load(args.scenario)
    rng = np.random.default_rng(args.seed)
    mean, std = np.zeros(3), np.full(3, 1.0)
    elite = max(2, args.population // 5)
    for g in range(args.generations):
        thetas = mean + std * rng.standard_normal((args.population, 3))
        scores = evaluate(scenario, thetas)
        best = thetas[np.argsort(scores)[-elite:]]
        mean, std = best.mean(axis=0), best.std(axis=0) + 0.02
        print(f"generation {g + 1}: best {scores.max():.3f}, mean {scores.mean():.3f}, theta {np.round(mean, 3)}")

    def learned(obs_dict):
        # The same policy on skyrelay.run's observation dictionary.
        p, v = obs_dict["position"][:2], obs_dict["velocity"][:2]
        s = obs_dict["sensors"]
        rel = s[:, :2] - p
        f = np.stack([rel.mean(axis=0), s[:, 4:6].mean(axis=0) - v, rel[np.linalg.norm(rel, axis=1).argmax()]])
        return np.clip(mean @ f, -1.0, 1.0)

    mine = skyrelay.run(scenario, router=learned).summary
    base = skyrelay.run(scenario, router="potential").summary
    print(f"learned:   connected {mine['connected_fraction']:.4f}, reward {mine['reward_mean']:.2f}")
    print(f"potential: connected {base['connected_fraction']:.4f}, reward {base['reward_mean']:.2f}")
    print("beats the potential router on reward" if mine["reward_mean"] > base["reward_mean"] else "does not beat it")


if __name__ == "__main__":
    main()
