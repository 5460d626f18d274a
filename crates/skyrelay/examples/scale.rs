//! Runs a large synthetic scenario to the end and prints its wall time and
//! the process's peak memory (Linux `VmHWM`), for the scale figures in the
//! README: `cargo run --release -p skyrelay --example scale -- L R SECONDS`.

#[path = "../benches/scale_scenario.rs"]
mod scale_scenario;

use skyrelay::Simulation;
use skyrelay::metrics::SummaryRecorder;
use std::time::Instant;

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().expect("numbers")).collect();
    let (l, r, seconds) = match args[..] {
        [l, r, s] => (l as usize, r as usize, s),
        _ => (1000, 500, 60.0),
    };
    // As `skyrelay run` does for a large team.
    skyrelay::swarm::join_thread_pool();
    let s = scale_scenario::scale_scenario(l, r, seconds);
    let started = Instant::now();
    let mut sum = SummaryRecorder::new(&s.name, "exact", 1, s.dt);
    Simulation::new(&s).run(&mut sum).expect("the run completes");
    let wall = started.elapsed().as_secs_f64();
    let summary = sum.finish(wall);
    let peak = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|t| t.lines().find(|l| l.starts_with("VmHWM")).map(str::to_string))
        .unwrap_or_else(|| "VmHWM: unknown".into());
    println!(
        "{l} sensors, {r} obstacles, {seconds} s ({} steps): {wall:.2} s wall, {:.0} steps/s, collisions {}, connected {:.3}; {peak}",
        summary.steps, summary.steps_per_second, summary.collisions, summary.connected_fraction
    );
}
