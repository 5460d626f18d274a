//! Structured fuzzing: arbitrary teams, shapes, gains, limits and time
//! steps, built as a typed scenario and validated as its file would be;
//! whatever validates is simulated for a short time, and no state, control, reward or summary value may be
//! non-finite. A run may only stop early by reporting that it left the
//! range of double precision.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use glam::{DVec2, DVec3};
use skyrelay::environment::{Prism, Target, Workspace};
use skyrelay::geometry::{ConvexPolygon, OrientedBox, Shape as Footprint};
use skyrelay::integrate::Method;
use skyrelay::lspi::pilot::{LspiSettings, PolicySource};
use skyrelay::lspi::policy::Policy;
use skyrelay::metrics::SummaryRecorder;
use skyrelay::record::MemoryRecorder;
use skyrelay::router::potential::PotentialGains;
use skyrelay::router::registry::RouterSpec;
use skyrelay::scenario::{RouterParams, SensorStart};
use skyrelay::sensor::{ActuatorLimits, AdvanceRule, SensorParams};
use skyrelay::sim::{SimError, Simulation};
use skyrelay::Scenario;

#[derive(Debug, Arbitrary)]
struct Shape {
    kind: u8,
    x: u8,
    y: u8,
    a: u8,
    b: u8,
    yaw: u8,
}

#[derive(Debug, Arbitrary)]
struct Input {
    sensors: Vec<(u8, u8, u8, u8)>,
    obstacles: Vec<Shape>,
    targets: Vec<Shape>,
    /// d_sens, d_col, d_obj, beta x3, k0, k1, body radius (log scales).
    gains: [u8; 9],
    limits: Option<(u8, u8, u8)>,
    router: (u8, u8, u8, u8, u8),
    router_gains: (u8, u8, u8),
    coverage: u8,
    dt: u8,
    steps: u8,
    integrator: u8,
    walls: bool,
    advance_any: bool,
    lspi: bool,
    /// `rtol`, `atol` of dopri5 on log scales (1e-16 to 1, 1e-20 to 1),
    /// reaching below the smallest the validator allows.
    tolerances: (u8, u8),
    /// Scales every position and length by 1e-4 to 1e7 (log): tiny and
    /// huge workspaces.
    scale: u8,
}

/// `b` in [lo, hi] on a linear scale.
fn lin(b: u8, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * f64::from(b) / 255.0
}

/// `b` in [lo, hi] on a log scale.
fn log(b: u8, lo: f64, hi: f64) -> f64 {
    (lo.ln() + (hi.ln() - lo.ln()) * f64::from(b) / 255.0).exp()
}

/// A footprint, or `None` for a polygon that is not strictly convex.
fn shape(s: &Shape, k: f64) -> Option<Prism> {
    let c = DVec2::new(lin(s.x, -2.0, 2.0), lin(s.y, -2.0, 2.0)) * k;
    let footprint = match s.kind % 3 {
        0 => {
            let size = DVec2::new(log(s.a, 1e-3, 3.0), log(s.b, 1e-3, 3.0)) * k;
            Footprint::Box(OrientedBox::new(c, size, lin(s.yaw, -7.0, 7.0)))
        }
        1 => Footprint::Circle { center: c, radius: log(s.a, 1e-3, 2.0) * k },
        _ => {
            let n = 3 + usize::from(s.b % 6);
            let r = log(s.a, 1e-3, 1.5) * k;
            let vertices = (0..n)
                .map(|k| {
                    let t = f64::from(s.yaw) + std::f64::consts::TAU * k as f64 / n as f64;
                    c + r * DVec2::new(t.cos(), t.sin())
                })
                .collect();
            Footprint::Polygon(ConvexPolygon::new(vertices).ok()?)
        }
    };
    Some(Prism { footprint, height: 0.5 * k })
}

