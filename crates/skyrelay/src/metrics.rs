//! Run metrics: `summary.json` (docs/model.md §8), accumulated as a
//! [`Recorder`] while the run goes.

use crate::record::{Event, EventKind, Flow, Frame, RecordError, Recorder};
use serde::{Deserialize, Serialize};

/// What `summary.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Integration method.
    pub integrator: String,
    /// Control step (s).
    pub dt: f64,
    /// Steps integrated: N, or fewer when stopped early (rows = steps + 1).
    pub steps: usize,
    /// `steps * dt` (s).
    pub sim_time: f64,
    /// Whether every target was measured.
    pub mission_complete: bool,
    /// Time of the `mission_complete` event (s), null if not complete.
    pub completion_time: Option<f64>,
    /// Time at which the team advanced past each target (s), null if never.
    pub target_times: Vec<Option<f64>>,
    /// Fraction of rows with the network connected (Def. 3.3).
    pub connected_fraction: f64,
    /// Fraction of rows where the sensors' minimum enclosing circle has
    /// radius at most the router's coverage radius: an upper bound on the
    /// connected fraction of any single router on this run
    /// ([`crate::enclosing`]); null when not computed (older files, or a
    /// recorder made without a coverage radius).
    #[serde(default)]
    pub coverage_bound: Option<f64>,
    /// Per sensor, the fraction of rows in which it was covered.
    pub coverage_fraction: Vec<f64>,
    /// The longest outage (s): a run of rows not connected lasts from its
    /// first row to the next connected row, or to the run's last row when
    /// it never ends (a run never connected: its whole `sim_time`).
    /// docs/model.md §10.
    pub longest_outage: f64,
    /// Minimum over rows, sensors, obstacles and walls of `rho_o -
    /// body_radius` (m); null with no obstacles and walls off.
    pub min_obstacle_clearance: Option<f64>,
    /// Minimum distance between two sensors (m); null with one sensor.
    pub min_sensor_separation: Option<f64>,
    /// Number of collision events.
    pub collisions: usize,
    /// Mean of `Upsilon` over rows.
    pub reward_mean: f64,
    /// Minimum of `Upsilon` over rows.
    pub reward_min: f64,
    /// `sum_{k < steps} |u_r,k|^2 dt` (m^2/s^3).
    pub router_effort: f64,
    /// Wall-clock time of the simulation (s); not deterministic.
    pub wall_time: f64,
    /// `steps / wall_time`; not deterministic.
    pub steps_per_second: f64,
    /// What ran: null in files written before it, and from a recorder
    /// made without a scenario ([`SummaryRecorder::new`]).
    #[serde(default)]
    pub provenance: Option<Provenance>,
    /// The network's figures, in a run with one (docs/network.md); absent
    /// from the paper model's summaries.
    #[serde(default, skip_serializing_if = "Option::is_none", flatten)]
    pub network: Option<NetworkSummary>,
}

/// What `summary.json` adds in a run with a network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetworkSummary {
    /// Mean over rows of the graph's algebraic connectivity.
    pub lambda2_mean: f64,
    /// Its minimum over rows (0 whenever the graph was disconnected).
    pub lambda2_min: f64,
    /// Largest number of connected components in a row.
    pub components_max: usize,
    /// Per team (the order of `scene.json`'s `teams`).
    pub groups: Vec<GroupSummary>,
    /// Per router, `sum_{k < steps} |u_r,k|^2 dt` (m^2/s^3); they sum to
    /// `router_effort`.
    pub router_efforts: Vec<f64>,
    /// Per router, the fraction of rows with a path to the base.
    pub router_connected_fraction: Vec<f64>,
}

/// One team's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupSummary {
    /// Its name (`"ungrouped"` for the sensors without a group).
    pub name: String,
    /// Fraction of rows where every sensor of the team has a path to the
    /// base.
    pub connected_fraction: f64,
    /// Whether it measured all its targets.
    pub mission_complete: bool,
    /// When (s), null if never.
    pub completion_time: Option<f64>,
}

/// Which run a summary describes (docs/model.md §8): enough to tell two
/// results apart and to run one again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The router controllers that flew, by name, `+`-joined in router order.
    pub router: String,
    /// The weights a learned router started from
    /// ([`crate::lspi::policy::theta_checksum`]); null for the others.
    pub policy_checksum: Option<String>,
    /// The scenario's seed.
    pub seed: u64,
    /// Integration method.
    pub integrator: String,
    /// `delta_r` (m).
    pub coverage_radius: f64,
    /// The skyrelay version that ran it.
    pub skyrelay_version: String,
    /// FNV-1a (64 bits, hex) of the scenario as run
    /// ([`crate::Scenario::to_toml`] after overrides): equal hashes, equal
    /// scenarios.
    pub scenario_hash: String,
}

