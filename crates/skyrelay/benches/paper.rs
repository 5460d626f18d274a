//! The paper scenario, 60 s of simulated time (6001 rows), with each
//! integrator, recorded to memory; and a full run directory with CSV.
//!
//! Run: `cargo bench -p skyrelay --bench paper`.

use criterion::{Criterion, criterion_group, criterion_main};
use skyrelay::integrate::Method;
use skyrelay::output::write_run;
use skyrelay::record::MemoryRecorder;
use skyrelay::{Scenario, Simulation};
use std::hint::black_box;
use std::path::Path;

fn paper() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
    Scenario::load(&path).expect("the shipped paper scenario is valid")
}

fn integrators(c: &mut Criterion) {
    let mut group = c.benchmark_group("paper_60s_to_memory");
    for method in [Method::Exact, Method::Rk4, Method::Dopri5] {
        let mut s = paper();
        s.integrator.method = method;
        group.bench_function(method.name(), |b| {
            b.iter(|| Simulation::run_to_memory(black_box(&s)).expect("the paper scenario runs"))
        });
    }
    group.finish();

    // The same with one recorder reused across runs, as a batch would: no
    // fresh 2 MB allocation (and its page faults) per run.
    let mut group = c.benchmark_group("paper_60s_to_reused_memory");
    for method in [Method::Exact, Method::Rk4, Method::Dopri5] {
        let mut s = paper();
        s.integrator.method = method;
        let mut rec = MemoryRecorder::with_capacity(s.steps() + 1, s.sensor_starts.len());
        group.bench_function(method.name(), |b| {
            b.iter(|| {
                rec.clear();
                Simulation::new(black_box(&s)).run(&mut rec).expect("the paper scenario runs");
                rec.rows.len()
            })
        });
    }
    group.finish();
}

fn run_directory(c: &mut Criterion) {
    let s = paper();
    let tmp = tempfile::tempdir().expect("a temporary directory");
    let dir = tmp.path().join("run");
    c.bench_function("paper_60s_run_directory_csv", |b| {
        b.iter(|| write_run(black_box(&s), &dir, true).expect("the run is written"))
    });
}

fn large_team(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/large-team.toml");
    let s = Scenario::load(&path).expect("valid");
    c.bench_function("large_team_60s_to_memory", |b| {
        b.iter(|| Simulation::run_to_memory(black_box(&s)).expect("the large-team scenario runs"))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = integrators, run_directory, large_team
}
criterion_main!(benches);
