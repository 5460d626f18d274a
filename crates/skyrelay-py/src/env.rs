//! The stepping cores of `skyrelay.envs` (docs/python.md): the router is
//! the agent, its action an xy acceleration held for `frame_skip` control
//! steps, its reward eq. (18) after the action, its observation a fixed-size
//! vector.
//!
//! Observation (float32), `OBS_ROUTER + OBS_PER_SENSOR * max_sensors`
//! values:
//! - `[0, 1]`: the router's xy velocity (m/s); `[2]`: its coverage radius
//!   `delta_r` (m);
//! - then, per sensor slot `i` (sensor order, padded to `max_sensors`):
//!   the sensor's xy position relative to the router `p_i - p_r` (m), its
//!   xy velocity `v_i (cos theta_i, sin theta_i)` (m/s), whether it is
//!   covered (Def. 3.2: xy distance below `delta_r`; 1 or 0), and whether
//!   the slot holds a sensor (1) or is padding (0, and zeros before it).
//!
//! Reward of a step: `rho_c` (eq. 15) of the state after the step minus
//! `u^T R u` (eq. 17) of the applied action, summed over the `frame_skip`
//! control steps: the consequence of the action, as the LSPI learner is
//! rewarded (docs/lspi.md). A step that records the run's last row (the
//! mission done with `stop_when_done`, or the duration reached) ends the
//! episode: `terminated` when the mission is complete, `truncated`
//! otherwise.

use crate::scenario::PyScenario;
use crate::{runtime_error, value_error};
use glam::{DVec2, DVec3};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use rayon::prelude::*;
use skyrelay::generate::{self, Counts};
use skyrelay::lspi::RouterMdp;
use skyrelay::record::{Flow, Frame, RecordError, Recorder};
use skyrelay::reward::{connectivity_reward, effort_cost};
use skyrelay::router::{RouterContext, RouterController};
use skyrelay::sim::{SimError, StepStatus};
use skyrelay::train::mix;
use skyrelay::{Scenario, Simulation};
use std::any::Any;

/// Values for the router at the front of an observation.
pub const OBS_ROUTER: usize = 3;
/// Values per sensor slot.
pub const OBS_PER_SENSOR: usize = 6;

/// A router controller driven from outside: it applies what it was last
/// handed.
#[derive(Debug, Default)]
struct External {
    u: DVec3,
}

impl RouterController for External {
    fn name(&self) -> &str {
        "external"
    }

    fn control(&mut self, _cx: &RouterContext<'_>) -> DVec3 {
        self.u
    }
}

/// Remembers whether the step recorded the last row.
#[derive(Default)]
struct Last {
    last: bool,
}

impl Recorder for Last {
    fn event(&mut self, _event: &skyrelay::record::Event) -> Result<(), RecordError> {
        Ok(())
    }

    fn frame(&mut self, f: &Frame<'_>) -> Result<Flow, RecordError> {
        self.last = f.last;
        Ok(Flow::Continue)
    }
}

/// Where an environment's scenarios come from.
#[derive(Clone)]
enum Source {
    /// One scenario, every episode.
    Fixed(Box<Scenario>),
    /// A generated scenario per episode, drawn from the episode's seed.
    Generated(Box<Counts>),
}

/// The action's meaning.
#[derive(Clone)]
enum Actions {
    /// `[-1, 1]^2` scaled by this acceleration (m/s^2).
    Continuous(f64),
    /// An index into the LSPI action grid.
    Discrete(RouterMdp),
}

/// One environment.
struct Env {
    source: Source,
    actions: Actions,
    frame_skip: usize,
    max_sensors: usize,
    /// The seed of the next episode drawn without an explicit seed.
    next_seed: u64,
    sim: Option<Simulation>,
    scenario: Option<Scenario>,
}

/// Why an environment could not reset or step: bad input from Python
/// (an action, a configuration; ValueError) or a simulation that failed
/// (RuntimeError).
enum EnvError {
    Input(String),
    Failed(String),
}

impl From<EnvError> for PyErr {
    fn from(e: EnvError) -> PyErr {
        match e {
            EnvError::Input(m) => value_error(m),
            EnvError::Failed(m) => runtime_error(m),
        }
    }
}

/// What a step gives back.
#[derive(Clone, Copy, Default)]
struct Outcome {
    reward: f64,
    terminated: bool,
    truncated: bool,
}

impl Env {
    fn obs_len(&self) -> usize {
        OBS_ROUTER + OBS_PER_SENSOR * self.max_sensors
    }

