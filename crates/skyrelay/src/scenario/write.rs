//! A validated [`Scenario`] written back as a scenario file (the format of
//! docs/model.md §7), so that scenarios built from typed values (the
//! generator, tests, fuzz targets, other programs) become files that
//! `skyrelay check` and `run` read back to the same scenario, bit for bit.
//!
//! Every key is written, defaults included, so a file does not change
//! meaning when a default does. Numbers are written in the shortest form
//! that reads back to the same double. A policy file is named by its
//! absolute path when it exists, so the file can be read from anywhere.

use super::Scenario;
use crate::environment::Prism;
use crate::geometry::Shape;
use crate::lspi::pilot::{LspiSettings, PolicySource};
use crate::network::{BaseLink, CommsParams, LinkModel};
use crate::router::registry::RouterSpec;
use crate::sensor::AdvanceRule;
use crate::sensor::{GuidanceMode, RoadmapParams};
use glam::{DVec2, DVec3};
use std::fmt::Write;

/// A double in the shortest form that reads back to it (`1.0`, `0.1`,
/// `1e-20`): Rust's `Debug` form, which is also TOML.
fn num(x: f64) -> String {
    format!("{x:?}")
}

fn list(xs: impl IntoIterator<Item = f64>) -> String {
    let items: Vec<String> = xs.into_iter().map(num).collect();
    format!("[{}]", items.join(", "))
}

fn xy(p: DVec2) -> String {
    list([p.x, p.y])
}

fn xyz(p: DVec3) -> String {
    list([p.x, p.y, p.z])
}

/// A TOML basic string.
fn string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 || c == '\u{7f}' => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The keys of a footprint and its height.
fn prism(out: &mut String, p: &Prism) {
    match &p.footprint {
        Shape::Box(b) => {
            let _ = writeln!(out, "shape = \"box\"\ncenter = {}\nsize = {}", xy(b.center), xy(b.half * 2.0));
            let _ = writeln!(out, "yaw = {}", num(b.yaw));
        }
        Shape::Circle { center, radius } => {
            let _ = writeln!(out, "shape = \"circle\"\ncenter = {}\nradius = {}", xy(*center), num(*radius));
        }
        Shape::Polygon(poly) => {
            let vertices: Vec<String> = poly.vertices().iter().map(|v| xy(*v)).collect();
            let _ = writeln!(out, "shape = \"polygon\"\nvertices = [{}]", vertices.join(", "));
        }
        // Walls come from [workspace], never from a prism of the file.
        Shape::HalfPlane { .. } => unreachable!("a scenario's prisms are boxes, circles or polygons"),
    }
    let _ = writeln!(out, "height = {}", num(p.height));
}

/// `lspi = { ... }`: the policy and learner; the MDP keys only for an
/// untrained learner (a policy carries its own MDP).
fn lspi(l: &LspiSettings) -> String {
    let mut keys = Vec::new();
    match &l.source {
        PolicySource::Builtin => keys.push("policy = \"builtin\"".to_string()),
        PolicySource::Untrained => keys.push("policy = \"none\"".to_string()),
        PolicySource::File(path) => {
            let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.clone());
            keys.push(format!("policy = {}", string(&path.to_string_lossy())));
        }
    }
    keys.push(format!("learn = {}", l.learn));
    if l.source == PolicySource::Untrained {
        let m = &l.mdp;
        keys.push(format!("decision_period = {}", num(m.decision_period)));
        keys.push(format!("accel = {}", num(m.accel)));
        keys.push(format!("levels = {}", m.levels));
        keys.push(format!("velocity = \"{}\"", m.velocity.name()));
        keys.push(format!("mirror = {}", m.mirror));
        keys.push(format!("reference = \"{}\"", m.reference.name()));
        let centres: Vec<String> = m.grid.axes().iter().map(|a| list(a.centres.iter().copied())).collect();
        keys.push(format!("centres = [{}]", centres.join(", ")));
        keys.push(format!("widths = {}", list(m.grid.axes().iter().map(|a| a.width))));
        keys.push(format!("gamma = {}", num(m.gamma)));
    }
    let c = &l.learner;
    keys.push(format!("k_theta = {}", c.k_theta));
    keys.push(format!("beta_gamma = {}", num(c.beta_gamma)));
    let e = c.epsilon;
    keys.push(format!("epsilon = {{ start = {}, min = {}, decay = {} }}", num(e.start), num(e.min), num(e.decay)));
    keys.push(format!("solver = \"{}\"", c.solver.name()));
    keys.push(format!("forgetting = {}", num(c.forgetting)));
    match l.shield {
        Some(s) => keys.push(format!("shield = true, shield_margin = {}", num(s.margin))),
        None => keys.push("shield = false".into()),
    }
    format!("lspi = {{ {} }}", keys.join(", "))
}

