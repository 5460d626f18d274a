//! The cost of online LSPI's two operations (Algorithm 2): one learning
//! transition (eq. 22 plus the Sherman-Morrison update of `B^-1`) and one
//! policy improvement (eq. 23, `theta = B^-1 z`), for m = 225 and m = 2025
//! features (25 and 225 RBFs x 9 actions); and, for reference, the dense LU
//! solve of eq. (23) at m = 225; training itself, 10 episodes; and
//! learning on from saved statistics (a resumed learner's transition, and
//! loading a policy with its statistics at m = 729).
//!
//! Run: `cargo bench -p skyrelay --bench lspi`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use skyrelay::Scenario;
use skyrelay::generate;
use skyrelay::lspi::RouterMdp;
use skyrelay::lspi::learner::{LspiConfig, Lstdq, OnlineLspi, Solver};
use skyrelay::lspi::pilot::LspiSettings;
use skyrelay::lspi::policy::Policy;
use skyrelay::train;
use std::hint::black_box;
use std::ops::ControlFlow;

const ACTIONS: usize = 9;

/// A normalised feature block with a deterministic pattern.
fn psi(n: usize, phase: usize) -> Vec<f64> {
    let raw: Vec<f64> = (0..n).map(|i| 1.0 + ((i * 7 + phase * 13) % 17) as f64).collect();
    let s: f64 = raw.iter().sum();
    raw.into_iter().map(|x| x / s).collect()
}

/// Statistics after 200 transitions, so `B^-1` is dense.
fn warmed(n: usize, solver: Solver) -> Lstdq {
    let mut l = Lstdq::new(n, ACTIONS, 0.98, 1e-3, solver, None);
    for k in 0..200 {
        l.add(&psi(n, k), k % ACTIONS, 1.0, &psi(n, k + 1), (k * 5) % ACTIONS);
    }
    l
}

fn lspi(c: &mut Criterion) {
    let mut g = c.benchmark_group("lspi");
    for n in [25, 225] {
        let m = n * ACTIONS;
        let mut l = warmed(n, Solver::ShermanMorrison);
        let (a, b) = (psi(n, 3), psi(n, 4));
        let mut k = 0;
        g.bench_function(BenchmarkId::new("transition", m), |bench| {
            bench.iter(|| {
                k += 1;
                l.add(black_box(&a), k % ACTIONS, 1.0, black_box(&b), (k + 4) % ACTIONS);
            })
        });
        let l = warmed(n, Solver::ShermanMorrison);
        g.bench_function(BenchmarkId::new("improvement", m), |bench| bench.iter(|| black_box(l.solve())));
    }
    let l = warmed(25, Solver::Dense);
    g.bench_function(BenchmarkId::new("dense_improvement", 225), |bench| bench.iter(|| black_box(l.solve())));
    g.finish();
}

/// Training with the default 729 features: 10 episodes of 60 s over 10
/// generated scenarios (simulation and learning), a twentieth of
/// `scripts/train-policy.sh`'s 200.
fn training(c: &mut Criterion) {
    let scenarios: Vec<Scenario> =
        generate::scenarios(10, 1, &generate::Counts::default(), "bench").expect("generation works");
    let settings = LspiSettings { shield: None, ..LspiSettings::untrained() };
    let plan = train::Plan { episodes: 10, seed: 1, order: train::Order::Shuffled };
    let mut g = c.benchmark_group("lspi_training");
    g.sample_size(10);
    g.bench_function("10_episodes_of_60s", |b| {
        b.iter(|| {
            train::train(black_box(&scenarios), &settings, plan, |_, _| ControlFlow::Continue(()))
                .expect("training runs")
        })
    });
    g.finish();
}

/// Learning on from saved statistics: a transition of a learner resumed
/// from a [`LearnerState`] beside a fresh one's (both `O(m^2)`; one in
/// `K_theta = 10` also improves the policy), with and without forgetting;
/// and loading a policy with its statistics at the
/// default m = 729 (the policy JSON, the 8.5 MB statistics file, checksum
/// and decoding).
fn continuing(c: &mut Criterion) {
    let n = 81;
    let mut fresh = OnlineLspi::new(n, ACTIONS, LspiConfig::defaults(0.99), None, (0..ACTIONS).collect());
    for k in 0..200 {
        fresh.learn(&psi(n, k), k % ACTIONS, 1.0, &psi(n, k + 1));
    }
    let state = fresh.state();
    let mut g = c.benchmark_group("lspi_continuing");
    {
        let mut learner = fresh.clone();
        let (a, b) = (psi(n, 3), psi(n, 4));
        let mut k = 0;
        g.bench_function("transition_729_fresh", |bench| {
            bench.iter(|| {
                k += 1;
                learner.learn_towards(black_box(&a), k % ACTIONS, 1.0, black_box(&b), (k + 4) % ACTIONS)
            })
        });
    }
    for forgetting in [1.0, 0.999] {
        let config = LspiConfig { forgetting, ..LspiConfig::defaults(0.99) };
        let mut resumed =
            OnlineLspi::resume(config, fresh.theta().to_vec(), &state, (0..ACTIONS).collect()).expect("fits");
        let (a, b) = (psi(n, 3), psi(n, 4));
        let mut k = 0;
        g.bench_function(BenchmarkId::new("transition_729_resumed_forgetting", forgetting), |bench| {
            bench.iter(|| {
                k += 1;
                // K_theta = 10: one in ten also improves the policy.
                resumed.learn_towards(black_box(&a), k % ACTIONS, 1.0, black_box(&b), (k + 4) % ACTIONS)
            })
        });
    }
    let dir = tempfile::tempdir().expect("a temporary directory");
    let path = dir.path().join("policy.json");
    let mut policy =
        Policy { mdp: RouterMdp::defaults(), theta: fresh.theta().to_vec(), training: None, statistics: None };
    policy.save(&path, false, Some(&state)).expect("saved");
    g.bench_function("load_policy_with_statistics_729", |bench| {
        bench.iter(|| {
            let p = Policy::load(black_box(&path)).expect("loads");
            black_box(p.learner_state().expect("statistics load"))
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = lspi, training, continuing
}
criterion_main!(benches);