    /// Starts an episode: `seed` (or the next in this environment's
    /// sequence) draws a generated scenario; a fixed scenario is the same
    /// every time.
    fn reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        let seed = seed.unwrap_or(self.next_seed);
        self.next_seed = mix(seed);
        let scenario = match &self.source {
            Source::Fixed(s) => (**s).clone(),
            Source::Generated(counts) => {
                let mut list =
                    generate::scenarios(1, seed, counts, "env").map_err(|e| EnvError::Input(e.to_string()))?;
                list.pop().expect("one scenario")
            }
        };
        if scenario.sensor_starts.len() > self.max_sensors {
            return Err(EnvError::Input(format!(
                "scenario {} has {} sensors, more than max_sensors = {}",
                scenario.name,
                scenario.sensor_starts.len(),
                self.max_sensors
            )));
        }
        self.sim = Some(Simulation::builder(&scenario).router(Box::new(External::default())).build());
        self.scenario = Some(scenario);
        Ok(())
    }

    /// The acceleration (m/s^2) of an action.
    fn acceleration(&self, action: Action) -> Result<DVec3, EnvError> {
        let bad = |m: String| Err(EnvError::Input(m));
        match (&self.actions, action) {
            (Actions::Continuous(a), Action::Continuous(x, y)) => {
                if !(x.is_finite() && y.is_finite()) {
                    return bad(format!("action [{x}, {y}] is not finite"));
                }
                Ok(DVec3::new(x.clamp(-1.0, 1.0) * a, y.clamp(-1.0, 1.0) * a, 0.0))
            }
            (Actions::Discrete(mdp), Action::Discrete(i)) => {
                if i < 0 || i as usize >= mdp.n_actions() {
                    return bad(format!("action {i} is outside 0..{}", mdp.n_actions()));
                }
                Ok(mdp.action(i as usize).extend(0.0))
            }
            (Actions::Continuous(_), Action::Discrete(_)) => bad("this environment takes continuous actions".into()),
            (Actions::Discrete(_), Action::Continuous(..)) => bad("this environment takes discrete actions".into()),
        }
    }

    fn step(&mut self, action: Action) -> Result<Outcome, EnvError> {
        let u = self.acceleration(action)?;
        let before_reset = || EnvError::Input("step before reset".into());
        let scenario = self.scenario.as_ref().ok_or_else(before_reset)?;
        let sim = self.sim.as_mut().ok_or_else(before_reset)?;
        let external = {
            let c: &mut dyn Any = sim.controllers_mut()[0].as_mut();
            c.downcast_mut::<External>().expect("the environment's own controller")
        };
        external.u = u;
        let mut out = Outcome::default();
        let delta_r = scenario.router().coverage_radius;
        for _ in 0..self.frame_skip {
            let mut last = Last::default();
            let status = sim.step(&mut last).map_err(|e: SimError| EnvError::Failed(e.to_string()))?;
            let p = sim.routers()[0].position.truncate();
            let rho_c =
                connectivity_reward(sim.sensors().iter().map(|s| p.distance(s.position)), delta_r, &scenario.reward);
            out.reward += rho_c - effort_cost(u, &scenario.reward);
            if status == StepStatus::Finished || last.last {
                let complete = sim.mission().is_complete();
                out.terminated = complete;
                out.truncated = !complete;
                break;
            }
        }
        Ok(out)
    }

    /// Writes the observation (see the module documentation) into `out`.
    fn observe(&self, out: &mut [f32]) {
        out.fill(0.0);
        let (Some(sim), Some(scenario)) = (&self.sim, &self.scenario) else { return };
        let r = &sim.routers()[0];
        let p = r.position.truncate();
        let delta_r = scenario.router().coverage_radius;
        out[0] = r.velocity.x as f32;
        out[1] = r.velocity.y as f32;
        out[2] = delta_r as f32;
        for (slot, s) in out[OBS_ROUTER..].chunks_exact_mut(OBS_PER_SENSOR).zip(sim.sensors()) {
            let d = s.position - p;
            let v = s.velocity();
            let covered = skyrelay::comms::is_covered(d.length(), delta_r);
            slot.copy_from_slice(&[d.x as f32, d.y as f32, v.x as f32, v.y as f32, f32::from(u8::from(covered)), 1.0]);
        }
    }

    /// The top view as RGB pixels, `width` wide (see `EnvCore::render`).
    fn render(&self, width: usize) -> (usize, usize, Vec<u8>) {
        let (Some(sim), Some(scenario)) = (&self.sim, &self.scenario) else { return (1, 1, vec![255; 3]) };
        let ws = &scenario.workspace;
        let (x0, y0, w, h) = (ws.min.x, ws.min.y, ws.max.x - ws.min.x, ws.max.y - ws.min.y);
        let height = ((width as f64 * h / w).round() as usize).max(1);
        let scale = width as f64 / w;
        let world =
            |px: usize, py: usize| DVec2::new(x0 + (px as f64 + 0.5) / scale, y0 + h - (py as f64 + 0.5) / scale);
        let router = sim.routers()[0].position.truncate();
        let delta_r = scenario.router().coverage_radius;
        let current = sim.mission().current();
        let mut img = vec![255u8; width * height * 3];
        for py in 0..height {
            for px in 0..width {
                let q = world(px, py);
                let mut c = [255u8, 255, 255];
                if q.distance(router) < delta_r {
                    c = [214, 232, 250];
                }
                for (j, t) in scenario.targets.iter().enumerate() {
                    if t.prism.footprint.contains(q, 0.0) {
                        c = match current.map(|c| c.0) {
                            Some(cur) if j < cur => [120, 200, 120],
                            Some(cur) if j == cur => [240, 120, 60],
                            None => [120, 200, 120],
                            _ => [250, 200, 120],
                        };
                    }
                }
                if scenario.obstacles.iter().any(|o| o.footprint.contains(q, 0.0)) {
                    c = [125, 125, 125];
                }
                img[(py * width + px) * 3..][..3].copy_from_slice(&c);
            }
        }
        let mut dot = |centre: DVec2, radius_px: f64, color: [u8; 3]| {
            let cx = (centre.x - x0) * scale;
            let cy = (y0 + h - centre.y) * scale;
            let r = radius_px.ceil() as i64 + 1;
            for dy in -r..=r {
                for dx in -r..=r {
                    let (px, py) = (cx as i64 + dx, cy as i64 + dy);
                    if px < 0 || py < 0 || px as usize >= width || py as usize >= height {
                        continue;
                    }
                    if ((px as f64 + 0.5 - cx).powi(2) + (py as f64 + 0.5 - cy).powi(2)).sqrt() <= radius_px {
                        img[(py as usize * width + px as usize) * 3..][..3].copy_from_slice(&color);
                    }
                }
            }
        };
        let body = (scenario.sensors.body_radius * scale).max(3.0);
        for s in sim.sensors() {
            let covered = skyrelay::comms::is_covered(s.position.distance(router), delta_r);
            dot(s.position, body, if covered { [31, 119, 180] } else { [220, 20, 20] });
        }
        dot(router, 5.0, [20, 20, 20]);
        (height, width, img)
    }
}

