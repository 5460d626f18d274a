//! Behaviour of the step pipeline (docs/model.md §4, §6, §8 and §9) on small
//! hand-built scenarios.

mod common;

use glam::{DVec2, DVec3};
use skyrelay::agent::SensorId;
use skyrelay::environment::TargetId;
use skyrelay::environment::{Prism, Target, Workspace};
use skyrelay::geometry::{OrientedBox, Shape};
use skyrelay::metrics::SummaryRecorder;
use skyrelay::record::{Contact, EventKind, MemoryRecorder};
use skyrelay::router::potential::PotentialGains;
use skyrelay::router::registry::RouterSpec;
use skyrelay::scenario::{RouterParams, SensorStart};
use skyrelay::sensor::{ActuatorLimits, AdvanceRule};
use skyrelay::{Scenario, Simulation};

/// A small scenario built from typed values: 2 s at `dt = 0.01` s in the
/// paper's workspace (walls on or off), the base station at the origin,
/// the potential router at `(0, 0, 1)` m covering 1 m, the paper's sensor
/// parameters, sensors at rest at `poses` `(x, y, heading)`; `edit`
/// changes anything else before the scenario is validated like a file.
fn scenario(walls: bool, poses: &[[f64; 3]], edit: impl FnOnce(&mut Scenario)) -> Scenario {
    let workspace = Workspace { min: DVec3::new(-2.0, -2.0, 0.0), max: DVec3::new(2.0, 2.0, 1.5), walls };
    let starts = poses
        .iter()
        .map(|p| SensorStart { position: DVec2::new(p[0], p[1]), heading: p[2], speed: 0.0, group: None })
        .collect();
    let router = RouterParams {
        position: DVec3::new(0.0, 0.0, 1.0),
        velocity: DVec3::ZERO,
        coverage_radius: 1.0,
        controller: RouterSpec::Potential(PotentialGains::PAPER),
        group: None,
    };
    let mut s = Scenario::new("test", workspace, starts, router);
    s.duration = 2.0;
    s.base_station = DVec3::ZERO;
    edit(&mut s);
    s.validate().unwrap_or_else(|e| panic!("{e}"))
}

/// A circular target of radius `r` (m) at `(x, y)`.
fn circle(x: f64, y: f64, r: f64, height: f64) -> Target {
    Target::new(Prism { footprint: Shape::Circle { center: DVec2::new(x, y), radius: r }, height })
}

/// A box target far from the origin.
fn target_far() -> Target {
    let footprint = Shape::Box(OrientedBox::new(DVec2::new(1.5, 1.5), DVec2::splat(0.2), 0.0));
    Target::new(Prism { footprint, height: 0.3 })
}

const ORIGIN: [f64; 3] = [0.0, 0.0, 0.0];

fn run(s: &Scenario) -> (MemoryRecorder, skyrelay::metrics::Summary) {
    let mut mem = MemoryRecorder::default();
    let mut sum = SummaryRecorder::new(&s.name, "exact", s.targets.len(), s.dt);
    Simulation::new(s).run(&mut (&mut mem, &mut sum)).unwrap();
    (mem, sum.finish(0.0))
}

#[test]
fn zero_targets_complete_at_t0_and_stop_when_done_keeps_one_row() {
    let s = scenario(true, &[ORIGIN], |s| s.stop_when_done = true);
    let (mem, sum) = run(&s);
    assert_eq!(mem.rows.len(), 1);
    assert_eq!(mem.events[0].kind, EventKind::MissionComplete);
    assert_eq!(mem.events[0].t, 0.0);
    assert_eq!(mem.rows[0].target, None);
    assert_eq!((sum.steps, sum.sim_time, sum.completion_time), (0, 0.0, Some(0.0)));
    assert_eq!(sum.router_effort, 0.0);
    // Without stop_when_done the run goes on for N + 1 rows; e_t = 0 keeps
    // a lone sensor at rest far from everything.
    let s = scenario(false, &[ORIGIN], |_| {});
    let (mem, sum) = run(&s);
    assert_eq!(mem.rows.len(), 201);
    assert!(mem.sensors.iter().all(|f| f.x == 0.0 && f.y == 0.0 && f.a == 0.0 && f.omega == 0.0));
    assert_eq!(sum.min_obstacle_clearance, None, "no obstacles and walls off");
    assert_eq!(sum.min_sensor_separation, None, "one sensor");
}

