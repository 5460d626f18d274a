//! Scenario files (docs/model.md §7 and §9): parsing, validation, defaults.
//!
//! A file is read in three passes: TOML syntax plus a scan for non-finite
//! numbers anywhere, deserialisation into
//! the raw [`file::ScenarioFile`] (types, unknown keys), and validation into a
//! [`Scenario`] whose invariants the simulator relies on. Every failure is a
//! [`ScenarioError`] naming the file, line and column.

mod error;
pub mod file;
mod overrides;
mod validate;
mod write;

pub use error::ScenarioError;
pub use overrides::{Override, OverrideError};

use crate::environment::{Prism, Target, Workspace};
use crate::integrate::IntegratorParams;
use crate::lspi::pilot::LspiSettings;
use crate::reward::RewardParams;
use crate::router::registry::RouterSpec;
use crate::sensor::SensorParams;
use glam::{DVec2, DVec3};
use std::path::Path;

/// A validated scenario: everything one run needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Run name; defaults to the file's stem (docs/model.md §9).
    pub name: String,
    /// Simulated duration (s).
    pub duration: f64,
    /// Control step (s); paper Sec. 5 uses 0.01 s.
    pub dt: f64,
    /// Seed for anything random (the LSPI router's exploration); in
    /// `[0, 2^63 - 1]`.
    pub seed: u64,
    /// End the run at the first row where the mission is complete.
    pub stop_when_done: bool,
    /// `skyrelay check` warns of a target the sensors cannot reach instead
    /// of refusing the file (docs/guidance.md, "Reachability").
    pub allow_unreachable: bool,
    /// The workspace box `W`.
    pub workspace: Workspace,
    /// Base station position `b` (m).
    pub base_station: DVec3,
    /// Static obstacles `O_k`, in file order.
    pub obstacles: Vec<Prism>,
    /// Targets `T_j`, visited in file order.
    pub targets: Vec<Target>,
    /// Parameters shared by all mobile sensors.
    pub sensors: SensorParams,
    /// Initial states of the mobile sensors `s_1..s_L` (L >= 1).
    pub sensor_starts: Vec<SensorStart>,
    /// The mobile routers, 1 to [`MAX_ROUTERS`] (`[router]` or
    /// `[[router]]`).
    pub routers: Vec<RouterParams>,
    /// The `[comms]` table (docs/network.md); `None` without one: the
    /// paper's disk model with router-base links that always hold.
    pub comms: Option<crate::network::CommsParams>,
    /// Router reward, eqs. (15)-(18).
    pub reward: RewardParams,
    /// Time integration of (5) and (6).
    pub integrator: IntegratorParams,
}

/// A mobile sensor's initial state.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorStart {
    /// Position (m).
    pub position: DVec2,
    /// Heading (rad), wrapped to `(-pi, pi]`.
    pub heading: f64,
    /// Speed (m/s); default 0.
    pub speed: f64,
    /// Its group (`group = "NAME"`), `None` without one.
    pub group: Option<String>,
}

/// The mobile router (docs/model.md §2).
#[derive(Debug, Clone, PartialEq)]
pub struct RouterParams {
    /// Initial position (m); its z is the flight altitude.
    pub position: DVec3,
    /// Initial velocity (m/s); `vz` must be 0.
    pub velocity: DVec3,
    /// `delta_r` (m): coverage radius; paper 1.0.
    pub coverage_radius: f64,
    /// Its controller and the controller's parameters.
    pub controller: RouterSpec,
    /// The sensor group it serves (`group = "NAME"`), `None` without one.
    pub group: Option<String>,
}

/// The most routers in one scenario.
pub const MAX_ROUTERS: usize = 16;

/// The largest scenario file read: 16 MiB. A file at the limits below
/// (100,000 sensors, 10,000 obstacles) is about 6 MB; parsing takes about
/// 60 bytes of memory per byte of TOML (0.87 GB for a 15 MB file), so this
/// bounds `check` and `run` below 1 GiB before a single value is looked at.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// The longest scenario `name` (bytes): it names directories and is
/// copied into every output file.
pub const MAX_NAME_BYTES: usize = 256;

/// The largest `|coordinate|` of any position, and the largest size,
/// radius or height (m): 1,000 km. Beyond it sums and differences of
/// positions lose the precision the controllers need, and figures cannot
/// be drawn.
pub const MAX_COORDINATE: f64 = 1e6;

/// The smallest extent of the workspace on each axis (m).
pub const MIN_EXTENT: f64 = 1e-3;

/// The most mobile sensors in one scenario.
pub const MAX_SENSORS: usize = 100_000;

