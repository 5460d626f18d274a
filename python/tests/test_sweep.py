import importlib.util

import pytest

import skyrelay


def records_without_wall_time(records):
    return [{k: v for k, v in r.items() if k not in ("wall_time", "steps_per_second")} for r in records]


def test_local_sweep_covers_every_cell(short_paper):
    grid = {"router.coverage_radius": [0.8, 1.2]}
    records = skyrelay.sweep([short_paper], ["potential", "centroid"], grid, seeds=[1, 2])
    assert len(records) == 1 * 2 * 2 * 2
    assert [(r["router"], r["router.coverage_radius"], r["seed"]) for r in records[:4]] == [
        ("potential", 0.8, 1),
        ("potential", 0.8, 2),
        ("potential", 1.2, 1),
        ("potential", 1.2, 2),
    ]
    # Each cell is the run of its overridden scenario.
    one = skyrelay.run(short_paper.with_overrides({"router.coverage_radius": 1.2}), router="centroid").summary
    cell = [r for r in records if r["router"] == "centroid" and r["router.coverage_radius"] == 1.2][0]
    assert cell["connected_fraction"] == one["connected_fraction"] and cell["reward_mean"] == one["reward_mean"]
    with pytest.raises(ValueError, match="unknown router"):
        skyrelay.sweep([short_paper], ["nope"])
    with pytest.raises(ValueError, match="router.coverage_radius"):
        skyrelay.sweep([short_paper], ["potential"], {"router.coverage_radius": [-1.0]})


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed")
def test_ray_sweep_equals_the_local_sweep(short_paper):
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        args = ([short_paper], ["potential", "lspi"], {"router.coverage_radius": [0.9, 1.1]}, [1, 3])
        local = skyrelay.sweep(*args, backend="local")
        remote = skyrelay.sweep(*args, backend="ray")
    finally:
        ray.shutdown()
    assert records_without_wall_time(remote) == records_without_wall_time(local)
