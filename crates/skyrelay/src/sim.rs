//! The step pipeline (SPEC section 6).

use crate::comms::{is_covered, router_distance};
use crate::control::router::potential_router_control;
use crate::control::sensor::{Gains, SensorContext, sensor_control};
use crate::integrate::{HeldControls, Integrator};
use crate::lspi::pilot::LspiPilot;
use crate::metrics::{Summary, SummaryRecorder};
use crate::record::{Contact, Event, EventKind, Frame, MemoryRecorder, Recorder, RouterFrame, SensorFrame};
use crate::reward::{Reward, connectivity_reward};
use crate::scenario::{AdvanceRule, PotentialGains, RouterController, Scenario};
use crate::world::{self, MobileRouter, MobileSensor, Repeller, RepellerId, SensorId, SensorInput, TargetId};
use glam::DVec3;
use std::io;
use std::time::Instant;

/// Why a run stopped before its end.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A recorder failed to write.
    #[error("recording the run failed: {0}")]
    Record(#[from] io::Error),
    /// A state, control or reward overflowed to infinity or NaN: the
    /// scenario's magnitudes (speeds, gains, distances) exceed what double
    /// precision can carry. Nothing non-finite is ever recorded.
    #[error(
        "the simulation left the range of double precision at t = {t} s ({what} is {value}); the scenario's magnitudes are too large"
    )]
    NonFinite {
        /// Time of the row that could not be recorded (s).
        t: f64,
        /// Which quantity, e.g. "sensor 1 speed".
        what: String,
        /// Its value.
        value: f64,
    },
}

/// The first non-finite quantity of a row, named for a message.
fn first_non_finite(sensors: &[SensorFrame], router: &RouterFrame, reward: f64) -> Option<(String, f64)> {
    // Fast path: `x * 0` is 0 for every finite `x` and NaN otherwise, so the
    // sum is 0 exactly when the whole row is finite.
    let zero = |v: &[f64]| v.iter().map(|x| x * 0.0).sum::<f64>();
    let mut probe = reward * 0.0;
    for f in sensors {
        probe += zero(&[f.x, f.y, f.theta, f.v, f.a, f.omega]);
    }
    probe += zero(&router.position.to_array()) + zero(&router.velocity.to_array()) + zero(&router.input.to_array());
    if probe == 0.0 {
        return None;
    }
    for (i, f) in sensors.iter().enumerate() {
        let named =
            [("x", f.x), ("y", f.y), ("heading", f.theta), ("speed", f.v), ("acceleration", f.a), ("omega", f.omega)];
        if let Some((name, v)) = named.iter().find(|(_, v)| !v.is_finite()) {
            return Some((format!("sensor {} {name}", i + 1), *v));
        }
    }
    let named = [("position", router.position), ("velocity", router.velocity), ("control", router.input)];
    for (name, v) in named {
        if let Some(x) = v.to_array().into_iter().find(|x| !x.is_finite()) {
            return Some((format!("router {name}"), x));
        }
    }
    (!reward.is_finite()).then(|| ("reward".to_string(), reward))
}

/// `summary`, or the error of a run whose totals left double precision
/// although every row was finite (see [`Summary::first_non_finite`]).
pub fn finite_summary(summary: Summary) -> Result<Summary, SimError> {
    match summary.first_non_finite() {
        None => Ok(summary),
        Some((what, value)) => {
            Err(SimError::NonFinite { t: summary.sim_time, what: format!("the summary's {what}"), value })
        }
    }
}

/// Whether the run goes on after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepStatus {
    /// More rows follow.
    Running,
    /// The last row has been recorded.
    Finished,
}

/// Progress through the target sequence (Sec. 4.1, SPEC section 4).
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// The team's current target; `None` once every target is measured.
    pub current: Option<TargetId>,
    /// Which sensors have measured the current target.
    pub measured: Vec<bool>,
}

/// The controller flying the router, with its state.
#[derive(Debug, Clone)]
pub enum RouterPilot {
    /// The potential router, eqs. (24)-(26).
    Potential(PotentialGains),
    /// The LSPI router (Algorithm 2), frozen or learning.
    Lspi(Box<LspiPilot>),
}

