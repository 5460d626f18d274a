//! The paper scenario end to end: integrator agreement, determinism, and a
//! golden digest of the trajectory.

mod common;

use skyrelay::Simulation;
use skyrelay::integrate::Method;
use skyrelay::output::write_run;
use skyrelay::record::MemoryRecorder;

/// Largest distance between the sensors' and the router's positions of two
/// runs, over rows `0..rows`.
fn max_position_gap(a: &MemoryRecorder, b: &MemoryRecorder, rows: usize) -> f64 {
    let mut gap: f64 = 0.0;
    for k in 0..rows {
        for (s, t) in a.sensors_at(k).iter().zip(b.sensors_at(k)) {
            gap = gap.max((s.x - t.x).abs()).max((s.y - t.y).abs());
        }
        let (p, q) = (a.rows[k].router.position, b.rows[k].router.position);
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
    Simulation::run_to_memory(&s)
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
        let (a, b) = (
            tmp.path().join(format!("a-{method:?}")),
            tmp.path().join(format!("b-{method:?}")),
        );
        write_run(&s, &a, false).unwrap();
        write_run(&s, &b, false).unwrap();
        for f in ["trajectory.csv", "events.jsonl"] {
            assert!(
                read(&a, f) == read(&b, f),
                "{f} differs between two runs ({method:?})"
            );
        }
        assert_eq!(deterministic_summary(&a), deterministic_summary(&b));
    }
}

/// FNV-1a over every number of the trajectory rounded to 1e-6: catches any
/// behavioural change above a micrometre while ignoring last-bit differences
/// of the platform's libm.
fn digest(run: &MemoryRecorder) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        for b in ((x * 1e6).round() as i64).to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for (k, row) in run.rows.iter().enumerate() {
        eat(row.t);
        for s in run.sensors_at(k) {
            for x in [
                s.x,
                s.y,
                s.theta,
                s.v,
                s.a,
                s.omega,
                s.eta_t,
                s.eta_c,
                s.eta_o,
                f64::from(u8::from(s.covered)),
            ] {
                eat(x);
            }
        }
        let r = row.router;
        for x in r
            .position
            .to_array()
            .into_iter()
            .chain(r.velocity.to_array())
            .chain(r.input.to_array())
        {
            eat(x);
        }
        eat(f64::from(u8::from(row.connected)));
        eat(row.reward);
        eat(row.target.map_or(0.0, |t| t.number() as f64));
    }
    h
}

#[test]
fn golden_paper_trajectory() {
    let run = run_with(Method::Exact, None);
    // Mission milestones of the shipped paper scenario.
    let advanced: Vec<f64> = run
        .events
        .iter()
        .filter_map(|e| match e.kind {
            skyrelay::record::EventKind::TargetAdvanced { .. } => Some(e.t),
            _ => None,
        })
        .collect();
    assert_eq!(advanced.len(), 2);
    assert!(
        (advanced[0] - 18.51).abs() < 1e-9 && (advanced[1] - 23.65).abs() < 1e-9,
        "{advanced:?}"
    );
    assert_eq!(
        digest(&run),
        GOLDEN_PAPER_DIGEST,
        "the paper trajectory changed; if intended, update the digest"
    );
}

const GOLDEN_PAPER_DIGEST: u64 = 841_886_413_641_612_393;
