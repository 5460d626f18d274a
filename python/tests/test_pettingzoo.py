import pytest

pettingzoo = pytest.importorskip("pettingzoo")
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

from skyrelay.envs import parallel_env  # noqa: E402


def test_parallel_api(short_paper):
    parallel_api_test(parallel_env(short_paper), num_cycles=600)


def test_parallel_seed(short_paper):
    parallel_seed_test(lambda: parallel_env(short_paper))


def test_discrete_and_generated():
    env = parallel_env(generate={}, action="discrete", max_sensors=5)
    parallel_api_test(env, num_cycles=50)
    obs, _ = env.reset(seed=2)
    assert list(obs) == ["router_0"]
