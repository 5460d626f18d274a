//! Runs the paper scenario to memory repeatedly, for profilers:
//! `cargo run --release -p skyrelay --example profile_paper -- 50`.

use skyrelay::{Scenario, Simulation};
use std::path::Path;

fn main() {
    let runs: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(20);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
    let scenario = Scenario::load(&path).expect("valid scenario");
    let started = std::time::Instant::now();
    let mut rows = 0;
    for _ in 0..runs {
        rows += Simulation::run_to_memory(&scenario).rows.len();
    }
    let per_run = started.elapsed().as_secs_f64() / runs as f64;
    println!("{runs} runs, {rows} rows, {:.3} ms per run (to memory)", per_run * 1e3);
    struct Null;
    impl skyrelay::record::Recorder for Null {
        fn frame(&mut self, _: &skyrelay::record::Frame<'_>) -> std::io::Result<()> {
            Ok(())
        }
        fn event(&mut self, _: &skyrelay::record::Event) -> std::io::Result<()> {
            Ok(())
        }
    }
    let started = std::time::Instant::now();
    for _ in 0..runs {
        Simulation::new(&scenario).run(&mut Null).expect("no I/O");
    }
    let per_run = started.elapsed().as_secs_f64() / runs as f64;
    println!("{:.3} ms per run (recording nothing)", per_run * 1e3);
}
