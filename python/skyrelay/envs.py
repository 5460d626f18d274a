"""Gymnasium and PettingZoo environments: the aerial router is the agent
(docs/python.md).

Observation: a float32 vector of ``3 + 6 * max_sensors`` values: the
router's xy velocity (m/s) and its coverage radius (m); then, per sensor slot,
the sensor's xy position relative to the router (m), its xy velocity (m/s),
whether it is covered (1/0) and whether the slot holds a sensor (1) or is
padding (0, with zeros before it), so that teams of different sizes share
one space.

Action: ``[ax, ay]`` in ``[-1, 1]^2`` (float32) scaled by ``max_accel``
(m/s^2), or with ``action="discrete"`` an index into the LSPI router's 3 x 3
acceleration grid (docs/lspi.md). It is held for ``frame_skip`` control steps.

Reward: eq. (15)'s ``rho_c`` of the state after the step minus eq. (17)'s
``u^T R u`` of the applied action (eq. 18 as the LSPI learner is rewarded),
summed over the control steps. ``terminated`` when the mission is complete
(if the scenario stops then), ``truncated`` at its duration.
"""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from ._native import OBS_PER_SENSOR, OBS_ROUTER, EnvCore, Scenario, VecEnvCore

__all__ = ["RouterEnv", "RouterVectorEnv", "RouterParallelEnv", "parallel_env"]

#: Bound of the unbounded observation entries (positions in m, velocities
#: in m/s): scenario coordinates are limited to 1e6 m (docs/model.md §11).
BOUND = 1.0e7

_DEFAULT_COUNTS = {"sensors": (2, 5), "obstacles": (0, 6), "targets": (1, 3)}


def _scenario(scenario):
    if scenario is None or isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, os.PathLike)):
        return Scenario.load(os.fspath(scenario))
    raise TypeError(f"scenario must be a skyrelay.Scenario or a path, got {type(scenario).__name__}")


def _counts(generate):
    if generate is None:
        return None
    unknown = set(generate) - set(_DEFAULT_COUNTS)
    if unknown:
        raise ValueError(f"generate: unknown keys {sorted(unknown)}, expected {sorted(_DEFAULT_COUNTS)}")
    merged = {**_DEFAULT_COUNTS, **generate}

    def pair(v):
        if isinstance(v, int):
            return (v, v)
        a, b = v
        return (int(a), int(b))

    return tuple(pair(merged[k]) for k in ("sensors", "obstacles", "targets"))


def _source(scenario, generate):
    """The fixed scenario or the generate counts, exactly one of them."""
    scenario, counts = _scenario(scenario), _counts(generate)
    if (scenario is None) == (counts is None):
        raise ValueError("give scenario=... or generate={...} (exactly one)")
    return scenario, counts


def _spaces(max_sensors: int, action: str, n_actions: int):
    low = np.full(OBS_ROUTER + OBS_PER_SENSOR * max_sensors, -BOUND, dtype=np.float32)
    high = np.full_like(low, BOUND)
    low[2] = 0.0
    for i in range(max_sensors):
        base = OBS_ROUTER + OBS_PER_SENSOR * i
        low[base + 4 : base + 6] = 0.0
        high[base + 4 : base + 6] = 1.0
    observation = spaces.Box(low, high, dtype=np.float32)
    if action == "discrete":
        return observation, spaces.Discrete(n_actions)
    return observation, spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)


def _continuous(action) -> tuple[float, float]:
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (2,):
        raise ValueError(f"action of shape {a.shape}, expected (2,)")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action {a} is not finite")
    return float(a[0]), float(a[1])


class RouterEnv(gym.Env):
    """The router as a Gymnasium agent (see the module documentation).

    ``scenario``: a ``Scenario`` or a path; or ``generate={"sensors": (2, 5),
    "obstacles": (0, 6), "targets": (1, 3)}`` to draw a generated scenario
    from each episode's seed. ``max_sensors`` pads the observation (default:
    the scenario's team, or the largest generated one).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        scenario=None,
        *,
        generate=None,
        action: str = "continuous",
        max_accel: float = 1.0,
        frame_skip: int = 1,
        max_sensors: int | None = None,
        render_mode: str | None = None,
        render_width: int = 480,
    ):
        scenario, counts = _source(scenario, generate)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}, expected None or 'rgb_array'")
        self._core = EnvCore(scenario, counts, action, max_accel, frame_skip, max_sensors)
        self._discrete = action == "discrete"
        self.observation_space, self.action_space = _spaces(self._core.max_sensors, action, self._core.n_actions)
        self.render_mode = render_mode
        self.render_width = render_width
        self._seeded = False

    @property
    def scenario(self) -> Scenario | None:
        """The current episode's scenario."""
        return self._core.scenario

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(0, 2**63 - 1))
        self._seeded = True
        obs = self._core.reset(seed)
        return obs, {"t": 0.0}

    def step(self, action):
        a = int(action) if self._discrete else _continuous(action)
        obs, reward, terminated, truncated = self._core.step(a)
        return obs, float(reward), bool(terminated), bool(truncated), {"t": self._core.t}

    def render(self):
        if self.render_mode == "rgb_array":
            return self._core.render(self.render_width)
        return None


class RouterVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` ``RouterEnv``s stepped together in Rust, in parallel
    across cores with the GIL released; next-step autoreset. ``reset(seed=s)``
    seeds environment ``i`` with ``s + i``, so a batch equals ``num_envs``
    single environments seeded the same way."""

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        scenario=None,
        *,
        generate=None,
        action: str = "continuous",
        max_accel: float = 1.0,
        frame_skip: int = 1,
        max_sensors: int | None = None,
    ):
        scenario, counts = _source(scenario, generate)
        self._core = VecEnvCore(num_envs, scenario, counts, action, max_accel, frame_skip, max_sensors)
        probe = EnvCore(scenario, counts, action, max_accel, frame_skip, max_sensors)
        self.num_envs = num_envs
        self._discrete = action == "discrete"
        self.single_observation_space, self.single_action_space = _spaces(probe.max_sensors, action, probe.n_actions)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._seeded = False

    def reset(self, *, seed=None, options: dict | None = None):
        if seed is None:
            seeds = [None] * self.num_envs
            if not self._seeded:
                base = int(np.random.SeedSequence().entropy % (2**63 - self.num_envs))
                seeds = [base + i for i in range(self.num_envs)]
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = [None if s is None else int(s) for s in seed]
        self._seeded = True
        return self._core.reset(seeds), {}

    def step(self, actions):
        if self._discrete:
            a = np.ascontiguousarray(actions, dtype=np.int64).reshape(self.num_envs)
        else:
            a = np.ascontiguousarray(actions, dtype=np.float32)
            if a.shape != (self.num_envs, 2):
                raise ValueError(f"actions of shape {a.shape}, expected ({self.num_envs}, 2)")
            if not np.all(np.isfinite(a)):
                raise ValueError("actions must be finite")
        obs, rewards, terminated, truncated = self._core.step(a)
        return obs, rewards, terminated, truncated, {}


try:
    from pettingzoo import ParallelEnv as _ParallelEnv
except ImportError:  # pettingzoo is optional: pip install "./python[pettingzoo]"
    _ParallelEnv = object


class RouterParallelEnv(_ParallelEnv):
    """The routers as PettingZoo agents (``router_0``; one router today),
    with ``RouterEnv``'s observation, action and reward per agent."""

    metadata = {"name": "skyrelay_router_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, scenario=None, **kwargs):
        if _ParallelEnv is object:
            raise ImportError('parallel_env needs pettingzoo: pip install "./python[pettingzoo]"')
        self._env = RouterEnv(scenario, **kwargs)
        self.possible_agents = ["router_0"]
        self.agents = []
        self.render_mode = self._env.render_mode
        self._observation_spaces = {a: self._env.observation_space for a in self.possible_agents}
        self._action_spaces = {a: self._env.action_space for a in self.possible_agents}

    def observation_space(self, agent):
        return self._observation_spaces[agent]

    def action_space(self, agent):
        return self._action_spaces[agent]

    def reset(self, seed=None, options=None):
        self.agents = list(self.possible_agents)
        obs, info = self._env.reset(seed=seed, options=options)
        return {"router_0": obs}, {"router_0": info}

    def step(self, actions):
        obs, reward, terminated, truncated, info = self._env.step(actions["router_0"])
        a = "router_0"
        if terminated or truncated:
            self.agents = []
        return {a: obs}, {a: reward}, {a: terminated}, {a: truncated}, {a: info}

    def render(self):
        return self._env.render()

    def close(self):
        pass


def parallel_env(scenario=None, **kwargs) -> RouterParallelEnv:
    """A PettingZoo ``ParallelEnv`` of the routers (``RouterEnv``'s keywords)."""
    return RouterParallelEnv(scenario, **kwargs)
