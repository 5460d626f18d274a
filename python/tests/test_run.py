import csv
import os
import subprocess

import numpy as np
import pytest

import skyrelay
from conftest import ROOT


def read_trajectory(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def test_arrays_have_the_documented_shapes(short_paper):
    r = skyrelay.run(short_paper)
    n = short_paper.steps + 1
    assert r.t.shape == (n,) and r.sensors.shape == (n, 3, 6) and r.routers.shape == (n, 1, 9)
    assert r.covered.shape == (n, 3) and r.covered.dtype == bool
    assert r.connected.shape == (n,) and r.reward.shape == (n,)
    assert r.summary["steps"] == short_paper.steps
    assert r.summary["connected_fraction"] == pytest.approx(r.connected.mean())
    assert r.summary["connected_fraction"] <= r.summary["coverage_bound"] <= 1.0


def test_same_numbers_as_the_written_trajectory_bit_for_bit(short_paper, tmp_path):
    r = skyrelay.run(short_paper)
    r.write(str(tmp_path / "run"))
    header, table = read_trajectory(tmp_path / "run" / "trajectory.csv")
    col = {name: i for i, name in enumerate(header)}
    assert np.array_equal(table[:, col["t"]], r.t)
    assert np.array_equal(table[:, col["s1_x"]], r.sensors[:, 0, 0])
    assert np.array_equal(table[:, col["s3_theta"]], r.sensors[:, 2, 2])
    assert np.array_equal(table[:, col["r_x"]], r.routers[:, 0, 0])
    assert np.array_equal(table[:, col["reward"]], r.reward)
    # Never over a run without overwrite.
    with pytest.raises(ValueError):
        r.write(str(tmp_path / "run"))
    r.write(str(tmp_path / "run"), overwrite=True)


@pytest.mark.skipif(not os.environ.get("SKYRELAY_BIN"), reason="SKYRELAY_BIN (the CLI) not set")
def test_same_numbers_as_the_cli(tmp_path):
    scenario = ROOT / "scenarios" / "paper.toml"
    subprocess.run([os.environ["SKYRELAY_BIN"], "run", str(scenario), "--out", str(tmp_path / "cli"), "-q"], check=True)
    header, table = read_trajectory(tmp_path / "cli" / "trajectory.csv")
    r = skyrelay.run(skyrelay.Scenario.load(str(scenario)))
    col = {name: i for i, name in enumerate(header)}
    for i in range(3):
        assert np.array_equal(table[:, col[f"s{i + 1}_x"]], r.sensors[:, i, 0])
        assert np.array_equal(table[:, col[f"s{i + 1}_v"]], r.sensors[:, i, 3])
    assert np.array_equal(table[:, col["r_y"]], r.routers[:, 0, 1])
    assert np.array_equal(table[:, col["reward"]], r.reward)


def potential_router(eta, k3, k4):
    """Eqs. (24)-(26) in numpy: the gradient of sum 1/2 eta rho^2 over the
    sensors at least delta_r / 2 away, and velocity damping."""

    def control(obs):
        p = obs["position"][:2]
        sensors = obs["sensors"][:, :2]
        far = obs["distances"] >= obs["coverage_radius"] / 2
        grad = (eta * (p - sensors[far])).sum(axis=0)
        u = -k3 * grad - k4 * obs["velocity"][:2]
        return [u[0], u[1], -k4 * obs["velocity"][2]]

    return control


def test_a_python_potential_router_reproduces_the_builtin(paper):
    builtin = skyrelay.run(paper, router="potential")
    mine = skyrelay.run(paper, router=potential_router(0.425, 0.95, 0.85))
    assert np.max(np.abs(mine.routers - builtin.routers)) < 1e-9
    assert np.max(np.abs(mine.reward - builtin.reward)) < 1e-9


def test_an_object_with_control_and_builtin_names(short_paper):
    class Hover:
        def control(self, obs):
            assert obs["sensors"].shape == (3, 6) and obs["covered"].dtype == bool
            return (0.0, 0.0)

    r = skyrelay.run(short_paper, router=Hover())
    assert np.all(r.routers[:, 0, 6:] == 0.0)
    for name in ["potential", "centroid", "mec", "lspi", "lspi-bare"]:
        assert skyrelay.run(short_paper, router=name).summary["steps"] == 500
    assert skyrelay.run(short_paper, integrator="rk4").summary["integrator"] == "rk4"


def test_bad_routers_raise_clear_errors(short_paper):
    def raises(obs):
        raise KeyError("my controller broke")

    with pytest.raises(KeyError, match="my controller broke"):
        skyrelay.run(short_paper, router=raises)
    with pytest.raises(ValueError, match="expected 2 or 3"):
        skyrelay.run(short_paper, router=lambda obs: [1.0])
    with pytest.raises(ValueError, match="non-finite"):
        skyrelay.run(short_paper, router=lambda obs: [float("nan"), 0.0])
    with pytest.raises(ValueError, match="expected 2 or 3 numbers"):
        skyrelay.run(short_paper, router=lambda obs: "fast")
    with pytest.raises(ValueError, match="unknown router"):
        skyrelay.run(short_paper, router="warp-drive")
    with pytest.raises(ValueError, match="callable"):
        skyrelay.run(short_paper, router=42)
    with pytest.raises(ValueError, match="integrator"):
        skyrelay.run(short_paper, integrator="euler")