/// The `[comms]` table, every key written.
fn comms(out: &mut String, c: &CommsParams) {
    let _ = writeln!(out, "[comms]\nmodel = \"{}\"\nline_of_sight = {}", c.model_name(), c.line_of_sight);
    let _ = writeln!(out, "sensor_height = {}", num(c.sensor_height));
    if c.router_range.is_finite() {
        let _ = writeln!(out, "router_range = {}", num(c.router_range));
    }
    match c.base_link {
        BaseLink::Always => out.push_str("base_link = \"always\"\n"),
        BaseLink::Range(r) => {
            let _ = writeln!(out, "base_link = \"range\"\nbase_range = {}", num(r));
        }
    }
    if let LinkModel::PathLoss(p) = c.model {
        let _ = writeln!(
            out,
            "path_loss = {{ tx_power_dbm = {}, ref_loss_db = {}, exponent = {}, obstacle_loss_db = {}, sensitivity_dbm = {}, fade_margin_db = {} }}",
            num(p.tx_power_dbm),
            num(p.ref_loss_db),
            num(p.exponent),
            num(p.obstacle_loss_db),
            num(p.sensitivity_dbm),
            num(p.fade_margin_db)
        );
    }
    out.push('\n');
}

impl Scenario {
    /// The scenario as a scenario file that reads back to an equal
    /// [`Scenario`] (see the module documentation).
    pub fn to_toml(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(t, "[scenario]\nname = {}", string(&self.name));
        let _ = writeln!(t, "duration = {}\ndt = {}\nseed = {}", num(self.duration), num(self.dt), self.seed);
        let _ = writeln!(t, "stop_when_done = {}", self.stop_when_done);
        // Keys added after the paper's model are written when they differ
        // from the paper, so the files (and scenario hashes) of scenarios
        // that do not use them stay as they were.
        if self.allow_unreachable {
            t.push_str("allow_unreachable = true\n");
        }
        t.push('\n');
        let w = &self.workspace;
        let _ = writeln!(t, "[workspace]\nmin = {}\nmax = {}\nwalls = {}\n", xyz(w.min), xyz(w.max), w.walls);
        let _ = writeln!(t, "[base_station]\nposition = {}\n", xyz(self.base_station));
        for o in &self.obstacles {
            t.push_str("[[obstacle]]\n");
            prism(&mut t, o);
            t.push('\n');
        }
        for target in &self.targets {
            t.push_str("[[target]]\n");
            prism(&mut t, &target.prism);
            let _ = writeln!(t, "points = [{}, {}]", xy(target.points[0]), xy(target.points[1]));
            if let Some(g) = &target.group {
                let _ = writeln!(t, "group = {}", string(g));
            }
            t.push('\n');
        }
        let s = &self.sensors;
        let _ = writeln!(t, "[sensors]\nd_sens = {}\nd_col = {}", num(s.sensing_distance), num(s.collision_distance));
        let _ = writeln!(t, "d_obj = {}\nbeta = {}", num(s.obstacle_distance), list(s.beta));
        let _ = writeln!(t, "k0 = {}\nk1 = {}\nbody_radius = {}", num(s.k0), num(s.k1), num(s.body_radius));
        let _ = writeln!(t, "fov = {{ range = {}, half_angle = {} }}", num(s.fov.range), num(s.fov.half_angle));
        let advance = match s.advance {
            AdvanceRule::All => "all",
            AdvanceRule::Any => "any",
        };
        let _ = writeln!(t, "advance = \"{advance}\"");
        let limits = [
            ("v_max", s.limits.v_max),
            ("a_max", s.limits.a_max),
            ("omega_max", s.limits.omega_max),
            ("cohesion_radius", s.cohesion_radius),
        ];
        for (key, value) in limits {
            if let Some(v) = value {
                let _ = writeln!(t, "{key} = {}", num(v));
            }
        }
        if s.guidance != GuidanceMode::None {
            let _ = writeln!(t, "guidance = \"{}\"", s.guidance.name());
        }
        let r = &s.roadmap;
        if s.guidance != GuidanceMode::None || *r != RoadmapParams::DEFAULT {
            let _ = writeln!(
                t,
                "roadmap = {{ margin = {}, resolution = {}, update_period = {}, lookahead = {}, stall_time = {}, stall_progress = {} }}",
                num(r.margin),
                num(r.resolution),
                num(r.update_period),
                num(r.lookahead),
                num(r.stall_time),
                num(r.stall_progress)
            );
        }
        t.push('\n');
        for start in &self.sensor_starts {
            let pose = list([start.position.x, start.position.y, start.heading]);
            let _ = writeln!(t, "[[sensor]]\npose = {pose}\nspeed = {}", num(start.speed));
            if let Some(g) = &start.group {
                let _ = writeln!(t, "group = {}", string(g));
            }
            t.push('\n');
        }
        // One router without a group is the paper's `[router]` table.
        let array = self.routers.len() > 1 || self.routers.iter().any(|r| r.group.is_some());
        for r in &self.routers {
            t.push_str(if array { "[[router]]\n" } else { "[router]\n" });
            let _ = writeln!(t, "position = {}\nvelocity = {}", xyz(r.position), xyz(r.velocity));
            let _ =
                writeln!(t, "coverage_radius = {}\ncontroller = \"{}\"", num(r.coverage_radius), r.controller.name());
            if let Some(g) = &r.group {
                let _ = writeln!(t, "group = {}", string(g));
            }
            match (&r.controller, r.controller.gains()) {
                (RouterSpec::Lspi(l), _) => {
                    let _ = writeln!(t, "{}", lspi(l));
                }
                (spec, Some(gains)) => {
                    let pairs: Vec<String> = gains.iter().map(|(key, v)| format!("{key} = {}", num(*v))).collect();
                    let _ = writeln!(t, "{} = {{ {} }}", spec.name(), pairs.join(", "));
                }
                (spec, None) => unreachable!("every router but LSPI has gains: {}", spec.name()),
            }
            t.push('\n');
        }
        if let Some(c) = &self.comms {
            comms(&mut t, c);
        }
        let w = &self.reward;
        let _ = writeln!(t, "[reward]\nzeta = {}\ntau = {}\nweights = {}", num(w.zeta), num(w.tau), list(w.weights));
        let i = &self.integrator;
        let _ = writeln!(t, "\n[integrator]\nmethod = \"{}\"", i.method.name());
        let _ = writeln!(t, "rtol = {}\natol = {}", num(i.rtol), num(i.atol));
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn strings_are_escaped() {
        assert_eq!(string("a \"b\" \\ c\n"), "\"a \\\"b\\\" \\\\ c\\u000A\"");
    }

    #[test]
    fn shipped_scenarios_round_trip() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let s = Scenario::load(&path).unwrap();
            let text = s.to_toml();
            let back = Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_eq!(back, s, "{}", path.display());
            assert_eq!(back.to_toml(), text);
        }
    }
}
