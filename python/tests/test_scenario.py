import pickle

import pytest

import skyrelay
from conftest import ROOT


def test_load_to_toml_round_trip(paper):
    again = skyrelay.Scenario.from_toml(paper.to_toml())
    assert again == paper
    assert again.to_toml() == paper.to_toml()
    assert (paper.name, paper.sensors, paper.dt, paper.steps) == ("paper", 3, 0.01, 6000)


def test_bad_files_name_line_and_column(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "scenarios" / "paper.toml").read_text().replace("dt = 0.01", "dt = -0.01"))
    with pytest.raises(ValueError, match=r"bad\.toml:8:\d+: .*dt"):
        skyrelay.Scenario.load(str(bad))
    with pytest.raises(ValueError, match=r"<string>:1:"):
        skyrelay.Scenario.from_toml("[scenario\n")
    with pytest.raises(ValueError, match="cannot read"):
        skyrelay.Scenario.load(str(tmp_path / "missing.toml"))


def test_overrides_are_validated_and_name_the_key(paper):
    s = paper.with_overrides({"router.coverage_radius": 1.2, "scenario.seed": 7, "sensor.0.speed": 0.1})
    assert (s.coverage_radius, s.seed) == (1.2, 7)
    assert paper.coverage_radius != 1.2, "the original is unchanged"
    for bad, key in [
        ({"router.coverage_radius": -1.0}, "router.coverage_radius"),
        ({"router.nope": 1}, "router.nope"),
        ({"sensor.7.speed": 0.0}, "sensor.7.speed"),
        ({"router.coverage_radius": "wide"}, "router.coverage_radius"),
        ({"scenario.duration": float("nan")}, "scenario.duration"),
    ]:
        with pytest.raises(ValueError, match=key.replace(".", r"\.")):
            paper.with_overrides(bad)


def test_scenarios_pickle_as_their_toml(paper):
    back = pickle.loads(pickle.dumps(paper))
    assert back == paper and back.to_toml() == paper.to_toml()


def test_generate_is_seeded():
    a = skyrelay.generate(3, seed=5)
    b = skyrelay.generate(3, seed=5)
    assert [s.to_toml() for s in a] == [s.to_toml() for s in b]
    assert [s.to_toml() for s in a] != [s.to_toml() for s in skyrelay.generate(3, seed=6)]
    assert all(2 <= s.sensors <= 5 for s in a)
    assert all(s.sensors == 1 for s in skyrelay.generate(2, seed=1, sensors=(1, 1)))
    with pytest.raises(ValueError):
        skyrelay.generate(1, seed=1, sensors=(0, 0))


def test_large_teams_are_generated_in_a_workspace_with_room():
    big = skyrelay.generate(1, seed=0, sensors=(300, 300), workspace=(20, 20))
    assert big[0].sensors == 300 and "max = [10.0, 10.0, 1.5]" in big[0].to_toml()
    # The default 3-5 m workspace cannot hold them: the error says what
    # failed and what to ask for.
    with pytest.raises(ValueError, match="failed at its sensors.*larger --workspace"):
        skyrelay.generate(1, seed=0, sensors=(300, 300))
    with pytest.raises(ValueError, match="workspace"):
        skyrelay.generate(1, workspace=(1, 2))


def test_trap_layouts_complete_with_roadmap_guidance():
    traps = skyrelay.generate(2, seed=4, layout="traps", obstacles=(0, 1))
    assert all("[[obstacle]]" in s.to_toml() for s in traps)
    guided = [s.with_overrides({"sensors.guidance": "roadmap"}) for s in traps]
    assert all('guidance = "roadmap"' in s.to_toml() for s in guided)
    assert all(skyrelay.run(s).summary["mission_complete"] for s in guided)
    with pytest.raises(ValueError, match="unknown layout"):
        skyrelay.generate(1, layout="maze")
