//! Structured fuzzing: arbitrary teams, shapes, gains, limits and time
//! steps, written as a scenario file; whatever validates is simulated for a
//! short time, and no state, control, reward or summary value may be
//! non-finite. A run may only stop early by reporting that it left the
//! range of double precision.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use skyrelay::metrics::SummaryRecorder;
use skyrelay::record::MemoryRecorder;
use skyrelay::sim::{SimError, Simulation};
use skyrelay::Scenario;
use std::fmt::Write;
use std::path::Path;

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
}

/// `b` in [lo, hi] on a linear scale.
fn lin(b: u8, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * f64::from(b) / 255.0
}

/// `b` in [lo, hi] on a log scale.
fn log(b: u8, lo: f64, hi: f64) -> f64 {
    (lo.ln() + (hi.ln() - lo.ln()) * f64::from(b) / 255.0).exp()
}

fn shape(s: &Shape) -> String {
    let (x, y) = (lin(s.x, -2.0, 2.0), lin(s.y, -2.0, 2.0));
    match s.kind % 3 {
        0 => format!(
            "shape = \"box\"\ncenter = [{x}, {y}]\nsize = [{}, {}]\nyaw = {}\nheight = 0.5\n",
            log(s.a, 1e-3, 3.0),
            log(s.b, 1e-3, 3.0),
            lin(s.yaw, -7.0, 7.0)
        ),
        1 => format!("shape = \"circle\"\ncenter = [{x}, {y}]\nradius = {}\nheight = 0.5\n", log(s.a, 1e-3, 2.0)),
        _ => {
            let n = 3 + usize::from(s.b % 6);
            let r = log(s.a, 1e-3, 1.5);
            let vertices: Vec<String> = (0..n)
                .map(|k| {
                    let t = f64::from(s.yaw) + std::f64::consts::TAU * k as f64 / n as f64;
                    format!("[{}, {}]", x + r * t.cos(), y + r * t.sin())
                })
                .collect();
            format!("shape = \"polygon\"\nvertices = [{}]\nheight = 0.5\n", vertices.join(", "))
        }
    }
}

fn scenario(input: &Input) -> String {
    let g = &input.gains;
    let dt = log(input.dt, 1e-4, 0.5);
    let duration = dt * (1.0 + f64::from(input.steps) * 4.0);
    let method = ["exact", "rk4", "dopri5"][usize::from(input.integrator % 3)];
    let mut t = format!(
        "[scenario]\nduration = {duration}\ndt = {dt}\n\n[workspace]\nmin = [-2.0, -2.0, 0.0]\nmax = [2.0, 2.0, 1.5]\nwalls = {}\n\n[base_station]\nposition = [-1.5, 1.5, 0.0]\n\n",
        input.walls
    );
    for o in input.obstacles.iter().take(12) {
        let _ = writeln!(t, "[[obstacle]]\n{}", shape(o));
    }
    for o in input.targets.iter().take(4) {
        let _ = writeln!(t, "[[target]]\n{}", shape(o));
    }
    let _ = writeln!(
        t,
        "[sensors]\nd_sens = {}\nd_col = {}\nd_obj = {}\nbeta = [{}, {}, {}]\nk0 = {}\nk1 = {}\nbody_radius = {}\nadvance = \"{}\"",
        log(g[0], 1e-3, 3.0),
        log(g[1], 1e-3, 1.0),
        log(g[2], 1e-3, 3.0),
        log(g[3], 1e-4, 1e3),
        log(g[4], 1e-4, 1e3),
        log(g[5], 1e-4, 1e3),
        log(g[6], 1e-3, 1e3),
        log(g[7], 1e-3, 1e3),
        log(g[8], 1e-4, 0.3),
        if input.advance_any { "any" } else { "all" }
    );
    if let Some((v, a, w)) = input.limits {
        let _ =
            writeln!(t, "v_max = {}\na_max = {}\nomega_max = {}", log(v, 1e-3, 1e2), log(a, 1e-3, 1e2), log(w, 1e-3, 1e2));
    }
    for (x, y, th, v) in input.sensors.iter().take(16) {
        let _ = writeln!(
            t,
            "\n[[sensor]]\npose = [{}, {}, {}]\nspeed = {}",
            lin(*x, -2.0, 2.0),
            lin(*y, -2.0, 2.0),
            lin(*th, -7.0, 7.0),
            lin(*v, -1.0, 1.0)
        );
    }
    let (rx, ry, rz, vx, vy) = input.router;
    let (eta, k3, k4) = input.router_gains;
    let _ = writeln!(
        t,
        "\n[router]\nposition = [{}, {}, {}]\nvelocity = [{}, {}, 0.0]\ncoverage_radius = {}\ncontroller = \"{}\"\npotential = {{ eta = {}, k3 = {}, k4 = {} }}",
        lin(rx, -2.0, 2.0),
        lin(ry, -2.0, 2.0),
        lin(rz, 0.0, 1.5),
        lin(vx, -3.0, 3.0),
        lin(vy, -3.0, 3.0),
        log(input.coverage, 1e-2, 5.0),
        if input.lspi { "lspi" } else { "potential" },
        log(eta, 1e-3, 1e2),
        log(k3, 1e-3, 1e2),
        log(k4, 1e-3, 1e2)
    );
    let _ = writeln!(t, "\n[integrator]\nmethod = \"{method}\"");
    t
}

fuzz_target!(|input: Input| {
    let text = scenario(&input);
    let Ok(s) = Scenario::from_toml(&text, Path::new("fuzz.toml")) else {
        return;
    };
    assert!(s.steps() <= 1021);
    let mut rec = (MemoryRecorder::default(), SummaryRecorder::new(&s.name, "fuzz", s.targets.len(), s.dt));
    match Simulation::new(&s).run(&mut rec) {
        Ok(()) => {}
        // The one allowed early stop: a value overflowed, and nothing
        // non-finite was recorded.
        Err(SimError::NonFinite { .. }) => {}
        Err(e) => panic!("{e}"),
    }
    let (memory, summary) = rec;
    for row in &memory.rows {
        let r = &row.router;
        let values = r.position.to_array().into_iter().chain(r.velocity.to_array()).chain(r.input.to_array());
        assert!(values.chain([row.t, row.reward]).all(f64::is_finite), "{row:?}");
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
