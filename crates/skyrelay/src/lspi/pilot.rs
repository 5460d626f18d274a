//! The LSPI router inside a simulation: a decision every
//! `decision_period`, the action held in between (docs/model.md §5), and,
//! when learning, one Algorithm 2 transition per decision interval.
//!
//! At the decision step `k`, the pilot
//! 1. reads the state `x_k` and the features of its mirror image
//!    ([`RouterMdp::canonical`]);
//! 2. if learning and a decision was made before, learns from the transition
//!    `(x_{k-1}, u_{k-1}) -> Upsilon_k, x_k`, where `Upsilon_k` is eq. (18)
//!    at the end of the interval with the applied action
//!    `rho_c(t_k) - u_{k-1}^T R u_{k-1}` (Algorithm 2, lines 6-14);
//! 3. picks `u_k`: greedy in the current `theta` (line 12), or, when
//!    learning, a uniform random action with probability `eps_k` (line 5),
//!    in the mirrored frame, and applies its reflection back;
//! 4. with a [`Shield`], replaces that choice by the admissible action with
//!    the highest Q-value when the shield's look-ahead rejects it. The
//!    transition learned from holds the action applied, and `phi'` takes
//!    the shielded greedy action: the policy evaluated is the one flown.

use super::RouterMdp;
use super::learner::{Epsilon, LearnerState, LspiConfig, OnlineLspi, q_value};
use super::policy::{Policy, PolicyError};
use super::shield::{Lookahead, Shield, threshold};
use crate::router::{RouterContext, RouterController};
use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::PathBuf;
use std::sync::Arc;

/// Where an LSPI router's policy comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum PolicySource {
    /// The policy shipped with skyrelay (`policies/lspi-router.json`).
    Builtin,
    /// None: `theta = 0`, learned from scratch.
    Untrained,
    /// A policy file.
    File(PathBuf),
}

/// A validated `[router.lspi]` table: the MDP, the starting policy, and
/// whether and how to keep learning.
#[derive(Debug, Clone, PartialEq)]
pub struct LspiSettings {
    /// Features, actions, timing, discount.
    pub mdp: RouterMdp,
    /// The starting `theta` (`None`: untrained, all zero).
    pub theta: Option<Arc<[f64]>>,
    /// Where `theta` came from.
    pub source: PolicySource,
    /// Whether the router keeps learning during the run.
    pub learn: bool,
    /// Algorithm 2's parameters (`gamma` equals `mdp.gamma`).
    pub learner: LspiConfig,
    /// What the starting policy's learner had learned, to learn on from
    /// (`None`: the statistics start at `Gamma_0 = beta_Gamma I`).
    pub statistics: Option<Arc<LearnerState>>,
    /// The safe-exploration shield ([`Shield`]), `None` for the bare
    /// Algorithm 2. On by default when learning.
    pub shield: Option<Shield>,
}

impl Epsilon {
    /// Exploration for learning on from `policy`: its training's schedule,
    /// continued at its transition count (so, after a long training, its
    /// floor); 0.05 held when the policy does not say.
    pub fn continuing(policy: &Policy) -> Epsilon {
        match &policy.training {
            Some(t) => Epsilon { start: t.epsilon[0], min: t.epsilon[1], decay: t.epsilon[2] },
            None => Epsilon { start: 0.05, min: 0.05, decay: 1.0 },
        }
    }
}

impl LspiSettings {
    /// A learner from scratch with the documented defaults
    /// ([`RouterMdp::defaults`], [`LspiConfig::defaults`]).
    pub fn untrained() -> Self {
        let mdp = RouterMdp::defaults();
        let learner = LspiConfig::defaults(mdp.gamma);
        LspiSettings {
            mdp,
            theta: None,
            source: PolicySource::Untrained,
            learn: true,
            learner,
            statistics: None,
            shield: Some(Shield::DEFAULT),
        }
    }

    /// `policy` flown frozen or, with `learn`, learning on from its saved
    /// statistics (refused when it has none) with its training's `K_theta`,
    /// `beta_Gamma` and exploration schedule, continued where it stopped;
    /// with the shield either way ([`Self::default_shield`]).
    pub fn from_policy(policy: &Policy, source: PolicySource, learn: bool) -> Result<Self, PolicyError> {
        let mut learner = LspiConfig { epsilon: Epsilon::continuing(policy), ..LspiConfig::defaults(policy.mdp.gamma) };
        if let Some(t) = &policy.training {
            learner.k_theta = t.k_theta.max(1);
            learner.beta_gamma = t.beta_gamma;
        }
        let statistics = if learn { Some(Arc::new(policy.learner_state()?)) } else { None };
        Ok(LspiSettings {
            mdp: policy.mdp.clone(),
            theta: Some(policy.theta.clone().into()),
            source,
            learn,
            learner,
            statistics,
            shield: Some(Self::default_shield(Some(policy))),
        })
    }