impl RouterPilot {
    /// The pilot `scenario` asks for; an LSPI router explores with the
    /// scenario's seed.
    pub fn for_scenario(scenario: &Scenario) -> Self {
        match &scenario.router.controller {
            RouterController::Potential(gains) => RouterPilot::Potential(*gains),
            RouterController::Lspi(settings) => RouterPilot::Lspi(Box::new(LspiPilot::new(settings, scenario.seed))),
        }
    }
}

/// A run in progress: the scenario, the world state, and the scratch space
/// of the step loop. [`Simulation::step`] does one step; [`Simulation::run`]
/// does them all.
#[derive(Debug, Clone)]
pub struct Simulation {
    scenario: Scenario,
    repellers: Vec<Repeller>,
    sensors: Vec<MobileSensor>,
    router: MobileRouter,
    mission: Mission,
    pilot: RouterPilot,
    integrator: Integrator,
    step: usize,
    last_step: usize,
    finished: bool,
    mission_announced: bool,
    /// Coverage at the previous row (held before `t_0`, SPEC section 9).
    covered: Vec<bool>,
    /// Sensor-repeller pairs `(i, k)` in collision at the previous row, in
    /// increasing order (sparse, like `pair_contact`).
    repeller_contact: Vec<(usize, usize)>,
    /// The same for this row, found in stage 2.
    repeller_contact_now: Vec<(usize, usize)>,
    /// Smallest `rho_o` of this row over sensors and repellers (m).
    min_repeller_distance: f64,
    /// Sensor pairs `(i, l)`, `i < l`, in collision at the previous row, in
    /// increasing order (sparse: memory grows with contacts, not `L^2`).
    pair_contact: Vec<(usize, usize)>,
    /// The same for this row, being built.
    pair_contact_now: Vec<(usize, usize)>,
    /// Each sensor's applied control at this step.
    inputs: Vec<SensorInput>,
    /// Each sensor's gains from Algorithm 1 at this step.
    gains: Vec<Gains>,
    /// Each sensor's xy distance to the router at this step (m).
    router_distances: Vec<f64>,
    /// `(sin, cos)` of each heading at this step, from the controller.
    heading_trig: Vec<(f64, f64)>,
    /// Scratch: `rho_o` of one sensor to each repeller (m).
    distances: Vec<f64>,
    frames: Vec<SensorFrame>,
    events: Vec<Event>,
}