#[test]
fn targets_measured_at_t0_advance_through_the_sequence_in_one_step() {
    // Both targets are within d_sens of the sensor at t = 0: the team advances
    // twice in step 0, testing the next target from the same state.
    let targets = vec![circle(0.2, 0.0, 0.05, 0.1), circle(-0.2, 0.1, 0.05, 0.1)];
    let s = scenario(true, &[ORIGIN], |s| s.targets = targets);
    let (mem, sum) = run(&s);
    let kinds: Vec<_> = mem.events.iter().take_while(|e| e.t == 0.0).map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        vec![
            EventKind::TargetMeasured { sensor: SensorId(0), target: TargetId(0) },
            EventKind::TargetAdvanced { target: TargetId(0), next: Some(TargetId(1)) },
            EventKind::TargetMeasured { sensor: SensorId(0), target: TargetId(1) },
            EventKind::TargetAdvanced { target: TargetId(1), next: None },
            EventKind::MissionComplete,
        ]
    );
    assert_eq!(sum.target_times, vec![Some(0.0), Some(0.0)]);
    assert_eq!(mem.rows[0].target, None);
}

#[test]
fn advance_any_needs_one_sensor() {
    // Sensor 1 starts within d_sens of the target; sensor 2 is far.
    let targets = vec![circle(0.3, 0.0, 0.05, 0.1), circle(1.5, 1.5, 0.05, 0.1)];
    let sensors = [ORIGIN, [-0.3, -0.3, 0.0]];
    let s = scenario(true, &sensors, |s| {
        s.targets = targets.clone();
        s.sensors.advance = AdvanceRule::Any;
    });
    let (mem, _) = run(&s);
    assert_eq!(mem.events[0].kind, EventKind::TargetMeasured { sensor: SensorId(0), target: TargetId(0) });
    assert_eq!(mem.events[1].kind, EventKind::TargetAdvanced { target: TargetId(0), next: Some(TargetId(1)) });
    assert_eq!(mem.rows[0].target, Some(TargetId(1)));
    // With "all" the team waits for sensor 2.
    let s = scenario(true, &sensors, |s| s.targets = targets);
    let (mem, _) = run(&s);
    assert_eq!(mem.rows[0].target, Some(TargetId(0)));
    let advanced = mem.events.iter().find(|e| matches!(e.kind, EventKind::TargetAdvanced { .. }));
    assert!(advanced.is_none_or(|e| e.t > 0.0));
}

#[test]
fn uncovered_at_t0_logs_coverage_lost_at_zero() {
    // Router at the origin with delta_r = 1; sensor 2 at 1.2 m.
    let s = scenario(true, &[[0.5, 0.0, 0.0], [1.2, 0.0, 0.0]], |_| {});
    let (mem, sum) = run(&s);
    let lost: Vec<_> = mem.events.iter().filter(|e| matches!(e.kind, EventKind::CoverageLost { .. })).collect();
    assert_eq!(lost[0].t, 0.0);
    assert_eq!(lost[0].kind, EventKind::CoverageLost { sensor: SensorId(1) });
    assert!(!mem.rows[0].connected);
    assert!(mem.sensors_at(0)[0].covered && !mem.sensors_at(0)[1].covered);
    // The router flies toward sensor 2 and regains it.
    assert!(mem.events.iter().any(|e| e.kind == EventKind::CoverageRegained { sensor: SensorId(1) }));
    assert!(sum.longest_outage > 0.0 && sum.connected_fraction < 1.0);
}

#[test]
fn collisions_are_events_when_a_pair_enters_contact() {
    // A sensor driving fast at a wall, and two sensors driving at each other,
    // too fast for the repulsion of eqs. (10) and (12) to stop them.
    let sensors = [[1.85, -0.5, 0.0], [-0.3, 0.5, 0.0], [0.0, 0.5, std::f64::consts::PI]];
    let s = scenario(true, &sensors, |s| s.sensor_starts.iter_mut().for_each(|start| start.speed = 4.0));
    let (mem, sum) = run(&s);
    let collisions: Vec<_> = mem
        .events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::Collision { sensor, with } => Some((sensor, with)),
            _ => None,
        })
        .collect();
    assert!(collisions.contains(&(SensorId(0), Contact::Wall(skyrelay::geometry::Wall::XMax))), "{collisions:?}");
    assert!(collisions.contains(&(SensorId(1), Contact::Sensor(SensorId(2)))), "{collisions:?}");
    assert_eq!(sum.collisions, collisions.len());
    assert!(sum.min_obstacle_clearance.unwrap() < 0.0);
    assert!(mem.sensors.iter().all(|f| f.x.is_finite() && f.y.is_finite() && f.v.is_finite()));
}

