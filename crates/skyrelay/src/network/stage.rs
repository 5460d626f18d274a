//! The network's stage of a step (docs/network.md): links and the graph,
//! link events, which router serves which sensor, and the relay tree, kept
//! between steps by the simulation.

use super::assign::{Assignment, Hub, relay_tree};
use super::{BaseLink, Network, NetworkState, Positions};
use crate::agent::{RouterId, SensorId};
use crate::record::{Event, EventKind, NetworkNode};
use crate::scenario::{Scenario, Teams};

/// The network's state carried from step to step.
#[derive(Debug, Clone)]
pub struct NetworkStage {
    network: Network,
    /// This step's links, flags, components and `lambda2`.
    pub state: NetworkState,
    /// Each sensor's and router's path to the base at the previous row
    /// (held as connected before `t_0`, like coverage, docs/model.md §9).
    was_connected: Vec<bool>,
    was_router_connected: Vec<bool>,
    /// Which router serves each sensor.
    pub assignment: Assignment,
    /// Per router, its neighbours in the relay tree (empty lists when the
    /// base link always holds).
    pub relay: Vec<Vec<Hub>>,
    /// The scenario's teams.
    pub teams: Teams,
    /// Per team, whether all of its sensors have a path to the base.
    pub team_connected: Vec<bool>,
    /// Per router, under line of sight, where it relays from while it
    /// serves nobody ([`super::relay::relay_goal`]).
    pub relay_goals: Vec<Option<glam::DVec2>>,
    /// The workspace's xy box (m).
    area: (glam::DVec2, glam::DVec2),
}

impl NetworkStage {
    /// The stage of a run of `scenario`.
    pub fn new(scenario: &Scenario) -> NetworkStage {
        let teams = scenario.teams();
        let (l, k) = (scenario.sensor_starts.len(), scenario.routers.len());
        NetworkStage {
            network: Network::new(scenario.comms_params()),
            state: NetworkState::default(),
            was_connected: vec![true; l],
            was_router_connected: vec![true; k],
            assignment: Assignment::new(&teams.sensors, &teams.routers),
            relay: vec![Vec::new(); k],
            team_connected: vec![true; teams.count],
            teams,
            relay_goals: vec![None; k],
            area: (scenario.workspace.min.truncate(), scenario.workspace.max.truncate()),
        }
    }

    /// The link parameters.
    pub fn comms(&self) -> &super::CommsParams {
        &self.network.params
    }

    /// Evaluates the network at time `t` (s) from `at` and the sensors'
    /// xy distances to the routers (`r * L + i`), pushing `link_lost` and
    /// `link_regained` events (sensors, then routers).
    pub fn evaluate(&mut self, t: f64, at: &Positions<'_>, distances: &[f64], events: &mut Vec<Event>) {
        self.network.evaluate(at, &mut self.state);
        let sensors = self.state.connected.iter().zip(self.was_connected.iter_mut());
        let sensor_nodes = sensors.enumerate().map(|(i, c)| (NetworkNode::Sensor(SensorId(i)), c));
        let routers = self.state.router_connected.iter().zip(self.was_router_connected.iter_mut());
        let router_nodes = routers.enumerate().map(|(r, c)| (NetworkNode::Router(RouterId(r)), c));
        for (node, (&now, before)) in sensor_nodes.chain(router_nodes) {
            if now != *before {
                let kind = if now { EventKind::LinkRegained { node } } else { EventKind::LinkLost { node } };
                events.push(Event { t, kind });
                *before = now;
            }
        }
        self.team_connected.fill(true);
        for (&team, &c) in self.teams.sensors.iter().zip(&self.state.connected) {
            self.team_connected[team] &= c;
        }
        self.assignment.update(distances, at.coverage_radii);
        if let BaseLink::Range(_) = self.network.params.base_link {
            self.relay = relay_tree(at.base, at.routers);
            let comms = self.network.params;
            for (r, goal) in self.relay_goals.iter_mut().enumerate() {
                let idle = !self.assignment.serving.contains(&r);
                *goal = (idle && comms.line_of_sight && !at.obstacles.is_empty())
                    .then(|| {
                        super::relay::relay_goal(
                            r,
                            at.routers,
                            at.base,
                            &comms,
                            &self.relay[r],
                            at.obstacles,
                            self.area,
                        )
                    })
                    .flatten();
            }
        }
    }
}
