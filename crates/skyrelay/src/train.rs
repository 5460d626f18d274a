//! Training: one online-LSPI learner (Algorithm 2) carried through many
//! episodes, each a full run of a scenario with the sensors driven by their
//! potential field as usual and the router flown by the learner.
//!
//! The statistics `Gamma`, `Lambda`, `z` and the exploration schedule
//! continue across episodes; no transition spans two episodes (the first
//! decision of an episode only starts a transition). A learner resumed from
//! a saved policy and its statistics carries on where it stopped.
//!
//! The random draws of episode `n` (counted over the learner's whole life,
//! saved with its statistics) depend only on the seed and `n`: its
//! exploration generator is seeded from both, and with
//! [`Order::Shuffled`] the scenarios are visited in passes, each in a
//! seeded random order drawn from the seed and the pass number. So 100
//! episodes equal 50, a save, a load and 50 more, bit for bit.

use crate::lspi::learner::LearnerState;
use crate::lspi::pilot::{EpisodeStats, LspiPilot, LspiSettings};
use crate::lspi::policy::{Policy, TrainingInfo};
use crate::lspi::steps_per_decision;
use crate::metrics::Summary;
use crate::scenario::Scenario;
use crate::sim::{SimError, Simulation};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::ops::ControlFlow;

/// The order episodes visit the scenarios in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// Passes over all scenarios, each pass in a fresh seeded random order
    /// (training).
    Shuffled,
    /// The scenarios as given, cycling (a sequence of missions).
    InOrder,
}

/// How many episodes, in what order, with which seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Plan {
    /// Episodes to run, >= 1.
    pub episodes: u64,
    /// Seed of exploration and order.
    pub seed: u64,
    /// Scenario order.
    pub order: Order,
}

/// What training gives: the final policy (with how it was trained) and the
/// learner's statistics, to save beside it.
#[derive(Debug, Clone)]
pub struct Trained {
    /// The greedy policy of the final `theta`.
    pub policy: Policy,
    /// The learner's statistics and counters.
    pub state: LearnerState,
}

/// SplitMix64's finaliser: a well-mixed 64-bit value of `x`, for deriving
/// seeds from seeds (training's episodes, the Python environments'
/// episode sequence).
pub fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// The seed of draw stream `tag` number `index` under `seed`.
fn stream_seed(seed: u64, tag: u64, index: u64) -> u64 {
    mix(mix(seed ^ tag) ^ index)
}

const EXPLORATION: u64 = 0x6578_706c_6f72_6521;
const PASS_ORDER: u64 = 0x7061_7373_6f72_6465;

/// The scenario of episode `episode` (1-based over the learner's life) of
/// a shuffled plan: pass `(episode - 1) / n`, position `(episode - 1) % n`
/// of that pass's Fisher-Yates order (u32 draws, portable).
fn shuffled_index(n: usize, seed: u64, episode: u64) -> usize {
    let (pass, position) = ((episode - 1) / n as u64, ((episode - 1) % n as u64) as usize);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed, PASS_ORDER, pass));
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i as u32) as usize;
        order.swap(i, j);
    }
    order[position]
}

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
/// statistics, Algorithm 2 parameters and shield; learning is switched on)
/// for `plan.episodes` episodes over `scenarios`. Calls `on_episode` after
/// each episode with its report and the pilot (whose learner can be saved);
/// [`ControlFlow::Break`] stops after that episode. The same inputs give
/// the same policy, bit for bit.
pub fn train(
    scenarios: &[Scenario],
    settings: &LspiSettings,
    plan: Plan,
    mut on_episode: impl FnMut(&EpisodeReport, &LspiPilot) -> ControlFlow<()>,
) -> Result<Trained, TrainError> {
    if scenarios.is_empty() {
        return Err(TrainError::Empty("no scenarios"));
    }
    if plan.episodes == 0 {
        return Err(TrainError::Empty("zero episodes"));
    }
    let period = settings.mdp.decision_period;
    for s in scenarios {
        if steps_per_decision(period, s.dt).is_none() {
            return Err(TrainError::DecisionPeriod { name: s.name.clone(), period, dt: s.dt });
        }
    }
    let settings = LspiSettings { learn: true, ..settings.clone() };
    let mut pilot = LspiPilot::new(&settings, plan.seed);
    for local in 0..plan.episodes {
        let episode = pilot.learner().expect("training pilots learn").episodes() + 1;
        let index = match plan.order {
            Order::Shuffled => shuffled_index(scenarios.len(), plan.seed, episode),
            Order::InOrder => (local % scenarios.len() as u64) as usize,
        };
        pilot.reseed(stream_seed(plan.seed, EXPLORATION, episode));
        let scenario = &scenarios[index];
        let (summary, back) = Simulation::run_summary(scenario, pilot)
            .map_err(|source| TrainError::Simulation { name: scenario.name.clone(), source })?;
        pilot = back;
        let learner = pilot.learner().expect("training pilots learn");
        let report = EpisodeReport {
            episode,
            scenario: index,
            summary,
            stats: pilot.episode(),
            transitions: learner.transitions(),
            improvements: learner.improvements(),
            epsilon: learner.epsilon(),
        };
        if on_episode(&report, &pilot).is_break() {
            break;
        }
    }
    Ok(finish(&pilot, scenarios.len(), plan.seed))
}

/// The policy and statistics of a learning pilot, with how it was trained.
pub fn finish(pilot: &LspiPilot, scenarios: usize, seed: u64) -> Trained {
    let learner = pilot.learner().expect("a learning pilot");
    let config = learner.config();
    let e = config.epsilon;
    let training = TrainingInfo {
        episodes: learner.episodes(),
        scenarios: scenarios as u64,
        transitions: learner.transitions(),
        improvements: learner.improvements(),
        seed,
        k_theta: config.k_theta,
        beta_gamma: config.beta_gamma,
        epsilon: [e.start, e.min, e.decay],
        shield_margin: pilot.shield().map(|s| s.margin),
        curve: None,
    };
    let policy =
        Policy { mdp: pilot.mdp().clone(), theta: pilot.theta().to_vec(), training: Some(training), statistics: None };
    Trained { policy, state: learner.state() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shuffled_passes_visit_every_scenario_once() {
        for n in [1, 2, 7] {
            for pass in 0..3u64 {
                let mut seen: Vec<usize> = (1..=n as u64).map(|k| shuffled_index(n, 5, pass * n as u64 + k)).collect();
                seen.sort_unstable();
                assert_eq!(seen, (0..n).collect::<Vec<_>>());
            }
        }
        // Another seed, another order (7! orders: a collision is unlikely).
        let order = |seed| (1..=7).map(|k| shuffled_index(7, seed, k)).collect::<Vec<_>>();
        assert_ne!(order(1), order(2));
    }
}
