//! The paper scenario end to end: integrator agreement, determinism, and a
//! golden digest of the trajectory.

mod common;

use skyrelay::Simulation;
use skyrelay::integrate::Method;
use skyrelay::output::write_run;
use skyrelay::record::{CsvRecorder, Frame, MemoryRecorder, Recorder};

/// Largest distance between the sensors' and the router's positions of two
/// runs, over rows `0..rows`.
fn max_position_gap(a: &MemoryRecorder, b: &MemoryRecorder, rows: usize) -> f64 {
    let mut gap: f64 = 0.0;
    for k in 0..rows {
        for (s, t) in a.sensors_at(k).iter().zip(b.sensors_at(k)) {
            gap = gap.max((s.x - t.x).abs()).max((s.y - t.y).abs());
        }
        let (p, q) = (a.routers_at(k)[0].position, b.routers_at(k)[0].position);
        gap = gap.max((p - q).abs().max_element());
    }
    gap
}

fn run_with(method: Method, dt: Option<f64>) -> MemoryRecorder {
    let mut s = common::load("paper.toml");
    s.integrator.method = method;
    s.integrator.rtol = 1e-6;
    s.integrator.atol = 1e-9;
    if let Some(dt) = dt {
        s.dt = dt;
    }
    Simulation::run_to_memory(&s).unwrap()
}

#[test]
fn dopri5_agrees_with_exact_over_the_whole_run() {
    let exact = run_with(Method::Exact, None);
    let dopri = run_with(Method::Dopri5, None);
    assert_eq!(exact.rows.len(), 6001);
    let gap = max_position_gap(&exact, &dopri, exact.rows.len());
    assert!(gap < 1e-6, "dopri5 vs exact: {gap:e} m");
}

/// RK4 at the paper's dt = 0.01 s agrees to 1e-6 m until the sensors crowd
/// inside each other's repulsive range around t = 20 s, where its
/// truncation error (O(dt^4)) is amplified by the stiff 1/rho^3 repulsion of
/// eq. (10) (see docs/model.md). Halving dt twice shrinks the gap below
/// 1e-6 m over the whole run, which shows it is truncation and not a model
/// difference.
#[test]
fn rk4_agrees_with_exact() {
    let exact = run_with(Method::Exact, None);
    let rk4 = run_with(Method::Rk4, None);
    let gap = max_position_gap(&exact, &rk4, 2001);
    assert!(gap < 1e-6, "rk4 vs exact over the first 20 s: {gap:e} m");

    let exact = run_with(Method::Exact, Some(0.0025));
    let rk4 = run_with(Method::Rk4, Some(0.0025));
    assert_eq!(exact.rows.len(), 24001);
    let gap = max_position_gap(&exact, &rk4, exact.rows.len());
    assert!(gap < 1e-6, "rk4 vs exact at dt = 0.0025 s: {gap:e} m");
}

fn read(dir: &std::path::Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap()
}

/// `summary.json` without the two wall-clock fields.
fn deterministic_summary(dir: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(&read(dir, "summary.json")).unwrap();
    let m = v.as_object_mut().unwrap();
    m.remove("wall_time").unwrap();
    m.remove("steps_per_second").unwrap();
    v
}

#[test]
fn two_runs_are_bit_identical() {
    let tmp = tempfile::tempdir().unwrap();
    for method in [Method::Exact, Method::Dopri5] {
        let mut s = common::load("paper.toml");
        s.integrator.method = method;
        let (a, b) = (tmp.path().join(format!("a-{method:?}")), tmp.path().join(format!("b-{method:?}")));
        write_run(&s, &a, false).unwrap();
        write_run(&s, &b, false).unwrap();
        for f in ["trajectory.csv", "events.jsonl"] {
            assert!(read(&a, f) == read(&b, f), "{f} differs between two runs ({method:?})");
        }
        assert_eq!(deterministic_summary(&a), deterministic_summary(&b));
    }
}

/// Every `GOLDEN_STRIDE`-th row of the exact paper trajectory, as CSV.
fn sampled_rows(run: &MemoryRecorder) -> String {
    let mut rec = CsvRecorder::new(Vec::new());
    for (k, row) in run.rows.iter().enumerate().step_by(GOLDEN_STRIDE) {
        let frame = Frame {
            step: k,
            t: row.t,
            sensors: run.sensors_at(k),
            routers: run.routers_at(k),
            connected: row.connected,
            reward: row.reward,
            target: row.target,
            min_clearance: None,
            min_separation: None,
            last: false,
            network: None,
        };
        let _ = rec.frame(&frame).unwrap();
    }
    String::from_utf8(rec.finish().unwrap()).unwrap()
}

const GOLDEN_STRIDE: usize = 50;
const GOLDEN_FILE: &str = "tests/golden/paper-exact-every-50th-row.csv";

/// The golden trajectory of the shipped paper scenario: every 50th row,
/// compared column by column to 1e-7 (flags and target exactly). Round-off
/// (another libm, a reordered sum) moves this trajectory by about 1e-10 m,
/// so the tolerance separates it from a behavioural change. Regenerate with
/// `SKYRELAY_UPDATE_GOLDEN=1 cargo test -p skyrelay --test paper`.
#[test]
fn golden_paper_trajectory() {
    let run = run_with(Method::Exact, None);
    let advanced: Vec<f64> = run
        .events
        .iter()
        .filter_map(|e| match e.kind {
            skyrelay::record::EventKind::TargetAdvanced { .. } => Some(e.t),
            _ => None,
        })
        .collect();
    assert_eq!(advanced.len(), 2);
    assert!((advanced[0] - 18.51).abs() < 1e-9 && (advanced[1] - 23.65).abs() < 1e-9, "{advanced:?}");

    let actual = sampled_rows(&run);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN_FILE);
    if std::env::var_os("SKYRELAY_UPDATE_GOLDEN").is_some() {
        std::fs::write(&path, &actual).unwrap();
    }
    let golden = std::fs::read_to_string(&path).expect("the golden file exists");
    let (gold_lines, actual_lines): (Vec<_>, Vec<_>) = (golden.lines().collect(), actual.lines().collect());
    assert_eq!(gold_lines.len(), actual_lines.len());
    assert_eq!(gold_lines[0], actual_lines[0], "header");
    let header: Vec<&str> = gold_lines[0].split(',').collect();
    for (g, a) in gold_lines[1..].iter().zip(&actual_lines[1..]) {
        let t = g.split(',').next().unwrap();
        for ((col, g), a) in header.iter().zip(g.split(',')).zip(a.split(',')) {
            let (g, a): (f64, f64) = (g.parse().unwrap(), a.parse().unwrap());
            let exact = col.ends_with("covered") || *col == "connected" || *col == "target" || col.contains("eta");
            let tol = if exact { 0.0 } else { 1e-7 * g.abs().max(1.0) };
            assert!((g - a).abs() <= tol, "{col} at t = {t}: golden {g}, now {a}");
        }
    }
}