/// Generated teams from Python: inclusive `(min, max)` counts of sensors,
/// obstacles and targets.
type CountsArg = ((usize, usize), (usize, usize), (usize, usize));

/// An action as it arrives from Python.
#[derive(Clone, Copy)]
enum Action {
    Continuous(f64, f64),
    Discrete(i64),
}

/// Builds an environment from the Python constructor's arguments.
fn make_env(
    scenario: Option<&PyScenario>,
    generate_counts: Option<CountsArg>,
    action: &str,
    max_accel: f64,
    frame_skip: usize,
    max_sensors: Option<usize>,
) -> PyResult<Env> {
    let source = match (scenario, generate_counts) {
        (Some(s), None) => Source::Fixed(Box::new(s.inner.clone())),
        (None, Some((sensors, obstacles, targets))) => Source::Generated(Box::new(Counts {
            sensors: sensors.0..=sensors.1,
            obstacles: obstacles.0..=obstacles.1,
            targets: targets.0..=targets.1,
            ..Counts::default()
        })),
        _ => return Err(value_error("give a scenario or generate counts, not both")),
    };
    let actions = match action {
        "continuous" => {
            if !(max_accel.is_finite() && max_accel > 0.0) {
                return Err(value_error(format!("max_accel must be > 0 m/s^2, got {max_accel}")));
            }
            Actions::Continuous(max_accel)
        }
        "discrete" => Actions::Discrete(RouterMdp::defaults()),
        other => return Err(value_error(format!("action {other:?}, expected \"continuous\" or \"discrete\""))),
    };
    if frame_skip == 0 {
        return Err(value_error("frame_skip must be at least 1"));
    }
    let max_sensors = match (&source, max_sensors) {
        (_, Some(m)) if m >= 1 => m,
        (_, Some(m)) => return Err(value_error(format!("max_sensors must be at least 1, got {m}"))),
        (Source::Fixed(s), None) => s.sensor_starts.len(),
        (Source::Generated(c), None) => *c.sensors.end(),
    };
    Ok(Env { source, actions, frame_skip, max_sensors, next_seed: 0, sim: None, scenario: None })
}

