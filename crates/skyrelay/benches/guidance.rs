//! Roadmap guidance's cost (docs/guidance.md, "Cost"): whole runs with and
//! without it (per step: divide by the steps), and its planning pieces on
//! a trap layout: the clearance map (once a run) and one target's
//! navigation field (once a target and at each replan).
//!
//! Run: `cargo bench -p skyrelay --bench guidance`.

use criterion::{Criterion, criterion_group, criterion_main};
use skyrelay::guidance::field::NavField;
use skyrelay::guidance::{ClearanceMap, GuidanceMode};
use skyrelay::{Scenario, Simulation};
use std::hint::black_box;
use std::path::Path;

fn shipped(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(name);
    Scenario::load(&path).expect("a shipped scenario is valid")
}

/// 30 s (3001 rows) of `name`, kept to a summary, without and with guidance.
fn runs(c: &mut Criterion) {
    for name in ["paper.toml", "trap-passage.toml"] {
        let mut group = c.benchmark_group(format!("guidance_30s_{}", name.trim_end_matches(".toml")));
        let mut s = shipped(name);
        s.duration = 30.0;
        for mode in [GuidanceMode::None, GuidanceMode::Roadmap] {
            s.sensors.guidance = mode;
            group.bench_function(mode.name(), |b| {
                b.iter(|| Simulation::new(black_box(&s)).summarize().expect("the scenario runs").0.steps)
            });
        }
        group.finish();
    }
}

fn planning(c: &mut Criterion) {
    let s = shipped("trap-passage.toml");
    let p = &s.sensors;
    let (clearance, prefer) = (p.guidance_clearance(), p.obstacle_distance);
    c.bench_function("guidance_map_trap_passage", |b| {
        b.iter(|| ClearanceMap::build(&s.workspace, black_box(&s.obstacles), p.roadmap.resolution, prefer).len())
    });
    let map = ClearanceMap::build(&s.workspace, &s.obstacles, p.roadmap.resolution, prefer);
    let [o1, o2] = s.targets[0].points;
    c.bench_function("guidance_field_trap_passage", |b| {
        b.iter(|| {
            let goal = |q: glam::DVec2| q.distance(o1).max(q.distance(o2)) < p.sensing_distance;
            NavField::build(black_box(&map), clearance, prefer, &[], goal).has_goal()
        })
    });
}

criterion_group!(benches, runs, planning);
criterion_main!(benches);
