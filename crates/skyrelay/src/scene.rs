//! `scene.json`: the static world of a run (workspace, base station,
//! obstacles, targets, the sizes that plots and viewers draw), written into
//! every run directory beside the trajectory, so that a run can be drawn
//! without its scenario file (which may have moved, or point at a policy by
//! a relative path).
//!
//! Footprints keep their exact shape (box, circle, polygon); viewers
//! tessellate them with [`Footprint::outline`].

use crate::environment::Prism;
use crate::geometry::{OrientedBox, Shape};
use crate::scenario::Scenario;
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// The `format` tag of a scene file.
pub const FORMAT: &str = "skyrelay-scene";
/// The version this build writes and reads.
pub const VERSION: u32 = 1;

/// What `scene.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// Scenario name.
    pub scenario: String,
    /// Control step (s).
    pub dt: f64,
    /// Workspace lower corner `(x, y, z)` (m).
    pub workspace_min: [f64; 3],
    /// Workspace upper corner (m).
    pub workspace_max: [f64; 3],
    /// Base station position (m).
    pub base_station: [f64; 3],
    /// Static obstacles, in file order.
    pub obstacles: Vec<ScenePrism>,
    /// Targets, in visiting order (target `j` is `targets[j - 1]`).
    pub targets: Vec<ScenePrism>,
    /// Number of mobile sensors L.
    pub sensors: usize,
    /// Sensor body radius (m).
    pub body_radius: f64,
    /// Field-of-view range (m).
    pub fov_range: f64,
    /// Field-of-view half opening angle (rad).
    pub fov_half_angle: f64,
    /// `d_sens` (m): measuring distance.
    pub sensing_distance: f64,
    /// `delta_r` (m): the router's coverage radius.
    pub coverage_radius: f64,
    /// The router controller's name: `"potential"`, `"centroid"`, `"lspi"`,
    /// or that of a controller of the user's
    /// ([`crate::router::RouterController::name`]).
    pub router_controller: String,
    /// Everything needed to recompute every link of a run with a network
    /// (docs/network.md, "Outputs"); absent in the paper's model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<SceneNetwork>,
}

/// The network of a run: routers, link model, groups.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneNetwork {
    /// Every router, in order (router `k` is `routers[k - 1]`).
    pub routers: Vec<SceneRouter>,
    /// `[comms] model`: `"disk"` or `"path_loss"`.
    pub model: String,
    /// Whether obstacle prisms block links.
    pub line_of_sight: bool,
    /// Height of the sensors' antennas (m).
    pub sensor_height: f64,
    /// Router-router range (m); null: unlimited.
    pub router_range: Option<f64>,
    /// `"always"` or `"range"`.
    pub base_link: String,
    /// Router-base range (m) with `base_link = "range"`, else null.
    pub base_range: Option<f64>,
    /// The path-loss parameters with `model = "path_loss"`, else null.
    pub path_loss: Option<crate::network::PathLoss>,
    /// The teams in the order of the `g{k}_target` columns and of
    /// `summary.json`'s `groups`: the named groups, then `"ungrouped"`
    /// when some sensors have no group.
    pub teams: Vec<String>,
    /// Per sensor, its team (0-based index into `teams`).
    pub sensor_teams: Vec<usize>,
    /// Per target, its team.
    pub target_teams: Vec<usize>,
    /// Number of `g{k}_target` columns in `trajectory.csv` (0 without
    /// groups).
    pub team_columns: usize,
}

/// One router of a network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneRouter {
    /// `delta_r` (m).
    pub coverage_radius: f64,
    /// Its controller's name.
    pub controller: String,
    /// The group it serves, null for none.
    pub group: Option<String>,
}

