//! Human-readable text: what a scenario describes (`check`) and how a run
//! went (`run`).

use skyrelay::Scenario;
use skyrelay::environment::Prism;
use skyrelay::geometry::Shape;
use skyrelay::lspi::pilot::{LspiSettings, PolicySource};
use skyrelay::metrics::Summary;
use skyrelay::router::registry::RouterSpec;
use skyrelay::sensor::AdvanceRule;
use std::fmt::Write;
use std::path::Path;

/// A number for people: at most 6 decimals, trailing zeros dropped
/// (`2.0500000000000003` -> `2.05`).
fn num(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".to_string() } else { s.to_string() }
}

/// An xy point for people.
fn xy(x: f64, y: f64) -> String {
    format!("({}, {})", num(x), num(y))
}

fn shape(p: &Prism) -> String {
    let body = match &p.footprint {
        Shape::Box(b) => {
            let yaw = if b.yaw == 0.0 { String::new() } else { format!(", yaw {} rad", num(b.yaw)) };
            format!(
                "box at {}, size {} x {} m{yaw}",
                xy(b.center.x, b.center.y),
                num(2.0 * b.half.x),
                num(2.0 * b.half.y)
            )
        }
        Shape::Circle { center, radius } => {
            format!("circle at ({}, {}), radius {radius} m", center.x, center.y)
        }
        Shape::Polygon(poly) => {
            let v: Vec<String> = poly.vertices().iter().map(|v| xy(v.x, v.y)).collect();
            format!("polygon {}", v.join(" "))
        }
        Shape::HalfPlane { wall, .. } => format!("wall {}", wall.name()),
    };
    format!("{body}, height {} m", p.height)
}

/// The `check` report.
pub fn describe(path: &Path, s: &Scenario) -> String {
    let mut out = String::new();
    let w = &s.workspace;
    let _ = writeln!(out, "{}: valid scenario \"{}\"", path.display(), s.name);
    let _ = writeln!(
        out,
        "  time:       {} s at dt = {} s ({} steps), integrator {}, seed {}{}",
        s.duration,
        s.dt,
        s.steps(),
        s.integrator.method.name(),
        s.seed,
        if s.stop_when_done { ", stops when the mission is done" } else { "" }
    );
    let _ = writeln!(
        out,
        "  workspace:  [{}, {}] x [{}, {}] x [{}, {}] m, walls {}",
        w.min.x,
        w.max.x,
        w.min.y,
        w.max.y,
        w.min.z,
        w.max.z,
        if w.walls { "on" } else { "off" }
    );
    let b = s.base_station;
    let _ = writeln!(out, "  base:       ({}, {}, {})", b.x, b.y, b.z);
    for (k, r) in s.routers.iter().enumerate() {
        let controller = match (&r.controller, r.controller.gains()) {
            (RouterSpec::Lspi(l), _) => lspi_description(l),
            (spec, Some(gains)) => {
                let gains: Vec<String> = gains.iter().map(|(key, v)| format!("{key} {v}")).collect();
                format!("{} controller ({})", spec.name(), gains.join(", "))
            }
            (spec, None) => format!("{} controller", spec.name()),
        };
        let label = if s.routers.len() == 1 { "router:    ".to_string() } else { format!("router {:<3}", k + 1) };
        let group = r.group.as_ref().map(|g| format!(", serves group `{g}`")).unwrap_or_default();
        let _ = writeln!(
            out,
            "  {label} at ({}, {}, {}), coverage radius {} m, {controller}{group}",
            r.position.x, r.position.y, r.position.z, r.coverage_radius
        );
    }
    if let Some(c) = &s.comms {
        let range = |r: f64| if r.is_finite() { format!("{r} m") } else { "unlimited".to_string() };
        let base = match c.base_link {
            skyrelay::network::BaseLink::Always => "always".to_string(),
            skyrelay::network::BaseLink::Range(r) => format!("within {r} m"),
        };
        let _ = writeln!(
            out,
            "  comms:      {} model, line of sight {}, sensor antennas at {} m, router-router {}, router-base {base}",
            c.model_name(),
            if c.line_of_sight { "on" } else { "off" },
            c.sensor_height,
            range(c.router_range)
        );
    }
    let p = &s.sensors;
    let _ = writeln!(
        out,
        "  sensors:    {} (d_sens {} m, d_col {} m, d_obj {} m, beta {:?}, body radius {} m, cohesion radius {} m)",
        s.sensor_starts.len(),
        p.sensing_distance,
        p.collision_distance,
        p.obstacle_distance,
        p.beta,
        p.body_radius,
        p.eq10_delta_r(s.router().coverage_radius) / 2.0
    );
    let lim = &p.limits;
    if lim.v_max.is_some() || lim.a_max.is_some() || lim.omega_max.is_some() {
        let f = |x: Option<f64>| x.map_or("none".to_string(), |v| v.to_string());
        let _ = writeln!(
            out,
            "              limits: v_max {} m/s, a_max {} m/s^2, omega_max {} rad/s",
            f(lim.v_max),
            f(lim.a_max),
            f(lim.omega_max)
        );
    }
    for (i, st) in s.sensor_starts.iter().enumerate() {
        let _ = writeln!(
            out,
            "    sensor {}: at {}, heading {:.4} rad, speed {} m/s",
            i + 1,
            xy(st.position.x, st.position.y),
            st.heading,
            num(st.speed)
        );
    }
    let _ = writeln!(out, "  obstacles:  {}", s.obstacles.len());
    for (k, o) in s.obstacles.iter().enumerate() {
        let _ = writeln!(out, "    obstacle {}: {}", k + 1, shape(o));
    }
    let rule = match p.advance {
        AdvanceRule::All => "all sensors",
        AdvanceRule::Any => "any sensor",
    };
    let _ = writeln!(
        out,
        "  targets:    {} (visited in order; the team advances when {rule} measured it)",
        s.targets.len()
    );
    for (j, t) in s.targets.iter().enumerate() {
        let [o1, o2] = t.points;
        let _ =
            writeln!(out, "    target {}: {}; o1 {}, o2 {}", j + 1, shape(&t.prism), xy(o1.x, o1.y), xy(o2.x, o2.y));
    }
    out
}

