//! Runs the paper scenario repeatedly, for profilers and instruction counts:
//! `cargo run --release -p skyrelay --example profile_paper -- RUNS [memory|none]`
//! records each run to memory (default) or to nothing.

use skyrelay::record::Discard;
use skyrelay::{Scenario, Simulation};
use std::path::Path;

fn main() {
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20);
    let to_memory = args.next().is_none_or(|a| a != "none");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
    let scenario = Scenario::load(&path).expect("valid scenario");
    let started = std::time::Instant::now();
    for _ in 0..runs {
        if to_memory {
            std::hint::black_box(Simulation::run_to_memory(&scenario).expect("the paper scenario runs"));
        } else {
            Simulation::new(&scenario).run(&mut Discard).expect("the paper scenario runs");
        }
    }
    let per_run = started.elapsed().as_secs_f64() / runs as f64;
    let what = if to_memory { "recorded to memory" } else { "recording nothing" };
    println!("{runs} runs, {:.3} ms per run ({what})", per_run * 1e3);
}