impl SceneNetwork {
    /// The network of `scenario`, `None` in the paper's model.
    pub fn of(scenario: &Scenario) -> Option<SceneNetwork> {
        use crate::network::{BaseLink, LinkModel};
        if !scenario.is_network() {
            return None;
        }
        let c = scenario.comms_params();
        let teams = scenario.teams();
        let layout = scenario.trajectory_layout();
        Some(SceneNetwork {
            routers: scenario
                .routers
                .iter()
                .map(|r| SceneRouter {
                    coverage_radius: r.coverage_radius,
                    controller: r.controller.name().to_string(),
                    group: r.group.clone(),
                })
                .collect(),
            model: c.model_name().to_string(),
            line_of_sight: c.line_of_sight,
            sensor_height: c.sensor_height,
            router_range: c.router_range.is_finite().then_some(c.router_range),
            base_link: match c.base_link {
                BaseLink::Always => "always",
                BaseLink::Range(_) => "range",
            }
            .to_string(),
            base_range: match c.base_link {
                BaseLink::Always => None,
                BaseLink::Range(r) => Some(r),
            },
            path_loss: match c.model {
                LinkModel::Disk => None,
                LinkModel::PathLoss(p) => Some(p),
            },
            teams: (0..teams.count).map(|g| teams.name(g).to_string()).collect(),
            sensor_teams: teams.sensors.clone(),
            target_teams: teams.targets.clone(),
            team_columns: layout.teams,
        })
    }

    /// The link parameters, as the run used them.
    pub fn comms_params(&self) -> crate::network::CommsParams {
        use crate::network::{BaseLink, CommsParams, LinkModel};
        let model = self.path_loss.map_or(LinkModel::Disk, LinkModel::PathLoss);
        CommsParams {
            model,
            line_of_sight: self.line_of_sight,
            sensor_height: self.sensor_height,
            router_range: self.router_range.unwrap_or(f64::INFINITY),
            base_link: self.base_range.map_or(BaseLink::Always, BaseLink::Range),
        }
    }

    /// The columns of `trajectory.csv` for `sensors` sensors.
    pub fn layout(&self, sensors: usize) -> crate::record::TrajectoryLayout {
        crate::record::TrajectoryLayout {
            sensors,
            routers: self.routers.len(),
            network: true,
            teams: self.team_columns,
        }
    }
}

/// A vertical prism: footprint and height (m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenePrism {
    /// The footprint in the xy plane.
    pub footprint: Footprint,
    /// Height above the ground (m).
    pub height: f64,
}

/// A footprint, as in the scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum Footprint {
    /// A box: centre, full size, yaw (rad).
    Box {
        /// Centre (m).
        center: [f64; 2],
        /// Full size along its own axes (m).
        size: [f64; 2],
        /// Rotation from the x axis (rad).
        yaw: f64,
    },
    /// A disc.
    Circle {
        /// Centre (m).
        center: [f64; 2],
        /// Radius (m).
        radius: f64,
    },
    /// A convex polygon.
    Polygon {
        /// Vertices (m), in file order (either orientation).
        vertices: Vec<[f64; 2]>,
    },
}

impl Footprint {
    /// The footprint as a shape; `None` for a polygon that is not strictly
    /// convex (a scene written by hand).
    pub fn shape(&self) -> Option<Shape> {
        Some(match self {
            Footprint::Box { center, size, yaw } => {
                Shape::Box(OrientedBox::new(DVec2::from_array(*center), DVec2::from_array(*size), *yaw))
            }
            Footprint::Circle { center, radius } => {
                Shape::Circle { center: DVec2::from_array(*center), radius: *radius }
            }
            Footprint::Polygon { vertices } => Shape::Polygon(
                crate::geometry::ConvexPolygon::new(vertices.iter().map(|v| DVec2::from_array(*v)).collect()).ok()?,
            ),
        })
    }

    fn of(shape: &Shape) -> Footprint {
        match shape {
            Shape::Box(b) => Footprint::Box { center: b.center.into(), size: (2.0 * b.half).into(), yaw: b.yaw },
            Shape::Circle { center, radius } => Footprint::Circle { center: (*center).into(), radius: *radius },
            Shape::Polygon(p) => Footprint::Polygon { vertices: p.vertices().iter().map(|&v| v.into()).collect() },
            Shape::HalfPlane { .. } => unreachable!("scenario obstacles and targets are bounded"),
        }
    }

