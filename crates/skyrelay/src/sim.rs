//! The step pipeline (docs/model.md §6): a [`Simulation`] advances a
//! [`World`] step by step, asking the sensors' potential field (Algorithm 1,
//! eqs. 7-14), each router's [`RouterController`] and the
//! [`CommsModel`] for their decisions, and hands every row and event to a
//! [`Recorder`].

use crate::agent::{MobileRouter, MobileSensor, RouterId, SensorId, SensorInput};
use crate::clock::Clock;
use crate::comms::{CommsModel, DiskModel, NetworkView, router_distance};
use crate::environment::TargetId;
use crate::environment::{Prism, RepellerId};
use crate::integrate::{HeldControls, IntegrateError, Integrator};
use crate::metrics::{Summary, SummaryRecorder};
use crate::mission::Missions;
use crate::network::assign::Assignment;
use crate::network::stage::NetworkStage;
use crate::record::{
    Contact, Event, EventKind, Flow, Frame, MemoryRecorder, NetworkFrame, RecordError, Recorder, RouterFrame,
    RunLayout, SensorFrame,
};
use crate::reward::{Reward, connectivity_reward_of};
use crate::router::{RouterContext, RouterController, RouterNetwork, StepOutcome};
use crate::scenario::Scenario;
use crate::sensor::{Gains, SensorContext, sensor_control, sensor_control_in_teams};
use crate::world::World;
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use std::any::Any;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Why a run stopped before its end.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A recorder failed.
    #[error("recording the run failed: {0}")]
    Record(#[from] RecordError),
    /// The cancellation flag ([`Simulation::set_cancel`]) was raised; the
    /// run stopped before recording the row at `t` (s).
    #[error("cancelled at t = {t} s")]
    Cancelled {
        /// Time of the row that was not recorded (s).
        t: f64,
    },
    /// The integrator could not complete a step (see [`IntegrateError`]).
    #[error("at t = {t} s: {error}")]
    Integrate {
        /// Start of the step (s).
        t: f64,
        /// Why.
        error: IntegrateError,
    },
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

/// A large team's sensor outcome, and where its input, heading's sine and
/// cosine and gains go.
type OutcomeCopy<'a> = (((&'a crate::swarm::SensorOutcome, &'a mut SensorInput), &'a mut (f64, f64)), &'a mut Gains);

/// The first non-finite quantity of a row, named for a message.
fn first_non_finite(sensors: &[SensorFrame], routers: &[RouterFrame], reward: f64) -> Option<(String, f64)> {
    // Fast path: `x * 0` is 0 for every finite `x` and NaN otherwise, so the
    // sum is 0 exactly when the whole row is finite.
    let zero = |v: &[f64]| v.iter().map(|x| x * 0.0).sum::<f64>();
    let sensor = |f: &SensorFrame| zero(&[f.x, f.y, f.theta, f.v, f.a, f.omega]);
    let mut probe = reward * 0.0;
    if crate::integrate::parallel(sensors.len()) {
        // A large team's sensors in parallel (whether all are finite does
        // not depend on the order).
        if !sensors.par_iter().all(|f| sensor(f) == 0.0) {
            probe = f64::NAN;
        }
    } else {
        for f in sensors {
            probe += sensor(f);
        }
    }
    for r in routers {
        probe += zero(&r.position.to_array()) + zero(&r.velocity.to_array()) + zero(&r.input.to_array());
    }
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
    for (k, router) in routers.iter().enumerate() {
        let named = [("position", router.position), ("velocity", router.velocity), ("control", router.input)];
        for (name, v) in named {
            if let Some(x) = v.to_array().into_iter().find(|x| !x.is_finite()) {
                // One router is "the router", as before there could be more.
                let who = if routers.len() == 1 { "router".to_string() } else { format!("router {}", k + 1) };
                return Some((format!("{who} {name}"), x));
            }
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

/// How many sensors (in the controllers) or sensor rows (in the pair
/// checks) go between two polls of the cancellation flag.
pub const CANCEL_POLL: usize = 256;

/// Whether the run goes on after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepStatus {
    /// More rows follow.
    Running,
    /// The last row has been recorded.
    Finished,
}

/// Builds a [`Simulation`] of a scenario, optionally with router
/// controllers or a communication model of your own instead of the
/// scenario's.
///
/// ```
/// # use skyrelay::{Scenario, Simulation};
/// # use skyrelay::router::centroid::{CentroidGains, CentroidRouter};
/// # let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
/// let scenario = Scenario::load(&path)?;
/// let sim = Simulation::builder(&scenario)
///     .router(Box::new(CentroidRouter { gains: CentroidGains::DEFAULT }))
///     .build();
/// assert_eq!(sim.controllers()[0].name(), "centroid");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct SimulationBuilder<'a> {
    scenario: &'a Scenario,
    controllers: Option<Vec<Box<dyn RouterController>>>,
    comms: Option<Box<dyn CommsModel>>,
}

impl SimulationBuilder<'_> {
    /// Flies the scenario's (first) router with `controller` instead of
    /// the one its file names; further routers fly their own.
    pub fn router(mut self, controller: Box<dyn RouterController>) -> Self {
        self.controllers = Some(vec![controller]);
        self
    }

    /// Flies the built-in router `spec` instead, on every router, with the
    /// scenario's own gains when the scenario flies that router too
    /// ([`crate::router::registry::RouterSpec::with_gains_of`]), exploring
    /// with the scenario's seed.
    pub fn router_spec(mut self, spec: &crate::router::registry::RouterSpec) -> Self {
        let scenario = self.scenario;
        let seed = scenario.seed;
        self.controllers =
            Some(scenario.routers.iter().map(|r| spec.with_gains_of(&r.controller).build(seed)).collect());
        self
    }

    /// Decides coverage and connectivity with `comms` instead of the disk
    /// model of Defs. 3.1-3.3. In a run with a network (docs/network.md)
    /// `comms` decides the `covered` flags and the row's `connected`; the
    /// graph's columns (`s{i}_connected`, components, lambda2) still come
    /// from the scenario's `[comms]` model.
    pub fn comms(mut self, comms: Box<dyn CommsModel>) -> Self {
        self.comms = Some(comms);
        self
    }

    /// The simulation at `t = 0`.
    pub fn build(self) -> Simulation {
        let scenario = self.scenario;
        let mut controllers = self.controllers.unwrap_or_default();
        for r in &scenario.routers[controllers.len().min(scenario.routers.len())..] {
            controllers.push(r.controller.build(scenario.seed));
        }
        let comms = self.comms.map_or(Comms::Disk(DiskModel), Comms::Custom);
        Simulation::assemble(scenario, controllers, comms)
    }
}

