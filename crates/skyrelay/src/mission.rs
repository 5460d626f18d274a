//! Progress through the target sequence (Sec. 4.1, docs/model.md §4): which
//! target the team pursues and which sensors have measured it.

use crate::agent::{MobileSensor, SensorId};
use crate::environment::{Target, TargetId};
use crate::record::{Event, EventKind};
use crate::sensor::{AdvanceRule, target_distance};

/// The team's progress through its targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// The team's current target; `None` once every target is measured.
    pub current: Option<TargetId>,
    /// Which sensors have measured the current target.
    pub measured: Vec<bool>,
    /// Whether `mission_complete` has been announced.
    announced: bool,
}

impl Mission {
    /// The start of a mission over `targets` targets for `sensors` sensors.
    pub fn new(targets: usize, sensors: usize) -> Mission {
        Mission { current: (targets > 0).then_some(TargetId(0)), measured: vec![false; sensors], announced: false }
    }

    /// Whether every target has been measured.
    pub fn is_complete(&self) -> bool {
        self.current.is_none()
    }

    /// Stage 1 of a step at time `t` (s): a sensor measures the current
    /// target at the first step where `rho_t < d_sens` (eq. 8's `rho_t`);
    /// the team advances under `rule`, clearing every `measured` flag, and
    /// tests the next target from the same state. Pushes the step's
    /// `target_measured`, `target_advanced` and `mission_complete` events.
    #[inline(always)]
    pub fn update(
        &mut self,
        t: f64,
        sensors: &[MobileSensor],
        targets: &[Target],
        d_sens: f64,
        rule: AdvanceRule,
        events: &mut Vec<Event>,
    ) {
        while let Some(j) = self.current {
            let points = targets[j.0].points;
            let measures = |s: &MobileSensor| target_distance(s.position, points).0 < d_sens;
            let event = |i: usize| Event { t, kind: EventKind::TargetMeasured { sensor: SensorId(i), target: j } };
            if crate::integrate::parallel(sensors.len()) {
                // A large team's distances in parallel, its events in order.
                use rayon::prelude::*;
                let measured = &self.measured;
                let newly: Vec<usize> =
                    (0..sensors.len()).into_par_iter().filter(|&i| !measured[i] && measures(&sensors[i])).collect();
                for i in newly {
                    self.measured[i] = true;
                    events.push(event(i));
                }
            } else {
                for (i, s) in sensors.iter().enumerate() {
                    if !self.measured[i] && measures(s) {
                        self.measured[i] = true;
                        events.push(event(i));
                    }
                }
            }
            let advance = match rule {
                AdvanceRule::All => self.measured.iter().all(|m| *m),
                AdvanceRule::Any => self.measured.iter().any(|m| *m),
            };
            if !advance {
                break;
            }
            let next = (j.0 + 1 < targets.len()).then_some(TargetId(j.0 + 1));
            events.push(Event { t, kind: EventKind::TargetAdvanced { target: j, next } });
            self.measured.fill(false);
            self.current = next;
        }
        if self.current.is_none() && !self.announced {
            self.announced = true;
            events.push(Event { t, kind: EventKind::MissionComplete });
        }
    }
}

/// One team's mission inside [`Missions`]: its sensors and targets by
/// their indices in the scenario.
#[derive(Debug, Clone, PartialEq)]
struct TeamMission {
    mission: Mission,
    sensors: Vec<usize>,
    targets: Vec<usize>,
    /// The team's sensors and targets, gathered for [`Mission::update`].
    scratch: Vec<MobileSensor>,
    own_targets: Vec<Target>,
}

/// The missions of every team of a scenario (docs/network.md, "Groups"):
/// each team pursues its own targets in file order under the advance rule,
/// and the mission is complete when every team's is. One team (no groups)
/// is exactly [`Mission`], event for event.
#[derive(Debug, Clone, PartialEq)]
pub struct Missions {
    teams: Vec<TeamMission>,
    /// Whether the whole mission's `mission_complete` has been announced.
    announced: bool,
    local: Vec<Event>,
}

impl Missions {
    /// The missions of `teams` teams, given each sensor's and each target's
    /// team.
    pub fn new(teams: usize, sensor_teams: &[usize], target_teams: &[usize], targets: &[Target]) -> Missions {
        let teams = (0..teams)
            .map(|g| {
                let sensors: Vec<usize> = (0..sensor_teams.len()).filter(|&i| sensor_teams[i] == g).collect();
                let own: Vec<usize> = (0..target_teams.len()).filter(|&j| target_teams[j] == g).collect();
                TeamMission {
                    mission: Mission::new(own.len(), sensors.len()),
                    scratch: Vec::with_capacity(sensors.len()),
                    own_targets: own.iter().map(|&j| targets[j].clone()).collect(),
                    sensors,
                    targets: own,
                }
            })
            .collect();
        Missions { teams, announced: false, local: Vec::new() }
    }

    /// Number of teams.
    pub fn teams(&self) -> usize {
        self.teams.len()
    }

    /// Team `g`'s current target (its index in the scenario), `None` once
    /// the team is done.
    pub fn team_current(&self, g: usize) -> Option<TargetId> {
        let team = &self.teams[g];
        team.mission.current.map(|j| TargetId(team.targets[j.0]))
    }

    /// Whether team `g` has measured all its targets.
    pub fn team_complete(&self, g: usize) -> bool {
        self.teams[g].mission.is_complete()
    }

    /// The first unfinished team's current target (the `target` column),
    /// `None` once every team is done; with one team, its current target.
    #[inline]
    pub fn current(&self) -> Option<TargetId> {
        if let [team] = &self.teams[..] {
            // One team pursues every target: its indices are the scenario's.
            return team.mission.current;
        }
        (0..self.teams.len()).find_map(|g| self.team_current(g))
    }

