import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import skyrelay
from skyrelay.envs import RouterEnv, RouterVectorEnv


def test_gymnasium_checker_passes_without_warnings(short_paper):
    for kwargs in [{}, {"action": "discrete"}, {"render_mode": "rgb_array"}]:
        # Made by id, so that the checker can try the other render modes.
        env = gymnasium.make("skyrelay/Router-v0", scenario=short_paper, **kwargs).unwrapped
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env, skip_render_check=False)


def test_made_by_id_with_a_path(short_paper, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(short_paper.to_toml())
    env = gymnasium.make("skyrelay/Router-v0", scenario=str(path))
    obs, info = env.reset(seed=1)
    assert obs.dtype == np.float32 and obs.shape == (3 + 6 * 3,)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert isinstance(reward, float) and type(terminated) is bool and type(truncated) is bool


def test_episodes_end_at_the_duration_or_the_mission(short_paper, paper):
    env = RouterEnv(short_paper)
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
        steps += 1
        done = terminated or truncated
    assert truncated and not terminated and steps == short_paper.steps + 1
    quick = paper.with_overrides({"scenario.stop_when_done": True})
    env = RouterEnv(quick)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
        done = terminated or truncated
    assert terminated and not truncated


def test_generated_scenarios_are_drawn_from_the_seed():
    env = RouterEnv(generate={"sensors": (1, 4)}, max_sensors=4)
    env.reset(seed=3)
    a = env.scenario.to_toml()
    env.reset(seed=4)
    assert env.scenario.to_toml() != a
    env.reset(seed=3)
    assert env.scenario.to_toml() == a
    obs, _ = env.reset(seed=3)
    present = obs[3:].reshape(4, 6)[:, 5]
    assert present.sum() == env.scenario.sensors and np.all(obs[3:].reshape(4, 6)[present == 0] == 0)


def test_render_is_the_top_view(short_paper):
    env = RouterEnv(short_paper, render_mode="rgb_array", render_width=200)
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (200, 200, 3)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) >= 4


def test_bad_actions_raise(short_paper):
    env = RouterEnv(short_paper)
    env.reset(seed=0)
    for bad in [[np.nan, 0.0], [1.0, 2.0, 3.0], "left"]:
        with pytest.raises((ValueError, TypeError)):
            env.step(bad)
    with pytest.raises(ValueError):
        RouterEnv(short_paper, frame_skip=0)
    with pytest.raises(ValueError):
        RouterEnv()


def test_vector_env_equals_single_envs(short_paper):
    n, steps = 4, 700  # past the 501-step episodes: autoreset included
    vec = RouterVectorEnv(n, short_paper.with_overrides({"scenario.duration": 3.0}))
    singles = [RouterEnv(short_paper.with_overrides({"scenario.duration": 3.0})) for _ in range(n)]
    obs, _ = vec.reset(seed=10)
    single_obs = [e.reset(seed=10 + i)[0] for i, e in enumerate(singles)]
    assert np.array_equal(obs, np.stack(single_obs))
    rng = np.random.default_rng(0)
    done = [False] * n
    for _ in range(steps):
        actions = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
        obs, rewards, term, trunc, _ = vec.step(actions)
        for i, e in enumerate(singles):
            if done[i]:
                o, _ = e.reset()
                r, t, u = 0.0, False, False
            else:
                o, r, t, u, _ = e.step(actions[i])
            done[i] = t or u
            assert np.array_equal(obs[i], o) and rewards[i] == r and term[i] == t and trunc[i] == u
    with pytest.raises(ValueError):
        vec.step(np.zeros((n, 3), np.float32))


def test_vector_env_generated_and_discrete():
    vec = RouterVectorEnv(8, generate={}, action="discrete", max_sensors=5)
    obs, _ = vec.reset(seed=1)
    assert obs.shape == (8, 3 + 6 * 5)
    obs, rewards, term, trunc, _ = vec.step(np.full(8, 4))
    assert rewards.shape == (8,) and term.dtype == bool
    assert isinstance(vec.single_action_space, gymnasium.spaces.Discrete)