#[test]
fn duration_not_a_multiple_of_dt_rounds_to_nearest_step() {
    let mut s = scenario(true, &[ORIGIN], |_| {});
    s.set_duration(0.0149).unwrap();
    assert_eq!(s.steps(), 1);
    s.set_duration(0.015).unwrap();
    assert_eq!(s.steps(), 2);
    let (mem, _) = run(&s);
    assert_eq!(mem.rows.len(), 3);
    assert_eq!(mem.rows[2].t, 2.0 * 0.01);
}

#[test]
fn actuator_limits_hold_on_every_row() {
    let s = common::load("actuator-limits.toml");
    let lim = s.sensors.limits;
    let (mem, sum) = run(&s);
    for f in &mem.sensors {
        assert!(f.v.abs() <= lim.v_max.unwrap() + 1e-12, "speed {}", f.v);
        assert!(f.a.abs() <= lim.a_max.unwrap() && f.omega.abs() <= lim.omega_max.unwrap());
    }
    assert!(sum.mission_complete);
}

/// The summary agrees with a recomputation from the rows.
#[test]
fn summary_matches_the_rows() {
    let s = common::load("single-sensor.toml");
    let (mem, sum) = run(&s);
    let rows = mem.rows.len() as f64;
    assert_eq!(sum.steps + 1, mem.rows.len());
    let connected = mem.rows.iter().filter(|r| r.connected).count() as f64;
    assert_eq!(sum.connected_fraction, connected / rows);
    // An outage lasts from its first row to the next connected row, or to
    // the last row when it never ends.
    let (mut longest, mut start) = (0.0f64, None);
    for r in &mem.rows {
        match (r.connected, start) {
            (true, Some(t0)) => {
                longest = longest.max(r.t - t0);
                start = None;
            }
            (false, None) => start = Some(r.t),
            _ => {}
        }
    }
    if let Some(t0) = start {
        longest = longest.max(mem.rows[mem.rows.len() - 1].t - t0);
    }
    assert!((sum.longest_outage - longest).abs() < 1e-9);
    let effort: f64 = mem.routers[..mem.routers.len() - 1].iter().map(|r| r.input.length_squared() * s.dt).sum();
    assert!((sum.router_effort - effort).abs() < 1e-12);
    let mean = mem.rows.iter().map(|r| r.reward).sum::<f64>() / rows;
    assert!((sum.reward_mean - mean).abs() < 1e-12);
    // stop_when_done: the last row is the first complete one.
    assert!(sum.mission_complete);
    assert_eq!(mem.rows.last().unwrap().target, None);
    assert!(mem.rows[mem.rows.len() - 2].target.is_some());
    // covered flags agree with distances, connected with all covered.
    for (k, r) in mem.rows.iter().enumerate() {
        let covered: Vec<bool> = mem
            .sensors_at(k)
            .iter()
            .map(|f| {
                let d = (mem.routers_at(k)[0].position.truncate() - glam::DVec2::new(f.x, f.y)).length();
                d < s.router().coverage_radius
            })
            .collect();
        assert_eq!(covered, mem.sensors_at(k).iter().map(|f| f.covered).collect::<Vec<_>>());
        assert_eq!(r.connected, covered.iter().all(|c| *c));
    }
}

/// Every recorded number of a run is finite.
fn all_finite(mem: &MemoryRecorder) -> bool {
    let rows = mem.rows.iter().all(|r| [r.t, r.reward].into_iter().all(f64::is_finite));
    let routers = mem.routers.iter().all(|r| {
        r.position.to_array().into_iter().chain(r.velocity.to_array()).chain(r.input.to_array()).all(f64::is_finite)
    });
    let sensors = mem
        .sensors
        .iter()
        .all(|f| [f.x, f.y, f.theta, f.v, f.a, f.omega, f.eta_t, f.eta_c, f.eta_o].iter().all(|v| v.is_finite()));
    rows && routers && sensors
}

#[test]
fn one_sensor_no_obstacles_walls_off() {
    let s = scenario(false, &[ORIGIN], |s| s.targets = vec![target_far()]);
    let (mem, sum) = run(&s);
    assert!(all_finite(&mem));
    assert_eq!(sum.min_obstacle_clearance, None);
    assert_eq!(sum.min_sensor_separation, None);
    assert_eq!(sum.collisions, 0);
}

#[test]
fn first_target_measured_at_t0_second_later() {
    let targets = vec![circle(0.2, 0.0, 0.05, 0.3), circle(1.0, 0.0, 0.05, 0.3)];
    let mut s = scenario(true, &[ORIGIN], |s| s.targets = targets);
    s.set_duration(20.0).unwrap();
    let (_, sum) = run(&s);
    assert_eq!(sum.target_times[0], Some(0.0));
    let second = sum.target_times[1].expect("the second target is reached");
    assert!(second > 0.0 && sum.completion_time == Some(second));
}

