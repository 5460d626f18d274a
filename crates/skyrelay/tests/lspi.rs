//! LSTD-Q and online LSPI (Algorithm 2) on a chain walk whose Q-function is
//! known in closed form, and the LSPI router's determinism.

mod common;

use skyrelay::lspi::RouterMdp;
use skyrelay::lspi::features::{Axis, RbfGrid};
use skyrelay::lspi::learner::{Epsilon, LspiConfig, Lstdq, OnlineLspi, Solver, greedy};
use skyrelay::lspi::pilot::{LspiSettings, PolicySource};
use skyrelay::router::registry::RouterSpec;
use skyrelay::train;
use std::ops::ControlFlow;

/// A deterministic chain of `N` states, actions left (0) and right (1),
/// moves clipped at the ends, reward 1 for arriving at (or staying in) the
/// goal state `N - 1`, 0 otherwise.
const N: usize = 6;
const GAMMA: f64 = 0.8;

fn step(s: usize, a: usize) -> (usize, f64) {
    let next = if a == 1 { (s + 1).min(N - 1) } else { s.saturating_sub(1) };
    (next, if next == N - 1 { 1.0 } else { 0.0 })
}

/// Closed form under the optimal policy "always right": from `s`, the first
/// reward comes after `d = N - 1 - s` steps (one step from the goal itself),
/// so `V*(s) = gamma^(max(d, 1) - 1) / (1 - gamma)`, and
/// `Q*(s, a) = r(s, a) + gamma V*(s')`.
fn v_star(s: usize) -> f64 {
    let d = (N - 1 - s).max(1);
    GAMMA.powi(d as i32 - 1) / (1.0 - GAMMA)
}

fn q_star(s: usize, a: usize) -> f64 {
    let (next, r) = step(s, a);
    r + GAMMA * v_star(next)
}

/// Narrow RBFs on the states: one-hot features up to e^-50.
fn features() -> RbfGrid {
    RbfGrid::new(vec![Axis { centres: (0..N).map(|s| s as f64).collect(), width: 0.1 }]).unwrap()
}

fn psi(grid: &RbfGrid, s: usize) -> Vec<f64> {
    let mut out = vec![0.0; grid.len()];
    grid.evaluate(&[s as f64], &mut out);
    out
}

#[test]
fn lstdq_recovers_the_closed_form_q_function() {
    let grid = features();
    let mut lstdq = Lstdq::new(N, 2, GAMMA, 1e-6, Solver::ShermanMorrison, None);
    // Every (state, action) 100 times, evaluating the policy "always right"
    // (repeats shrink the bias of Gamma_0 = beta I to beta / 100).
    for _ in 0..100 {
        for s in 0..N {
            for a in 0..2 {
                let (next, r) = step(s, a);
                lstdq.add(&psi(&grid, s), a, r, &psi(&grid, next), 1);
            }
        }
    }
    let theta = lstdq.solve();
    for s in 0..N {
        for a in 0..2 {
            let q = skyrelay::lspi::learner::q_value(&theta, &psi(&grid, s), a);
            assert!((q - q_star(s, a)).abs() < 1e-6, "Q({s}, {a}) = {q}, closed form {}", q_star(s, a));
        }
    }
    let dense = lstdq.solve_dense();
    let norm = dense.iter().map(|x| x * x).sum::<f64>().sqrt();
    let diff = theta.iter().zip(&dense).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
    assert!(diff <= 1e-8 * norm, "incremental vs dense: {diff} / {norm}");
}

fn chain_learner(solver: Solver) -> OnlineLspi {
    let config = LspiConfig {
        gamma: GAMMA,
        k_theta: 5,
        beta_gamma: 1e-3,
        epsilon: Epsilon { start: 1.0, min: 0.2, decay: 0.999 },
        solver,
        forgetting: 1.0,
    };
    OnlineLspi::new(N, 2, config, None, vec![0, 1])
}

/// Algorithm 2 on the chain from state 0, restarting at a random state
/// every 20 steps; returns the learner.
fn run_online(solver: Solver, seed: u64) -> OnlineLspi {
    use rand::{RngExt, SeedableRng};
    let grid = features();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut learner = chain_learner(solver);
    let mut s = 0;
    for k in 0..20_000 {
        if k % 20 == 0 {
            s = rng.random_range(0..N as u32) as usize;
        }
        let here = psi(&grid, s);
        let a = if rng.random::<f64>() < learner.epsilon() {
            rng.random_range(0..2u32) as usize
        } else {
            learner.greedy(&here)
        };
        let (next, r) = step(s, a);
        learner.learn(&here, a, r, &psi(&grid, next));
        s = next;
    }
    learner
}

