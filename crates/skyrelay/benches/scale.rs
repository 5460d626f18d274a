//! Team size: 1 s of simulated time (100 steps) with L sensors and L / 2
//! obstacles, L = 125 ... 1000, into a summary only: the large-team stage
//! (module `swarm`, near-linear in L), stepped on a thread of the pool as
//! `skyrelay run` steps a large team.
//!
//! Run: `cargo bench -p skyrelay --bench scale`. Memory:
//! `cargo run --release -p skyrelay --example scale -- 1000 500 60`.

#[path = "scale_scenario.rs"]
mod scale_scenario;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use skyrelay::Simulation;
use skyrelay::metrics::SummaryRecorder;
use std::hint::black_box;

fn scale(c: &mut Criterion) {
    skyrelay::swarm::join_thread_pool();
    let mut g = c.benchmark_group("scale_1s");
    g.sample_size(10);
    for l in [125, 250, 500, 1000] {
        let s = scale_scenario::scale_scenario(l, l / 2, 1.0);
        g.bench_function(BenchmarkId::new("sensors", l), |b| {
            b.iter(|| {
                let mut sum = SummaryRecorder::new(&s.name, "exact", 1, s.dt);
                Simulation::new(black_box(&s)).run(&mut sum).expect("runs");
                sum.finish(0.0)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, scale);
criterion_main!(benches);
