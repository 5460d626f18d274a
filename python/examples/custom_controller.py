"""A router of your own in ten lines: fly to the sensors' centroid, leading
it by its velocity, and compare with the paper's potential router.

    python python/examples/custom_controller.py [scenarios/paper.toml]
"""

import sys

import numpy as np

import skyrelay


def lead_the_team(obs, kp=1.0, kd=2.0, lead=0.5):
    """PD towards where the team's centroid will be in `lead` seconds."""
    sensors = obs["sensors"]
    centroid, team_velocity = sensors[:, :2].mean(axis=0), sensors[:, 4:6].mean(axis=0)
    goal = centroid + lead * team_velocity
    u = kp * (goal - obs["position"][:2]) + kd * (team_velocity - obs["velocity"][:2])
    return np.clip(u, -1.0, 1.0)


if __name__ == "__main__":
    scenario = skyrelay.Scenario.load(sys.argv[1] if len(sys.argv) > 1 else "scenarios/paper.toml")
    for name, router in [("potential", "potential"), ("lead the team", lead_the_team)]:
        s = skyrelay.run(scenario, router=router).summary
        print(f"{name:>14}: connected {s['connected_fraction']:.4f}, reward {s['reward_mean']:.2f}, "
              f"effort {s['router_effort']:.2f}")