/// The communication model of a run: the default disk model is called
/// directly (it runs every step of every run), any other through its trait
/// object.
#[derive(Debug)]
enum Comms {
    Disk(DiskModel),
    Custom(Box<dyn CommsModel>),
}

/// One team's roadmap guide and the sensors it guides.
#[derive(Debug)]
struct TeamGuide {
    guide: crate::guidance::Guide,
    /// The team's sensors (their indices in the scenario).
    members: Vec<usize>,
    /// Their states this step.
    scratch: Vec<MobileSensor>,
}

/// A run in progress: the scenario, the world, the controllers and the
/// scratch space of the step loop. [`Simulation::step`] does one step;
/// [`Simulation::run`] does them all.
#[derive(Debug)]
pub struct Simulation {
    scenario: Scenario,
    world: World,
    mission: Missions,
    /// The network's stage, in a run with one (docs/network.md).
    network: Option<Box<NetworkStage>>,
    /// Per sensor, its team, in a scenario with several teams.
    sensor_teams: Option<Vec<usize>>,
    /// Per team, eq. (10)'s `delta_r` (m): from the smallest coverage
    /// radius among the routers that may serve it.
    team_delta_r: Vec<f64>,
    /// Per team, its current target.
    team_targets: Vec<Option<TargetId>>,
    /// Scratch: the sensors a router serves, their distances and coverage.
    served_sensors: Vec<MobileSensor>,
    served_distances: Vec<f64>,
    served_covered: Vec<bool>,
    /// Scratch: eq. (15)'s terms of a large team.
    reward_terms: Vec<f64>,
    controllers: Vec<Box<dyn RouterController>>,
    comms: Comms,
    integrator: Integrator,
    layout: RunLayout,
    /// Raised, the run stops at the next poll ([`Simulation::set_cancel`]).
    cancel: Option<Arc<AtomicBool>>,
    step: usize,
    /// The large-team sensor stage ([`crate::swarm`]), from
    /// [`crate::swarm::SWARM_THRESHOLD`] sensors.
    swarm: Option<crate::swarm::Swarm>,
    /// The roadmap guides of the target term, one per team, when
    /// `[sensors] guidance` is on ([`crate::guidance`]).
    guides: Vec<TeamGuide>,
    /// With several teams, every sensor's guided points, gathered from its
    /// team's guide each step.
    guided: Vec<[DVec2; 2]>,
    /// The row's smallest sensor separation, from the swarm stage.
    swarm_separation: f64,
    /// The sensors of the large team's stage that touch a repeller or
    /// another sensor this row, in index order (usually few or none).
    swarm_touching: Vec<u32>,
    /// Times of the steps, `t_k = k dt` without decimal noise.
    clock: Clock,
    begun: bool,
    finished: bool,
    /// Coverage at the previous row (held before `t_0`, docs/model.md §9).
    covered: Vec<bool>,
    /// Coverage at this row, from the communication model.
    covered_now: Vec<bool>,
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
    /// `(sin, cos)` of each heading at this step, from the controller.
    heading_trig: Vec<(f64, f64)>,
    /// Scratch: `rho_o` of one sensor to each repeller (m).
    distances: Vec<f64>,
    /// Each sensor's xy distance to each router at this step (m), router
    /// by router (`r * L + i`).
    router_distances: Vec<f64>,
    /// Each router's coverage radius `delta_r` (m).
    coverage_radii: Vec<f64>,
    /// Each router's control at this step (m/s^2).
    router_inputs: Vec<DVec3>,
    /// Each router's `Upsilon_k`, eq. (18).
    router_rewards: Vec<f64>,
    frames: Vec<SensorFrame>,
    router_frames: Vec<RouterFrame>,
    events: Vec<Event>,
}