    /// The shield an LSPI router flies with unless told otherwise (frozen
    /// or learning; training in simulation flies without): the margin the
    /// policy learned with, if it learned shielded, else the default.
    pub fn default_shield(policy: Option<&Policy>) -> Shield {
        let margin = policy.and_then(|p| p.training.as_ref()).and_then(|t| t.shield_margin);
        Shield { margin: margin.unwrap_or(Shield::MARGIN) }
    }
}

/// What one episode taught, for progress reports and learning curves.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeStats {
    /// Transitions learned from.
    pub transitions: u64,
    /// Decisions that explored.
    pub explored: u64,
    /// Sum of the transitions' rewards.
    pub reward_sum: f64,
    /// Decisions whose choice the shield replaced.
    pub shielded: u64,
}

/// The LSPI router controller (see the module documentation).
#[derive(Debug, Clone)]
pub struct LspiPilot {
    mdp: RouterMdp,
    preference: Vec<usize>,
    /// The frozen policy's `theta` (empty when learning: the learner has it).
    theta: Vec<f64>,
    learner: Option<OnlineLspi>,
    shield: Option<Shield>,
    /// Scratch: each world-frame action's excess, and the admission
    /// threshold, at the current decision.
    excess: Vec<f64>,
    admit: f64,
    rng: Xoshiro256PlusPlus,
    steps_per_decision: usize,
    action: usize,
    /// The action of the last decision of this episode, if any.
    pending: Option<usize>,
    psi: Vec<f64>,
    psi_prev: Vec<f64>,
    episode: EpisodeStats,
    /// [`super::policy::theta_checksum`] of the starting weights.
    start_checksum: String,
}

impl LspiPilot {
    /// A pilot for `settings`, exploring with a generator seeded by `seed`.
    ///
    /// # Panics
    /// If `settings.statistics` do not fit its MDP (the readers check this).
    pub fn new(settings: &LspiSettings, seed: u64) -> Self {
        let mdp = settings.mdp.clone();
        let preference = mdp.preference();
        let m = mdp.n_features();
        let theta = settings.theta.as_deref().map_or_else(|| vec![0.0; m], <[f64]>::to_vec);
        let start_checksum = super::policy::theta_checksum(&theta);
        // A learner owns theta; a frozen pilot keeps it here.
        let (theta, learner) = if settings.learn {
            let config = LspiConfig { gamma: mdp.gamma, ..settings.learner };
            let learner = match &settings.statistics {
                Some(state) => OnlineLspi::resume(config, theta, state, preference.clone())
                    .expect("statistics that fit the policy (checked when read)"),
                None => OnlineLspi::new(mdp.grid.len(), mdp.n_actions(), config, Some(theta), preference.clone()),
            };
            (Vec::new(), Some(learner))
        } else {
            (theta, None)
        };
        let n = mdp.grid.len();
        LspiPilot {
            action: preference[0],
            excess: vec![0.0; mdp.n_actions()],
            admit: f64::INFINITY,
            shield: settings.shield,
            preference,
            theta,
            learner,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            steps_per_decision: 1,
            pending: None,
            psi: vec![0.0; n],
            psi_prev: vec![0.0; n],
            episode: EpisodeStats::default(),
            start_checksum,
            mdp,
        }
    }

    /// The MDP.
    pub fn mdp(&self) -> &RouterMdp {
        &self.mdp
    }

    /// The current policy's `theta`.
    pub fn theta(&self) -> &[f64] {
        self.learner.as_ref().map_or(&self.theta, |l| l.theta())
    }

    /// The shield, if it flies with one.
    pub fn shield(&self) -> Option<Shield> {
        self.shield
    }

    /// The learner, when learning.
    pub fn learner(&self) -> Option<&OnlineLspi> {
        self.learner.as_ref()
    }

    /// This episode's statistics so far.
    pub fn episode(&self) -> EpisodeStats {
        self.episode
    }

    /// Restarts the exploration generator from `seed` (training seeds each
    /// episode from its number, so that a training resumed from a saved
    /// policy draws what an uninterrupted one would have).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    }