/// The `run` report.
pub fn run_report(s: &Scenario, sum: &Summary, out_dir: &Path) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: {} steps ({:.2} s simulated) with {} in {:.1} ms",
        s.name,
        sum.steps,
        sum.sim_time,
        sum.integrator,
        sum.wall_time * 1e3
    );
    if let Some(p) = &sum.provenance {
        let policy = p.policy_checksum.as_ref().map_or(String::new(), |c| format!(" (policy {c})"));
        let _ = writeln!(
            out,
            "  router:      {}{policy}, coverage radius {} m, seed {}",
            p.router, p.coverage_radius, p.seed
        );
    }
    let measured = sum.target_times.iter().filter(|t| t.is_some()).count();
    match sum.completion_time {
        Some(t) => {
            let _ = writeln!(out, "  mission:     complete at {t:.2} s");
        }
        None => {
            let _ = writeln!(
                out,
                "  mission:     NOT complete ({measured} of {} targets measured)",
                sum.target_times.len()
            );
        }
    }
    for (j, t) in sum.target_times.iter().enumerate() {
        let when = t.map_or("not reached".to_string(), |t| format!("{t:.2} s"));
        let _ = writeln!(out, "    target {}: {when}", j + 1);
    }
    let _ = writeln!(
        out,
        "  network:     connected {:.1}% of the time, longest outage {:.2} s",
        100.0 * sum.connected_fraction,
        sum.longest_outage
    );
    let f = |x: Option<f64>| x.map_or("n/a".to_string(), |v| format!("{v:.3} m"));
    let _ = writeln!(
        out,
        "  safety:      {} collisions, min obstacle clearance {}, min sensor separation {}",
        sum.collisions,
        f(sum.min_obstacle_clearance),
        f(sum.min_sensor_separation)
    );
    let _ = writeln!(
        out,
        "  reward:      mean {:.4}, min {:.4}; router effort {:.4}",
        sum.reward_mean, sum.reward_min, sum.router_effort
    );
    let _ = writeln!(
        out,
        "  wrote:       {}/{{trajectory.csv, events.jsonl, scene.json, summary.json}}",
        out_dir.display()
    );
    out
}

/// One line on an LSPI router: its policy, whether it learns, its MDP size.
pub fn lspi_description(l: &LspiSettings) -> String {
    let policy = match &l.source {
        PolicySource::Builtin => "the shipped policy".to_string(),
        PolicySource::Untrained => "no policy (from scratch)".to_string(),
        PolicySource::File(p) => format!("policy {}", p.display()),
    };
    let mode = match (l.learn, &l.statistics) {
        (false, _) => "frozen".to_string(),
        (true, None) => "learning".to_string(),
        (true, Some(s)) => format!("learning on from its {} samples", s.samples),
    };
    let shield = match l.shield {
        Some(s) => format!("shield margin {}", s.margin),
        None => "no shield".to_string(),
    };
    format!(
        "LSPI controller ({policy}, {mode}, {shield}; {} RBFs x {} actions = {} features, decision every {} s)",
        l.mdp.grid.len(),
        l.mdp.n_actions(),
        l.mdp.n_features(),
        l.mdp.decision_period
    )
}
