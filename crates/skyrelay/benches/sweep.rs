//! The cost of a sweep's bookkeeping: 1,000 cells of the paper scenario
//! (60 s each, the potential router, seeds 1 to 1000) run by
//! `study::run::run_sweep` (a journal line fsynced per cell, the tables
//! written at the end) against the same simulations in a bare loop, both
//! on one thread. The goal: the sweep within 2x the loop (docs/studies.md).
//!
//! Run: `cargo bench -p skyrelay --bench sweep` (about 30 s on 2 cores;
//! `SKYRELAY_SWEEP_CELLS=N` for another size). A custom harness: one
//! timed pass of each after a warm-up, since one pass is already
//! thousands of runs.

use skyrelay::Simulation;
use skyrelay::study::journal::Shard;
use skyrelay::study::plan::Plan;
use skyrelay::study::run::{SweepOptions, run_sweep};
use std::path::Path;
use std::time::Instant;

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` does not.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let cells: usize = std::env::var("SKYRELAY_SWEEP_CELLS").ok().and_then(|v| v.parse().ok()).unwrap_or(1000);
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
    let seeds: Vec<String> = (1..=cells).map(|s| s.to_string()).collect();
    let text = format!("[sweep]\nscenarios = [{paper:?}]\nrouters = [\"potential\"]\nseeds = [{}]\n", seeds.join(", "));
    let plan = Plan::from_toml(&text, Path::new("bench.toml")).expect("a valid sweep");

    let bare = |n: usize| {
        for i in 0..n {
            let (scenario, router) = plan.cell(i);
            let sim = Simulation::builder(scenario).router_spec(&router.spec).build();
            std::hint::black_box(sim.summarize().expect("the paper scenario runs"));
        }
    };
    bare(20.min(cells));
    let started = Instant::now();
    bare(cells);
    let loop_time = started.elapsed().as_secs_f64();

    // On the disk of the build directory, where fsync costs what it costs.
    let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).expect("a temporary directory");
    let options = SweepOptions { jobs: 1, shard: Shard::ALL, resume: false, overwrite: true, cancel: None };
    let started = Instant::now();
    let outcome = run_sweep(&plan, dir.path(), &options, &|_, _| {}).expect("the sweep runs");
    let sweep_time = started.elapsed().as_secs_f64();
    assert!(outcome.complete && outcome.results.len() == cells);

    println!(
        "sweep/{cells}_paper_cells/bare_loop   {loop_time:.3} s ({:.2} ms per run)",
        1e3 * loop_time / cells as f64
    );
    println!(
        "sweep/{cells}_paper_cells/run_sweep   {sweep_time:.3} s ({:.2} ms per cell)",
        1e3 * sweep_time / cells as f64
    );
    println!("sweep/{cells}_paper_cells/ratio       {:.3} (goal <= 2)", sweep_time / loop_time);
}
