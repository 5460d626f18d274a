//! LSTD-Q and online LSPI (Algorithm 2) on a chain walk whose Q-function is
//! known in closed form, and the LSPI router's determinism.

mod common;

use skyrelay::lspi::RouterMdp;
use skyrelay::lspi::features::{Axis, RbfGrid};
use skyrelay::lspi::learner::{Epsilon, LspiConfig, Lstdq, OnlineLspi, Solver, greedy};
use skyrelay::lspi::pilot::{LspiSettings, PolicySource};
use skyrelay::router::registry::RouterSpec;
use skyrelay::train;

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
    };
    LspiSettings { mdp, theta: None, source: PolicySource::Untrained, learn: true, learner }
}

#[test]
fn training_is_deterministic_and_learns() {
    let mut scenario = common::load("paper.toml");
    scenario.set_duration(8.0).unwrap();
    let scenarios = vec![scenario.clone(), scenario];
    let settings = fresh_settings();
    let mut reports = Vec::new();
    let a = train::train(&scenarios, &settings, 3, 11, |r| reports.push(r.clone())).unwrap();
    let b = train::train(&scenarios, &settings, 3, 11, |_| {}).unwrap();
    assert_eq!(a, b, "same seed, same theta");
    assert!(a.theta.iter().zip(&b.theta).all(|(x, y)| x.to_bits() == y.to_bits()));
    let c = train::train(&scenarios, &settings, 3, 12, |_| {}).unwrap();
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
    scenario.router.controller = RouterSpec::Lspi(Box::new(settings));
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