impl Simulation {
    /// A simulation at `t = 0` of `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        Self::with_pilot(scenario, RouterPilot::for_scenario(scenario))
    }

    /// A simulation at `t = 0` of `scenario` with the router flown by
    /// `pilot` instead of the scenario's controller: how a learner is
    /// carried from one episode to the next ([`Self::into_pilot`]).
    pub fn with_pilot(scenario: &Scenario, mut pilot: RouterPilot) -> Self {
        if let RouterPilot::Lspi(p) = &mut pilot {
            p.begin_episode(scenario.dt);
        }
        let (sensors, router) = world::initial_agents(scenario);
        let repellers = world::repellers(scenario);
        let l = sensors.len();
        let r = repellers.len();
        let i = &scenario.integrator;
        Simulation {
            integrator: Integrator::new(i.method, i.rtol, i.atol),
            mission: Mission {
                current: (!scenario.targets.is_empty()).then_some(TargetId(0)),
                measured: vec![false; l],
            },
            step: 0,
            last_step: scenario.steps(),
            finished: false,
            mission_announced: false,
            pilot,
            covered: vec![true; l],
            repeller_contact: Vec::new(),
            repeller_contact_now: Vec::new(),
            min_repeller_distance: f64::INFINITY,
            pair_contact: Vec::new(),
            pair_contact_now: Vec::new(),
            gains: Vec::with_capacity(l),
            inputs: vec![SensorInput::default(); l],
            heading_trig: vec![(0.0, 1.0); l],
            router_distances: vec![0.0; l],
            distances: vec![0.0; r],
            frames: vec![SensorFrame::default(); l],
            events: Vec::new(),
            scenario: scenario.clone(),
            repellers,
            sensors,
            router,
        }
    }

    /// The scenario being run.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The sensors' current states.
    pub fn sensors(&self) -> &[MobileSensor] {
        &self.sensors
    }

    /// The router's current state.
    pub fn router(&self) -> &MobileRouter {
        &self.router
    }

    /// The router's controller.
    pub fn pilot(&self) -> &RouterPilot {
        &self.pilot
    }

    /// Ends the simulation, handing back the router's controller.
    pub fn into_pilot(self) -> RouterPilot {
        self.pilot
    }

    /// Target progress.
    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    /// The index `k` of the next step to record.
    pub fn step_index(&self) -> usize {
        self.step
    }

    /// The integrator (for its statistics).
    pub fn integrator(&self) -> &Integrator {
        &self.integrator
    }

    /// One step `k` at `t_k = k dt`, in SPEC section 6's order:
    /// 1. update measured targets from the state at `t_k`, advancing (and
    ///    testing the next target from the same state) while the advance rule
    ///    holds;
    /// 2. compute every control: each sensor's (Algorithm 1, eqs. 7-14) and
    ///    the router's (eqs. 24-26);
    /// 3. record the row for `t_k` (state, applied controls, gains, coverage,
    ///    `Upsilon_k`), after this step's events: targets, then coverage, then
    ///    collisions;
    /// 4. unless this was the last row (`k = N`, or the mission is complete
    ///    with `stop_when_done`), integrate to `t_{k+1}`.
    ///
    /// A row with any non-finite value is not recorded: the step fails with
    /// [`SimError::NonFinite`] instead.
    pub fn step<R: Recorder + ?Sized>(&mut self, recorder: &mut R) -> Result<StepStatus, SimError> {
        if self.finished {
            return Ok(StepStatus::Finished);
        }
        let k = self.step;
        let dt = self.scenario.dt;
        let t = k as f64 * dt;
        self.events.clear();

        self.update_targets(t);
        let (u_r, rho_c) = self.compute_controls(k);
        let (connected, min_clearance, min_separation) = self.connectivity_and_contacts(t);
        // Eq. (18): Upsilon_k = rho_c(t_k) - u_r,k^T R u_r,k.
        let upsilon = Reward::new(rho_c, u_r, &self.scenario.reward).total;

        for (((frame, s), u), g) in self.frames.iter_mut().zip(&self.sensors).zip(&self.inputs).zip(&self.gains) {
            *frame = SensorFrame {
                x: s.position.x,
                y: s.position.y,
                theta: s.heading,
                v: s.speed,
                a: u.accel,
                omega: u.omega,
                eta_t: g.target,
                eta_c: g.connectivity,
                eta_o: g.obstacle,
                covered: frame.covered,
            };
        }
        let router = RouterFrame { position: self.router.position, velocity: self.router.velocity, input: u_r };
        if let Some((what, value)) = first_non_finite(&self.frames, &router, upsilon) {
            self.finished = true;
            return Err(SimError::NonFinite { t, what, value });
        }
        for e in &self.events {
            recorder.event(e)?;
        }
        let complete = self.mission.current.is_none();
        let last = k >= self.last_step || (self.scenario.stop_when_done && complete);
        recorder.frame(&Frame {
            step: k,
            t,
            sensors: &self.frames,
            router,
            connected,
            reward: upsilon,
            target: self.mission.current,
            min_clearance,
            min_separation,
            last,
        })?;

        if last {
            self.finished = true;
            return Ok(StepStatus::Finished);
        }
        let held = HeldControls { sensors: &self.inputs, heading_trig: Some(&self.heading_trig), router: u_r };
        self.integrator.advance(&mut self.sensors, &mut self.router, &held, dt);
        self.step += 1;
        Ok(StepStatus::Running)
    }

    /// Runs every remaining step into `recorder`.
    pub fn run<R: Recorder + ?Sized>(&mut self, recorder: &mut R) -> Result<(), SimError> {
        while self.step(recorder)? == StepStatus::Running {}
        Ok(())
    }

    /// Runs `scenario` to the end, keeping everything in memory.
    pub fn run_to_memory(scenario: &Scenario) -> Result<MemoryRecorder, SimError> {
        // Reserve for the whole run, but not absurdly much up front for a
        // very long one: the vectors grow as needed past this.
        let rows = scenario.steps().saturating_add(1).min(1 << 20);
        let mut rec = MemoryRecorder::with_capacity(rows, scenario.sensor_starts.len());
        let mut sim = Simulation::new(scenario);
        sim.run(&mut rec)?;
        Ok(rec)
    }

    /// Runs `scenario` to the end with `pilot` flying the router, keeping
    /// only its summary; returns the pilot too (a learner carries over). A
    /// summary with a non-finite total is an error, as in a run directory.
    pub fn run_summary(scenario: &Scenario, pilot: RouterPilot) -> Result<(Summary, RouterPilot), SimError> {
        let mut summary = SummaryRecorder::for_scenario(scenario);
        let started = Instant::now();
        let mut sim = Simulation::with_pilot(scenario, pilot);
        sim.run(&mut summary)?;
        let summary = finite_summary(summary.finish(started.elapsed().as_secs_f64()))?;
        Ok((summary, sim.into_pilot()))
    }

    /// Stage 1: a sensor measures the current target at the first step where
    /// `rho_t < d_sens`; the team advances under the advance rule, clearing
    /// every `measured` flag, and tests the next target from the same state.
    fn update_targets(&mut self, t: f64) {
        let d_sens = self.scenario.sensors.sensing_distance;
        while let Some(j) = self.mission.current {
            let points = self.scenario.targets[j.0].points;
            for (i, s) in self.sensors.iter().enumerate() {
                let (rho_t, _) = crate::control::sensor::target_distance(s.position, points);
                if !self.mission.measured[i] && rho_t < d_sens {
                    self.mission.measured[i] = true;
                    self.events.push(Event { t, kind: EventKind::TargetMeasured { sensor: SensorId(i), target: j } });
                }
            }
            let advance = match self.scenario.sensors.advance {
                AdvanceRule::All => self.mission.measured.iter().all(|m| *m),
                AdvanceRule::Any => self.mission.measured.iter().any(|m| *m),
            };
            if !advance {
                break;
            }
            let next = (j.0 + 1 < self.scenario.targets.len()).then_some(TargetId(j.0 + 1));
            self.events.push(Event { t, kind: EventKind::TargetAdvanced { target: j, next } });
            self.mission.measured.fill(false);
            self.mission.current = next;
        }
        if self.mission.current.is_none() && !self.mission_announced {
            self.mission_announced = true;
            self.events.push(Event { t, kind: EventKind::MissionComplete });
        }
    }

    /// Stage 2: every sensor's command and the router's, held over the step;
    /// also each sensor's distance to the router, which stage 3 reuses, and
    /// `rho_c(t_k)` (eq. 15), which the reward and the LSPI router use.
    fn compute_controls(&mut self, k: usize) -> (DVec3, f64) {
        let sc = &self.scenario;
        let cx = SensorContext {
            params: &sc.sensors,
            coverage_radius: sc.router.coverage_radius,
            target: self.mission.current.map(|j| sc.targets[j.0].points),
            repellers: &self.repellers,
            dt: sc.dt,
        };
        let body = sc.sensors.body_radius;
        self.gains.clear();
        self.repeller_contact_now.clear();
        self.min_repeller_distance = f64::INFINITY;
        for i in 0..self.sensors.len() {
            let cmd = sensor_control(i, &self.sensors, &cx, &mut self.distances);
            self.inputs[i] = cmd.input;
            self.heading_trig[i] = cmd.heading_trig;
            self.gains.push(cmd.gains);
            // For stage 3: this sensor's contacts and the row's clearance.
            for (k, &rho_o) in self.distances.iter().enumerate() {
                if rho_o < self.min_repeller_distance {
                    self.min_repeller_distance = rho_o;
                }
                if rho_o < body {
                    self.repeller_contact_now.push((i, k));
                }
            }
        }
        let router_xy = self.router.position.truncate();
        for (d, s) in self.router_distances.iter_mut().zip(&self.sensors) {
            *d = router_distance(router_xy, s.position);
        }
        let delta_r = sc.router.coverage_radius;
        let rho_c = connectivity_reward(self.router_distances.iter().copied(), delta_r, &sc.reward);
        let u_r = match &mut self.pilot {
            RouterPilot::Potential(gains) => {
                let sensors = self.sensors.iter().map(|s| s.position).zip(self.router_distances.iter().copied());
                potential_router_control(self.router.position, self.router.velocity, sensors, gains, delta_r)
            }
            RouterPilot::Lspi(pilot) => pilot.control(k, &self.router, &self.sensors, rho_c, &sc.reward),
        };
        (u_r, rho_c)
    }

    /// Stage 3, before recording: coverage (Defs. 3.1-3.3) and collisions,
    /// with their events; returns whether the network is connected and the
    /// row's minimum clearance and separation.
    fn connectivity_and_contacts(&mut self, t: f64) -> (bool, Option<f64>, Option<f64>) {
        let delta_r = self.scenario.router.coverage_radius;
        let mut connected = true;
        for i in 0..self.sensors.len() {
            let covered = is_covered(self.router_distances[i], delta_r);
            connected &= covered;
            self.frames[i].covered = covered;
            if covered != self.covered[i] {
                let sensor = SensorId(i);
                let kind =
                    if covered { EventKind::CoverageRegained { sensor } } else { EventKind::CoverageLost { sensor } };
                self.events.push(Event { t, kind });
                self.covered[i] = covered;
            }
        }

        let body = self.scenario.sensors.body_radius;
        let (l, r) = (self.sensors.len(), self.repellers.len());
        let mut min_separation = f64::INFINITY;
        self.pair_contact_now.clear();
        // Walk the previous rows' sorted contact lists alongside this row's,
        // which are built in the same order.
        let mut previous = self.pair_contact.iter().copied().peekable();
        let mut previous_rep = self.repeller_contact.iter().copied().peekable();
        let mut now_rep = self.repeller_contact_now.iter().copied().peekable();
        for i in 0..l {
            let sensor = SensorId(i);
            while let Some((_, k)) = now_rep.next_if(|c| c.0 == i) {
                while previous_rep.next_if(|c| *c < (i, k)).is_some() {}
                if previous_rep.next_if_eq(&(i, k)).is_none() {
                    let with = match self.repellers[k].id {
                        RepellerId::Obstacle(o) => Contact::Obstacle(o),
                        RepellerId::Wall(w) => Contact::Wall(w),
                    };
                    self.events.push(Event { t, kind: EventKind::Collision { sensor, with } });
                }
            }
            let p = self.sensors[i].position;
            for (m, other) in self.sensors.iter().enumerate().skip(i + 1) {
                let rho_s = p.distance(other.position);
                if rho_s < min_separation {
                    min_separation = rho_s;
                }
                if rho_s < 2.0 * body {
                    while previous.next_if(|p| *p < (i, m)).is_some() {}
                    if previous.next_if_eq(&(i, m)).is_none() {
                        self.events.push(Event {
                            t,
                            kind: EventKind::Collision { sensor, with: Contact::Sensor(SensorId(m)) },
                        });
                    }
                    self.pair_contact_now.push((i, m));
                }
            }
        }
        drop((previous, previous_rep, now_rep));
        std::mem::swap(&mut self.pair_contact, &mut self.pair_contact_now);
        std::mem::swap(&mut self.repeller_contact, &mut self.repeller_contact_now);
        let min_clearance = (r > 0).then_some(self.min_repeller_distance - body);
        let min_separation = (l > 1).then_some(min_separation);
        (connected, min_clearance, min_separation)
    }
}