/// One environment's core (`skyrelay.envs.RouterEnv` wraps it).
#[pyclass(module = "skyrelay._native", unsendable)]
pub struct EnvCore {
    env: Env,
}

#[pymethods]
impl EnvCore {
    #[new]
    #[pyo3(signature = (scenario = None, generate = None, action = "continuous", max_accel = 1.0, frame_skip = 1, max_sensors = None))]
    fn new(
        scenario: Option<PyRef<'_, PyScenario>>,
        generate: Option<CountsArg>,
        action: &str,
        max_accel: f64,
        frame_skip: usize,
        max_sensors: Option<usize>,
    ) -> PyResult<Self> {
        Ok(EnvCore { env: make_env(scenario.as_deref(), generate, action, max_accel, frame_skip, max_sensors)? })
    }

    /// Observation length.
    #[getter]
    fn obs_len(&self) -> usize {
        self.env.obs_len()
    }

    /// Sensor slots in the observation.
    #[getter]
    fn max_sensors(&self) -> usize {
        self.env.max_sensors
    }

    /// Number of discrete actions (0 for continuous).
    #[getter]
    fn n_actions(&self) -> usize {
        match &self.env.actions {
            Actions::Discrete(m) => m.n_actions(),
            Actions::Continuous(_) => 0,
        }
    }

    /// The current episode's scenario.
    #[getter]
    fn scenario(&self) -> Option<PyScenario> {
        self.env.scenario.clone().map(|inner| PyScenario { source: format!("{}.toml", inner.name).into(), inner })
    }

    /// The current time (s).
    #[getter]
    fn t(&self) -> f64 {
        self.env.sim.as_ref().map_or(0.0, |s| skyrelay::clock::Clock::new(s.scenario().dt).time(s.step_index()))
    }

    /// Starts an episode; returns the first observation.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.env.reset(seed)?;
        let mut obs = vec![0.0f32; self.env.obs_len()];
        self.env.observe(&mut obs);
        Ok(PyArray1::from_vec(py, obs))
    }

    /// One step with a continuous action `[ax, ay]` in [-1, 1]^2 (or an
    /// integer for discrete actions): `(obs, reward, terminated,
    /// truncated)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool)> {
        let action = parse_action(action, &self.env.actions)?;
        let out = self.env.step(action)?;
        let mut obs = vec![0.0f32; self.env.obs_len()];
        self.env.observe(&mut obs);
        Ok((PyArray1::from_vec(py, obs), out.reward, out.terminated, out.truncated))
    }

    /// The top view as a (H, W, 3) uint8 array, `width` pixels wide:
    /// obstacles grey, targets (measured green, current orange, pending
    /// light orange), the coverage disk light blue, sensors blue (red when
    /// uncovered), the router black.
    #[pyo3(signature = (width = 480))]
    fn render<'py>(&self, py: Python<'py>, width: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let (h, w, img) = self.env.render(width.clamp(16, 4096));
        PyArray1::from_vec(py, img).reshape([h, w, 3])
    }
}

fn parse_action(action: &Bound<'_, PyAny>, actions: &Actions) -> PyResult<Action> {
    match actions {
        Actions::Discrete(_) => {
            let i: i64 = action.extract().map_err(|_| value_error(format!("action {action} is not an integer")))?;
            Ok(Action::Discrete(i))
        }
        Actions::Continuous(_) => {
            let v: Vec<f64> = action.extract().map_err(|_| value_error(format!("action {action} is not 2 numbers")))?;
            match v.as_slice() {
                [x, y] => Ok(Action::Continuous(*x, *y)),
                _ => Err(value_error(format!("action of {} values, expected shape (2,)", v.len()))),
            }
        }
    }
}

/// A batch of environments stepped together in Rust, in parallel, with
/// next-step autoreset (`skyrelay.envs.RouterVectorEnv` wraps it).
#[pyclass(module = "skyrelay._native", unsendable)]
pub struct VecEnvCore {
    envs: Vec<Env>,
    needs_reset: Vec<bool>,
}

