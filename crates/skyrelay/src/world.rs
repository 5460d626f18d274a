//! The world a run starts from, built from a [`Scenario`]: the environment
//! (workspace, base station, obstacles as repellers, targets) and the agents
//! at `t = 0`, sensors and routers each in a vector indexed by their ids.

use crate::agent::{MobileRouter, MobileSensor};
use crate::environment::{Repeller, Target, Workspace, repellers};
use crate::scenario::Scenario;
use glam::DVec3;

/// Everything that exists in a run: static environment and agent states.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// The workspace box `W`.
    pub workspace: Workspace,
    /// Base station position `b` (m).
    pub base_station: DVec3,
    /// What repels a sensor: obstacles in file order, then the walls.
    pub repellers: Vec<Repeller>,
    /// Targets in visiting order.
    pub targets: Vec<Target>,
    /// The mobile sensors, indexed by [`crate::agent::SensorId`].
    pub sensors: Vec<MobileSensor>,
    /// The mobile routers, indexed by [`crate::agent::RouterId`].
    pub routers: Vec<MobileRouter>,
}

impl World {
    /// The world of `scenario` at `t = 0`.
    pub fn new(scenario: &Scenario) -> World {
        let sensors = scenario
            .sensor_starts
            .iter()
            .map(|s| MobileSensor { position: s.position, heading: s.heading, speed: s.speed })
            .collect();
        World {
            workspace: scenario.workspace,
            base_station: scenario.base_station,
            repellers: repellers(&scenario.obstacles, &scenario.workspace),
            targets: scenario.targets.clone(),
            sensors,
            routers: scenario
                .routers
                .iter()
                .map(|r| MobileRouter { position: r.position, velocity: r.velocity })
                .collect(),
        }
    }
}
