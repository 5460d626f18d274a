//! The large-team sensor stage (`skyrelay::swarm`) against the direct
//! loops of `sensor::sensor_control`: the same errors and gains exactly,
//! the same field to rounding, the same contacts and nearest distances,
//! and the same bits for any number of threads.

use glam::DVec2;
use proptest::prelude::*;
use skyrelay::agent::MobileSensor;
use skyrelay::environment::{Prism, Workspace, repellers};
use skyrelay::geometry::{OrientedBox, Shape};
use skyrelay::sensor::{SensorContext, SensorParams, sensor_control};
use skyrelay::swarm::Swarm;

fn team(points: &[(f64, f64, f64)]) -> Vec<MobileSensor> {
    points.iter().map(|&(x, y, h)| MobileSensor { position: DVec2::new(x, y), heading: h, speed: 0.1 }).collect()
}

fn obstacles(specs: &[(f64, f64, f64, u8)]) -> Vec<Prism> {
    specs
        .iter()
        .map(|&(x, y, r, kind)| {
            let footprint = if kind == 0 {
                Shape::Circle { center: DVec2::new(x, y), radius: r }
            } else {
                Shape::Box(OrientedBox::new(DVec2::new(x, y), DVec2::new(2.0 * r, r), x))
            };
            Prism { footprint, height: 1.0 }
        })
        .collect()
}

/// Checks every sensor of `sensors` in the field of `obstacles`.
fn agree(sensors: &[MobileSensor], obstacles: &[Prism], delta_r: f64, walls: bool) -> Result<(), TestCaseError> {
    let workspace =
        Workspace { min: glam::DVec3::new(-30.0, -30.0, 0.0), max: glam::DVec3::new(30.0, 30.0, 2.0), walls };
    let reps = repellers(obstacles, &workspace);
    let params = SensorParams::PAPER;
    let cx = SensorContext {
        params: &params,
        coverage_radius: delta_r,
        target: Some([DVec2::new(5.0, 5.0), DVec2::new(5.2, 5.2)]),
        guided: None,
        repellers: &reps,
        dt: 0.01,
    };
    let body = params.body_radius;
    let mut swarm = Swarm::default();
    let fast = swarm.step(sensors, &cx, body, None).to_vec();
    let mut distances = vec![0.0; reps.len()];
    let (mut min_rep, mut min_sep) = (f64::INFINITY, f64::INFINITY);
    for (i, o) in fast.iter().enumerate() {
        let direct = sensor_control(i, sensors, &cx, &mut distances);
        prop_assert_eq!(o.command.errors, direct.errors, "sensor {}", i);
        prop_assert_eq!(o.command.gains, direct.gains, "sensor {}", i);
        // The field: rounding only, against the size of its terms.
        let p = sensors[i].position;
        let scale: f64 = sensors.iter().map(|s| (p - s.position).length()).sum::<f64>() + 1.0;
        let err = (o.command.gradient - direct.gradient).length();
        prop_assert!(
            err <= 1e-9 * scale,
            "sensor {}: {} vs {} (scale {})",
            i,
            o.command.gradient,
            direct.gradient,
            scale
        );
        let contacts: Vec<usize> = (0..reps.len()).filter(|&k| distances[k] < body).collect();
        prop_assert_eq!(&o.contacts, &contacts);
        let touching: Vec<usize> =
            (i + 1..sensors.len()).filter(|&m| p.distance(sensors[m].position) < 2.0 * body).collect();
        prop_assert_eq!(&o.touching, &touching);
        min_rep = distances.iter().copied().fold(min_rep, f64::min);
        for s in &sensors[i + 1..] {
            min_sep = min_sep.min(p.distance(s.position));
        }
    }
    let (rep, sep) = swarm.nearest(sensors, &reps, None);
    prop_assert_eq!(rep, min_rep);
    prop_assert_eq!(sep, min_sep);
    // A second row, with the bounds and the closest pair of the first.
    swarm.step(sensors, &cx, body, None);
    let (rep, sep) = swarm.nearest(sensors, &reps, None);
    prop_assert_eq!(rep, min_rep);
    prop_assert_eq!(sep, min_sep);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn the_swarm_stage_is_the_direct_one(
        points in prop::collection::vec((-8.0..8.0f64, -8.0..8.0f64, -3.0..3.0f64), 2..120),
        obs in prop::collection::vec((-8.0..8.0f64, -8.0..8.0f64, 0.05..0.6f64, 0u8..2), 0..40),
        delta_r in prop::sample::select(vec![0.6, 1.0, 2.0, 6.0, 40.0]),
        walls: bool,
    ) {
        agree(&team(&points), &obstacles(&obs), delta_r, walls)?;
    }
}

#[test]
fn ties_at_exactly_delta_r_over_2_and_d_col() {
    // Pairs at exactly delta_r / 2 = 0.5 m (dead band, not attraction) and
    // exactly d_col = 0.2 m (repulsion's edge), on a lattice.
    let mut points = Vec::new();
    for i in 0..12 {
        for j in 0..12 {
            points.push((i as f64 * 0.5, j as f64 * 0.5, 0.0));
        }
    }
    points.push((0.2, 0.0, 1.0));
    agree(&team(&points), &obstacles(&[(1.25, 1.25, 0.1, 0), (3.0, 0.3, 0.2, 1)]), 1.0, true).unwrap();
    agree(&team(&points), &[], 1.0, false).unwrap();
    // A 1 m lattice: no pair within the local radius, nearest sensors and
    // obstacles found by search.
    let lattice: Vec<(f64, f64, f64)> = (0..400).map(|k| ((k % 20) as f64, (k / 20) as f64, 0.3)).collect();
    let obs: Vec<(f64, f64, f64, u8)> =
        (0..50).map(|k| ((k % 10) as f64 * 2.0 + 0.5, (k / 10) as f64 * 3.0 + 0.5, 0.15, 0)).collect();
    agree(&team(&lattice), &obstacles(&obs), 1.0, false).unwrap();
    agree(&team(&lattice), &obstacles(&obs), 1.0, true).unwrap();
}

#[test]
fn any_number_of_threads_gives_the_same_bits() {
    let s = {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/large-team.toml");
        let mut s = skyrelay::Scenario::load(&path).unwrap();
        // A team large enough for the swarm stage.
        let base = s.sensor_starts.clone();
        for k in 1..10 {
            for b in &base {
                let mut b = b.clone();
                b.position += DVec2::new(0.0, 0.02 * k as f64);
                s.sensor_starts.push(b);
            }
        }
        s.set_duration(3.0).unwrap();
        s
    };
    assert!(s.sensor_starts.len() >= skyrelay::swarm::SWARM_THRESHOLD);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| skyrelay::Simulation::run_to_memory(&s).unwrap())
    };
    let (one, two) = (run(1), run(3));
    assert_eq!(one.sensors, two.sensors);
    assert_eq!(one.rows, two.rows);
}