/// The most obstacles.
pub const MAX_OBSTACLES: usize = 10_000;

/// The most targets.
pub const MAX_TARGETS: usize = 1_000;

/// The most vertices of one polygon.
pub const MAX_VERTICES: usize = 1_000;

/// The most polygon vertices over all obstacles and targets.
pub const MAX_TOTAL_VERTICES: usize = 100_000;

/// The most sensor-obstacle pairs `L x R`. A team of 48 sensors or more
/// finds its obstacles through grids (docs/model.md §6, "Large teams"), so a
/// step usually costs `O(L + R)`; but where the obstacles crowd where the
/// sensors are, the grids prune nothing and a step costs up to `L x R`
/// distance evaluations (a few nanoseconds each: of the order of a second
/// per step at this bound). It admits the scale benchmark's largest case,
/// 16,000 sensors and 8,000 obstacles.
pub const MAX_SENSOR_OBSTACLE_PAIRS: usize = 200_000_000;

/// The paper's control step (Sec. 5), 0.01 s.
pub const PAPER_DT: f64 = 0.01;

/// The most control steps one run may have: 1e8 (about 11.6 days of
/// simulated time at the paper's `dt = 0.01` s, a day at `dt = 0.001` s).
/// Beyond it `dt` is almost certainly a typo, and the run would take hours
/// and fill the disk before it ended.
pub const MAX_STEPS: f64 = 1e8;

/// Why a duration and a control step do not make a time grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TimeGridError {
    /// The duration is not a positive, finite time.
    #[error("duration must be a finite number > 0 s, got {0}")]
    Duration(f64),
    /// One step is longer than the whole run.
    #[error("dt = {dt} s is longer than duration = {duration} s, expected dt <= duration")]
    StepTooLong {
        /// Control step (s).
        dt: f64,
        /// Duration (s).
        duration: f64,
    },
    /// More than [`MAX_STEPS`] steps.
    #[error(
        "duration / dt = {duration:e} s / {dt:e} s gives {steps:e} steps, more than the {MAX_STEPS:e} one run may have; expected a larger dt or a shorter duration"
    )]
    TooManySteps {
        /// Duration (s).
        duration: f64,
        /// Control step (s).
        dt: f64,
        /// `floor(duration / dt + 0.5)`.
        steps: f64,
    },
}

