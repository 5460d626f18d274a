//! The simulated world: agent states, typed indices, and the static
//! environment (obstacles and walls) as the sensor controller sees it.

use crate::geometry::{Shape, Wall};
use crate::scenario::Scenario;
use glam::{DVec2, DVec3};

/// Index of a mobile sensor (0-based inside the library; 1-based in files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct SensorId(pub usize);

/// Index of a target in visiting order (0-based; 1-based in files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TargetId(pub usize);

/// Index of an obstacle in file order (0-based; 1-based in files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ObstacleId(pub usize);

impl SensorId {
    /// The 1-based number used in files and messages.
    pub fn number(self) -> usize {
        self.0 + 1
    }
}

impl TargetId {
    /// The 1-based number used in files and messages.
    pub fn number(self) -> usize {
        self.0 + 1
    }
}

impl ObstacleId {
    /// The 1-based number used in files and messages.
    pub fn number(self) -> usize {
        self.0 + 1
    }
}

/// State of a mobile sensor, unicycle model (5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MobileSensor {
    /// `(x_i, y_i)` (m).
    pub position: DVec2,
    /// `theta_i` (rad), kept in `(-pi, pi]`.
    pub heading: f64,
    /// `v_i` (m/s), signed.
    pub speed: f64,
}

/// Control of a mobile sensor, `u_i = [a_i, omega_i]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorInput {
    /// Linear acceleration `a_i` (m/s^2).
    pub accel: f64,
    /// Angular velocity `omega_i` (rad/s).
    pub omega: f64,
}

/// State of the mobile router, double integrator (6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MobileRouter {
    /// `q_r` (m).
    pub position: DVec3,
    /// `q_r'` (m/s).
    pub velocity: DVec3,
}

/// What repels a sensor: an obstacle or a wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RepellerId {
    /// An obstacle of the file.
    Obstacle(ObstacleId),
    /// A face of the workspace (when `walls = true`).
    Wall(Wall),
}

/// One repelling region with its identity.
#[derive(Debug, Clone, PartialEq)]
pub struct Repeller {
    /// Which obstacle or wall.
    pub id: RepellerId,
    /// Its footprint.
    pub shape: Shape,
}

/// The static environment: obstacles in file order, then the walls in the
/// order `x_min, x_max, y_min, y_max` (SPEC section 9).
pub fn repellers(scenario: &Scenario) -> Vec<Repeller> {
    let mut out: Vec<Repeller> = scenario
        .obstacles
        .iter()
        .enumerate()
        .map(|(k, o)| Repeller { id: RepellerId::Obstacle(ObstacleId(k)), shape: o.footprint.clone() })
        .collect();
    if scenario.workspace.walls {
        let walls = scenario.workspace.wall_shapes();
        out.extend(walls.into_iter().map(|(wall, shape)| Repeller { id: RepellerId::Wall(wall), shape }));
    }
    out
}

/// The agents' states at `t = 0`.
pub fn initial_agents(scenario: &Scenario) -> (Vec<MobileSensor>, MobileRouter) {
    let sensors = scenario
        .sensor_starts
        .iter()
        .map(|s| MobileSensor { position: s.position, heading: s.heading, speed: s.speed })
        .collect();
    let router = MobileRouter { position: scenario.router.position, velocity: scenario.router.velocity };
    (sensors, router)
}
