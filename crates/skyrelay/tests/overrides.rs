//! `--set KEY=VALUE` overrides (docs/studies.md): applied before
//! validation, checked like the file's own values, errors naming the
//! override.

mod common;

use skyrelay::{Override, Scenario, ScenarioError};
use std::path::Path;

fn set(list: &[&str]) -> Vec<Override> {
    list.iter().map(|s| s.parse().unwrap_or_else(|e| panic!("{e}"))).collect()
}

fn paper_with(list: &[&str]) -> Result<Scenario, ScenarioError> {
    Scenario::load_with(&common::scenario_path("paper.toml"), &set(list))
}

#[test]
fn overrides_replace_values_like_an_edited_file() {
    let s = paper_with(&["router.coverage_radius=1.2", "sensors.beta=[0.3,0.12,0.1]", "scenario.duration=90"]).unwrap();
    let edited = common::paper_text().replacen("coverage_radius = 1.0", "coverage_radius = 1.2", 1).replacen(
        "duration = 60.0",
        "duration = 90.0",
        1,
    );
    let mut expected = Scenario::from_toml(&edited, Path::new("paper.toml")).unwrap();
    expected.sensors.beta = [0.3, 0.12, 0.1];
    assert_eq!(s, expected);
    // A key the file leaves out, a bare word, a table of an array.
    let s = paper_with(&["integrator.method=rk4", "sensor.1.speed=0.25", "scenario.seed=7"]).unwrap();
    assert_eq!(s.integrator.method.name(), "rk4");
    assert_eq!((s.sensor_starts[1].speed, s.seed), (0.25, 7));
    // No override: the file as it is.
    assert_eq!(paper_with(&[]).unwrap(), common::load("paper.toml"));
    // The same overrides on the scenario's values.
    let again = common::load("paper.toml").with_overrides(&set(&[
        "integrator.method=rk4",
        "sensor.1.speed=0.25",
        "scenario.seed=7",
    ]));
    assert_eq!(again.unwrap(), s);
}

#[test]
fn a_bad_value_names_the_override() {
    for (list, expected) in [
        (&["router.coverage_radius=-1"][..], "--set router.coverage_radius=-1: coverage_radius"),
        (&["router.coverage_radius=\"far\""][..], "--set router.coverage_radius=\"far\": invalid type"),
        (&["router.colour=1"][..], "--set router.colour=1: unknown field `colour`"),
        (&["sensors.beta=[1,2]"][..], "--set sensors.beta=[1,2]:"),
        (&["sensor.9.speed=1"][..], "--set sensor.9.speed=1: `sensor` has 3 entries"),
        (&["scenario.duration.x=1"][..], "--set scenario.duration.x=1: `duration` is a float"),
        (&["scenario.dt=1.0e400"][..], "--set scenario.dt=1.0e400:"),
        (&["integrator.method=midpoint"][..], "--set integrator.method=\"midpoint\": unknown variant"),
        (&["router.coverage_radius=1.1", "scenario.seed=-3"][..], "--set scenario.seed=-3: seed must be"),
    ] {
        let e = paper_with(list).expect_err(expected);
        let text = e.to_string();
        assert!(matches!(e, ScenarioError::Override { .. }), "{text}");
        assert!(text.contains(expected), "`{text}` lacks `{expected}`");
        assert!(text.contains("paper.toml"), "{text}");
    }
}

#[test]
fn errors_in_the_file_still_point_at_the_file() {
    let text = common::paper_text().replacen("dt = 0.01", "dt = -0.01", 1);
    let line = text.lines().position(|l| l.contains("dt = -0.01")).unwrap() + 1;
    let e = Scenario::from_toml(&text, Path::new("bad.toml")).unwrap_err();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, &text).unwrap();
    let with = Scenario::load_with(&file, &set(&["router.coverage_radius=1.2"])).unwrap_err();
    match (e, with) {
        (ScenarioError::Invalid { line: a, .. }, ScenarioError::Invalid { line: b, .. }) => {
            assert_eq!((a, b), (line, line));
        }
        other => panic!("{other:?}"),
    }
    // An override can mend the file.
    assert_eq!(Scenario::load_with(&file, &set(&["scenario.dt=0.01"])).unwrap(), common::load("paper.toml"));
}

#[test]
fn a_cohesion_radius_decouples_the_sensors_from_the_coverage_radius() {
    use skyrelay::record::MemoryRecorder;
    let sensors_path = |s: &Scenario| {
        let mut mem = MemoryRecorder::default();
        skyrelay::Simulation::new(s).run(&mut mem).unwrap();
        mem.sensors.iter().map(|f| (f.x, f.y, f.theta)).collect::<Vec<_>>()
    };
    let paper = paper_with(&[]).unwrap();
    // cohesion_radius = delta_r / 2 is the paper's coupling, exactly.
    let same = paper_with(&["sensors.cohesion_radius=0.5"]).unwrap();
    assert_eq!(sensors_path(&same), sensors_path(&paper));
    // A wider router with the cohesion held: the same sensor paths.
    let wide = paper_with(&["sensors.cohesion_radius=0.5", "router.coverage_radius=1.4"]).unwrap();
    assert_eq!(sensors_path(&wide), sensors_path(&paper));
    // Without it, the team spreads further apart.
    let coupled = paper_with(&["router.coverage_radius=1.4"]).unwrap();
    assert_ne!(sensors_path(&coupled), sensors_path(&paper));
}