/// Checks the time grid of positive `duration` and `dt` (s): `dt <= duration`
/// (docs/model.md §9) and `N = floor(duration / dt + 0.5)` at most
/// [`MAX_STEPS`].
fn check_time_grid(duration: f64, dt: f64) -> Result<(), TimeGridError> {
    if dt > duration {
        return Err(TimeGridError::StepTooLong { dt, duration });
    }
    let steps = (duration / dt + 0.5).floor();
    if steps > MAX_STEPS || !steps.is_finite() {
        return Err(TimeGridError::TooManySteps { duration, dt, steps });
    }
    Ok(())
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        Self::load_with(path, &[])
    }

    /// Reads a scenario file, replaces the values `overrides` name
    /// (`--set KEY=VALUE`) and validates the result, the overridden values
    /// exactly as if the file held them.
    pub fn load_with(path: &Path, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        let text = Self::read_text(path)?;
        validate::parse_with(&text, path, overrides)
    }

    /// Reads and validates a scenario file like [`Scenario::load_with`],
    /// handing back its text too (for messages that point into it, e.g.
    /// [`ScenarioError::at_target`]).
    pub fn load_text(path: &Path, overrides: &[Override]) -> Result<(Scenario, String), ScenarioError> {
        let text = Self::read_text(path)?;
        let scenario = validate::parse_with(&text, path, overrides)?;
        Ok((scenario, text))
    }

    fn read_text(path: &Path) -> Result<String, ScenarioError> {
        let bytes = crate::fsio::read_input(path, MAX_FILE_BYTES)
            .map_err(|source| ScenarioError::Io { path: path.to_path_buf(), source })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            // Point at the first byte that is not UTF-8.
            let valid = e.utf8_error().valid_up_to();
            let prefix = String::from_utf8_lossy(&e.as_bytes()[..valid]).into_owned();
            ScenarioError::at(path, &prefix, valid..valid, "the file is not valid UTF-8 text, expected a TOML file")
        })?;
        Ok(text)
    }

    /// Reads a learner configuration for `skyrelay train --config`: a TOML
    /// file with one `[lspi]` table of `[router.lspi]`'s keys, where
    /// `policy` defaults to `"none"` (learn from scratch) and learning is
    /// always on. `dt` (s) is the control step the decision period must be
    /// a whole multiple of.
    pub fn load_lspi_config(path: &Path, dt: f64) -> Result<LspiSettings, ScenarioError> {
        let bytes = crate::fsio::read_input(path, MAX_FILE_BYTES)
            .map_err(|source| ScenarioError::Io { path: path.to_path_buf(), source })?;
        let text = String::from_utf8_lossy(&bytes);
        validate::parse_lspi_config(&text, path, dt)
    }

    /// Parses and validates scenario text; `path` names it in messages and
    /// gives the default `name`.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        validate::parse(text, path)
    }

    /// This scenario with `overrides` applied and checked as
    /// [`Scenario::load_with`] does (errors name `<name>.toml`).
    pub fn with_overrides(&self, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        if overrides.is_empty() {
            return Ok(self.clone());
        }
        validate::parse_with(&self.to_toml(), Path::new(&format!("{}.toml", self.name)), overrides)
    }

    /// A scenario from typed values: `sensor_starts` in `workspace` with
    /// `router`; 60 s at `dt = 0.01` s, seed 1, the base station at the
    /// workspace's lower corner, no obstacles or targets, the paper's
    /// sensor parameters and reward, the `exact` integrator. Change any
    /// field, then [`Scenario::validate`] it.
    pub fn new(name: &str, workspace: Workspace, sensor_starts: Vec<SensorStart>, router: RouterParams) -> Scenario {
        Scenario {
            name: name.to_string(),
            duration: 60.0,
            dt: 0.01,
            seed: 1,
            stop_when_done: false,
            allow_unreachable: false,
            base_station: workspace.min,
            workspace,
            obstacles: Vec::new(),
            targets: Vec::new(),
            sensors: SensorParams::PAPER,
            sensor_starts,
            routers: vec![router],
            comms: None,
            reward: RewardParams::PAPER,
            integrator: IntegratorParams::DEFAULT,
        }
    }

    /// Checks a scenario built from values exactly as its file would be
    /// checked ([`Scenario::to_toml`] read back): the validated scenario,
    /// or the error a file would get, located in that text.
    pub fn validate(&self) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml(&self.to_toml(), Path::new(&format!("{}.toml", self.name)))
    }

    /// The first router (the only one in the paper's scenarios).
    pub fn router(&self) -> &RouterParams {
        &self.routers[0]
    }

    /// The first router, mutably.
    pub fn router_mut(&mut self) -> &mut RouterParams {
        &mut self.routers[0]
    }

    /// Whether the run records the network (docs/network.md, "Outputs"):
    /// several routers, a `[comms]` table or a group. Without any of them
    /// every output file is exactly the paper model's.
    pub fn is_network(&self) -> bool {
        self.routers.len() > 1 || self.comms.is_some() || !self.group_names().is_empty()
    }

    /// The columns of this scenario's `trajectory.csv`.
    pub fn trajectory_layout(&self) -> crate::record::TrajectoryLayout {
        let named = !self.group_names().is_empty();
        crate::record::TrajectoryLayout {
            sensors: self.sensor_starts.len(),
            routers: self.routers.len(),
            network: self.is_network(),
            teams: if named { self.teams().count } else { 0 },
        }
    }

    /// The communication parameters: the `[comms]` table's, or the
    /// defaults (the paper's model).
    pub fn comms_params(&self) -> crate::network::CommsParams {
        self.comms.unwrap_or(crate::network::CommsParams::DEFAULT)
    }

    /// The named groups, in order of their first sensor; empty when no
    /// sensor has a group.
    pub fn group_names(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for g in self.sensor_starts.iter().filter_map(|s| s.group.as_ref()) {
            if !names.contains(g) {
                names.push(g.clone());
            }
        }
        names
    }

    /// The teams of the mission: each named group, then the sensors
    /// without a group (when there are any) as one more team; a scenario
    /// without groups is one team. Per sensor and per target, the index of
    /// its team in [`Scenario::group_names`] order (the unnamed team last).
    pub fn teams(&self) -> Teams {
        let names = self.group_names();
        let index = |g: &Option<String>| match g {
            Some(name) => names.iter().position(|n| n == name).unwrap_or(names.len()),
            None => names.len(),
        };
        let sensors: Vec<usize> = self.sensor_starts.iter().map(|s| index(&s.group)).collect();
        let targets: Vec<usize> = self.targets.iter().map(|t| index(&t.group)).collect();
        let unnamed = sensors.contains(&names.len());
        let count = names.len() + usize::from(unnamed);
        let routers = self.routers.iter().map(|r| r.group.as_ref().map(|g| index(&Some(g.clone())))).collect();
        Teams { names, count, sensors, targets, routers }
    }

    /// Number of control steps `N = floor(duration / dt + 0.5)` (docs/model.md §9).
    pub fn steps(&self) -> usize {
        (self.duration / self.dt + 0.5).floor() as usize
    }

    /// Replaces the duration (s), checking it as the file's would be.
    pub fn set_duration(&mut self, duration: f64) -> Result<(), TimeGridError> {
        if !duration.is_finite() || duration <= 0.0 {
            return Err(TimeGridError::Duration(duration));
        }
        check_time_grid(duration, self.dt)?;
        self.duration = duration;
        Ok(())
    }
}

