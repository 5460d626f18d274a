//! The network stage (docs/network.md): cost per step with K = 1, 4, 16
//! routers and L = 3, 30, 300 sensors, the network on (`[comms]` table,
//! disk model; and line of sight through 8 obstacles), 20 steps into a
//! summary. Criterion reports the time of 20 steps: divide by 20.
//!
//! Run: `cargo bench -p skyrelay --bench network`.

#[path = "scale_scenario.rs"]
mod scale_scenario;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::{DVec2, DVec3};
use skyrelay::network::CommsParams;
use skyrelay::record::Discard;
use skyrelay::{Scenario, Simulation};
use std::hint::black_box;

/// `l` sensors on the scale benchmark's grid, `k` routers spread over it
/// (each covering a disk of a third of the team's extent), the network on.
fn network_scenario(k: usize, l: usize, line_of_sight: bool) -> Scenario {
    let mut s = scale_scenario::scale_scenario(l, 8, 0.2);
    let side = (l as f64).sqrt().ceil();
    let first = s.router().clone();
    let radius = (side / 2.0).max(1.5);
    s.routers = (0..k)
        .map(|r| {
            let a = std::f64::consts::TAU * r as f64 / k as f64;
            let at = if k == 1 { DVec2::ZERO } else { DVec2::new(a.cos(), a.sin()) * side / 4.0 };
            skyrelay::scenario::RouterParams { position: at.extend(1.0), coverage_radius: radius, ..first.clone() }
        })
        .collect();
    s.comms = Some(CommsParams { line_of_sight, ..CommsParams::DEFAULT });
    s.base_station = DVec3::ZERO;
    s.validate().expect("a valid network scenario")
}

fn network(c: &mut Criterion) {
    let mut g = c.benchmark_group("network_20_steps");
    g.sample_size(10);
    for (k, l) in [1, 4, 16].into_iter().flat_map(|k| [3, 30, 300].map(move |l| (k, l))) {
        for los in [false, true] {
            let s = network_scenario(k, l, los);
            let name = format!("K{k}_L{l}{}", if los { "_los" } else { "" });
            g.bench_function(BenchmarkId::new("routers_sensors", name), |b| {
                b.iter(|| Simulation::new(black_box(&s)).run(&mut Discard).expect("runs"))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, network);
criterion_main!(benches);
