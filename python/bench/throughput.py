"""Throughput of the Python package (figures in docs/python.md).

- one RouterEnv.step through Python (paper scenario, one physics step per
  env step): median and 90th percentile over 100,000 steps;
- RouterVectorEnv with 1,024 environments: env-steps per second;
- a 60 s paper run through skyrelay.run against the Rust time inside it.

    python python/bench/throughput.py [--quick]
"""

import argparse
import statistics
import time

import numpy as np

import skyrelay
from skyrelay.envs import RouterEnv, RouterVectorEnv


def single_step(scenario, steps):
    env = RouterEnv(scenario)
    env.reset(seed=0)
    action = np.array([0.1, -0.1], dtype=np.float32)
    times = []
    clock = time.perf_counter_ns
    for _ in range(steps):
        t0 = clock()
        _, _, terminated, truncated, _ = env.step(action)
        times.append(clock() - t0)
        if terminated or truncated:
            env.reset()
    times.sort()
    return statistics.median(times) / 1e3, times[int(0.9 * len(times))] / 1e3


def vector_steps(scenario, num_envs, steps):
    env = RouterVectorEnv(num_envs, scenario)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (num_envs, 2)).astype(np.float32)
    env.step(actions)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(actions)
    return num_envs * steps / (time.perf_counter() - t0)


def whole_run(scenario, repeats):
    python, rust = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = skyrelay.run(scenario)
        python.append(time.perf_counter() - t0)
        rust.append(r.summary["wall_time"])
    return statistics.median(python) * 1e3, statistics.median(rust) * 1e3


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="scenarios/paper.toml")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    scenario = skyrelay.Scenario.load(args.scenario)
    median, p90 = single_step(scenario, 10_000 if args.quick else 100_000)
    print(f"RouterEnv.step: median {median:.2f} us, 90th percentile {p90:.2f} us")
    for n in [1, 64, 1024]:
        rate = vector_steps(scenario, n, 200 if args.quick else 2000)
        print(f"RouterVectorEnv, {n:>5} envs: {rate:,.0f} env-steps/s")
    py, rust = whole_run(scenario, 5 if args.quick else 30)
    print(f"skyrelay.run, 60 s paper run: {py:.2f} ms (Rust inside it: {rust:.2f} ms, ratio {py / rust:.3f})")


if __name__ == "__main__":
    main()
