//! Training: one online-LSPI learner (Algorithm 2) carried through many
//! episodes, each a full run of a scenario with the sensors driven by their
//! potential field as usual and the router flown by the learner.
//!
//! The statistics `Gamma`, `Lambda`, `z` and the exploration schedule
//! continue across episodes; no transition spans two episodes (the first
//! decision of an episode only starts a transition). Episodes visit the
//! scenarios in a fresh seeded random order on every pass.

use crate::lspi::pilot::{EpisodeStats, LspiPilot, LspiSettings};
use crate::lspi::policy::{Policy, TrainingInfo};
use crate::lspi::steps_per_decision;
use crate::metrics::Summary;
use crate::scenario::Scenario;
use crate::sim::{SimError, Simulation};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// What one training episode gave.
#[derive(Debug, Clone)]
pub struct EpisodeReport {
    /// 1-based episode number.
    pub episode: u64,
    /// Index of the scenario in the training set.
    pub scenario: usize,
    /// The run's metrics with the learning router.
    pub summary: Summary,
    /// Transitions, explorations and rewards of the episode.
    pub stats: EpisodeStats,
    /// Transitions learned from in all episodes so far.
    pub transitions: u64,
    /// Policy improvements so far.
    pub improvements: u64,
    /// `eps_k` at the end of the episode.
    pub epsilon: f64,
}

/// Why training stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    /// No scenarios, or no episodes.
    #[error("nothing to train on: {0}")]
    Empty(&'static str),
    /// A scenario's `dt` does not divide the decision period.
    #[error("scenario {name}: decision_period = {period} s is not a whole number of steps of its dt = {dt} s")]
    DecisionPeriod {
        /// Scenario name.
        name: String,
        /// The learner's decision period (s).
        period: f64,
        /// The scenario's step (s).
        dt: f64,
    },
    /// An episode's simulation failed.
    #[error("scenario {name}: {source}")]
    Simulation {
        /// Scenario name.
        name: String,
        /// The failure.
        source: SimError,
    },
}

/// Trains a learner set up by `settings` (its MDP, starting policy and
/// Algorithm 2 parameters; learning is switched on) for `episodes`
/// episodes over `scenarios`, with exploration and episode order seeded by
/// `seed`. Calls `on_episode` after each episode. The same inputs give the
/// same policy, bit for bit.
pub fn train(
    scenarios: &[Scenario],
    settings: &LspiSettings,
    episodes: u64,
    seed: u64,
    mut on_episode: impl FnMut(&EpisodeReport),
) -> Result<Policy, TrainError> {
    if scenarios.is_empty() {
        return Err(TrainError::Empty("no scenarios"));
    }
    if episodes == 0 {
        return Err(TrainError::Empty("zero episodes"));
    }
    let period = settings.mdp.decision_period;
    for s in scenarios {
        if steps_per_decision(period, s.dt).is_none() {
            return Err(TrainError::DecisionPeriod { name: s.name.clone(), period, dt: s.dt });
        }
    }
    let settings = LspiSettings { learn: true, ..settings.clone() };
    let mut order_rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    // The pilot's exploration stream is independent of the episode order's.
    order_rng.jump();
    let mut pilot = LspiPilot::new(&settings, seed);
    let mut order: Vec<usize> = Vec::new();
    for episode in 1..=episodes {
        if order.is_empty() {
            order = (0..scenarios.len()).collect();
            // Fisher-Yates, drawing u32 indices (portable across platforms).
            for i in (1..order.len()).rev() {
                let j = order_rng.random_range(0..=i as u32) as usize;
                order.swap(i, j);
            }
            order.reverse();
        }
        let index = order.pop().expect("refilled above");
        let scenario = &scenarios[index];
        let (summary, back) = Simulation::run_summary(scenario, pilot)
            .map_err(|source| TrainError::Simulation { name: scenario.name.clone(), source })?;
        pilot = back;
        let p = &pilot;
        let learner = p.learner().expect("training pilots learn");
        on_episode(&EpisodeReport {
            episode,
            scenario: index,
            summary,
            stats: p.episode(),
            transitions: learner.transitions(),
            improvements: learner.improvements(),
            epsilon: learner.epsilon(),
        });
    }
    let p = pilot;
    let learner = p.learner().expect("training pilots learn");
    let config = learner.config();
    let e = config.epsilon;
    let training = TrainingInfo {
        episodes,
        scenarios: scenarios.len() as u64,
        transitions: learner.transitions(),
        improvements: learner.improvements(),
        seed,
        k_theta: config.k_theta,
        beta_gamma: config.beta_gamma,
        epsilon: [e.start, e.min, e.decay],
        curve: None,
    };
    Ok(Policy { mdp: p.mdp().clone(), theta: p.theta().to_vec(), training: Some(training) })
}