/// Two sensors at exactly one point (a state no file may start in, set
/// here directly), and two 1 um apart: the pair term is at or near its
/// singularity. Coincident sensors exert no force on each other (docs/model.md
/// §9); both runs stay finite and log the collision.
#[test]
fn sensors_at_one_point_stay_finite() {
    let sensors = [ORIGIN, [0.5, 0.0, 3.0]];
    for gap in [0.0, 1e-6] {
        let mut s = scenario(true, &sensors, |s| s.targets = vec![target_far()]);
        s.sensor_starts[1].position = glam::DVec2::new(gap, 0.0);
        let (mem, sum) = run(&s);
        assert!(all_finite(&mem), "gap {gap}");
        assert_eq!(sum.min_sensor_separation.map(|d| d <= gap), Some(true));
        assert!(mem.events.iter().any(|e| matches!(e.kind, EventKind::Collision { with: Contact::Sensor(_), .. })));
    }
}

/// A sensor that can neither brake nor turn (a_max = 0.05 m/s^2 at 1 m/s,
/// omega_max = 0.01 rad/s) is driven into
/// an obstacle: a collision event, the repulsion clamped at its singularity
/// (docs/model.md §9), and no NaN or infinity. Physically it has crashed: the
/// model does not stop it at the surface.
#[test]
fn a_sensor_driven_into_an_obstacle() {
    let obstacle =
        Prism { footprint: Shape::Box(OrientedBox::new(DVec2::new(0.5, 0.0), DVec2::splat(0.4), 0.0)), height: 0.5 };
    let s = scenario(true, &[[-0.5, 0.0, 0.0]], |s| {
        s.obstacles = vec![obstacle];
        s.targets = vec![target_far()];
        s.sensors.limits = ActuatorLimits { v_max: Some(1.0), a_max: Some(0.05), omega_max: Some(0.01) };
        s.sensor_starts[0].speed = 1.0;
    });
    let (mem, sum) = run(&s);
    assert!(all_finite(&mem));
    assert!(mem.events.iter().any(|e| matches!(e.kind, EventKind::Collision { with: Contact::Obstacle(_), .. })));
    // Inside the footprint rho_o = 0: clearance is -body_radius.
    assert_eq!(sum.min_obstacle_clearance, Some(-s.sensors.body_radius));
}

#[test]
fn very_small_and_very_large_steps_stay_finite() {
    let sensors = [ORIGIN, [0.3, 0.3, 1.0]];
    for (dt, duration) in [(1e-5, 0.05), (0.5, 30.0), (1.0, 60.0)] {
        let mut s = scenario(true, &sensors, |s| s.targets = vec![target_far()]);
        s.dt = dt;
        s.set_duration(duration).unwrap();
        let (mem, sum) = run(&s);
        assert!(all_finite(&mem), "dt = {dt}");
        assert_eq!(mem.rows.len(), sum.steps + 1);
    }
}

/// A huge team (14,400 sensors): a raised cancellation flag stops the run
/// promptly, within its step, not at the end of the run (found by the
/// robustness audit: Ctrl-C waited 31 s with 10^5 sensors).
#[test]
fn cancelling_stops_a_long_step_promptly() {
    use skyrelay::sim::SimError;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let side = 120; // 14,400 sensors on a 0.5 m grid
    let poses: Vec<[f64; 3]> =
        (0..side * side).map(|i| [(i % side) as f64 * 0.5 - 30.0, (i / side) as f64 * 0.5 - 30.0, 0.0]).collect();
    // Built directly (a valid team by construction): validating it is the
    // quadratic part this test is not about.
    let mut s = scenario(true, &[ORIGIN], |_| {});
    s.workspace = Workspace { min: DVec3::new(-31.0, -31.0, 0.0), max: DVec3::new(31.0, 31.0, 1.5), walls: true };
    s.sensor_starts = poses
        .iter()
        .map(|p| SensorStart { position: DVec2::new(p[0], p[1]), heading: p[2], speed: 0.0, group: None })
        .collect();
    s.router_mut().coverage_radius = 100.0;
    let mut sim = Simulation::new(&s);
    let flag = Arc::new(AtomicBool::new(false));
    sim.set_cancel(flag.clone());
    let raiser = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(100));
        flag.store(true, Ordering::Relaxed);
        std::time::Instant::now()
    });
    let mut mem = MemoryRecorder::default();
    let out = sim.run(&mut mem);
    let stopped = std::time::Instant::now();
    let raised = raiser.join().unwrap();
    // With the large-team stage a step of this team takes milliseconds, so
    // the flag may land in any step; none of that step's row is recorded.
    let Err(SimError::Cancelled { t }) = out else { panic!("{out:?}") };
    assert_eq!(mem.rows.len(), (t / s.dt).round() as usize, "only whole rows before the cancelled step");
    let waited = stopped.duration_since(raised);
    assert!(waited < std::time::Duration::from_secs(2), "stopped {waited:?} after the flag");
}