#[test]
fn online_lspi_reaches_the_optimal_policy() {
    let grid = features();
    let learner = run_online(Solver::ShermanMorrison, 3);
    assert_eq!(learner.improvements(), 4000);
    for s in 0..N {
        assert_eq!(learner.greedy(&psi(&grid, s)), 1, "state {s} should go right");
        // The values approach Q*; samples taken under early policies (whose
        // next actions were not yet "right") keep a small bias.
        let q = learner.q_value(&psi(&grid, s), 1);
        assert!((q - q_star(s, 1)).abs() < 0.03 * q_star(s, 1), "Q({s}, right) = {q} vs {}", q_star(s, 1));
    }
    // After 20,000 Sherman-Morrison updates, theta still equals the dense
    // solve of Algorithm 2, line 11, on the same statistics.
    let dense = learner.statistics().solve_dense();
    let norm = dense.iter().map(|x| x * x).sum::<f64>().sqrt();
    let diff = learner.theta().iter().zip(&dense).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
    assert!(diff <= 1e-8 * norm, "incremental vs dense after 20,000 transitions: {diff} / {norm}");
    // The literal dense learner learns the optimal policy too. (Its run
    // differs: a round-off-level change in theta can flip an exploratory
    // tie, and the data follow the policy.)
    let dense = run_online(Solver::Dense, 3);
    for s in 0..N {
        assert_eq!(greedy(dense.theta(), &psi(&grid, s), &[0, 1]), 1, "dense: state {s}");
    }
}

/// A fresh learner on the paper scenario (short episodes).
fn fresh_settings() -> LspiSettings {
    let mdp = RouterMdp::defaults();
    let learner = LspiConfig {
        gamma: mdp.gamma,
        k_theta: 10,
        beta_gamma: 1e-3,
        epsilon: Epsilon { start: 0.5, min: 0.05, decay: 0.999 },
        solver: Solver::ShermanMorrison,
        forgetting: 1.0,
    };
    // The untrained defaults (RouterMdp::defaults), this learner, no shield.
    LspiSettings { mdp, learner, shield: None, ..LspiSettings::untrained() }
}

fn plan(episodes: u64, seed: u64) -> train::Plan {
    train::Plan { episodes, seed, order: train::Order::Shuffled }
}

#[test]
fn training_is_deterministic_and_learns() {
    let mut scenario = common::load("paper.toml");
    scenario.set_duration(8.0).unwrap();
    let scenarios = vec![scenario.clone(), scenario];
    let settings = fresh_settings();
    let mut reports = Vec::new();
    let a = train::train(&scenarios, &settings, plan(3, 11), |r, _| {
        reports.push(r.clone());
        ControlFlow::Continue(())
    })
    .unwrap()
    .policy;
    let b = train::train(&scenarios, &settings, plan(3, 11), |_, _| ControlFlow::Continue(())).unwrap().policy;
    assert_eq!(a, b, "same seed, same theta");
    assert!(a.theta.iter().zip(&b.theta).all(|(x, y)| x.to_bits() == y.to_bits()));
    let c = train::train(&scenarios, &settings, plan(3, 12), |_, _| ControlFlow::Continue(())).unwrap().policy;
    assert_ne!(a.theta, c.theta, "another seed explores differently");
    // 8 s at one decision per 0.1 s: 81 decisions, 80 transitions an episode.
    assert_eq!(reports.iter().map(|r| r.stats.transitions).collect::<Vec<_>>(), [80, 80, 80]);
    assert_eq!(reports[2].transitions, 240);
    assert_eq!(reports[2].improvements, 24);
    assert!(a.theta.iter().any(|t| *t != 0.0));
    let info = a.training.unwrap();
    assert_eq!((info.episodes, info.transitions, info.seed), (3, 240, 11));
}

#[test]
fn a_frozen_policy_flies_deterministically_and_holds_actions() {
    let mut scenario = common::load("paper.toml");
    scenario.set_duration(10.0).unwrap();
    let mut settings = fresh_settings();
    settings.learn = false;
    settings.theta = Some(skyrelay::lspi::policy::Policy::builtin().theta.clone().into());
    settings.source = PolicySource::Builtin;
    scenario.router_mut().controller = RouterSpec::Lspi(Box::new(settings));
    let a = skyrelay::Simulation::run_to_memory(&scenario).unwrap();
    let b = skyrelay::Simulation::run_to_memory(&scenario).unwrap();
    assert_eq!(a.rows, b.rows);
    assert_eq!(a.routers, b.routers);
    let mdp = RouterMdp::defaults();
    for k in 0..a.rows.len() {
        let u = a.routers_at(k)[0].input;
        assert_eq!(u.z, 0.0);
        // Every control is one of the discrete actions...
        assert!((0..mdp.n_actions()).any(|i| mdp.action(i) == u.truncate()), "row {k}: {u}");
        // ...held between decisions (every 10 steps).
        if k % 10 != 0 {
            assert_eq!(u, a.routers_at(k - 1)[0].input, "row {k}");
        }
    }
}

