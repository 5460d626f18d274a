//! The cost of online LSPI's two operations (Algorithm 2): one learning
//! transition (eq. 22 plus the Sherman-Morrison update of `B^-1`) and one
//! policy improvement (eq. 23, `theta = B^-1 z`), for m = 225 and m = 2025
//! features (25 and 225 RBFs x 9 actions); and, for reference, the dense LU
//! solve of eq. (23) at m = 225; and training itself, 10 episodes.
//!
//! Run: `cargo bench -p skyrelay --bench lspi`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use skyrelay::Scenario;
use skyrelay::generate;
use skyrelay::lspi::learner::{Lstdq, Solver};
use skyrelay::lspi::pilot::LspiSettings;
use skyrelay::train;
use std::hint::black_box;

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
    let settings = LspiSettings::untrained();
    let mut g = c.benchmark_group("lspi_training");
    g.sample_size(10);
    g.bench_function("10_episodes_of_60s", |b| {
        b.iter(|| train::train(black_box(&scenarios), &settings, 10, 1, |_| {}).expect("training runs"))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = lspi, training
}
criterion_main!(benches);
