//! Properties of whole runs over random valid scenarios (proptest): each
//! case is a scenario from `skyrelay generate`'s generator (1-6 sensors,
//! 0-6 obstacles of three shapes, 0-3 targets) with a proptest-chosen seed,
//! shortened to a few seconds so that the debug build stays fast.

use proptest::prelude::*;
use skyrelay::generate::{self, Counts};
use skyrelay::integrate::Method;
use skyrelay::lspi::pilot::LspiSettings;
use skyrelay::metrics::SummaryRecorder;
use skyrelay::record::MemoryRecorder;
use skyrelay::router::centroid::CentroidGains;
use skyrelay::router::potential::PotentialGains;
use skyrelay::router::registry::RouterSpec;
use skyrelay::sensor::ActuatorLimits;
use skyrelay::{Scenario, Simulation};
use std::path::Path;

/// Cases per property: 256, or `PROPTEST_CASES` from the environment.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(256)
}

fn random_scenario(seed: u64, duration: f64) -> Scenario {
    let counts = Counts { sensors: 1..=6, obstacles: 0..=6, targets: 0..=3, ..Counts::default() };
    let mut s = generate::scenarios(1, seed, &counts, "prop").expect("generation works").remove(0);
    s.set_duration(duration).unwrap();
    s
}

fn run(s: &Scenario) -> (MemoryRecorder, skyrelay::metrics::Summary) {
    let mut mem = MemoryRecorder::default();
    let mut sum = SummaryRecorder::new(&s.name, "exact", s.targets.len(), s.dt);
    Simulation::new(s).run(&mut (&mut mem, &mut sum)).expect("the run completes");
    (mem, sum.finish(0.0))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    /// A scenario written as a file reads back to itself, bit for bit, with
    /// every integrator and router, and its file is what `generate` writes.
    #[test]
    fn scenarios_written_as_files_read_back(seed in any::<u64>(), method in 0..3usize, router in 0..3usize) {
        let mut s = random_scenario(seed, 3.0);
        s.integrator.method = [Method::Exact, Method::Rk4, Method::Dopri5][method];
        s.router_mut().controller = match router {
            0 => RouterSpec::Potential(PotentialGains { eta: 0.1 + seed as f64 / 1e20, k3: 1.0 / 3.0, k4: 0.85 }),
            1 => RouterSpec::Centroid(CentroidGains { kp: 1.0 / 7.0, kd: 2.0 }),
            _ => RouterSpec::Lspi(Box::new(LspiSettings::untrained())),
        };
        s.sensors.limits.v_max = (seed % 2 == 0).then_some(0.3);
        let text = s.to_toml();
        let back = Scenario::from_toml(&text, Path::new("back.toml")).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(&back, &s);
        let file = generate::file_text(&s);
        prop_assert_eq!(Scenario::from_toml(&file, Path::new("gen.toml")).unwrap(), s);
    }

    /// Same scenario, same build: identical rows and events.
    #[test]
    fn runs_are_deterministic(seed in any::<u64>()) {
        let s = random_scenario(seed, 3.0);
        let (a, _) = run(&s);
        let (b, _) = run(&s);
        prop_assert_eq!(&a.rows, &b.rows);
        prop_assert_eq!(&a.sensors, &b.sensors);
        prop_assert_eq!(format!("{:?}", a.events), format!("{:?}", b.events));
    }

    /// Each row's covered and connected flags agree with its distances
    /// (Defs. 3.1-3.3), and its reward with eqs. (15)-(18): `rho_c =
    /// Upsilon + u^T R u` is the sum over sensors of `zeta exp(-(d_i -
    /// delta_r) / tau)`, so it lies in `(0, L zeta exp(delta_r / tau)]`.
    #[test]
    fn flags_and_reward_agree_with_the_row(seed in any::<u64>()) {
        let s = random_scenario(seed, 3.0);
        let (mem, _) = run(&s);
        let (delta, r) = (s.router().coverage_radius, s.reward);
        let bound = mem.sensors_per_row as f64 * r.zeta * (delta / r.tau).exp();
        for (k, row) in mem.rows.iter().enumerate() {
            let p = mem.routers_at(k)[0].position.truncate();
            let mut rho_c = 0.0;
            let mut all = true;
            for f in mem.sensors_at(k) {
                let d = p.distance(glam::DVec2::new(f.x, f.y));
                prop_assert_eq!(f.covered, d < delta, "row {}", k);
                all &= f.covered;
                rho_c += r.zeta * (-(d - delta) / r.tau).exp();
            }
            prop_assert_eq!(row.connected, all);
            let u = mem.routers_at(k)[0].input;
            let effort = r.weights[0] * u.x * u.x + r.weights[1] * u.y * u.y + r.weights[2] * u.z * u.z;
            let recorded = row.reward + effort;
            prop_assert!(recorded > 0.0 && recorded <= bound * (1.0 + 1e-12), "row {}: {}", k, recorded);
            prop_assert!((recorded - rho_c).abs() <= 1e-9 * rho_c.max(1.0), "row {}: {} vs {}", k, recorded, rho_c);
        }
    }

    /// `exact` and `rk4` agree on a short horizon (1 s).
    #[test]
    fn exact_and_rk4_agree_on_short_horizons(seed in any::<u64>()) {
        let s = random_scenario(seed, 1.0);
        let mut rk4 = s.clone();
        rk4.integrator.method = Method::Rk4;
        let (a, _) = run(&s);
        let (b, _) = run(&rk4);
        let gap = a.sensors.iter().zip(&b.sensors).map(|(p, q)| (p.x - q.x).hypot(p.y - q.y)).fold(0.0, f64::max);
        prop_assert!(gap < 1e-6, "max sensor position gap {} m", gap);
        let router = a.routers.iter().zip(&b.routers).map(|(p, q)| p.position.distance(q.position)).fold(0.0, f64::max);
        prop_assert!(router < 1e-9, "router gap {} m", router);
    }

    /// Safety, where the scenario makes it possible. Assumptions: every
    /// sensor starts at rest at least 0.3 m (`d_obj`) from every obstacle
    /// (the generator guarantees it); `v_max = 0.2` m/s and `a_max = 1`
    /// m/s^2, so a sensor can stop within `v_max^2 / (2 a_max) = 0.02` m,
    /// well inside `d_obj - body_radius`; turning is unlimited. Then the
    /// obstacle repulsion, unbounded as `rho_o -> 0`, always brakes in time:
    /// no sensor is ever inside an obstacle footprint.
    #[test]
    fn sensors_that_can_stop_never_enter_obstacles(seed in any::<u64>()) {
        let mut s = random_scenario(seed, 8.0);
        s.sensors.limits = ActuatorLimits { v_max: Some(0.2), a_max: Some(1.0), omega_max: None };
        let (mem, _) = run(&s);
        for (k, _) in mem.rows.iter().enumerate() {
            for f in mem.sensors_at(k) {
                let p = glam::DVec2::new(f.x, f.y);
                for o in &s.obstacles {
                    let d = o.footprint.proximity(p).distance;
                    prop_assert!(d > 0.0, "row {}: a sensor is inside an obstacle at {:?}", k, p);
                }
            }
        }
    }

    /// `summary.json` agrees with a recomputation from `trajectory.csv`.
    #[test]
    fn summary_agrees_with_trajectory_csv(seed in any::<u64>()) {
        let s = random_scenario(seed, 3.0);
        let dir = tempfile::tempdir().unwrap();
        let summary = skyrelay::output::write_run(&s, dir.path(), false).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
        let n = rows.len() as f64;
        prop_assert_eq!(rows.len(), summary.steps + 1);
        let connected: Vec<bool> = rows.iter().map(|r| r[col("connected")] == 1.0).collect();
        prop_assert_eq!(summary.connected_fraction, connected.iter().filter(|c| **c).count() as f64 / n);
        // An outage lasts from its first row's time to the next connected
        // row's, or to the last row's when it never ends.
        let times: Vec<f64> = rows.iter().map(|r| r[col("t")]).collect();
        let (mut longest, mut start) = (0.0f64, None);
        for (c, t) in connected.iter().zip(&times) {
            match (c, start) {
                (true, Some(t0)) => {
                    longest = longest.max(t - t0);
                    start = None;
                }
                (false, None) => start = Some(*t),
                _ => {}
            }
        }
        if let Some(t0) = start {
            longest = longest.max(times[times.len() - 1] - t0);
        }
        prop_assert!((summary.longest_outage - longest).abs() < 1e-9, "{} vs {}", summary.longest_outage, longest);
        for (i, fraction) in summary.coverage_fraction.iter().enumerate() {
            let c = col(&format!("s{}_covered", i + 1));
            prop_assert_eq!(*fraction, rows.iter().filter(|r| r[c] == 1.0).count() as f64 / n);
        }
        let reward = col("reward");
        let mean = rows.iter().map(|r| r[reward]).sum::<f64>() / n;
        prop_assert!((summary.reward_mean - mean).abs() <= 1e-12 * mean.abs().max(1.0));
        prop_assert_eq!(summary.reward_min, rows.iter().map(|r| r[reward]).fold(f64::INFINITY, f64::min));
        let (ux, uy, uz) = (col("r_ux"), col("r_uy"), col("r_uz"));
        let effort: f64 =
            rows[..rows.len() - 1].iter().map(|r| (r[ux] * r[ux] + r[uy] * r[uy] + r[uz] * r[uz]) * s.dt).sum();
        prop_assert!((summary.router_effort - effort).abs() <= 1e-12 * effort.max(1.0));
    }
}