/// The incremental solver against the dense solve at the default size
/// (m = 729) after 30 episodes of the paper scenario (18,000 transitions).
/// Slow in a debug build: `cargo test --release -p skyrelay --test lspi -- --ignored`.
#[test]
#[ignore]
fn sherman_morrison_matches_dense_at_full_size() {
    use skyrelay::lspi::pilot::LspiPilot;
    use skyrelay::sim::Simulation;
    let scenario = common::load("paper.toml");
    let mut pilot = LspiPilot::new(&fresh_settings(), 5);
    for _ in 0..30 {
        pilot = Simulation::run_summary(&scenario, pilot).unwrap().1;
    }
    let learner = pilot.learner().unwrap();
    assert_eq!(learner.transitions(), 18_000);
    let dense = learner.statistics().solve_dense();
    let norm = dense.iter().map(|x| x * x).sum::<f64>().sqrt();
    let diff = learner.theta().iter().zip(&dense).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
    eprintln!("m = {}: |theta_sm - theta_dense| / |theta_dense| = {:e}", learner.theta().len(), diff / norm);
    assert!(diff <= 1e-8 * norm, "{diff} / {norm}");
}

/// A small learner (2 x 2 x 2 x 2 RBFs x 9 actions = 144 features) with
/// the shield, and short paper-scenario episodes: cheap enough for 100
/// episodes in a debug build.
fn small_settings() -> (LspiSettings, Vec<skyrelay::Scenario>) {
    let p = Axis { centres: vec![0.0, 1.0], width: 0.5 };
    let v = Axis { centres: vec![-0.5, 0.5], width: 0.5 };
    let mdp = RouterMdp { grid: RbfGrid::new(vec![p.clone(), p, v.clone(), v]).unwrap(), ..RouterMdp::defaults() };
    let mut settings = fresh_settings();
    settings.learner.gamma = mdp.gamma;
    settings.mdp = mdp;
    settings.shield = Some(skyrelay::lspi::shield::Shield::DEFAULT);
    let mut a = common::load("paper.toml");
    a.set_duration(2.0).unwrap();
    let mut b = common::load("single-sensor.toml");
    b.set_duration(2.0).unwrap();
    (settings, vec![a, b, common::load("paper.toml").with_duration(1.5)])
}

trait WithDuration {
    fn with_duration(self, d: f64) -> Self;
}