impl Provenance {
    /// The provenance of a run of `scenario`, before its routers are known.
    pub fn of(scenario: &crate::scenario::Scenario) -> Provenance {
        Provenance {
            router: scenario.router().controller.name().to_string(),
            policy_checksum: None,
            seed: scenario.seed,
            integrator: scenario.integrator.method.name().to_string(),
            coverage_radius: scenario.router().coverage_radius,
            skyrelay_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario_hash: crate::lspi::policy::checksum_of(scenario.to_toml().as_bytes()),
        }
    }
}

/// `2^-64`: rewards are summed scaled by it, so that the sum of up to 2^64
/// finite rewards cannot overflow, and their mean is always finite. A power
/// of two scales exactly: the mean is bit for bit the unscaled one (unless
/// rewards are below 1e-289).
const SUM_SCALE: f64 = 1.0 / 18_446_744_073_709_551_616.0;

impl Summary {
    /// The first non-finite value, named: a run whose totals exceed double
    /// precision (e.g. `router_effort` summed over many huge controls) even
    /// though each row is finite. Such a summary is never written.
    pub fn first_non_finite(&self) -> Option<(&'static str, f64)> {
        let named = [
            ("sim_time", Some(self.sim_time)),
            ("longest_outage", Some(self.longest_outage)),
            ("reward_mean", Some(self.reward_mean)),
            ("reward_min", Some(self.reward_min)),
            ("router_effort", Some(self.router_effort)),
            ("min_obstacle_clearance", self.min_obstacle_clearance),
            ("min_sensor_separation", self.min_sensor_separation),
            ("completion_time", self.completion_time),
            ("lambda2_mean", self.network.as_ref().map(|n| n.lambda2_mean)),
        ];
        named.into_iter().find_map(|(name, v)| v.filter(|x| !x.is_finite()).map(|x| (name, x)))
    }
}

/// Accumulates a [`Summary`] from frames and events.
#[derive(Debug, Clone)]
pub struct SummaryRecorder {
    scenario: String,
    integrator: String,
    rows: usize,
    last_step: usize,
    connected_rows: usize,
    covered_rows: Vec<usize>,
    /// Step of the first row of the outage going on, if any.
    outage_start: Option<usize>,
    /// Longest finished outage, in steps.
    longest_outage: usize,
    /// Times of the steps (and `dt`).
    clock: crate::clock::Clock,
    min_clearance: Option<f64>,
    min_separation: Option<f64>,
    collisions: usize,
    /// Sum of `Upsilon` over rows, times [`SUM_SCALE`].
    reward_sum: f64,
    reward_min: f64,
    effort: f64,
    previous_effort: Option<f64>,
    target_times: Vec<Option<f64>>,
    completion_time: Option<f64>,
    /// `delta_r` (m) for the coverage bound, and the rows within it.
    coverage_radius: Option<f64>,
    bound_rows: usize,
    /// Scratch: the sensors' xy positions of a row.
    points: Vec<glam::DVec2>,
    provenance: Option<Provenance>,
    /// The network's accumulators, in a run with one.
    network: Option<NetworkTotals>,
}

/// What [`SummaryRecorder`] sums for [`NetworkSummary`].
#[derive(Debug, Clone, Default)]
struct NetworkTotals {
    /// Sum of `lambda2` times [`SUM_SCALE`].
    lambda2_sum: f64,
    lambda2_min: f64,
    components_max: usize,
    names: Vec<String>,
    team_connected_rows: Vec<usize>,
    team_completion: Vec<Option<f64>>,
    efforts: Vec<f64>,
    previous_efforts: Vec<f64>,
    router_connected_rows: Vec<usize>,
}

fn min_opt(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, None) | (None, x) => x,
    }
}

