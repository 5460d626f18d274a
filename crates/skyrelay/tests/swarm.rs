//! The large-team sensor stage (`skyrelay::swarm`) against the direct
//! loops of `sensor::sensor_control`: the same errors and gains exactly,
//! the same field to rounding, the same contacts and nearest distances,
//! and the same bits for any number of threads.

use glam::DVec2;
use proptest::prelude::*;
use skyrelay::agent::MobileSensor;
use skyrelay::environment::{Prism, Repeller, Workspace, repellers};
use skyrelay::geometry::{OrientedBox, Shape};
use skyrelay::sensor::{SensorContext, SensorParams, sensor_control};
use skyrelay::swarm::Swarm;

#[path = "../benches/scale_scenario.rs"]
mod scale_scenario;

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

/// The repellers of `obstacles` in the workspace `[-half, half]^2` (2 m
/// high), with or without its walls.
fn field(obstacles: &[Prism], half: f64, walls: bool) -> Vec<Repeller> {
    let (min, max) = (glam::DVec3::new(-half, -half, 0.0), glam::DVec3::new(half, half, 2.0));
    repellers(obstacles, &Workspace { min, max, walls })
}

/// The paper's sensors among `reps`, a coverage radius `delta_r`, toward
/// one target.
fn context<'a>(params: &'a SensorParams, reps: &'a [Repeller], delta_r: f64) -> SensorContext<'a> {
    let target = Some([DVec2::new(5.0, 5.0), DVec2::new(5.2, 5.2)]);
    SensorContext { params, coverage_radius: delta_r, target, guided: None, repellers: reps, dt: 0.01 }
}

/// Checks every sensor of `sensors` in the field of `obstacles`.
fn agree(sensors: &[MobileSensor], obstacles: &[Prism], delta_r: f64, walls: bool) -> Result<(), TestCaseError> {
    agree_in(sensors, obstacles, delta_r, walls, 30.0)
}

/// [`agree`] in the workspace `[-half, half]^2`.
fn agree_in(
    sensors: &[MobileSensor],
    obstacles: &[Prism],
    delta_r: f64,
    walls: bool,
    half: f64,
) -> Result<(), TestCaseError> {
    let reps = field(obstacles, half, walls);
    let params = SensorParams::PAPER;
    let cx = context(&params, &reps, delta_r);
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

/// The direct loops' row minima of sensor-repeller and sensor-sensor
/// distances.
fn direct_minima(sensors: &[MobileSensor], reps: &[Repeller]) -> (f64, f64) {
    let mut rep = f64::INFINITY;
    let mut sep = f64::INFINITY;
    for (i, s) in sensors.iter().enumerate() {
        for r in reps {
            rep = rep.min(r.shape.proximity(s.position).distance);
        }
        for o in &sensors[i + 1..] {
            sep = sep.min(s.position.distance(o.position));
        }
    }
    (rep, sep)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// Row after row of a moving team, the carried bounds and lists of
    /// `Swarm::nearest` give the direct minima exactly; walls near the team
    /// and far from it.
    #[test]
    fn moving_teams_keep_the_row_minima_exact(
        points in prop::collection::vec((-8.0..8.0f64, -8.0..8.0f64, -3.0..3.0f64), 2..40),
        // Sparse: the row's nearest obstacle is mostly beyond the local
        // radius, found from the carried bounds and lists.
        obs in prop::collection::vec((-8.0..8.0f64, -8.0..8.0f64, 0.05..0.3f64, 0u8..2), 0..8),
        half in prop::sample::select(vec![8.1, 9.0, 30.0]),
        step in prop::sample::select(vec![0.003, 0.05, 0.4]),
        seed: u64,
    ) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let reps = field(&obstacles(&obs), half, true);
        let params = SensorParams::PAPER;
        let cx = context(&params, &reps, 1.0);
        let mut sensors = team(&points);
        let mut swarm = Swarm::default();
        for row in 0..40 {
            swarm.step(&sensors, &cx, params.body_radius, None);
            let got = swarm.nearest(&sensors, &reps, None);
            prop_assert_eq!(got, direct_minima(&sensors, &reps), "row {}", row);
            // A drift toward +x (the team closes on obstacles and walls)
            // with a random jitter.
            for s in &mut sensors {
                let jitter = DVec2::new(rng.random::<f64>() - 0.3, rng.random::<f64>() - 0.5);
                s.position = (s.position + jitter * step).clamp(DVec2::splat(-half), DVec2::splat(half));
            }
        }
    }

    #[test]
    fn walls_near_the_team_are_visited(
        points in prop::collection::vec((-8.0..8.0f64, -8.0..8.0f64, -3.0..3.0f64), 2..80),
        half in prop::sample::select(vec![8.05, 8.2, 8.4]),
    ) {
        agree_in(&team(&points), &[], 1.0, true, half)?;
    }
}