#[pymethods]
impl VecEnvCore {
    #[new]
    #[pyo3(signature = (num_envs, scenario = None, generate = None, action = "continuous", max_accel = 1.0, frame_skip = 1, max_sensors = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        scenario: Option<PyRef<'_, PyScenario>>,
        generate: Option<CountsArg>,
        action: &str,
        max_accel: f64,
        frame_skip: usize,
        max_sensors: Option<usize>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(value_error("num_envs must be at least 1"));
        }
        let envs = (0..num_envs)
            .map(|_| make_env(scenario.as_deref(), generate, action, max_accel, frame_skip, max_sensors))
            .collect::<PyResult<Vec<Env>>>()?;
        Ok(VecEnvCore { envs, needs_reset: vec![false; num_envs] })
    }

    /// Observation length of one environment.
    #[getter]
    fn obs_len(&self) -> usize {
        self.envs[0].obs_len()
    }

    /// Resets every environment, environment `i` with `seeds[i]` (or its
    /// next seed where `None`); returns the (n, obs_len) observations.
    fn reset<'py>(&mut self, py: Python<'py>, seeds: Vec<Option<u64>>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        if seeds.len() != self.envs.len() {
            return Err(value_error(format!("{} seeds for {} environments", seeds.len(), self.envs.len())));
        }
        let d = self.obs_len();
        let mut obs = vec![0.0f32; self.envs.len() * d];
        let envs = &mut self.envs;
        py.detach(|| {
            envs.par_iter_mut().zip(obs.par_chunks_mut(d)).zip(seeds).try_for_each(|((env, o), seed)| {
                env.reset(seed)?;
                env.observe(o);
                Ok::<(), EnvError>(())
            })
        })?;
        self.needs_reset.fill(false);
        PyArray1::from_vec(py, obs).reshape([self.envs.len(), d])
    }

    /// Steps every environment with its row of `actions` ((n, 2) float32 in
    /// [-1, 1], or (n,) integers for discrete actions); an environment
    /// whose episode ended at the previous step is reset instead (its
    /// action ignored, reward 0, flags false). Returns observations,
    /// rewards, terminations, truncations.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let n = self.envs.len();
        let parsed: Vec<Action> = match &self.envs[0].actions {
            Actions::Continuous(_) => {
                let a: PyReadonlyArray2<'_, f32> = actions
                    .extract()
                    .map_err(|_| value_error(format!("actions must be a float32 array of shape ({n}, 2)")))?;
                let a = a.as_array();
                if a.shape() != [n, 2] {
                    return Err(value_error(format!("actions of shape {:?}, expected ({n}, 2)", a.shape())));
                }
                a.rows().into_iter().map(|r| Action::Continuous(f64::from(r[0]), f64::from(r[1]))).collect()
            }
            Actions::Discrete(_) => {
                let a: PyReadonlyArray1<'_, i64> = actions
                    .extract()
                    .map_err(|_| value_error(format!("actions must be an int64 array of shape ({n},)")))?;
                let a = a.as_array();
                if a.len() != n {
                    return Err(value_error(format!("{} actions, expected {n}", a.len())));
                }
                a.iter().map(|&i| Action::Discrete(i)).collect()
            }
        };
        let d = self.obs_len();
        let mut obs = vec![0.0f32; n * d];
        let mut outcomes = vec![Outcome::default(); n];
        let (envs, needs_reset) = (&mut self.envs, &mut self.needs_reset);
        const CHUNK: usize = 16;
        py.detach(|| {
            envs.par_chunks_mut(CHUNK)
                .zip(obs.par_chunks_mut(CHUNK * d))
                .zip(outcomes.par_chunks_mut(CHUNK))
                .zip(needs_reset.par_chunks_mut(CHUNK))
                .zip(parsed.par_chunks(CHUNK))
                .try_for_each(|((((envs, obs), outs), resets), actions)| {
                    for ((((env, o), out), reset), &a) in
                        envs.iter_mut().zip(obs.chunks_mut(d)).zip(outs).zip(resets).zip(actions)
                    {
                        if *reset {
                            env.reset(None)?;
                            *reset = false;
                        } else {
                            *out = env.step(a)?;
                            *reset = out.terminated || out.truncated;
                        }
                        env.observe(o);
                    }
                    Ok::<(), EnvError>(())
                })
        })?;
        let rewards = PyArray1::from_iter(py, outcomes.iter().map(|o| o.reward));
        let terminated = PyArray1::from_iter(py, outcomes.iter().map(|o| o.terminated));
        let truncated = PyArray1::from_iter(py, outcomes.iter().map(|o| o.truncated));
        Ok((PyArray1::from_vec(py, obs).reshape([n, d])?, rewards, terminated, truncated))
    }
}