impl SummaryRecorder {
    /// A recorder for a run of `scenario`, with its coverage bound.
    pub fn for_scenario(scenario: &crate::scenario::Scenario) -> Self {
        let mut recorder =
            Self::new(&scenario.name, scenario.integrator.method.name(), scenario.targets.len(), scenario.dt);
        // The bound is a single router's (docs/coverage.md).
        if scenario.routers.len() == 1 {
            recorder = recorder.with_coverage_bound(scenario.router().coverage_radius);
        }
        recorder.provenance = Some(Provenance::of(scenario));
        if scenario.is_network() {
            let teams = scenario.teams();
            let k = scenario.routers.len();
            recorder.network = Some(NetworkTotals {
                lambda2_min: f64::INFINITY,
                names: (0..teams.count).map(|g| teams.name(g).to_string()).collect(),
                team_connected_rows: vec![0; teams.count],
                team_completion: vec![None; teams.count],
                efforts: vec![0.0; k],
                previous_efforts: vec![0.0; k],
                router_connected_rows: vec![0; k],
                ..NetworkTotals::default()
            });
        }
        recorder
    }

    /// Also computes the coverage bound for a router of coverage radius
    /// `delta_r` (m).
    pub fn with_coverage_bound(mut self, delta_r: f64) -> Self {
        self.coverage_radius = Some(delta_r);
        self
    }

    /// A recorder for a scenario with `targets` targets and step `dt` (s).
    pub fn new(scenario: &str, integrator: &str, targets: usize, dt: f64) -> Self {
        Self {
            scenario: scenario.to_string(),
            integrator: integrator.to_string(),
            rows: 0,
            last_step: 0,
            connected_rows: 0,
            covered_rows: Vec::new(),
            outage_start: None,
            longest_outage: 0,
            clock: crate::clock::Clock::new(dt),
            min_clearance: None,
            min_separation: None,
            collisions: 0,
            reward_sum: 0.0,
            reward_min: f64::INFINITY,
            effort: 0.0,
            previous_effort: None,
            target_times: vec![None; targets],
            completion_time: None,
            coverage_radius: None,
            bound_rows: 0,
            points: Vec::new(),
            provenance: None,
            network: None,
        }
    }

    /// The longest outage in steps, counting one still going on up to the
    /// last row.
    fn longest_outage_steps(&self) -> usize {
        let open = self.outage_start.map_or(0, |start| self.last_step - start);
        self.longest_outage.max(open)
    }

    /// The summary; `wall_time` (s) is the measured simulation time.
    pub fn finish(&self, wall_time: f64) -> Summary {
        let rows = self.rows.max(1) as f64;
        Summary {
            scenario: self.scenario.clone(),
            integrator: self.integrator.clone(),
            dt: self.clock.dt(),
            steps: self.last_step,
            sim_time: self.clock.time(self.last_step),
            mission_complete: self.completion_time.is_some(),
            completion_time: self.completion_time,
            target_times: self.target_times.clone(),
            connected_fraction: self.connected_rows as f64 / rows,
            coverage_bound: self.coverage_radius.map(|_| self.bound_rows as f64 / rows),
            coverage_fraction: self.covered_rows.iter().map(|c| *c as f64 / rows).collect(),
            longest_outage: self.clock.time(self.longest_outage_steps()),
            min_obstacle_clearance: self.min_clearance,
            min_sensor_separation: self.min_separation,
            collisions: self.collisions,
            reward_mean: self.reward_sum / rows / SUM_SCALE,
            reward_min: self.reward_min,
            router_effort: self.effort,
            wall_time,
            steps_per_second: if wall_time > 0.0 { self.last_step as f64 / wall_time } else { 0.0 },
            provenance: self.provenance.clone(),
            network: self.network.as_ref().map(|n| {
                let completion =
                    |g: usize| if n.names.len() == 1 { self.completion_time } else { n.team_completion[g] };
                NetworkSummary {
                    lambda2_mean: n.lambda2_sum / rows / SUM_SCALE,
                    lambda2_min: if self.rows == 0 { 0.0 } else { n.lambda2_min },
                    components_max: n.components_max,
                    groups: (0..n.names.len())
                        .map(|g| GroupSummary {
                            name: n.names[g].clone(),
                            connected_fraction: n.team_connected_rows[g] as f64 / rows,
                            mission_complete: completion(g).is_some(),
                            completion_time: completion(g),
                        })
                        .collect(),
                    router_efforts: n.efforts.clone(),
                    router_connected_fraction: n.router_connected_rows.iter().map(|c| *c as f64 / rows).collect(),
                }
            }),
        }
    }
}