    /// Whether every team is done.
    #[inline]
    pub fn is_complete(&self) -> bool {
        self.teams.iter().all(|t| t.mission.is_complete())
    }

    /// Stage 1 of a step: [`Mission::update`] for each team, its events in
    /// the scenario's indices, team by team; `group_complete` when a team
    /// of several finishes, `mission_complete` when the last does.
    #[inline(always)]
    pub fn update(
        &mut self,
        t: f64,
        sensors: &[MobileSensor],
        targets: &[Target],
        d_sens: f64,
        rule: AdvanceRule,
        events: &mut Vec<Event>,
    ) {
        if let [team] = &mut self.teams[..] {
            // One team: the paper's mission on the whole team, as it was.
            team.mission.update(t, sensors, targets, d_sens, rule, events);
        } else {
            self.update_teams(t, sensors, d_sens, rule, events);
        }
    }

    /// [`Missions::update`] with several teams.
    #[inline(never)]
    fn update_teams(
        &mut self,
        t: f64,
        sensors: &[MobileSensor],
        d_sens: f64,
        rule: AdvanceRule,
        events: &mut Vec<Event>,
    ) {
        for (g, team) in self.teams.iter_mut().enumerate() {
            let was_complete = team.mission.is_complete();
            team.scratch.clear();
            team.scratch.extend(team.sensors.iter().map(|&i| sensors[i]));
            self.local.clear();
            team.mission.update(t, &team.scratch, &team.own_targets, d_sens, rule, &mut self.local);
            for e in &self.local {
                let kind = match e.kind {
                    EventKind::TargetMeasured { sensor, target } => EventKind::TargetMeasured {
                        sensor: SensorId(team.sensors[sensor.0]),
                        target: TargetId(team.targets[target.0]),
                    },
                    EventKind::TargetAdvanced { target, next } => EventKind::TargetAdvanced {
                        target: TargetId(team.targets[target.0]),
                        next: next.map(|n| TargetId(team.targets[n.0])),
                    },
                    EventKind::MissionComplete if !was_complete => EventKind::GroupComplete { group: g },
                    _ => continue,
                };
                events.push(Event { t: e.t, kind });
            }
        }
        if !self.announced && self.is_complete() {
            self.announced = true;
            events.push(Event { t, kind: EventKind::MissionComplete });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::environment::Prism;
    use crate::geometry::Shape;
    use glam::DVec2;

    fn target(x: f64) -> Target {
        Target::new(Prism { footprint: Shape::Circle { center: DVec2::new(x, 0.0), radius: 0.05 }, height: 0.1 })
    }

    #[test]
    fn a_large_team_measures_in_parallel_as_on_one_thread() {
        // Sensors on a line, every third one within d_sens of the target.
        let n = crate::integrate::PARALLEL_FROM + 100;
        let targets = [target(0.0)];
        let sensors: Vec<MobileSensor> = (0..n)
            .map(|i| MobileSensor {
                position: DVec2::new(if i % 3 == 0 { 0.2 } else { 3.0 }, 0.0),
                heading: 0.0,
                speed: 0.0,
            })
            .collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut m = Mission::new(1, n);
            let mut events = Vec::new();
            pool.install(|| m.update(0.0, &sensors, &targets, 0.5, AdvanceRule::All, &mut events));
            (m, events)
        };
        let (one, three) = (run(1), run(3));
        assert_eq!(one, three);
        assert_eq!(one.1.len(), n.div_ceil(3));
        assert_eq!(one.1[1].kind, EventKind::TargetMeasured { sensor: SensorId(3), target: TargetId(0) });
    }

    #[test]
    fn teams_pursue_their_own_targets_and_finish_together() {
        let targets = [target(0.0), target(5.0), target(10.0)];
        // Sensor 0 in team 0 (targets 0 and 2), sensor 1 in team 1 (target 1).
        let mut m = Missions::new(2, &[0, 1], &[0, 1, 0], &targets);
        let at = |x: f64| MobileSensor { position: DVec2::new(x, 0.0), heading: 0.0, speed: 0.0 };
        let mut events = Vec::new();
        m.update(0.0, &[at(0.0), at(20.0)], &targets, 0.5, AdvanceRule::All, &mut events);
        assert_eq!((m.team_current(0), m.team_current(1)), (Some(TargetId(2)), Some(TargetId(1))));
        assert_eq!(m.current(), Some(TargetId(2)));
        assert!(events.contains(&Event {
            t: 0.0,
            kind: EventKind::TargetAdvanced { target: TargetId(0), next: Some(TargetId(2)) }
        }));
        events.clear();
        m.update(1.0, &[at(20.0), at(5.0)], &targets, 0.5, AdvanceRule::All, &mut events);
        assert!(events.contains(&Event { t: 1.0, kind: EventKind::GroupComplete { group: 1 } }));
        assert!(!m.is_complete());
        events.clear();
        m.update(2.0, &[at(10.0), at(5.0)], &targets, 0.5, AdvanceRule::All, &mut events);
        assert!(m.is_complete());
        assert_eq!(events.last().unwrap().kind, EventKind::MissionComplete);
        assert!(events.contains(&Event { t: 2.0, kind: EventKind::GroupComplete { group: 0 } }));
        // Nothing more once done.
        events.clear();
        m.update(3.0, &[at(10.0), at(5.0)], &targets, 0.5, AdvanceRule::All, &mut events);
        assert!(events.is_empty());
    }
}
