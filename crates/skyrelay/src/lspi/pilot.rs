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
//!    in the mirrored frame, and applies its reflection back.

use super::RouterMdp;
use super::learner::{Epsilon, LspiConfig, OnlineLspi, greedy};
use super::policy::Policy;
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
}

impl Epsilon {
    /// Exploration for learning on from `policy`: held at the rate its
    /// training ended with (its epsilon floor; 0.05 when unknown).
    pub fn continuing(policy: &Policy) -> Epsilon {
        let rate = policy.training.as_ref().map_or(0.05, |t| t.epsilon[1]);
        Epsilon { start: rate, min: rate, decay: 1.0 }
    }
}

impl LspiSettings {
    /// A learner from scratch with the documented defaults
    /// ([`RouterMdp::defaults`], [`LspiConfig::defaults`]).
    pub fn untrained() -> Self {
        let mdp = RouterMdp::defaults();
        let learner = LspiConfig::defaults(mdp.gamma);
        LspiSettings { mdp, theta: None, source: PolicySource::Untrained, learn: true, learner }
    }

    /// `policy` flown frozen or, with `learn`, still learning with the
    /// default learner parameters, except that exploration stays at the
    /// rate the policy's training ended with (its epsilon floor; 0.05 when
    /// unknown) instead of starting over.
    pub fn from_policy(policy: &Policy, source: PolicySource, learn: bool) -> Self {
        let learner = LspiConfig { epsilon: Epsilon::continuing(policy), ..LspiConfig::defaults(policy.mdp.gamma) };
        LspiSettings { mdp: policy.mdp.clone(), theta: Some(policy.theta.clone().into()), source, learn, learner }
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
}

/// The LSPI router controller (see the module documentation).
#[derive(Debug, Clone)]
pub struct LspiPilot {
    mdp: RouterMdp,
    preference: Vec<usize>,
    /// The frozen policy's `theta` (empty when learning: the learner has it).
    theta: Vec<f64>,
    learner: Option<OnlineLspi>,
    rng: Xoshiro256PlusPlus,
    steps_per_decision: usize,
    action: usize,
    /// The action of the last decision of this episode, if any.
    pending: Option<usize>,
    psi: Vec<f64>,
    psi_prev: Vec<f64>,
    episode: EpisodeStats,
}

impl LspiPilot {
    /// A pilot for `settings`, exploring with a generator seeded by `seed`.
    pub fn new(settings: &LspiSettings, seed: u64) -> Self {
        let mdp = settings.mdp.clone();
        let preference = mdp.preference();
        let m = mdp.n_features();
        let theta = settings.theta.as_deref().map_or_else(|| vec![0.0; m], <[f64]>::to_vec);
        // A learner owns theta; a frozen pilot keeps it here.
        let (theta, learner) = if settings.learn {
            let config = LspiConfig { gamma: mdp.gamma, ..settings.learner };
            let learner = OnlineLspi::new(mdp.grid.len(), mdp.n_actions(), config, Some(theta), preference.clone());
            (Vec::new(), Some(learner))
        } else {
            (theta, None)
        };
        let n = mdp.grid.len();
        LspiPilot {
            action: preference[0],
            preference,
            theta,
            learner,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            steps_per_decision: 1,
            pending: None,
            psi: vec![0.0; n],
            psi_prev: vec![0.0; n],
            episode: EpisodeStats::default(),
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

    /// The learner, when learning.
    pub fn learner(&self) -> Option<&OnlineLspi> {
        self.learner.as_ref()
    }

    /// This episode's statistics so far.
    pub fn episode(&self) -> EpisodeStats {
        self.episode
    }

    fn decide(&mut self, cx: &RouterContext<'_>) {
        let (x, flip) = self.mdp.canonical(self.mdp.state(cx.router(), cx.sensors));
        self.mdp.grid.evaluate(&x, &mut self.psi);
        let action = match &mut self.learner {
            None => greedy(&self.theta, &self.psi, &self.preference),
            Some(learner) => {
                if let Some(prev) = self.pending {
                    // `prev` is canonical in the previous state's frame, like
                    // `psi_prev`; the reward takes the action as applied.
                    let upsilon = cx.reward_for(self.mdp.action(self.action).extend(0.0));
                    learner.learn(&self.psi_prev, prev, upsilon, &self.psi);
                    self.episode.transitions += 1;
                    self.episode.reward_sum += upsilon;
                }
                let explore = self.rng.random::<f64>() < learner.epsilon();
                if explore {
                    self.episode.explored += 1;
                    self.rng.random_range(0..self.mdp.n_actions() as u32) as usize
                } else {
                    learner.greedy(&self.psi)
                }
            }
        };
        // The canonical choice, reflected back into the world frame.
        self.action = self.mdp.reflect_action(action, flip);
        self.pending = Some(action);
        std::mem::swap(&mut self.psi, &mut self.psi_prev);
    }
}

impl RouterController for LspiPilot {
    fn name(&self) -> &str {
        "lspi"
    }

    /// Starts an episode with control step `dt` (s): no pending
    /// transition, the hover action held until the first decision. The
    /// decision period is rounded to a whole number of steps (at least one):
    /// a policy trained at 0.1 s decisions flown at `dt = 0.03` s decides
    /// every 3 steps (0.09 s).
    fn begin(&mut self, dt: f64) {
        self.steps_per_decision = ((self.mdp.decision_period / dt).round() as usize).max(1);
        self.pending = None;
        self.action = self.preference[0];
        self.episode = EpisodeStats::default();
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