    /// The outline as a closed polygon (the first vertex is not repeated),
    /// counter-clockwise; a circle becomes a regular `circle_segments`-gon.
    pub fn outline(&self, circle_segments: usize) -> Vec<DVec2> {
        match self {
            Footprint::Box { center, size, yaw } => {
                OrientedBox::new(DVec2::from(*center), DVec2::from(*size), *yaw).corners().to_vec()
            }
            Footprint::Circle { center, radius } => {
                let n = circle_segments.max(3);
                (0..n)
                    .map(|k| {
                        let a = std::f64::consts::TAU * k as f64 / n as f64;
                        DVec2::new(center[0] + radius * a.cos(), center[1] + radius * a.sin())
                    })
                    .collect()
            }
            Footprint::Polygon { vertices } => {
                let mut v: Vec<DVec2> = vertices.iter().map(|&v| DVec2::from(v)).collect();
                let twice_area: f64 = (0..v.len()).map(|i| v[i].perp_dot(v[(i + 1) % v.len()])).sum();
                if twice_area < 0.0 {
                    v.reverse();
                }
                v
            }
        }
    }

    /// Whether every number is finite and the sizes are positive (a hand-
    /// edited scene is refused rather than drawn wrongly).
    fn is_valid(&self) -> bool {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            Footprint::Box { center, size, yaw } => {
                finite(center) && finite(size) && yaw.is_finite() && size.iter().all(|&s| s > 0.0)
            }
            Footprint::Circle { center, radius } => finite(center) && radius.is_finite() && *radius > 0.0,
            Footprint::Polygon { vertices } => vertices.len() >= 3 && vertices.iter().all(|v| finite(v)),
        }
    }
}

impl Scene {
    /// The scene of a validated scenario.
    pub fn of(scenario: &Scenario) -> Scene {
        let prism = |p: &Prism| ScenePrism { footprint: Footprint::of(&p.footprint), height: p.height };
        Scene {
            format: FORMAT.to_string(),
            version: VERSION,
            scenario: scenario.name.clone(),
            dt: scenario.dt,
            workspace_min: scenario.workspace.min.into(),
            workspace_max: scenario.workspace.max.into(),
            base_station: scenario.base_station.into(),
            obstacles: scenario.obstacles.iter().map(prism).collect(),
            targets: scenario.targets.iter().map(|t| prism(&t.prism)).collect(),
            sensors: scenario.sensor_starts.len(),
            body_radius: scenario.sensors.body_radius,
            fov_range: scenario.sensors.fov.range,
            fov_half_angle: scenario.sensors.fov.half_angle,
            sensing_distance: scenario.sensors.sensing_distance,
            coverage_radius: scenario.router().coverage_radius,
            router_controller: scenario.router().controller.name().to_string(),
            network: SceneNetwork::of(scenario),
        }
    }

    /// The columns of this run's `trajectory.csv`.
    pub fn layout(&self) -> crate::record::TrajectoryLayout {
        match &self.network {
            Some(n) => n.layout(self.sensors),
            None => crate::record::TrajectoryLayout::paper(self.sensors),
        }
    }

