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
    #[inline]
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
            for (i, s) in sensors.iter().enumerate() {
                let (rho_t, _) = target_distance(s.position, points);
                if !self.measured[i] && rho_t < d_sens {
                    self.measured[i] = true;
                    events.push(Event { t, kind: EventKind::TargetMeasured { sensor: SensorId(i), target: j } });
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
