//! Scenario files (SPEC sections 7 and 9): parsing, validation, defaults.
//!
//! A file is read in three passes: TOML syntax plus a scan for non-finite
//! numbers anywhere, deserialisation into
//! the raw [`file::ScenarioFile`] (types, unknown keys), and validation into a
//! [`Scenario`] whose invariants the simulator relies on. Every failure is a
//! [`ScenarioError`] naming the file, line and column.

mod error;
pub mod file;
mod validate;

pub use error::ScenarioError;

use crate::geometry::{Shape, Wall};
use crate::integrate::Method;
use crate::lspi::pilot::LspiSettings;
use glam::{DVec2, DVec3};
use std::path::Path;

/// A validated scenario: everything one run needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Run name; defaults to the file's stem (SPEC section 9).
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
    /// The mobile router.
    pub router: RouterParams,
    /// Router reward, eqs. (15)-(18).
    pub reward: RewardParams,
    /// Time integration of (5) and (6).
    pub integrator: IntegratorParams,
}

/// The workspace box `W` (SPEC section 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// Lower corner (m); paper: `(-2, -2, 0)`.
    pub min: DVec3,
    /// Upper corner (m); paper: `(2, 2, 1.5)`.
    pub max: DVec3,
    /// Whether the four vertical faces repel sensors like obstacles (default
    /// true; SPEC section 1).
    pub walls: bool,
}

impl Workspace {
    /// Whether the xy point lies in the closed footprint of `W`.
    pub fn contains_xy(&self, p: DVec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Whether the point lies in the closed box `W`.
    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The four walls as half-planes, in the order `x_min, x_max, y_min,
    /// y_max` (SPEC section 9), whether or not `walls` is on.
    pub fn wall_shapes(&self) -> [(Wall, Shape); 4] {
        let wall = |wall, bound| (wall, Shape::HalfPlane { wall, bound });
        [
            wall(Wall::XMin, self.min.x),
            wall(Wall::XMax, self.max.x),
            wall(Wall::YMin, self.min.y),
            wall(Wall::YMax, self.max.y),
        ]
    }
}

/// A vertical prism: a convex footprint and a height (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Prism {
    /// The footprint in the xy plane.
    pub footprint: Shape,
    /// Height above the ground (m); used for drawing only.
    pub height: f64,
}

/// A target `T_j` (SPEC section 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Its footprint and height.
    pub prism: Prism,
    /// The reference points `o1`, `o2` of `rho_t` (eq. 8), inside the target.
    pub points: [DVec2; 2],
}

/// When the team moves on to the next target (SPEC section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdvanceRule {
    /// Every sensor has measured the current target (default).
    All,
    /// Any sensor has.
    Any,
}

/// A sensor's field of view: a circular sector centred on its heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldOfView {
    /// Range (m); default 0.6.
    pub range: f64,
    /// Half opening angle (rad), in `(0, pi]`; default 0.5236 (30 degrees).
    pub half_angle: f64,
}

impl FieldOfView {
    /// SPEC section 7's default: 0.6 m, and 0.5236 rad as printed there
    /// (30 degrees to four places).
    #[allow(clippy::approx_constant)]
    pub const DEFAULT: FieldOfView = FieldOfView { range: 0.6, half_angle: 0.5236 };
}

/// Optional actuator limits of a mobile sensor (SPEC section 4).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorLimits {
    /// Maximum speed `|v|` (m/s).
    pub v_max: Option<f64>,
    /// Maximum `|a|` (m/s^2).
    pub a_max: Option<f64>,
    /// Maximum `|omega|` (rad/s).
    pub omega_max: Option<f64>,
}

/// Parameters shared by every mobile sensor (Sec. 4.1; paper values Sec. 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams {
    /// `d_osens` (m): a target is measured once `rho_t < d_sens`; paper 0.5.
    pub sensing_distance: f64,
    /// `d_ocol` (m): inter-sensor clearance of eq. (10); paper 0.2.
    pub collision_distance: f64,
    /// `d_oobj` (m): influence distance of obstacles, eq. (12); paper 0.3.
    pub obstacle_distance: f64,
    /// `beta_1 > beta_2 > beta_3 > 0` of Algorithm 1; paper (0.295, 0.125, 0.105).
    pub beta: [f64; 3],
    /// `k0` (1/s): speed damping of eq. (13); paper 0.75.
    pub k0: f64,
    /// `k1` (1/s): heading gain of eq. (14); paper 0.75.
    pub k1: f64,
    /// Body radius (m), for collisions only; 0.06 in the paper scenario.
    pub body_radius: f64,
    /// Field of view (drawing and reporting).
    pub fov: FieldOfView,
    /// Target advance rule.
    pub advance: AdvanceRule,
    /// Actuator limits; none by default.
    pub limits: ActuatorLimits,
}

/// A mobile sensor's initial state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorStart {
    /// Position (m).
    pub position: DVec2,
    /// Heading (rad), wrapped to `(-pi, pi]`.
    pub heading: f64,
    /// Speed (m/s); default 0.
    pub speed: f64,
}

/// Gains of the potential router, eqs. (24)-(26).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PotentialGains {
    /// `eta_r` (1/s^2 per m of potential); paper 0.425.
    pub eta: f64,
    /// `k3`; paper 0.95.
    pub k3: f64,
    /// `k4` (1/s), velocity damping (SPEC section 5 reading); paper 0.85.
    pub k4: f64,
}

