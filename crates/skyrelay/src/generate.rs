//! Random scenarios in the SPEC section 7 format, for training and
//! evaluating routers (`skyrelay generate`).
//!
//! Each scenario draws, from one seeded generator:
//! - a workspace `[-hx, hx] x [-hy, hy] x [0, 1.5]` m, `hx, hy` in
//!   [1.5, 2.5] m, walls on, the base station in a random corner;
//! - a team of sensors (the paper's gains and sizes) started at rest with
//!   random headings in a cluster around a random point, at least 0.25 m
//!   apart;
//! - obstacles: boxes (random size and yaw), circles and convex polygons,
//!   none within 0.3 m of a sensor's start;
//! - targets (boxes, circles, triangles) at least 0.8 m from the team's
//!   start and 0.3 m clear of every obstacle;
//! - the router near the team (within 1 m of its centroid per axis) at an
//!   altitude in [0.8, 1.4] m, with a speed of up to 0.4 m/s per axis;
//! - 60 s at `dt = 0.01` s, the potential router.
//!
//! A draw that the validator rejects (rare: e.g. a target's reference
//! point outside the workspace) is discarded and drawn again, so every file
//! passes `skyrelay check`. The same seed gives the same files.

use crate::geometry::{ConvexPolygon, OrientedBox, Shape};
use crate::scenario::Scenario;
use glam::DVec2;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;
use std::fmt::Write;
use std::ops::RangeInclusive;
use std::path::Path;

/// How many of each thing a generated scenario has.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Counts {
    /// Mobile sensors, at least 1.
    pub sensors: RangeInclusive<usize>,
    /// Obstacles.
    pub obstacles: RangeInclusive<usize>,
    /// Targets.
    pub targets: RangeInclusive<usize>,
}

impl Default for Counts {
    /// 2-5 sensors, 0-6 obstacles, 1-3 targets.
    fn default() -> Self {
        Counts { sensors: 2..=5, obstacles: 0..=6, targets: 1..=3 }
    }
}

/// Why scenarios could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// A count range is empty or asks for no sensor.
    #[error("{0}")]
    BadCounts(String),
    /// Too many draws failed validation (the counts ask for a crowded
    /// workspace).
    #[error("could not place {what} after {tries} tries; ask for fewer sensors, obstacles or targets")]
    Crowded {
        /// What could not be placed.
        what: &'static str,
        /// Draws made.
        tries: usize,
    },
}

const TRIES: usize = 1000;