    /// Checks a scene read from a file: its format and version, finite
    /// numbers, a non-empty workspace, sensors, valid footprints.
    pub fn check(&self) -> Result<(), SceneError> {
        if self.format != FORMAT {
            return Err(SceneError::Format(self.format.clone()));
        }
        if self.version != VERSION {
            return Err(SceneError::Version(self.version));
        }
        let numbers = [self.dt, self.body_radius, self.fov_range, self.fov_half_angle, self.coverage_radius]
            .into_iter()
            .chain(self.workspace_min)
            .chain(self.workspace_max)
            .chain(self.base_station)
            .chain([self.sensing_distance]);
        if numbers.clone().any(|x| !x.is_finite()) {
            return Err(SceneError::NonFinite);
        }
        if (0..3).any(|k| self.workspace_min[k] >= self.workspace_max[k]) {
            return Err(SceneError::EmptyWorkspace);
        }
        if self.dt <= 0.0 || self.coverage_radius <= 0.0 {
            return Err(SceneError::NotPositive);
        }
        if self.sensors == 0 || self.sensors > MAX_SENSORS {
            return Err(SceneError::Sensors(self.sensors));
        }
        let prisms = self.obstacles.iter().chain(&self.targets);
        if prisms.clone().any(|p| !p.footprint.is_valid() || !p.height.is_finite() || p.height < 0.0) {
            return Err(SceneError::Prism);
        }
        if let Some(n) = &self.network {
            let teams = n.teams.len();
            let radii_ok = n.routers.iter().all(|r| r.coverage_radius.is_finite() && r.coverage_radius > 0.0);
            if n.routers.is_empty()
                || n.routers.len() > crate::scenario::MAX_ROUTERS
                || !radii_ok
                || n.sensor_teams.len() != self.sensors
                || n.target_teams.len() != self.targets.len()
                || n.sensor_teams.iter().chain(&n.target_teams).any(|&g| g >= teams)
                || n.team_columns > teams
            {
                return Err(SceneError::Network);
            }
        }
        Ok(())
    }
}

/// The most sensors a scene may describe.
pub const MAX_SENSORS: usize = 1_000_000;

/// What is wrong with a scene read from a file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// Another `format` tag.
    #[error("format is {0:?}, expected {FORMAT:?}")]
    Format(String),
    /// Another version.
    #[error("version {0} is not supported, expected {VERSION}")]
    Version(u32),
    /// A number is infinite or NaN.
    #[error("a number is not finite")]
    NonFinite,
    /// `min >= max` on some axis.
    #[error("the workspace is empty (min >= max)")]
    EmptyWorkspace,
    /// `dt` or the coverage radius is not positive.
    #[error("dt and coverage_radius must be positive")]
    NotPositive,
    /// No sensors, or more than [`MAX_SENSORS`].
    #[error("{0} sensors, expected 1 to {MAX_SENSORS}")]
    Sensors(usize),
    /// A footprint or height is invalid.
    #[error("an obstacle or target has a non-finite or empty footprint or height")]
    Prism,
    /// The network's routers, teams or counts do not fit the scene.
    #[error("the network's routers, teams or team indices do not fit the scene")]
    Network,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_outline_is_rotated_about_its_centre() {
        let f = Footprint::Box { center: [1.0, 2.0], size: [2.0, 1.0], yaw: std::f64::consts::FRAC_PI_2 };
        let o = f.outline(0);
        // Local (-1, -0.5) rotated by 90 degrees is (0.5, -1).
        assert!((o[0] - DVec2::new(1.5, 1.0)).length() < 1e-12);
        assert!((o[2] - DVec2::new(0.5, 3.0)).length() < 1e-12);
    }

    #[test]
    fn circle_outline_has_its_radius() {
        let o = Footprint::Circle { center: [0.5, 0.0], radius: 2.0 }.outline(16);
        assert_eq!(o.len(), 16);
        assert!(o.iter().all(|p| ((*p - DVec2::new(0.5, 0.0)).length() - 2.0).abs() < 1e-12));
    }

    #[test]
    fn paper_scene_round_trips_and_is_valid() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
        let scene = Scene::of(&Scenario::load(&path).unwrap());
        assert_eq!(scene.check(), Ok(()));
        assert_eq!((scene.sensors, scene.obstacles.len(), scene.targets.len()), (3, 4, 2));
        let text = serde_json::to_string(&scene).unwrap();
        assert_eq!(serde_json::from_str::<Scene>(&text).unwrap(), scene);
        let mut bad = scene.clone();
        bad.version = 2;
        assert_eq!(bad.check(), Err(SceneError::Version(2)));
        assert!(bad.check().unwrap_err().to_string().contains("version 2"));
    }
}