impl PotentialGains {
    /// The paper's gains (Sec. 5; SPEC section 7 defaults).
    pub const PAPER: PotentialGains = PotentialGains { eta: 0.425, k3: 0.95, k4: 0.85 };
}

/// Which controller flies the router.
#[derive(Debug, Clone, PartialEq)]
pub enum RouterController {
    /// The potential-field router the paper simulated (SPEC section 5).
    Potential(PotentialGains),
    /// Online LSPI (Algorithm 2, SPEC section 5), trained or learning.
    Lspi(Box<LspiSettings>),
}

/// The mobile router (SPEC section 2).
#[derive(Debug, Clone, PartialEq)]
pub struct RouterParams {
    /// Initial position (m); its z is the flight altitude.
    pub position: DVec3,
    /// Initial velocity (m/s); `vz` must be 0.
    pub velocity: DVec3,
    /// `delta_r` (m): coverage radius; paper 1.0.
    pub coverage_radius: f64,
    /// Controller.
    pub controller: RouterController,
}

/// Router reward parameters, eqs. (15)-(18).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardParams {
    /// `zeta` of eq. (15) (the paper's "eta = 0.5").
    pub zeta: f64,
    /// `tau` (m) of eq. (15); paper 0.275.
    pub tau: f64,
    /// Diagonal `(a, b, c)` of `R_r`, eq. (17); paper 0.5 each.
    pub weights: [f64; 3],
}

impl RewardParams {
    /// The paper's values (Sec. 5; SPEC section 5 and 7 defaults).
    pub const PAPER: RewardParams = RewardParams { zeta: 0.5, tau: 0.275, weights: [0.5; 3] };
}

/// Integration settings (SPEC section 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegratorParams {
    /// The method.
    pub method: Method,
    /// Relative tolerance of `dopri5`; default 1e-6 (ode45's default 1e-3 is
    /// too loose to compare with the closed form).
    pub rtol: f64,
    /// Absolute tolerance of `dopri5`; default 1e-9.
    pub atol: f64,
}

impl IntegratorParams {
    /// SPEC section 7 defaults: `exact`, `rtol = 1e-6`, `atol = 1e-9`.
    pub const DEFAULT: IntegratorParams = IntegratorParams { method: Method::Exact, rtol: 1e-6, atol: 1e-9 };
}

/// The largest scenario file read: 256 MiB (a team of 1,000 sensors and
/// 500 obstacles is about 60 KB).
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// The most control steps one run may have: 1e8 (about 11.6 days of
/// simulated time at the paper's `dt = 0.01` s, a day at `dt = 0.001` s).
/// Beyond it `dt` is almost certainly a typo, and the run would take hours
/// and fill the disk before it ended.
pub const MAX_STEPS: f64 = 1e8;

/// Checks the time grid of positive `duration` and `dt` (s): `dt <= duration`
/// (SPEC section 9) and `N = floor(duration / dt + 0.5)` at most
/// [`MAX_STEPS`].
fn check_time_grid(duration: f64, dt: f64) -> Result<(), String> {
    if dt > duration {
        return Err(format!("dt = {dt} s is longer than duration = {duration} s, expected dt <= duration"));
    }
    let steps = (duration / dt + 0.5).floor();
    if steps > MAX_STEPS || !steps.is_finite() {
        return Err(format!(
            "duration / dt = {duration:e} s / {dt:e} s gives {steps:e} steps, more than the {MAX_STEPS:e} one run may have; expected a larger dt or a shorter duration"
        ));
    }
    Ok(())
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let bytes = crate::output::read_input(path, MAX_FILE_BYTES)
            .map_err(|source| ScenarioError::Io { path: path.to_path_buf(), source })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            // Point at the first byte that is not UTF-8.
            let valid = e.utf8_error().valid_up_to();
            let prefix = String::from_utf8_lossy(&e.as_bytes()[..valid]).into_owned();
            ScenarioError::at(path, &prefix, valid..valid, "the file is not valid UTF-8 text, expected a TOML file")
        })?;
        Self::from_toml(&text, path)
    }

    /// Reads a learner configuration for `skyrelay train --config`: a TOML
    /// file with one `[lspi]` table of `[router.lspi]`'s keys, where
    /// `policy` defaults to `"none"` (learn from scratch) and learning is
    /// always on. `dt` (s) is the control step the decision period must be
    /// a whole multiple of.
    pub fn load_lspi_config(path: &Path, dt: f64) -> Result<LspiSettings, ScenarioError> {
        let bytes = crate::output::read_input(path, MAX_FILE_BYTES)
            .map_err(|source| ScenarioError::Io { path: path.to_path_buf(), source })?;
        let text = String::from_utf8_lossy(&bytes);
        validate::parse_lspi_config(&text, path, dt)
    }

    /// Parses and validates scenario text; `path` names it in messages and
    /// gives the default `name`.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        validate::parse(text, path)
    }

    /// Number of control steps `N = floor(duration / dt + 0.5)` (SPEC 9).
    pub fn steps(&self) -> usize {
        (self.duration / self.dt + 0.5).floor() as usize
    }

    /// Replaces the duration (s), checking it as the file's would be.
    pub fn set_duration(&mut self, duration: f64) -> Result<(), String> {
        if !duration.is_finite() || duration <= 0.0 {
            return Err(format!("duration must be a finite number > 0 s, got {duration}"));
        }
        check_time_grid(duration, self.dt)?;
        self.duration = duration;
        Ok(())
    }
}