impl Recorder for SummaryRecorder {
    /// Records the routers that fly in the provenance.
    fn begin(&mut self, layout: &crate::record::RunLayout) -> Result<(), RecordError> {
        if let Some(p) = &mut self.provenance {
            p.router = layout.controllers.join("+");
            let policies: Vec<&str> = layout.policies.iter().flatten().map(String::as_str).collect();
            p.policy_checksum = (!policies.is_empty()).then(|| policies.join("+"));
        }
        Ok(())
    }

    fn frame(&mut self, f: &Frame<'_>) -> Result<Flow, RecordError> {
        if let Some(e) = self.previous_effort {
            self.effort += e;
        }
        // Every router's `|u_r|^2`, summed in router order.
        let effort: f64 = f.routers.iter().map(|r| r.input.length_squared()).sum();
        self.previous_effort = Some(effort * self.clock.dt());
        if let (Some(n), Some(nf)) = (&mut self.network, &f.network) {
            // Per router, the effort of the previous row's control, as the total.
            for ((e, p), r) in n.efforts.iter_mut().zip(n.previous_efforts.iter_mut()).zip(f.routers) {
                if self.previous_effort.is_some() {
                    *e += *p;
                }
                *p = r.input.length_squared() * self.clock.dt();
            }
            n.lambda2_sum += nf.lambda2 * SUM_SCALE;
            n.lambda2_min = n.lambda2_min.min(nf.lambda2);
            n.components_max = n.components_max.max(nf.components);
            for (count, c) in n.team_connected_rows.iter_mut().zip(nf.team_connected) {
                *count += usize::from(*c);
            }
            for (count, c) in n.router_connected_rows.iter_mut().zip(nf.router_connected) {
                *count += usize::from(*c);
            }
        }
        if self.covered_rows.len() < f.sensors.len() {
            self.covered_rows.resize(f.sensors.len(), 0);
        }
        for (count, s) in self.covered_rows.iter_mut().zip(f.sensors) {
            *count += usize::from(s.covered);
        }
        if f.connected {
            self.connected_rows += 1;
            if let Some(start) = self.outage_start.take() {
                self.longest_outage = self.longest_outage.max(f.step - start);
            }
        } else if self.outage_start.is_none() {
            self.outage_start = Some(f.step);
        }
        if let Some(delta_r) = self.coverage_radius {
            self.points.clear();
            self.points.extend(f.sensors.iter().map(|s| glam::DVec2::new(s.x, s.y)));
            self.bound_rows += usize::from(crate::enclosing::fits_in_radius(&mut self.points, delta_r));
        }
        self.min_clearance = min_opt(self.min_clearance, f.min_clearance);
        self.min_separation = min_opt(self.min_separation, f.min_separation);
        self.reward_sum += f.reward * SUM_SCALE;
        self.reward_min = self.reward_min.min(f.reward);
        self.rows += 1;
        self.last_step = f.step;
        Ok(Flow::Continue)
    }

    fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        match e.kind {
            EventKind::TargetAdvanced { target, .. } => self.target_times[target.0] = Some(e.t),
            EventKind::MissionComplete => self.completion_time = Some(e.t),
            EventKind::Collision { .. } => self.collisions += 1,
            EventKind::GroupComplete { group } => {
                if let Some(n) = &mut self.network {
                    n.team_completion[group] = Some(e.t);
                }
            }
            _ => {}
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::RouterFrame;

    fn frame(step: usize, reward: f64, u: f64) -> (RouterFrame, usize, f64) {
        let router =
            RouterFrame { position: glam::DVec3::ZERO, velocity: glam::DVec3::ZERO, input: glam::DVec3::X * u };
        (router, step, reward)
    }

    /// Found by fuzzing: finite rewards near -f64::MAX summed to -inf. The
    /// mean stays finite; an effort total past double precision is named.
    #[test]
    fn huge_finite_rows_give_a_finite_mean() {
        let mut rec = SummaryRecorder::new("s", "exact", 0, 0.5);
        for k in 0..4 {
            let (router, step, reward) = frame(k, -1.5e308, 1.3e154);
            let f = Frame {
                step,
                t: step as f64 * 0.5,
                sensors: &[],
                routers: &[router],
                connected: false,
                reward,
                target: None,
                min_clearance: None,
                min_separation: None,
                last: k == 3,
                network: None,
            };
            let _ = rec.frame(&f).unwrap();
        }
        let s = rec.finish(0.0);
        assert_eq!(s.reward_mean, -1.5e308);
        assert_eq!(s.first_non_finite(), Some(("router_effort", f64::INFINITY)));
    }
}
