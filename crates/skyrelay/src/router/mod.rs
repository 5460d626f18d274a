//! Mobile-router controllers: what flies each aerial router.
//!
//! A controller implements [`RouterController`]: at every control step it
//! reads a [`RouterContext`] (time, step, its router's state, the sensors'
//! states and coverage, the parameters of the scenario it may use) and
//! returns the router's acceleration `u_r` (m/s^2), held over the step
//! (zero-order hold, docs/model.md §6). A learning controller also sees the
//! reward (eq. 18) of each step through [`RouterController::observe`].
//!
//! Built in, each in its own file:
//! - [`potential`]: the potential router the paper simulated (eqs. 24-26);
//! - [`centroid`]: a PD law to the sensors' centroid, a geometric baseline;
//! - [`mec`]: a PD law to the centre of the sensors' minimum enclosing
//!   circle, leading the team, with an acceleration limit: the strong
//!   baseline;
//! - [`lambda2`]: ascent of the network's smoothed algebraic connectivity
//!   (Sabattini et al., IJRR 2013), for several routers and relays;
//! - the LSPI router (Algorithm 2), [`crate::lspi::pilot::LspiPilot`].
//!
//! [`registry`] maps a scenario's `controller = "..."` to one of them. A
//! controller of your own needs none of this: implement the trait and hand
//! it to [`crate::sim::Simulation::builder`] (see
//! `examples/custom_router.rs`).

pub mod centroid;
pub mod lambda2;
pub mod mec;
pub mod potential;
pub mod registry;

use crate::agent::{MobileRouter, MobileSensor, RouterId};
use crate::reward::{Reward, RewardParams};
use glam::DVec3;
use std::any::Any;
use std::fmt::Debug;

/// One gain of a built-in router's parameter table (`potential = { eta =
/// ..., k3 = ..., k4 = ... }`): its key in the scenario file and its
/// default. Every gain must be a finite number > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gain {
    /// The key, e.g. `"eta"`.
    pub key: &'static str,
    /// The value when the key is missing.
    pub default: f64,
}

/// What a router controller sees at step `k`: the state at `t_k = k dt` and
/// the scenario's parameters a controller may use. Coverage is the
/// communication model's decision at `t_k` (Defs. 3.1-3.3 for the default
/// disk model).
#[derive(Debug, Clone, Copy)]
pub struct RouterContext<'a> {
    /// Step index `k`.
    pub step: usize,
    /// `t_k` (s).
    pub t: f64,
    /// Control step (s).
    pub dt: f64,
    /// Which router this controller flies.
    pub id: RouterId,
    /// Every router's state, indexed by [`RouterId`].
    pub routers: &'a [MobileRouter],
    /// The sensors this router serves: every sensor in the paper's
    /// single-router model; in a network, those assigned to it
    /// ([`crate::network::assign`]), in sensor order.
    pub sensors: &'a [MobileSensor],
    /// Each of those sensors' xy distance to this router (m), as eqs. (15),
    /// (16) and (24) use it.
    pub distances: &'a [f64],
    /// Whether each of those sensors is covered at `t_k`.
    pub covered: &'a [bool],
    /// `delta_r` (m): this router's coverage radius, the constant of eqs.
    /// (16) and (24).
    pub coverage_radius: f64,
    /// `rho_c(t_k)`, eq. (15), for this router.
    pub rho_c: f64,
    /// The reward's parameters, eqs. (15)-(18).
    pub reward: &'a RewardParams,
    /// The rest of the network, in a run with one (several routers, groups
    /// or a `[comms]` table); `None` in the paper's model.
    pub network: Option<&'a RouterNetwork<'a>>,
}

/// What a router sees of the network beyond the sensors it serves
/// (docs/network.md, "Serving and relaying").
#[derive(Debug, Clone, Copy)]
pub struct RouterNetwork<'a> {
    /// The base station (m).
    pub base_station: DVec3,
    /// The link parameters (ranges, model).
    pub comms: &'a crate::network::CommsParams,
    /// Every sensor's state.
    pub all_sensors: &'a [MobileSensor],
    /// Per sensor, the router that serves it.
    pub serving: &'a [usize],
    /// Each router's coverage radius (m).
    pub coverage_radii: &'a [f64],
    /// Per router, its neighbours in the relay tree (the links to keep to
    /// the base); empty lists when the base link always holds.
    pub relay: &'a [Vec<crate::network::assign::Hub>],
    /// Per router, under line of sight, where it relays from while it
    /// serves nobody.
    pub relay_goals: &'a [Option<glam::DVec2>],
}

impl RouterContext<'_> {
    /// This router's state.
    pub fn router(&self) -> &MobileRouter {
        &self.routers[self.id.0]
    }

    /// `Upsilon = rho_c(t_k) - u^T R u`, eq. (18), for a control `u` held
    /// from `t_k`: what a learner is rewarded for the action it applied.
    pub fn reward_for(&self, u: DVec3) -> f64 {
        Reward::new(self.rho_c, u, self.reward).total
    }
}

/// What happened at a recorded step, for a controller that learns from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Step index `k`.
    pub step: usize,
    /// `t_k` (s).
    pub t: f64,
    /// The control this router applied from `t_k` (m/s^2).
    pub control: DVec3,
    /// `Upsilon_k`, eq. (18), of the row: `rho_c(t_k) - u_k^T R u_k`.
    pub reward: f64,
    /// Whether the network was connected at `t_k` (Def. 3.3).
    pub connected: bool,
}

/// A controller flying one mobile router.
///
/// Implementations must be deterministic given their construction (seed
/// your own random generator), so that runs repeat bit for bit.
pub trait RouterController: Debug + Send + Any {
    /// A short name for files, figures and messages, e.g. `"potential"`.
    fn name(&self) -> &str;

    /// Called once before the first step of a run with the control step
    /// `dt` (s). The default does nothing.
    fn begin(&mut self, dt: f64) {
        let _ = dt;
    }

    /// The router's acceleration `u_r` (m/s^2) at step `k`, held until
    /// `t_{k+1}`. The router flies at its initial altitude: the simulator
    /// uses `u_z` as given, so return 0 there to keep it.
    fn control(&mut self, cx: &RouterContext<'_>) -> DVec3;

    /// The outcome of step `k`, after it was recorded. The default ignores
    /// it; a learner may learn from it.
    fn observe(&mut self, outcome: &StepOutcome) {
        let _ = outcome;
    }

    /// Whether the controller keeps its router's links to the other routers
    /// and the base itself; if not (the default), a run with a network
    /// adds the relay term to its command ([`crate::network::relay`]) and
    /// flies the router itself while it serves no sensor.
    fn keeps_links(&self) -> bool {
        false
    }

    /// For a run's provenance (`summary.json`): the checksum of the
    /// weights a learned controller starts the run from, e.g. the LSPI
    /// router's [`crate::lspi::policy::theta_checksum`]. The default, for
    /// controllers without weights: `None`.
    fn policy_checksum(&self) -> Option<String> {
        None
    }
}