/// `count` scenarios as `(name, TOML text)`, named `{prefix}-0001`...
pub fn scenarios(
    count: usize,
    seed: u64,
    counts: &Counts,
    prefix: &str,
) -> Result<Vec<(String, String)>, GenerateError> {
    for (what, r) in
        [("--sensors", &counts.sensors), ("--obstacles", &counts.obstacles), ("--targets", &counts.targets)]
    {
        if r.is_empty() {
            return Err(GenerateError::BadCounts(format!("{what} {}..{} is an empty range", r.start(), r.end())));
        }
    }
    if *counts.sensors.start() == 0 {
        return Err(GenerateError::BadCounts("--sensors must start at 1 or more".into()));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let width = count.to_string().len().max(4);
    (1..=count)
        .map(|i| {
            let name = format!("{prefix}-{i:0width$}");
            for _ in 0..TRIES {
                let seed_i = rng.random::<u32>();
                if let Some(text) = draw(&mut rng, counts, &name, seed_i)
                    && Scenario::from_toml(&text, Path::new(&name)).is_ok()
                {
                    return Ok((name, text));
                }
            }
            Err(GenerateError::Crowded { what: "a valid scenario", tries: TRIES })
        })
        .collect()
}

fn uniform(rng: &mut Xoshiro256PlusPlus, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

fn count(rng: &mut Xoshiro256PlusPlus, r: &RangeInclusive<usize>) -> usize {
    *r.start() + rng.random_range(0..=(*r.end() - *r.start()) as u32) as usize
}

/// Rounds to 4 decimals, the precision the files are written with.
fn r4(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

fn point(rng: &mut Xoshiro256PlusPlus, hx: f64, hy: f64, margin: f64) -> DVec2 {
    DVec2::new(r4(uniform(rng, -hx + margin, hx - margin)), r4(uniform(rng, -hy + margin, hy - margin)))
}

/// One footprint with its TOML keys.
struct Footprint {
    shape: Shape,
    toml: String,
}

fn obstacle(rng: &mut Xoshiro256PlusPlus, c: DVec2) -> Footprint {
    match rng.random_range(0..3u32) {
        0 => {
            let size = DVec2::new(r4(uniform(rng, 0.2, 0.6)), r4(uniform(rng, 0.2, 0.6)));
            let yaw = r4(uniform(rng, -PI / 2.0, PI / 2.0));
            Footprint {
                shape: Shape::Box(OrientedBox::new(c, size, yaw)),
                toml: format!(
                    "shape = \"box\"\ncenter = [{}, {}]\nsize = [{}, {}]\nyaw = {yaw}\n",
                    c.x, c.y, size.x, size.y
                ),
            }
        }
        1 => {
            let radius = r4(uniform(rng, 0.1, 0.3));
            Footprint {
                shape: Shape::Circle { center: c, radius },
                toml: format!("shape = \"circle\"\ncenter = [{}, {}]\nradius = {radius}\n", c.x, c.y),
            }
        }
        _ => {
            let n = rng.random_range(3..=6u32) as usize;
            let radius = uniform(rng, 0.15, 0.35);
            polygon(rng, c, radius, n)
        }
    }
}

/// A convex polygon: `n` vertices on a circle at sorted random angles.
fn polygon(rng: &mut Xoshiro256PlusPlus, c: DVec2, radius: f64, n: usize) -> Footprint {
    let offset = uniform(rng, 0.0, 2.0 * PI);
    // Evenly spaced angles, each jittered by under a third of the spacing:
    // distinct, increasing, so the polygon is strictly convex and CCW.
    let gap = 2.0 * PI / n as f64;
    let vertices: Vec<DVec2> = (0..n)
        .map(|k| {
            let a = offset + gap * (k as f64 + uniform(rng, -0.3, 0.3));
            DVec2::new(r4(c.x + radius * a.cos()), r4(c.y + radius * a.sin()))
        })
        .collect();
    let list = vertices.iter().map(|v| format!("[{}, {}]", v.x, v.y)).collect::<Vec<_>>().join(", ");
    let shape = ConvexPolygon::new(vertices).map_or(Shape::Circle { center: c, radius }, Shape::Polygon);
    Footprint { shape, toml: format!("shape = \"polygon\"\nvertices = [{list}]\n") }
}

fn target(rng: &mut Xoshiro256PlusPlus, c: DVec2) -> Footprint {
    match rng.random_range(0..3u32) {
        0 => Footprint {
            shape: Shape::Box(OrientedBox::new(c, DVec2::splat(0.2), 0.0)),
            toml: format!("shape = \"box\"\ncenter = [{}, {}]\nsize = [0.2, 0.2]\n", c.x, c.y),
        },
        1 => Footprint {
            shape: Shape::Circle { center: c, radius: 0.1 },
            toml: format!("shape = \"circle\"\ncenter = [{}, {}]\nradius = 0.1\n", c.x, c.y),
        },
        _ => polygon(rng, c, 0.12, 3),
    }
}

/// `n` things from `draw` (given the generator and those placed so far;
/// `None` rejects a candidate), within [`TRIES`] candidates; `None` if they
/// did not all fit.
fn place<T>(
    rng: &mut Xoshiro256PlusPlus,
    n: usize,
    mut draw: impl FnMut(&mut Xoshiro256PlusPlus, &[T]) -> Option<T>,
) -> Option<Vec<T>> {
    let mut placed = Vec::with_capacity(n);
    for _ in 0..TRIES {
        if placed.len() == n {
            break;
        }
        if let Some(x) = draw(rng, &placed) {
            placed.push(x);
        }
    }
    (placed.len() == n).then_some(placed)
}

/// One draw; `None` when something could not be placed.
fn draw(rng: &mut Xoshiro256PlusPlus, counts: &Counts, name: &str, seed: u32) -> Option<String> {
    let (hx, hy) = (r4(uniform(rng, 1.5, 2.5)), r4(uniform(rng, 1.5, 2.5)));
    let n_sensors = count(rng, &counts.sensors);
    let n_obstacles = count(rng, &counts.obstacles);
    let n_targets = count(rng, &counts.targets);

    let start = point(rng, hx, hy, 0.5);
    let spread = 0.25 + 0.1 * n_sensors as f64;
    let sensors = place(rng, n_sensors, |rng, placed: &[(DVec2, f64)]| {
        let p = start + DVec2::new(uniform(rng, -spread, spread), uniform(rng, -spread, spread));
        let p = DVec2::new(r4(p.x), r4(p.y));
        let inside = p.x.abs() < hx - 0.2 && p.y.abs() < hy - 0.2;
        (inside && placed.iter().all(|(q, _)| q.distance(p) >= 0.25)).then(|| (p, r4(uniform(rng, -PI, PI))))
    })?;
    let obstacles = place(rng, n_obstacles, |rng, placed: &[Footprint]| {
        let at = point(rng, hx, hy, 0.3);
        let o = obstacle(rng, at);
        let clear = sensors.iter().all(|(p, _)| o.shape.proximity(*p).distance >= 0.3);
        (clear && placed.iter().all(|q| !q.shape.overlaps(&o.shape))).then_some(o)
    })?;
    let targets = place(rng, n_targets, |rng, _: &[Footprint]| {
        let c = point(rng, hx, hy, 0.4);
        let t = target(rng, c);
        let far = c.distance(start) >= 0.8;
        let clear = obstacles.iter().all(|o| o.shape.proximity(c).distance >= 0.45);
        (far && clear).then_some(t)
    })?;

    let centroid = sensors.iter().map(|(p, _)| *p).sum::<DVec2>() / n_sensors as f64;
    let router = centroid + DVec2::new(uniform(rng, -1.0, 1.0), uniform(rng, -1.0, 1.0));
    let router = DVec2::new(r4(router.x.clamp(-hx + 0.05, hx - 0.05)), r4(router.y.clamp(-hy + 0.05, hy - 0.05)));
    let altitude = r4(uniform(rng, 0.8, 1.4));
    let (vx, vy) = (r4(uniform(rng, -0.4, 0.4)), r4(uniform(rng, -0.4, 0.4)));
    let (bx, by) = (
        if rng.random::<bool>() { hx - 0.25 } else { -hx + 0.25 },
        if rng.random::<bool>() { hy - 0.25 } else { -hy + 0.25 },
    );

    let mut t = String::new();
    let _ = writeln!(t, "# Generated by `skyrelay generate` (skyrelay {}).\n", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(t, "[scenario]\nname = \"{name}\"\nduration = 60.0\ndt = 0.01\nseed = {seed}\n");
    let _ = writeln!(t, "[workspace]\nmin = [{}, {}, 0.0]\nmax = [{hx}, {hy}, 1.5]\nwalls = true\n", -hx, -hy);
    let _ = writeln!(t, "[base_station]\nposition = [{bx:.4}, {by:.4}, 0.0]\n");
    for o in &obstacles {
        let height = r4(uniform(rng, 0.3, 1.0));
        let _ = writeln!(t, "[[obstacle]]\n{}height = {height}\n", o.toml);
    }
    for tg in &targets {
        let _ = writeln!(t, "[[target]]\n{}height = 0.3\n", tg.toml);
    }
    let _ = writeln!(
        t,
        "[sensors]\nd_sens = 0.5\nd_col = 0.2\nd_obj = 0.3\nbeta = [0.295, 0.125, 0.105]\nk0 = 0.75\nk1 = 0.75\nbody_radius = 0.06\n"
    );
    for (p, heading) in &sensors {
        let _ = writeln!(t, "[[sensor]]\npose = [{}, {}, {heading}]\n", p.x, p.y);
    }
    let _ = writeln!(
        t,
        "[router]\nposition = [{}, {}, {altitude}]\nvelocity = [{vx}, {vy}, 0.0]\ncoverage_radius = 1.0\ncontroller = \"potential\"",
        router.x, router.y
    );
    Some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_scenarios_are_valid_varied_and_reproducible() {
        let counts = Counts { sensors: 1..=6, obstacles: 0..=8, targets: 0..=3 };
        let a = scenarios(30, 5, &counts, "g").unwrap();
        assert_eq!(a, scenarios(30, 5, &counts, "g").unwrap());
        assert_ne!(a, scenarios(30, 6, &counts, "g").unwrap());
        let parsed: Vec<Scenario> = a.iter().map(|(n, t)| Scenario::from_toml(t, Path::new(n)).unwrap()).collect();
        let sizes: std::collections::BTreeSet<usize> = parsed.iter().map(|s| s.sensor_starts.len()).collect();
        assert!(sizes.len() >= 4, "team sizes {sizes:?}");
        assert!(parsed.iter().all(|s| (1..=6).contains(&s.sensor_starts.len()) && s.obstacles.len() <= 8));
        let kinds = |s: &Scenario| s.obstacles.iter().map(|o| std::mem::discriminant(&o.footprint)).collect::<Vec<_>>();
        let all: std::collections::HashSet<_> = parsed.iter().flat_map(kinds).collect();
        assert_eq!(all.len(), 3, "boxes, circles and polygons");
        assert_eq!(a[0].0, "g-0001");
    }

    #[test]
    fn bad_counts_are_refused() {
        let c = Counts { sensors: 0..=2, ..Counts::default() };
        assert!(scenarios(1, 0, &c, "x").is_err());
        #[allow(clippy::reversed_empty_ranges)]
        let c = Counts { targets: 3..=1, ..Counts::default() };
        assert!(scenarios(1, 0, &c, "x").is_err());
    }
}