impl WithDuration for skyrelay::Scenario {
    fn with_duration(mut self, d: f64) -> Self {
        self.set_duration(d).unwrap();
        self
    }
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// 100 episodes at once equal 50, a save of the policy with its
/// statistics, a load, and 50 more, bit for bit (theta, B, B^-1, z and
/// every counter), as do the per-episode results.
#[test]
fn continuing_from_saved_statistics_equals_uninterrupted_learning() {
    use skyrelay::lspi::policy::Policy;
    let (settings, scenarios) = small_settings();
    let mut whole_rewards = Vec::new();
    let whole = train::train(&scenarios, &settings, plan(100, 3), |r, _| {
        whole_rewards.push(r.summary.reward_mean.to_bits());
        ControlFlow::Continue(())
    })
    .unwrap();
    let first = train::train(&scenarios, &settings, plan(50, 3), |_, _| ControlFlow::Continue(())).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half.json");
    let mut saved = first.policy.clone();
    saved.save(&path, false, Some(&first.state)).unwrap();
    assert!(dir.path().join("half.stats").exists());
    let loaded = Policy::load(&path).unwrap();
    assert_eq!(loaded.learner_state().unwrap(), first.state, "statistics load bit for bit");
    let resumed = LspiSettings::from_policy(&loaded, PolicySource::File(path), true).unwrap();
    assert_eq!(resumed.learner, settings.learner, "the saved learner's parameters come back");
    let mut second_rewards = Vec::new();
    let second = train::train(&scenarios, &resumed, plan(50, 3), |r, _| {
        second_rewards.push(r.summary.reward_mean.to_bits());
        ControlFlow::Continue(())
    })
    .unwrap();
    assert_eq!(bits(&second.policy.theta), bits(&whole.policy.theta));
    let (s, w) = (&second.state, &whole.state);
    assert_eq!(bits(&s.b), bits(&w.b));
    assert_eq!(bits(s.inverse.as_ref().unwrap()), bits(w.inverse.as_ref().unwrap()));
    assert_eq!(bits(&s.z), bits(&w.z));
    assert_eq!((s.samples, s.transitions, s.improvements, s.episodes), (w.samples, w.transitions, w.improvements, 100));
    assert_eq!(second_rewards, whole_rewards[50..]);
    assert_eq!(second.policy.training.unwrap().episodes, 100);
}

/// The shield never applies an action its look-ahead rejects: at every
/// decision of shielded online learning from scratch, the applied
/// acceleration's excess, recomputed here from the recorded states, is at
/// most the best action's (or zero when some action is safe).
#[test]
fn the_shield_never_applies_a_rejected_action() {
    use skyrelay::lspi::shield::{Lookahead, Shield, threshold};
    let mut scenario = common::load("paper.toml");
    scenario.set_duration(20.0).unwrap();
    let settings = LspiSettings::untrained();
    let shield = settings.shield.expect("on by default when learning");
    assert_eq!(shield, Shield::DEFAULT);
    let mdp = settings.mdp.clone();
    scenario.router_mut().controller = RouterSpec::Lspi(Box::new(settings));
    let run = skyrelay::Simulation::run_to_memory(&scenario).unwrap();
    let mut overridden = 0;
    let mut unsafe_decisions = 0;
    for k in (0..run.rows.len() - 1).step_by(10) {
        let router = &run.routers_at(k)[0];
        let sensors: Vec<skyrelay::agent::MobileSensor> = run
            .sensors_at(k)
            .iter()
            .map(|s| skyrelay::agent::MobileSensor {
                position: skyrelay::glam::DVec2::new(s.x, s.y),
                heading: s.theta,
                speed: s.v,
            })
            .collect();
        let look = Lookahead {
            position: router.position.truncate(),
            velocity: router.velocity.truncate(),
            sensors: &sensors,
            coverage_radius: scenario.router().coverage_radius,
            hold: 10.0 * scenario.dt,
            brake: mdp.accel,
        };
        let all: Vec<f64> = (0..mdp.n_actions()).map(|a| shield.excess(&look, mdp.action(a))).collect();
        let applied = shield.excess(&look, router.input.truncate());
        assert!(
            applied <= threshold(&all),
            "t = {}: applied excess {applied}, admissible up to {}",
            run.rows[k].t,
            threshold(&all)
        );
        overridden += usize::from(all.iter().any(|&e| e > threshold(&all)));
        unsafe_decisions += usize::from(threshold(&all) > 0.0);
    }
    // The check is not vacuous: some actions were rejected.
    assert!(overridden > 0, "no decision had a rejected action");
    eprintln!("{overridden} decisions with rejected actions, {unsafe_decisions} with none safe");
}

/// Policy files of version 2 (the previous format, without statistics)
/// still load and fly frozen; learning on from them is refused with a
/// message that says why.
#[test]
fn version_2_policies_load_frozen_and_refuse_to_learn_on() {
    use skyrelay::lspi::policy::{Policy, PolicyError};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/policy-v2.json");
    let policy = Policy::load(&path).unwrap();
    assert!(policy.statistics.is_none());
    assert_eq!(policy.theta.len(), 729);
    let frozen = LspiSettings::from_policy(&policy, PolicySource::File(path.clone()), false).unwrap();
    let mut scenario = common::load("paper.toml");
    scenario.set_duration(5.0).unwrap();
    scenario.router_mut().controller = RouterSpec::Lspi(Box::new(frozen));
    assert!(skyrelay::Simulation::run_to_memory(&scenario).is_ok());
    let err = LspiSettings::from_policy(&policy, PolicySource::File(path), true).unwrap_err();
    assert!(matches!(err, PolicyError::NoStatistics));
    assert!(err.to_string().contains("forget what it learned"), "{err}");
}

/// A statistics file that is not the one its policy names (another
/// training's, or damaged) is refused.
#[test]
fn statistics_of_another_policy_are_refused() {
    use skyrelay::lspi::policy::Policy;
    let (settings, scenarios) = small_settings();
    let a = train::train(&scenarios[..1], &settings, plan(1, 1), |_, _| ControlFlow::Continue(())).unwrap();
    let b = train::train(&scenarios[..1], &settings, plan(2, 1), |_, _| ControlFlow::Continue(())).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (pa, pb) = (dir.path().join("a.json"), dir.path().join("b.json"));
    a.policy.clone().save(&pa, false, Some(&a.state)).unwrap();
    b.policy.clone().save(&pb, false, Some(&b.state)).unwrap();
    std::fs::copy(dir.path().join("b.stats"), dir.path().join("a.stats")).unwrap();
    let err = Policy::load(&pa).unwrap().learner_state().unwrap_err().to_string();
    assert!(err.contains("not the statistics its policy names"), "{err}");
    std::fs::remove_file(dir.path().join("a.stats")).unwrap();
    assert!(Policy::load(&pa).unwrap().learner_state().is_err());
    // Saving refuses to replace the statistics without overwrite.
    let err = b.policy.clone().save(&pb, false, Some(&b.state)).unwrap_err().to_string();
    assert!(err.contains("exists"), "{err}");
}