impl Simulation {
    /// A simulation at `t = 0` of `scenario`, with the controllers and
    /// communication model it names.
    pub fn new(scenario: &Scenario) -> Self {
        Self::builder(scenario).build()
    }

    /// A builder for a simulation of `scenario` with parts of your own.
    pub fn builder(scenario: &Scenario) -> SimulationBuilder<'_> {
        SimulationBuilder { scenario, controllers: None, comms: None }
    }

    fn assemble(scenario: &Scenario, mut controllers: Vec<Box<dyn RouterController>>, comms: Comms) -> Self {
        for c in &mut controllers {
            c.begin(scenario.dt);
        }
        let world = World::new(scenario);
        let teams = scenario.teams();
        let (l, k, r) = (world.sensors.len(), world.routers.len(), world.repellers.len());
        let i = &scenario.integrator;
        let layout = RunLayout {
            scenario: scenario.name.clone(),
            integrator: i.method.name().to_string(),
            dt: scenario.dt,
            steps: scenario.steps(),
            targets: scenario.targets.len(),
            trajectory: scenario.trajectory_layout(),
            controllers: controllers.iter().map(|c| c.name().to_string()).collect(),
            policies: controllers.iter().map(|c| c.policy_checksum()).collect(),
        };
        Simulation {
            integrator: Integrator::new(i.method, i.rtol, i.atol),
            mission: Missions::new(teams.count, &teams.sensors, &teams.targets, &scenario.targets),
            network: scenario.is_network().then(|| Box::new(NetworkStage::new(scenario))),
            sensor_teams: (teams.count > 1).then(|| teams.sensors.clone()),
            team_delta_r: (0..teams.count)
                .map(|g| {
                    let eligible = Assignment::new(&[g], &teams.routers);
                    let radius = eligible
                        .eligible(0)
                        .iter()
                        .map(|&r| scenario.routers[r].coverage_radius)
                        .fold(f64::INFINITY, f64::min);
                    scenario.sensors.eq10_delta_r(radius)
                })
                .collect(),
            team_targets: vec![None; if scenario.group_names().is_empty() { 0 } else { teams.count }],
            served_sensors: Vec::with_capacity(l),
            served_distances: Vec::with_capacity(l),
            reward_terms: Vec::new(),
            served_covered: Vec::with_capacity(l),
            layout,
            cancel: None,
            step: 0,
            // Teams of several groups go the direct way (docs/network.md).
            swarm: (l >= crate::swarm::SWARM_THRESHOLD && teams.count == 1).then(crate::swarm::Swarm::default),
            swarm_separation: f64::INFINITY,
            swarm_touching: Vec::new(),
            guides: if scenario.sensors.guidance == crate::guidance::GuidanceMode::Roadmap {
                (0..teams.count)
                    .map(|g| {
                        let members: Vec<usize> = (0..l).filter(|&i| teams.sensors[i] == g).collect();
                        let guide = crate::guidance::Guide::for_team(scenario, g, &members);
                        TeamGuide { guide, scratch: Vec::with_capacity(members.len()), members }
                    })
                    .collect()
            } else {
                Vec::new()
            },
            guided: if teams.count > 1 { vec![[DVec2::ZERO; 2]; l] } else { Vec::new() },
            clock: Clock::new(scenario.dt),
            begun: false,
            finished: false,
            controllers,
            comms,
            covered: vec![true; l],
            covered_now: vec![true; l],
            repeller_contact: Vec::new(),
            repeller_contact_now: Vec::new(),
            min_repeller_distance: f64::INFINITY,
            pair_contact: Vec::new(),
            pair_contact_now: Vec::new(),
            gains: Vec::with_capacity(l),
            inputs: vec![SensorInput::default(); l],
            heading_trig: vec![(0.0, 1.0); l],
            distances: vec![0.0; r],
            router_distances: vec![0.0; k * l],
            coverage_radii: scenario.routers.iter().map(|r| r.coverage_radius).collect(),
            router_inputs: vec![DVec3::ZERO; k],
            router_rewards: vec![0.0; k],
            frames: vec![SensorFrame::default(); l],
            router_frames: vec![RouterFrame { position: DVec3::ZERO, velocity: DVec3::ZERO, input: DVec3::ZERO }; k],
            events: Vec::new(),
            scenario: scenario.clone(),
            world,
        }
    }

    /// Stops the run soon after `flag` is raised (e.g. by Ctrl-C): it is
    /// polled before each step, every [`CANCEL_POLL`] sensors and sensor
    /// rows within one, and between `dopri5` sub-steps, so even a step of a
    /// huge team or a stiff one ends promptly with [`SimError::Cancelled`].
    pub fn set_cancel(&mut self, flag: Arc<AtomicBool>) {
        self.integrator.set_cancel(Some(flag.clone()));
        self.cancel = Some(flag);
    }

    fn cancelled(&self) -> bool {
        self.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// The scenario being run.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The world: environment and the agents' current states.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The sensors' current states.
    pub fn sensors(&self) -> &[MobileSensor] {
        &self.world.sensors
    }

    /// The routers' current states.
    pub fn routers(&self) -> &[MobileRouter] {
        &self.world.routers
    }

    /// The routers' controllers, in router order.
    pub fn controllers(&self) -> &[Box<dyn RouterController>] {
        &self.controllers
    }

    /// The routers' controllers, mutably: e.g. to hand a controller driven
    /// from outside its next action between steps (downcast through
    /// `Any`).
    pub fn controllers_mut(&mut self) -> &mut [Box<dyn RouterController>] {
        &mut self.controllers
    }

    /// Ends the simulation, handing back the routers' controllers (a
    /// learner is carried from one episode to the next this way).
    pub fn into_controllers(self) -> Vec<Box<dyn RouterController>> {
        self.controllers
    }

    /// What the run records, as its recorders are told.
    pub fn layout(&self) -> &RunLayout {
        &self.layout
    }

    /// The roadmap guide of a scenario without groups, when `[sensors]
    /// guidance` is on.
    pub fn guide(&self) -> Option<&crate::guidance::Guide> {
        match &self.guides[..] {
            [one] => Some(&one.guide),
            _ => None,
        }
    }

    /// Every team's roadmap guide, in team order (docs/network.md,
    /// "Groups"); empty when guidance is off.
    pub fn guides(&self) -> impl Iterator<Item = &crate::guidance::Guide> {
        self.guides.iter().map(|g| &g.guide)
    }

    /// Target progress, team by team.
    pub fn mission(&self) -> &Missions {
        &self.mission
    }

    /// The index `k` of the next step to record.
    pub fn step_index(&self) -> usize {
        self.step
    }

    /// One step `k` at `t_k = k dt`, in docs/model.md §6's order:
    /// 1. update measured targets from the state at `t_k`, advancing (and
    ///    testing the next target from the same state) while the advance rule
    ///    holds;
    /// 2. decide coverage and connectivity (the communication model), then
    ///    compute every control: each sensor's (Algorithm 1, eqs. 7-14) and
    ///    each router's (its controller, e.g. eqs. 24-26);
    /// 3. record the row for `t_k` (state, applied controls, gains, coverage,
    ///    `Upsilon_k`), after this step's events: targets, then coverage, then
    ///    collisions; then show each router controller the row's outcome;
    /// 4. unless this was the last row (`k = N`, the mission is complete
    ///    with `stop_when_done`, or a recorder said stop), integrate to
    ///    `t_{k+1}`.
    ///
    /// Before the first row every recorder is told the run's layout. A row
    /// with any non-finite value is not recorded: the step fails with
    /// [`SimError::NonFinite`] instead.
    pub fn step<R: Recorder + ?Sized>(&mut self, recorder: &mut R) -> Result<StepStatus, SimError> {
        if self.finished {
            return Ok(StepStatus::Finished);
        }
        if !self.begun {
            self.begun = true;
            recorder.begin(&self.layout)?;
        }
        let k = self.step;
        let dt = self.scenario.dt;
        let clock = self.clock;
        let t = clock.time(k);
        if self.cancelled() {
            self.finished = true;
            return Err(SimError::Cancelled { t });
        }
        self.events.clear();

        let sensors = &self.scenario.sensors;
        self.mission.update(
            t,
            &self.world.sensors,
            &self.world.targets,
            sensors.sensing_distance,
            sensors.advance,
            &mut self.events,
        );
        for (g, target) in self.team_targets.iter_mut().enumerate() {
            *target = self.mission.team_current(g);
        }
        let connected = self.coverage(t);
        self.sensor_controls(k, t);
        self.router_controls(k, t);
        let (min_clearance, min_separation) = self.contacts(t);
        if self.cancelled() {
            // Raised during the stages above, which stopped early.
            self.finished = true;
            return Err(SimError::Cancelled { t });
        }
        // Eq. (18) per router, summed over the routers in order.
        let upsilon = self.router_rewards[1..].iter().fold(self.router_rewards[0], |a, b| a + b);

        let connected_now = self.network.as_ref().map(|n| &n.state.connected[..]).unwrap_or(&self.covered_now);
        let (sensors, inputs, gains, covered) = (&self.world.sensors, &self.inputs, &self.gains, &self.covered_now);
        crate::integrate::for_each_sensor(&mut self.frames, |i, frame| {
            let (s, u, g) = (&sensors[i], &inputs[i], &gains[i]);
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
                covered: covered[i],
                connected: connected_now[i],
            };
        });
        for ((frame, r), u) in self.router_frames.iter_mut().zip(&self.world.routers).zip(&self.router_inputs) {
            *frame = RouterFrame { position: r.position, velocity: r.velocity, input: *u };
        }
        if let Some((what, value)) = first_non_finite(&self.frames, &self.router_frames, upsilon) {
            self.finished = true;
            return Err(SimError::NonFinite { t, what, value });
        }
        for e in &self.events {
            recorder.event(e)?;
        }
        let complete = self.mission.is_complete();
        let last = k >= self.layout.steps || (self.scenario.stop_when_done && complete);
        let flow = recorder.frame(&Frame {
            step: k,
            t,
            sensors: &self.frames,
            routers: &self.router_frames,
            connected,
            reward: upsilon,
            target: self.mission.current(),
            min_clearance,
            min_separation,
            last,
            network: self.network.as_ref().map(|n| NetworkFrame {
                components: n.state.components,
                lambda2: n.state.lambda2,
                team_targets: &self.team_targets,
                team_connected: &n.team_connected,
                router_connected: &n.state.router_connected,
            }),
        })?;
        for ((c, u), reward) in self.controllers.iter_mut().zip(&self.router_inputs).zip(&self.router_rewards) {
            c.observe(&StepOutcome { step: k, t, control: *u, reward: *reward, connected });
        }

        if last || flow == Flow::Stop {
            self.finished = true;
            return Ok(StepStatus::Finished);
        }
        let held = HeldControls {
            sensors: &self.inputs,
            heading_trig: Some(&self.heading_trig),
            routers: &self.router_inputs,
        };
        if let Err(error) = self.integrator.advance(&mut self.world.sensors, &mut self.world.routers, &held, dt) {
            self.finished = true;
            return Err(match error {
                IntegrateError::Cancelled => SimError::Cancelled { t: clock.time(k + 1) },
                error => SimError::Integrate { t, error },
            });
        }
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
        Self::new(scenario).run_into_memory()
    }

    /// Runs this simulation to the end, keeping everything in memory.
    pub fn run_into_memory(mut self) -> Result<MemoryRecorder, SimError> {
        // Reserve for the whole run, but not absurdly much up front for a
        // very long one: the vectors grow as needed past this.
        let rows = self.layout.steps.saturating_add(1).min(1 << 20);
        let mut rec = MemoryRecorder::with_capacity(rows, self.world.sensors.len());
        self.run(&mut rec)?;
        Ok(rec)
    }

    /// Runs `scenario` to the end with `controller` flying its router,
    /// keeping only its summary; returns the controller too (a learner
    /// carries over). A summary with a non-finite total is an error, as in
    /// a run directory.
    pub fn run_summary<C: RouterController>(scenario: &Scenario, controller: C) -> Result<(Summary, C), SimError> {
        let (summary, mut controllers) =
            Simulation::builder(scenario).router(Box::new(controller)).build().summarize()?;
        let boxed: Box<dyn Any> = controllers.pop().expect("the router's controller");
        let controller = boxed.downcast::<C>().expect("the controller handed in comes back");
        Ok((summary, *controller))
    }

    /// Runs this simulation to the end keeping only its summary, and hands
    /// back the routers' controllers. A summary with a non-finite total is
    /// an error, as in a run directory.
    pub fn summarize(mut self) -> Result<(Summary, Vec<Box<dyn RouterController>>), SimError> {
        let mut summary = SummaryRecorder::for_scenario(&self.scenario);
        let started = Instant::now();
        self.run(&mut summary)?;
        let summary = finite_summary(summary.finish(started.elapsed().as_secs_f64()))?;
        Ok((summary, self.controllers))
    }

    /// Stage 2a: each sensor's xy distance to each router, which coverage,
    /// the router controllers and the reward use, and coverage and
    /// connectivity (the communication model; Defs. 3.1-3.3 by default),
    /// with the coverage events. Returns whether the network is connected.
    #[inline(always)]
    fn coverage(&mut self, t: f64) -> bool {
        let l = self.world.sensors.len();
        for (r, router) in self.world.routers.iter().enumerate() {
            let xy = router.position.truncate();
            let sensors = &self.world.sensors;
            crate::integrate::for_each_sensor(&mut self.router_distances[r * l..(r + 1) * l], |i, d| {
                *d = router_distance(xy, sensors[i].position);
            });
        }
        let obstacles: &[Prism] = &self.scenario.obstacles;
        let view = NetworkView {
            sensors: &self.world.sensors,
            routers: &self.world.routers,
            coverage_radii: &self.coverage_radii,
            distances: &self.router_distances,
            base_station: self.world.base_station,
            obstacles,
        };
        let mut connected = match &self.comms {
            Comms::Disk(disk) => disk.evaluate(&view, &mut self.covered_now),
            Comms::Custom(model) => model.evaluate(&view, &mut self.covered_now),
        };
        let mut link_events = Vec::new();
        if let Some(network) = &mut self.network {
            let at = crate::network::Positions {
                base: self.world.base_station,
                routers: &self.world.routers,
                coverage_radii: &self.coverage_radii,
                sensors: &self.world.sensors,
                obstacles,
            };
            network.evaluate(t, &at, &self.router_distances, &mut link_events);
            if let Comms::Disk(_) = self.comms {
                // The network decides; a model of one's own keeps its say.
                self.covered_now.copy_from_slice(&network.state.covered);
                connected = network.state.all_connected;
            }
        }
        // Compared whole first (a memcmp): most rows change nothing.
        if self.covered_now != self.covered {
            for (i, (&now, before)) in self.covered_now.iter().zip(self.covered.iter_mut()).enumerate() {
                if now != *before {
                    let sensor = SensorId(i);
                    let kind =
                        if now { EventKind::CoverageRegained { sensor } } else { EventKind::CoverageLost { sensor } };
                    self.events.push(Event { t, kind });
                    *before = now;
                }
            }
        }
        if !link_events.is_empty() {
            self.events.append(&mut link_events);
        }
        connected
    }

    /// Stage 2b: every sensor's command (Algorithm 1, eqs. 7-14), held over
    /// the step, toward the current target or the guide's carrot; also the
    /// row's sensor-repeller contacts and clearance for stage 3.
    #[inline(always)]
    fn sensor_controls(&mut self, k: usize, t: f64) {
        let sc = &self.scenario;
        let (sensors, targets, current) = (&self.world.sensors, &self.world.targets, self.mission.current());
        match &mut self.guides[..] {
            [] => {}
            [one] => one.guide.advance(k, t, sensors, targets, current),
            teams => {
                // Each team's guide over its own sensors and target; the
                // points scattered back to the sensors' indices.
                for (g, team) in teams.iter_mut().enumerate() {
                    team.scratch.clear();
                    team.scratch.extend(team.members.iter().map(|&i| sensors[i]));
                    team.guide.advance(k, t, &team.scratch, targets, self.mission.team_current(g));
                    for (&i, &p) in team.members.iter().zip(team.guide.points()) {
                        self.guided[i] = p;
                    }
                }
            }
        }
        let guided = match &self.guides[..] {
            [] => None,
            [one] => Some(one.guide.points()),
            _ => Some(&self.guided[..]),
        };
        let cx = SensorContext {
            params: &sc.sensors,
            coverage_radius: self.team_delta_r[0],
            target: current.map(|j| targets[j.0].points),
            guided,
            repellers: &self.world.repellers,
            dt: sc.dt,
        };
        let body = sc.sensors.body_radius;
        self.gains.clear();
        self.repeller_contact_now.clear();
        if let Some(swarm) = &mut self.swarm {
            // Large teams: the same commands at near-linear cost.
            if self.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed)) {
                return;
            }
            let sensors = &self.world.sensors;
            let cancel = self.cancel.as_deref();
            let outcomes = swarm.step(sensors, &cx, body, cancel);
            let zero = Gains { target: 0.0, connectivity: 0.0, obstacle: 0.0 };
            self.gains.resize(outcomes.len(), zero);
            // The commands copied out, and which sensors touch a repeller
            // or another sensor (usually few: only theirs are the contacts
            // walked, in order, here and in stage 3).
            let take = |(i, (((o, input), trig), gains)): (usize, OutcomeCopy<'_>)| {
                (*input, *trig, *gains) = (o.command.input, o.command.heading_trig, o.command.gains);
                (!o.contacts.is_empty() || !o.touching.is_empty()).then_some(i as u32)
            };
            let (inputs, trig, gains) = (&mut self.inputs, &mut self.heading_trig, &mut self.gains);
            let touching = &mut self.swarm_touching;
            touching.clear();
            if crate::integrate::parallel(outcomes.len()) {
                // (In index order, as rayon collects.)
                touching.par_extend(outcomes.par_iter().zip(inputs).zip(trig).zip(gains).enumerate().filter_map(take));
            } else {
                touching.extend(outcomes.iter().zip(inputs).zip(trig).zip(gains).enumerate().filter_map(take));
            }
            for &i in touching.iter() {
                let i = i as usize;
                self.repeller_contact_now.extend(outcomes[i].contacts.iter().map(|&k| (i, k)));
            }
            let (rep, sep) = swarm.nearest(sensors, &self.world.repellers, cancel);
            self.min_repeller_distance = rep;
            self.swarm_separation = sep;
            return;
        }
        // Kept in a local: a field would be stored on every comparison.
        let mut min_distance = f64::INFINITY;
        // Sensor i's command, its contacts with repellers and the smallest
        // rho_o so far.
        macro_rules! record {
            ($i:ident, $cmd:expr) => {{
                let i = $i;
                let cmd = $cmd;
                self.inputs[i] = cmd.input;
                self.heading_trig[i] = cmd.heading_trig;
                self.gains.push(cmd.gains);
                for (k, &rho_o) in self.distances.iter().enumerate() {
                    if rho_o < min_distance {
                        min_distance = rho_o;
                    }
                    if rho_o < body {
                        self.repeller_contact_now.push((i, k));
                    }
                }
            }};
        }
        if let Some(teams) = &self.sensor_teams {
            // Docs/network.md, "Groups": each sensor toward its team's
            // target, eq. (10) within its team.
            for (i, &g) in teams.iter().enumerate() {
                if i % CANCEL_POLL == CANCEL_POLL - 1 && self.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed))
                {
                    return;
                }
                let target = self.mission.team_current(g).map(|j| targets[j.0].points);
                let cx = SensorContext { coverage_radius: self.team_delta_r[g], target, ..cx };
                record!(i, sensor_control_in_teams(i, &self.world.sensors, teams, &cx, &mut self.distances));
            }
        } else {
            for i in 0..self.world.sensors.len() {
                if i % CANCEL_POLL == CANCEL_POLL - 1 && self.cancelled() {
                    return;
                }
                record!(i, sensor_control(i, &self.world.sensors, &cx, &mut self.distances));
            }
        }
        self.min_repeller_distance = min_distance;
    }

    /// Stage 2c: each router's control from its controller, and its reward
    /// `Upsilon_k = rho_c(t_k) - u_r,k^T R u_r,k` (eqs. 15-18).
    #[inline(always)]
    fn router_controls(&mut self, k: usize, t: f64) {
        let sc = &self.scenario;
        let l = self.world.sensors.len();
        let network = self.network.as_deref().map(|n| RouterNetwork {
            base_station: self.world.base_station,
            comms: n.comms(),
            all_sensors: &self.world.sensors,
            serving: &n.assignment.serving,
            coverage_radii: &self.coverage_radii,
            relay: &n.relay,
            relay_goals: &n.relay_goals,
        });
        for (r, controller) in self.controllers.iter_mut().enumerate() {
            let all = &self.router_distances[r * l..(r + 1) * l];
            // In a network a router serves its assigned sensors
            // (docs/network.md); eq. (15) sums over them.
            let (sensors, distances, covered) = match &network {
                None => (&self.world.sensors[..], all, &self.covered_now[..]),
                Some(n) => {
                    let served = || n.serving.iter().enumerate().filter(|(_, s)| **s == r).map(|(i, _)| i);
                    self.served_sensors.clear();
                    self.served_sensors.extend(served().map(|i| self.world.sensors[i]));
                    self.served_distances.clear();
                    self.served_distances.extend(served().map(|i| all[i]));
                    self.served_covered.clear();
                    self.served_covered.extend(served().map(|i| self.covered_now[i]));
                    (&self.served_sensors[..], &self.served_distances[..], &self.served_covered[..])
                }
            };
            let delta_r = self.coverage_radii[r];
            let rho_c = connectivity_reward_of(distances, delta_r, &sc.reward, &mut self.reward_terms);
            let cx = RouterContext {
                step: k,
                t,
                dt: sc.dt,
                id: RouterId(r),
                routers: &self.world.routers,
                sensors,
                distances,
                covered,
                coverage_radius: delta_r,
                rho_c,
                reward: &sc.reward,
                network: network.as_ref(),
            };
            let u = match &network {
                Some(n) if !controller.keeps_links() => {
                    // Docs/network.md: a router serving nobody is flown by
                    // the relay law; the others get the relay term.
                    let idle = sensors.is_empty().then_some(n.relay_goals[r]);
                    let relay = crate::network::relay::relay_command(
                        r,
                        &self.world.routers,
                        n.base_station,
                        n.comms,
                        &n.relay[r],
                        idle,
                    );
                    if idle.is_some() { relay } else { controller.control(&cx) + relay }
                }
                _ => controller.control(&cx),
            };
            self.router_inputs[r] = u;
            self.router_rewards[r] = Reward::new(rho_c, u, &sc.reward).total;
        }
    }

    /// Stage 3, before recording: collisions with their events; returns
    /// the row's minimum clearance and separation.
    #[inline(always)]
    fn contacts(&mut self, t: f64) -> (Option<f64>, Option<f64>) {
        let body = self.scenario.sensors.body_radius;
        let sensors = &self.world.sensors;
        let (l, r) = (sensors.len(), self.world.repellers.len());
        let mut min_separation = f64::INFINITY;
        self.pair_contact_now.clear();
        // Walk the previous rows' sorted contact lists alongside this row's,
        // which are built in the same order.
        let mut previous = self.pair_contact.iter().copied().peekable();
        let mut previous_rep = self.repeller_contact.iter().copied().peekable();
        let mut now_rep = self.repeller_contact_now.iter().copied().peekable();
        let swarm = self.swarm.as_ref().map(|s| s.outcomes());
        if swarm.is_some() {
            min_separation = self.swarm_separation;
        }
        // Sensor i's new contacts with repellers (this row's, in order,
        // against the previous rows').
        macro_rules! repeller_events {
            ($i:expr) => {{
                let i = $i;
                while let Some((_, k)) = now_rep.next_if(|c| c.0 == i) {
                    while previous_rep.next_if(|c| *c < (i, k)).is_some() {}
                    if previous_rep.next_if_eq(&(i, k)).is_none() {
                        let with = match self.world.repellers[k].id {
                            RepellerId::Obstacle(o) => Contact::Obstacle(o),
                            RepellerId::Wall(w) => Contact::Wall(w),
                        };
                        self.events.push(Event { t, kind: EventKind::Collision { sensor: SensorId(i), with } });
                    }
                }
            }};
        }
        // The pair (i, m) in contact this row: an event if it was not in
        // the previous row.
        macro_rules! pair_contact {
            ($i:expr, $m:expr) => {{
                let (i, m) = ($i, $m);
                while previous.next_if(|p| *p < (i, m)).is_some() {}
                if previous.next_if_eq(&(i, m)).is_none() {
                    self.events.push(Event {
                        t,
                        kind: EventKind::Collision { sensor: SensorId(i), with: Contact::Sensor(SensorId(m)) },
                    });
                }
                self.pair_contact_now.push((i, m));
            }};
        }
        if let Some(outcomes) = swarm {
            // A large team's contacts are those of the sensors that touch
            // something, in index order.
            for (n, &i) in self.swarm_touching.iter().enumerate() {
                if n % CANCEL_POLL == CANCEL_POLL - 1 && self.cancelled() {
                    break;
                }
                let i = i as usize;
                repeller_events!(i);
                for &m in &outcomes[i].touching {
                    pair_contact!(i, m);
                }
            }
        } else {
            for i in 0..l {
                if i % CANCEL_POLL == CANCEL_POLL - 1 && self.cancelled() {
                    break;
                }
                repeller_events!(i);
                let p = sensors[i].position;
                for (m, other) in sensors.iter().enumerate().skip(i + 1) {
                    let rho_s = p.distance(other.position);
                    if rho_s < min_separation {
                        min_separation = rho_s;
                    }
                    if rho_s < 2.0 * body {
                        pair_contact!(i, m);
                    }
                }
            }
        }
        drop((previous, previous_rep, now_rep));
        std::mem::swap(&mut self.pair_contact, &mut self.pair_contact_now);
        std::mem::swap(&mut self.repeller_contact, &mut self.repeller_contact_now);
        let min_clearance = (r > 0).then_some(self.min_repeller_distance - body);
        let min_separation = (l > 1).then_some(min_separation);
        (min_clearance, min_separation)
    }
}