/// The teams of a scenario ([`Scenario::teams`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Teams {
    /// The named groups, in order of their first sensor.
    pub names: Vec<String>,
    /// Number of teams: the named groups, plus one for sensors without a
    /// group when there are such sensors (at least 1).
    pub count: usize,
    /// Per sensor, its team.
    pub sensors: Vec<usize>,
    /// Per target, its team.
    pub targets: Vec<usize>,
    /// Per router, the team it serves (`None`: no group).
    pub routers: Vec<Option<usize>>,
}

impl Teams {
    /// The team's name for files and messages: its group's, or
    /// `"ungrouped"`.
    pub fn name(&self, team: usize) -> &str {
        self.names.get(team).map_or("ungrouped", String::as_str)
    }
}

/// The largest team the paper's gains keep together without actuator
/// limits, measured: 12 generated sensors stay within the workspace, 20
/// are flung to 1e24 m.
pub const LARGE_TEAM: usize = 12;

/// A valid scenario whose start is likely not what its author meant
/// (`skyrelay check` prints these as warnings; a run goes ahead).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StartWarning {
    /// The router starts covering none of the sensors (Def. 3.1): the run
    /// begins disconnected until it gets there.
    #[error(
        "the router starts covering none of the {sensors} sensors: the nearest is {nearest:.3} m away in xy, beyond coverage_radius = {radius} m, so the run starts disconnected"
    )]
    NoSensorCovered {
        /// Team size.
        sensors: usize,
        /// The nearest sensor's xy distance to the router (m).
        nearest: f64,
        /// `delta_r` (m).
        radius: f64,
    },
    /// A large team without actuator limits: eq. (10)'s attraction grows
    /// with the team, and the paper's gains then fling the sensors apart
    /// (20 generated sensors reach 1e24 m).
    #[error(
        "{sensors} sensors without actuator limits ([sensors] v_max, a_max, omega_max): eq. (10)'s pull grows with the team, and teams of more than {LARGE_TEAM} are flung apart (sensors at 1e24 m); set limits, e.g. v_max = 0.3, a_max = 0.5, omega_max = 2.0"
    )]
    LargeTeamWithoutLimits {
        /// Team size.
        sensors: usize,
    },
    /// A potential router (eqs. 24-26) over more sensors than its loop can
    /// hold: with all of them beyond `delta_r / 2` it settles only while
    /// `k3 eta_r N < 2 k4 / dt` (docs/model.md, "How stiff a barrier the
    /// 100 Hz loop holds"), and past that it swings out without bound.
    #[error(
        "router {router}'s potential controller holds it at dt = {dt} s only while fewer than {bound:.2} sensors pull it (k3 eta_r N < 2 k4 / dt, with them beyond delta_r / 2), and it serves up to {sensors}: spread out, they fling it (1,000 sensors in a 32 m grid sent it to 1e15 m in 60 s); lower eta_r below {eta:.6}, or dt"
    )]
    RouterLoopUnstable {
        /// The router, 1-based in file order.
        router: usize,
        /// The sensors it may serve: its group's, or the whole team.
        sensors: usize,
        /// `2 k4 / (dt k3 eta_r)`: the most pulling sensors it holds.
        bound: f64,
        /// `dt` (s).
        dt: f64,
        /// The `eta_r` at which the bound would be `sensors`: `2 k4 / (dt k3 N)`.
        eta: f64,
    },
    /// No router position can cover the whole team at `t = 0`: the
    /// sensors' minimum enclosing circle is wider than the coverage disk.
    #[error(
        "no router position covers the whole team at t = 0: the sensors' enclosing circle has radius {team:.3} m > coverage_radius = {radius} m, so the run starts disconnected whatever the router does"
    )]
    TeamWiderThanCoverage {
        /// The sensors' minimum enclosing circle's radius (m).
        team: f64,
        /// `delta_r` (m).
        radius: f64,
    },
}