/// The scenario the input describes, from typed values; the validator
/// then checks it exactly as it would check its file.
fn scenario(input: &Input) -> Option<Scenario> {
    let g = &input.gains;
    let k = log(input.scale, 1e-4, 1e7);
    let workspace =
        Workspace { min: DVec3::new(-2.0, -2.0, 0.0) * k, max: DVec3::new(2.0, 2.0, 1.5) * k, walls: input.walls };
    let starts = input
        .sensors
        .iter()
        .take(16)
        .map(|(x, y, th, v)| SensorStart {
            position: DVec2::new(lin(*x, -2.0, 2.0), lin(*y, -2.0, 2.0)) * k,
            heading: lin(*th, -7.0, 7.0),
            speed: lin(*v, -1.0, 1.0),
        })
        .collect();
    let (rx, ry, rz, vx, vy) = input.router;
    let (eta, k3, k4) = input.router_gains;
    let controller = if input.lspi {
        RouterSpec::Lspi(Box::new(
            LspiSettings::from_policy(Policy::builtin(), PolicySource::Builtin, false).expect("flies frozen"),
        ))
    } else {
        RouterSpec::Potential(PotentialGains { eta: log(eta, 1e-3, 1e2), k3: log(k3, 1e-3, 1e2), k4: log(k4, 1e-3, 1e2) })
    };
    let router = RouterParams {
        position: DVec3::new(lin(rx, -2.0, 2.0), lin(ry, -2.0, 2.0), lin(rz, 0.0, 1.5)) * k,
        velocity: DVec3::new(lin(vx, -3.0, 3.0), lin(vy, -3.0, 3.0), 0.0),
        coverage_radius: log(input.coverage, 1e-2, 5.0) * k,
        controller,
    };
    let mut s = Scenario::new("fuzz", workspace, starts, router);
    s.dt = log(input.dt, 1e-4, 0.5);
    s.duration = s.dt * (1.0 + f64::from(input.steps) * 4.0);
    s.base_station = DVec3::new(-1.5, 1.5, 0.0) * k;
    s.obstacles = input.obstacles.iter().take(12).map(|o| shape(o, k)).collect::<Option<_>>()?;
    s.targets = input.targets.iter().take(4).map(|t| shape(t, k).map(Target::new)).collect::<Option<_>>()?;
    s.sensors = SensorParams {
        sensing_distance: log(g[0], 1e-3, 3.0) * k,
        collision_distance: log(g[1], 1e-3, 1.0) * k,
        obstacle_distance: log(g[2], 1e-3, 3.0) * k,
        beta: [log(g[3], 1e-4, 1e3), log(g[4], 1e-4, 1e3), log(g[5], 1e-4, 1e3)],
        k0: log(g[6], 1e-3, 1e3),
        k1: log(g[7], 1e-3, 1e3),
        body_radius: log(g[8], 1e-4, 0.3) * k,
        advance: if input.advance_any { AdvanceRule::Any } else { AdvanceRule::All },
        limits: input.limits.map_or(ActuatorLimits::default(), |(v, a, w)| ActuatorLimits {
            v_max: Some(log(v, 1e-3, 1e2)),
            a_max: Some(log(a, 1e-3, 1e2)),
            omega_max: Some(log(w, 1e-3, 1e2)),
        }),
        ..SensorParams::PAPER
    };
    s.integrator.method = [Method::Exact, Method::Rk4, Method::Dopri5][usize::from(input.integrator % 3)];
    s.integrator.rtol = log(input.tolerances.0, 1e-16, 1.0);
    s.integrator.atol = log(input.tolerances.1, 1e-20, 1.0);
    s.validate().ok()
}

fuzz_target!(|input: Input| {
    let Some(s) = scenario(&input) else {
        return;
    };
    assert!(s.steps() <= 1021);
    let mut rec = (MemoryRecorder::default(), SummaryRecorder::new(&s.name, "fuzz", s.targets.len(), s.dt));
    match Simulation::new(&s).run(&mut rec) {
        Ok(()) => {}
        // The allowed early stops: a value overflowed, and nothing
        // non-finite was recorded; or dopri5 could not meet its tolerances
        // within its sub-step budget.
        Err(SimError::NonFinite { .. } | SimError::Integrate { .. }) => {}
        Err(e) => panic!("{e}"),
    }
    let (memory, summary) = rec;
    for row in &memory.rows {
        assert!([row.t, row.reward].iter().all(|v| v.is_finite()), "{row:?}");
    }
    for r in &memory.routers {
        let values = r.position.to_array().into_iter().chain(r.velocity.to_array()).chain(r.input.to_array());
        assert!(values.into_iter().all(f64::is_finite), "{r:?}");
    }
    for f in &memory.sensors {
        let values = [f.x, f.y, f.theta, f.v, f.a, f.omega, f.eta_t, f.eta_c, f.eta_o];
        assert!(values.iter().all(|v| v.is_finite()), "{f:?}");
    }
    if !memory.rows.is_empty() {
        let sm = summary.finish(0.0);
        // The mean of finite rewards is always finite; a total past double
        // precision (router_effort) is reported, never written.
        assert!(sm.reward_mean.is_finite() && sm.connected_fraction.is_finite(), "{sm:?}");
        assert!(sm.coverage_fraction.iter().all(|c| c.is_finite()));
        if let Some((what, _)) = sm.first_non_finite() {
            assert_eq!(what, "router_effort", "{sm:?}");
        }
    }
});