/// The coverage bound in the summary is the fraction of rows whose
/// sensors fit in a circle of the coverage radius, recomputed here by brute
/// force over every circle on two or three of the recorded positions.
#[test]
fn the_coverage_bound_is_recomputed_from_the_recorded_positions() {
    use skyrelay::glam::DVec2;
    let mut s =
        skyrelay::Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml"))
            .unwrap();
    s.router_mut().coverage_radius = 0.6;
    let mut mem = MemoryRecorder::default();
    let mut sum = SummaryRecorder::for_scenario(&s);
    Simulation::new(&s).run(&mut (&mut mem, &mut sum)).unwrap();
    let summary = sum.finish(0.0);
    let smallest = |p: &[DVec2]| -> f64 {
        let fits = |c: DVec2, r: f64| p.iter().all(|q| q.distance(c) <= r * (1.0 + 1e-12));
        let mut best = f64::INFINITY;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let (c, r) = ((p[i] + p[j]) / 2.0, p[i].distance(p[j]) / 2.0);
                if fits(c, r) {
                    best = best.min(r);
                }
                for k in j + 1..p.len() {
                    let (a, b) = (p[j] - p[i], p[k] - p[i]);
                    let d = 2.0 * a.perp_dot(b);
                    if d.abs() > 1e-12 {
                        let c = p[i]
                            + DVec2::new(
                                b.y * a.length_squared() - a.y * b.length_squared(),
                                a.x * b.length_squared() - b.x * a.length_squared(),
                            ) / d;
                        let r = c.distance(p[i]);
                        if fits(c, r) {
                            best = best.min(r);
                        }
                    }
                }
            }
        }
        best
    };
    let rows = mem.rows.len();
    let within = (0..rows)
        .filter(|&k| {
            let pts: Vec<DVec2> = mem.sensors_at(k).iter().map(|f| DVec2::new(f.x, f.y)).collect();
            smallest(&pts) <= 0.6
        })
        .count();
    let bound = summary.coverage_bound.expect("computed for a scenario");
    assert!((bound - within as f64 / rows as f64).abs() <= 1e-12, "{bound} vs {within}/{rows}");
    assert!(bound < 1.0 && bound > 0.5, "a radius that the team sometimes outgrows: {bound}");
    assert!(summary.connected_fraction <= bound, "no router beats the bound");
}

/// The coverage router with its default gains comes within 0.01 of the
/// coverage bound on wide teams (5-8 sensors, a 0.7 m disk: the team often
/// barely fits), where the potential router does not (docs/coverage.md).
#[test]
fn mec_comes_within_a_hundredth_of_the_bound_on_wide_teams() {
    let counts = skyrelay::generate::Counts { sensors: 5..=8, ..Default::default() };
    let scenarios = skyrelay::generate::scenarios(10, 11, &counts, "wide").unwrap();
    let gap = |spec: &RouterSpec| -> f64 {
        let mut gaps = Vec::new();
        for s in &scenarios {
            let mut s = s.clone();
            s.router_mut().coverage_radius = 0.7;
            s.set_duration(30.0).unwrap();
            let mut sum = SummaryRecorder::for_scenario(&s);
            Simulation::builder(&s).router_spec(spec).build().run(&mut sum).unwrap();
            let summary = sum.finish(0.0);
            let bound = summary.coverage_bound.unwrap();
            assert!(summary.connected_fraction <= bound + 1e-12, "{}: above the bound", s.name);
            gaps.push(bound - summary.connected_fraction);
        }
        gaps.iter().sum::<f64>() / gaps.len() as f64
    };
    let (mec, potential) =
        (gap(&RouterSpec::from_name("mec").unwrap()), gap(&RouterSpec::from_name("potential").unwrap()));
    assert!(mec <= 0.01, "mec is {mec:.4} short of the bound on average");
    assert!(potential > mec, "potential {potential:.4} vs mec {mec:.4}");
}