    /// Whether the shield admits canonical action `a` in the state whose
    /// reflections are `flip` (always, without a shield).
    fn admissible(&self, a: usize, flip: [bool; 2]) -> bool {
        self.shield.is_none() || self.excess[self.mdp.reflect_action(a, flip)] <= self.admit
    }

    /// The admissible canonical action with the highest Q-value in
    /// `theta`, ties to the earliest in the preference order: the greedy
    /// action (eq. 20) restricted to what the shield admits.
    fn best_admissible(&self, theta: &[f64], flip: [bool; 2]) -> usize {
        let mut best: Option<(usize, f64)> = None;
        for &a in &self.preference {
            if !self.admissible(a, flip) {
                continue;
            }
            let q = q_value(theta, &self.psi, a);
            if best.is_none_or(|(_, b)| q > b) {
                best = Some((a, q));
            }
        }
        best.expect("the action with the least excess is always admissible").0
    }

    /// The shield's verdict on every action at this decision.
    fn look_ahead(&mut self, cx: &RouterContext<'_>) {
        let Some(shield) = self.shield else { return };
        let router = cx.router();
        let look = Lookahead {
            position: router.position.truncate(),
            velocity: router.velocity.truncate(),
            sensors: cx.sensors,
            coverage_radius: cx.coverage_radius,
            hold: self.steps_per_decision as f64 * cx.dt,
            brake: self.mdp.accel,
        };
        for (a, e) in self.excess.iter_mut().enumerate() {
            *e = shield.excess(&look, self.mdp.action(a));
        }
        self.admit = threshold(&self.excess);
    }

    fn decide(&mut self, cx: &RouterContext<'_>) {
        let (x, flip) = self.mdp.canonical(self.mdp.state(cx.router(), cx.sensors));
        self.mdp.grid.evaluate(&x, &mut self.psi);
        self.look_ahead(cx);
        let proposed = match self.learner.take() {
            None => self.best_admissible(&self.theta, flip),
            Some(mut learner) => {
                if let Some(prev) = self.pending {
                    // `prev` is canonical in the previous state's frame, like
                    // `psi_prev`; the reward takes the action as applied;
                    // `phi'` the action the (shielded) policy takes now.
                    let upsilon = cx.reward_for(self.mdp.action(self.action).extend(0.0));
                    let next = self.best_admissible(learner.theta(), flip);
                    learner.learn_towards(&self.psi_prev, prev, upsilon, &self.psi, next);
                    self.episode.transitions += 1;
                    self.episode.reward_sum += upsilon;
                }
                let explore = self.rng.random::<f64>() < learner.epsilon();
                let choice = if explore {
                    self.episode.explored += 1;
                    self.rng.random_range(0..self.mdp.n_actions() as u32) as usize
                } else {
                    learner.greedy(&self.psi)
                };
                let choice = if self.admissible(choice, flip) {
                    choice
                } else {
                    self.episode.shielded += 1;
                    self.best_admissible(learner.theta(), flip)
                };
                self.learner = Some(learner);
                choice
            }
        };
        // The canonical choice, reflected back into the world frame.
        self.action = self.mdp.reflect_action(proposed, flip);
        self.pending = Some(proposed);
        std::mem::swap(&mut self.psi, &mut self.psi_prev);
    }
}

impl RouterController for LspiPilot {
    fn name(&self) -> &str {
        "lspi"
    }

    fn policy_checksum(&self) -> Option<String> {
        Some(self.start_checksum.clone())
    }

    /// Starts an episode with control step `dt` (s): no pending
    /// transition, the hover action held until the first decision; a
    /// learner counts the episode. The
    /// decision period is rounded to a whole number of steps (at least one):
    /// a policy trained at 0.1 s decisions flown at `dt = 0.03` s decides
    /// every 3 steps (0.09 s).
    fn begin(&mut self, dt: f64) {
        self.steps_per_decision = ((self.mdp.decision_period / dt).round() as usize).max(1);
        self.pending = None;
        self.action = self.preference[0];
        self.episode = EpisodeStats::default();
        if let Some(learner) = &mut self.learner {
            learner.begin_episode();
        }
    }

    /// The router's control at step `k` (see the module documentation):
    /// a decision every `steps_per_decision` steps, learning from the
    /// reward `cx.reward_for` the held action earned (eq. 18).
    fn control(&mut self, cx: &RouterContext<'_>) -> DVec3 {
        if cx.step.is_multiple_of(self.steps_per_decision) {
            self.decide(cx);
        }
        self.mdp.action(self.action).extend(0.0)
    }
}