/// A sensor moving fast from its nearest obstacle toward another: the list
/// carried from the first row (the nearest alone) must not be trusted once
/// the other may be nearer.
#[test]
fn a_list_gone_stale_is_searched_again() {
    // At 3.0 m and 3.4 m: the first search lists the first alone (slack
    // d_obj = 0.3 m); 0.3 m later the second is nearer (3.1 vs 3.3 m).
    let reps = field(&obstacles(&[(3.1, 0.0, 0.1, 0), (-3.5, 0.0, 0.1, 0)]), 30.0, false);
    let params = SensorParams::PAPER;
    let cx = context(&params, &reps, 1.0);
    let mut sensors = team(&[(0.0, 0.0, 0.0), (0.0, 9.0, 0.0)]);
    let mut swarm = Swarm::default();
    for row in 0..4 {
        swarm.step(&sensors, &cx, params.body_radius, None);
        assert_eq!(swarm.nearest(&sensors, &reps, None), direct_minima(&sensors, &reps), "row {row}");
        sensors[0].position.x -= 0.3;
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

/// A team of several search chunks (256 sensors each), large enough to be
/// searched in parallel, on one thread and on three: the row minima stay
/// exact, lattice ties included.
#[test]
fn chunked_searches_keep_the_row_minima_exact_on_any_number_of_threads() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
    let lattice: Vec<(f64, f64, f64)> =
        (0..34 * 34).map(|k| ((k % 34) as f64 - 17.0, (k / 34) as f64 - 17.0, 0.3)).collect();
    assert!(lattice.len() >= skyrelay::integrate::PARALLEL_FROM);
    let obs: Vec<(f64, f64, f64, u8)> =
        (0..60).map(|k| ((k % 10) as f64 * 3.0 - 16.5, (k / 10) as f64 * 5.0 - 16.5, 0.15, (k % 2) as u8)).collect();
    let reps = field(&obstacles(&obs), 18.0, true);
    let params = SensorParams::PAPER;
    let cx = context(&params, &reps, 1.0);
    let rows = |threads: usize, rng: &mut rand_xoshiro::Xoshiro256PlusPlus| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut sensors = team(&lattice);
        let mut swarm = Swarm::default();
        let mut got = Vec::new();
        for _ in 0..12 {
            got.push(pool.install(|| {
                swarm.step(&sensors, &cx, params.body_radius, None);
                swarm.nearest(&sensors, &reps, None)
            }));
            assert_eq!(*got.last().unwrap(), direct_minima(&sensors, &reps));
            for s in &mut sensors {
                let jitter = DVec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
                s.position = (s.position + jitter * 0.02).clamp(DVec2::splat(-17.9), DVec2::splat(17.9));
            }
        }
        got
    };
    let one = rows(1, &mut rng.clone());
    // Nothing within d_obj: the minima come from the chunked searches.
    assert!(one.iter().all(|&(rep, sep)| rep > params.obstacle_distance && sep > 0.5), "{one:?}");
    assert_eq!(one, rows(3, &mut rng));
}

/// A team large enough that the closed form and RK4 integrate its sensors
/// in parallel too: the same bits on one thread and on three.
#[test]
fn a_team_integrated_in_parallel_gives_the_same_bits() {
    let l = skyrelay::integrate::PARALLEL_FROM + 100;
    for method in [skyrelay::integrate::Method::Exact, skyrelay::integrate::Method::Rk4] {
        let mut s = scale_scenario::scale_scenario(l, 40, 0.2);
        s.integrator.method = method;
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| skyrelay::Simulation::run_to_memory(&s).unwrap())
        };
        let (one, three) = (run(1), run(3));
        assert_eq!(one.sensors, three.sensors, "{method:?}");
        assert_eq!(one.rows, three.rows, "{method:?}");
    }
}

/// A large team driven into its obstacles (each sensor starts at 0.3 m/s
/// toward one 0.087 m away, and needs 0.09 m to stop at 0.5 m/s^2; its
/// body, 0.06 m, touches after 0.027 m): the
/// contacts the parallel stage finds are the same events, in the same
/// order, on one thread and on three.
#[test]
fn a_large_team_touching_obstacles_gives_the_same_events_on_any_number_of_threads() {
    use skyrelay::record::{Contact, EventKind};
    let l = skyrelay::integrate::PARALLEL_FROM + 100;
    let mut s = scale_scenario::scale_scenario(l, 300, 0.5);
    for o in &mut s.obstacles {
        if let skyrelay::geometry::Shape::Circle { radius, .. } = &mut o.footprint {
            // 0.707 - 0.62 = 0.087 m from the four nearest grid points.
            *radius = 0.62;
        }
    }
    for start in &mut s.sensor_starts {
        (start.heading, start.speed) = (std::f64::consts::FRAC_PI_4, 0.3);
    }
    let s = s.validate().unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| skyrelay::Simulation::run_to_memory(&s).unwrap())
    };
    let (one, three) = (run(1), run(3));
    let touches =
        |e: &skyrelay::record::Event| matches!(e.kind, EventKind::Collision { with: Contact::Obstacle(_), .. });
    assert!(one.events.iter().filter(|e| touches(e)).count() > 10, "{:?}", &one.events[..5]);
    assert_eq!(one.events, three.events);
    assert_eq!(one.sensors, three.sensors);
    assert_eq!(one.rows, three.rows);
}