impl Scenario {
    /// What is odd about the start: a router that covers no sensor, a team
    /// no single router can cover (Def. 3.1-3.3 at `t = 0`), a large team
    /// without actuator limits, a potential router over more sensors than
    /// its control loop holds.
    pub fn start_warnings(&self) -> Vec<StartWarning> {
        let radius = self.router().coverage_radius;
        let router = self.router().position.truncate();
        let points: Vec<DVec2> = self.sensor_starts.iter().map(|s| s.position).collect();
        let mut out = Vec::new();
        let nearest = points.iter().map(|p| p.distance(router)).fold(f64::INFINITY, f64::min);
        if nearest > radius {
            out.push(StartWarning::NoSensorCovered { sensors: points.len(), nearest, radius });
        }
        let limits = &self.sensors.limits;
        let unlimited = limits.v_max.is_none() && limits.a_max.is_none();
        if points.len() > LARGE_TEAM && unlimited {
            out.push(StartWarning::LargeTeamWithoutLimits { sensors: points.len() });
        }
        if let Some(c) = crate::enclosing::min_enclosing_circle(&points)
            && c.radius > radius
        {
            out.push(StartWarning::TeamWiderThanCoverage { team: c.radius, radius });
        }
        let teams = self.teams();
        for (i, r) in self.routers.iter().enumerate() {
            let RouterSpec::Potential(g) = &r.controller else { continue };
            let served = match teams.routers[i] {
                Some(team) => teams.sensors.iter().filter(|&&t| t == team).count(),
                None => points.len(),
            };
            let bound = g.loop_bound(self.dt);
            if served as f64 >= bound {
                out.push(StartWarning::RouterLoopUnstable {
                    router: i + 1,
                    sensors: served,
                    bound,
                    dt: self.dt,
                    eta: g.eta_holding(served, self.dt),
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod start_tests {
    use super::*;

    #[test]
    fn starts_the_router_cannot_serve_are_named() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper.toml")).unwrap();
        let paper = Scenario::from_toml(&text, Path::new("paper.toml")).unwrap();
        assert_eq!(paper.start_warnings(), vec![]);
        let mut far = paper.clone();
        far.router_mut().position.x += 5.0;
        assert!(matches!(far.start_warnings()[..], [StartWarning::NoSensorCovered { sensors: 3, .. }]));
        let mut narrow = paper.clone();
        narrow.router_mut().coverage_radius = 0.05;
        let w = narrow.start_warnings();
        assert!(w.iter().any(|w| matches!(w, StartWarning::TeamWiderThanCoverage { .. })), "{w:?}");
        let mut big = paper.clone();
        let first = big.sensor_starts[0].clone();
        big.sensor_starts = (0..13)
            .map(|k| SensorStart { position: first.position + DVec2::X * 0.1 * k as f64, ..first.clone() })
            .collect();
        assert!(big.start_warnings().contains(&StartWarning::LargeTeamWithoutLimits { sensors: 13 }));
        big.sensors.limits.v_max = Some(0.3);
        assert!(!big.start_warnings().contains(&StartWarning::LargeTeamWithoutLimits { sensors: 13 }));
    }

    #[test]
    fn a_potential_router_over_more_sensors_than_its_loop_holds_is_named() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper.toml")).unwrap();
        let mut s = Scenario::from_toml(&text, Path::new("paper.toml")).unwrap();
        let unstable = |s: &Scenario| {
            s.start_warnings().into_iter().find(|w| matches!(w, StartWarning::RouterLoopUnstable { .. }))
        };
        let first = s.sensor_starts[0].clone();
        // 2 k4 / (dt k3 eta_r) = 2 (0.85) / (0.01 (0.95) (0.425)) = 421.05.
        for (n, warned) in [(421, false), (422, true)] {
            s.sensor_starts = vec![first.clone(); n];
            let w = unstable(&s);
            assert_eq!(w.is_some(), warned, "{n}: {w:?}");
        }
        let Some(StartWarning::RouterLoopUnstable { router: 1, sensors: 422, bound, eta, .. }) = unstable(&s) else {
            panic!()
        };
        assert!((bound - 421.0526).abs() < 1e-3 && (eta - 0.42405).abs() < 1e-5, "{bound} {eta}");
        // The eta_r it names holds them.
        if let RouterSpec::Potential(g) = &mut s.router_mut().controller {
            g.eta = 0.424;
        }
        assert_eq!(unstable(&s), None);
    }
}
