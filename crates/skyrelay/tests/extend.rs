//! The extension points, used from outside the crate as a user would: a
//! router controller, a communication model and a recorder of one's own,
//! and the built-in centroid router chosen from a scenario file.

mod common;

use glam::DVec3;
use skyrelay::comms::{CommsModel, DiskModel, NetworkView};
use skyrelay::output::{RunOptions, write_simulation};
use skyrelay::record::{Event, Flow, Frame, MemoryRecorder, RecordError, Recorder, RunLayout};
use skyrelay::router::registry::RouterSpec;
use skyrelay::router::{RouterContext, RouterController, StepOutcome};
use skyrelay::rundir::RunData;
use skyrelay::sim::{SimError, Simulation};
use skyrelay::{Scenario, ScenarioError};
use std::path::Path;

/// Hovers where it starts, and counts what it observed.
#[derive(Debug, Default)]
struct Hover {
    steps: usize,
    observed: usize,
    reward_sum: f64,
}

impl RouterController for Hover {
    fn name(&self) -> &str {
        "hover"
    }
    fn control(&mut self, cx: &RouterContext<'_>) -> DVec3 {
        assert_eq!(cx.step, self.steps, "one call per step, in order");
        assert_eq!(cx.distances.len(), cx.sensors.len());
        assert_eq!(cx.reward_for(DVec3::ZERO), cx.rho_c);
        self.steps += 1;
        -cx.router().velocity
    }
    fn observe(&mut self, outcome: &StepOutcome) {
        self.observed += 1;
        self.reward_sum += outcome.reward;
    }
}

#[test]
fn a_user_router_flies_writes_and_comes_back() {
    let mut scenario = common::load("paper.toml");
    scenario.set_duration(2.0).unwrap();
    let (summary, hover) = Simulation::run_summary(&scenario, Hover::default()).unwrap();
    assert_eq!((hover.steps, hover.observed), (201, 201));
    assert!((summary.reward_mean - hover.reward_sum / 201.0).abs() < 1e-12);

    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("hover");
    let sim = Simulation::builder(&scenario).router(Box::new(Hover::default())).build();
    let written = write_simulation(sim, &dir, &RunOptions::default()).unwrap();
    let run = RunData::read(&dir).unwrap();
    assert_eq!(run.scene.router_controller, "hover");
    assert_eq!(run.summary, written);
    // Hovering from rest, the router never moves.
    assert!(run.trajectory.router[0].iter().all(|x| *x == scenario.router().position.x));
}

/// Covers nobody: every sensor is out of reach.
#[derive(Debug)]
struct Jammed;

impl CommsModel for Jammed {
    fn name(&self) -> &str {
        "jammed"
    }
    fn evaluate(&self, view: &NetworkView<'_>, covered: &mut [bool]) -> bool {
        assert_eq!(covered.len(), view.sensors.len());
        covered.fill(false);
        false
    }
}

#[test]
fn the_communication_model_decides_coverage() {
    let mut scenario = common::load("paper.toml");
    scenario.set_duration(1.0).unwrap();
    let disk = Simulation::builder(&scenario).comms(Box::new(DiskModel)).build().run_into_memory().unwrap();
    let plain = Simulation::run_to_memory(&scenario).unwrap();
    assert_eq!(disk.rows, plain.rows, "the disk model is the default");
    let jammed = Simulation::builder(&scenario).comms(Box::new(Jammed)).build().run_into_memory().unwrap();
    assert!(jammed.rows.iter().all(|r| !r.connected));
    assert!(jammed.sensors.iter().all(|f| !f.covered));
    // Controllers and sensors are unaffected: the same motion.
    assert_eq!(
        jammed.sensors.iter().map(|f| f.x).collect::<Vec<_>>(),
        plain.sensors.iter().map(|f| f.x).collect::<Vec<_>>()
    );
}

/// Stops the run at `t >= until`, checks the layout it was told, and can
/// fail on demand.
struct Until {
    until: f64,
    told: Option<RunLayout>,
    fail_at: Option<usize>,
}

impl Recorder for Until {
    fn begin(&mut self, layout: &RunLayout) -> Result<(), RecordError> {
        assert!(self.told.is_none(), "begin comes once");
        self.told = Some(layout.clone());
        Ok(())
    }
    fn event(&mut self, _: &Event) -> Result<(), RecordError> {
        assert!(self.told.is_some(), "begin comes first");
        Ok(())
    }
    fn frame(&mut self, f: &Frame<'_>) -> Result<Flow, RecordError> {
        if self.fail_at == Some(f.step) {
            return Err(RecordError::new("until.log", std::io::Error::other("disk on fire")));
        }
        Ok(if f.t >= self.until { Flow::Stop } else { Flow::Continue })
    }
}

#[test]
fn recorders_are_told_the_layout_can_stop_and_name_their_failure() {
    let scenario = common::load("paper.toml");
    let mut rec = (MemoryRecorder::default(), Until { until: 0.5, told: None, fail_at: None });
    Simulation::new(&scenario).run(&mut rec).unwrap();
    assert_eq!(rec.0.rows.len(), 51, "rows 0..=50, stopped at t = 0.5 s");
    let layout = rec.1.told.unwrap();
    assert_eq!((layout.trajectory.sensors, layout.trajectory.routers, layout.steps), (3, 1, 6000));
    assert_eq!(layout.controllers, ["potential"]);
    assert_eq!(layout.trajectory.columns().len(), layout.trajectory.width());

    let mut failing = Until { until: f64::INFINITY, told: None, fail_at: Some(3) };
    let e = Simulation::new(&scenario).run(&mut failing).unwrap_err();
    assert!(matches!(e, SimError::Record(_)));
    assert!(e.to_string().contains("until.log: disk on fire"), "{e}");
}

#[test]
fn the_centroid_router_from_a_scenario_file() {
    let text = common::paper_text()
        .replace("controller = \"potential\"", "controller = \"centroid\"\ncentroid = { kp = 1.5, kd = 2.5 }");
    let scenario = Scenario::from_toml(&text, Path::new("centroid.toml")).unwrap();
    let RouterSpec::Centroid(g) = scenario.router().controller else { panic!("not the centroid router") };
    assert_eq!((g.kp, g.kd), (1.5, 2.5));
    let sim = Simulation::new(&scenario);
    assert_eq!(sim.controllers()[0].name(), "centroid");

    let bad = common::paper_text()
        .replace("controller = \"potential\"", "controller = \"centroid\"\ncentroid = { kp = -1.0 }");
    let e = Scenario::from_toml(&bad, Path::new("bad.toml")).unwrap_err();
    let ScenarioError::Invalid { line, ref message, .. } = e else { panic!("{e}") };
    assert!(message.contains("centroid kp"), "{message}");
    assert_eq!(line, bad.lines().position(|l| l.starts_with("centroid = ")).unwrap() + 1);
    let unknown = common::paper_text().replace("controller = \"potential\"", "controller = \"nearest\"");
    let e = Scenario::from_toml(&unknown, Path::new("bad.toml")).unwrap_err();
    assert!(
        e.to_string().contains("unknown controller `nearest`, expected one of `potential`, `centroid`, `lspi`"),
        "{e}"
    );
    let typo = common::paper_text().replace("k3 = 0.95", "k_3 = 0.95");
    let e = Scenario::from_toml(&typo, Path::new("bad.toml")).unwrap_err();
    assert!(e.to_string().contains("unknown key `k_3` in `potential`, expected one of `eta`, `k3`, `k4`"), "{e}");
}
