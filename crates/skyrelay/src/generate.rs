//! Random scenarios, for training and evaluating routers (`skyrelay
//! generate`), built as typed [`Scenario`]s and written with
//! [`Scenario::to_toml`].
//!
//! Each scenario draws, from one seeded generator:
//! - a workspace `[-hx, hx] x [-hy, hy] x [0, 1.5]` m, `hx, hy` in
//!   [1.5, 2.5] m, walls on, the base station in a random corner;
//! - a team of sensors (the paper's gains and sizes) started at rest with
//!   random headings in a cluster around a random point, at least 0.25 m
//!   apart (a square `0.25 + 0.1 n` m either side for `n` up to 12, then
//!   growing as `sqrt(n)`, at the density of a team of 12);
//! - obstacles: boxes (random size and yaw), circles and convex polygons,
//!   none within 0.3 m of a sensor's start;
//! - targets (boxes, circles, triangles) at least 0.8 m from the team's
//!   start and 0.3 m clear of every obstacle;
//! - the router near the team (within 1 m of its centroid per axis) at an
//!   altitude in [0.8, 1.4] m, with a speed of up to 0.4 m/s per axis (a
//!   team of 422 or more, more than its loop holds at the paper's gains,
//!   gets a smaller `eta_r`);
//! - 60 s at `dt = 0.01` s, the potential router.
//!
//! A draw that the validator rejects (rare: e.g. a target's reference
//! point outside the workspace) is discarded and drawn again, so every file
//! passes `skyrelay check`. The same seed gives the same files.

use crate::environment::{Prism, Target, Workspace};
use crate::geometry::{ConvexPolygon, OrientedBox, Shape};
use crate::router::potential::PotentialGains;
use crate::router::registry::RouterSpec;
use crate::scenario::{RouterParams, Scenario, SensorStart};
use glam::{DVec2, DVec3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;
use std::ops::RangeInclusive;

/// How many of each thing a generated scenario has, and the ranges its
/// sizes are drawn from.
#[derive(Debug, Clone, PartialEq)]
pub struct Counts {
    /// Mobile sensors, at least 1.
    pub sensors: RangeInclusive<usize>,
    /// Obstacles.
    pub obstacles: RangeInclusive<usize>,
    /// Targets.
    pub targets: RangeInclusive<usize>,
    /// Ranges of sizes and limits.
    pub knobs: Knobs,
    /// How obstacles are laid out.
    pub layout: Layout,
    /// Several routers, groups and a `[comms]` table; `None`: the paper's
    /// model (and the files of earlier versions, seed for seed).
    pub network: Option<NetworkKnobs>,
}

/// `generate --routers A..B --groups A..B --comms disk|los|path_loss`.
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkKnobs {
    /// Routers per scenario (1 to 16).
    pub routers: RangeInclusive<usize>,
    /// Sensor groups per scenario (1: no groups), at most the team size.
    pub groups: RangeInclusive<usize>,
    /// The `[comms]` table.
    pub comms: CommsKind,
}

/// The `[comms]` table a generated network gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommsKind {
    /// The paper's disk model, as a `[comms]` table of defaults.
    Disk,
    /// Line of sight on, and the base reached by range: half the
    /// workspace's diagonal, as the routers reach each other.
    Los,
    /// The path-loss model, with a -20 dBm transmitter (links up to about
    /// 6.8 m in the open, 3 m through one obstacle).
    PathLoss,
}

impl std::str::FromStr for CommsKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "disk" => Ok(CommsKind::Disk),
            "los" => Ok(CommsKind::Los),
            "path_loss" => Ok(CommsKind::PathLoss),
            other => Err(format!("unknown comms {other:?}, expected \"disk\", \"los\" or \"path_loss\"")),
        }
    }
}

impl Default for Counts {
    /// 2-5 sensors, 0-6 obstacles, 1-3 targets, the default [`Knobs`], random
    /// obstacles.
    fn default() -> Self {
        Counts {
            sensors: 2..=5,
            obstacles: 0..=6,
            targets: 1..=3,
            knobs: Knobs::default(),
            layout: Layout::Random,
            network: None,
        }
    }
}

/// How a generated scenario's obstacles are laid out (`generate --layout`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layout {
    /// Obstacles anywhere, targets anywhere (the generator's original).
    #[default]
    Random,
    /// A trap of the paper's field between the team and its targets: a
    /// U-shaped pocket facing the team, a wall with one narrow passage off
    /// the line to the target, or a corridor ending in a cul-de-sac; then
    /// `obstacles` random obstacles around (see [`draw_trap`]).
    Traps,
}

impl std::str::FromStr for Layout {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "random" => Ok(Layout::Random),
            "traps" => Ok(Layout::Traps),
            other => Err(format!("unknown layout {other:?}, expected \"random\" or \"traps\"")),
        }
    }
}

/// Ranges of a generated scenario's sizes, each drawn uniformly (to 4
/// decimals). A knob left at `None` keeps what the generator has always
/// done, so files generated without knobs stay the same: `workspace`
/// replaces the bounds of the side lengths it always draws; the others,
/// when set, are drawn after everything else, in the order of the fields.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Knobs {
    /// The router's coverage radius `delta_r` (m); default 1.0. At least
    /// twice `d_col` (0.4 m), eq. (10).
    pub coverage_radius: Option<RangeInclusive<f64>>,
    /// Duration (s); default 60.
    pub duration: Option<RangeInclusive<f64>>,
    /// The workspace's side lengths in x and y (m), each drawn; default
    /// 3 to 5 m. At least 2 m.
    pub workspace: Option<RangeInclusive<f64>>,
    /// `d_sens` (m), the sensing distance of eq. (7); default 0.5.
    pub sensing_distance: Option<RangeInclusive<f64>>,
    /// The sensors' speed limit `v_max` (m/s); default none.
    pub v_max: Option<RangeInclusive<f64>>,
}

impl Knobs {
    /// Each knob's name (as `generate --NAME` and `[sweep.generate]` key),
    /// range and smallest allowed value.
    fn ranges(&self) -> [(&'static str, &Option<RangeInclusive<f64>>, f64); 5] {
        [
            ("coverage-radius", &self.coverage_radius, 0.4),
            ("duration", &self.duration, 0.01),
            ("workspace", &self.workspace, 2.0),
            ("sensing-distance", &self.sensing_distance, 1e-3),
            ("v-max", &self.v_max, 1e-3),
        ]
    }
}

/// Why scenarios could not be generated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GenerateError {
    /// A count range is empty or asks for no sensor.
    #[error("{0}")]
    BadCounts(String),
    /// Too many draws failed validation (the counts ask for a crowded
    /// workspace).
    #[error(
        "could not place {what} after {tries} tries (the last draw failed at {last}); ask for fewer sensors, \
         obstacles or targets, or a larger --workspace"
    )]
    Crowded {
        /// What could not be placed.
        what: &'static str,
        /// Draws made.
        tries: usize,
        /// Where the last draw failed: placing its sensors, obstacles or
        /// targets, validation, or reachability.
        last: &'static str,
    },
}

const TRIES: usize = 1000;
/// Candidates [`place`] may draw per thing it places: [`TRIES`] cannot
/// place a thousand sensors even if every candidate fitted, and a team's
/// cluster may reach beyond the workspace (a candidate outside it is drawn
/// again).
const CANDIDATES_PER_ITEM: usize = 50;

/// The most scenarios one call makes (each is written as it is drawn, so
/// this bounds time, not memory).
pub const MAX_COUNT: usize = 1_000_000;
/// The most sensors a generated scenario may ask for. The team is drawn
/// 0.25 m apart in a square cluster within the workspace, a team larger
/// than 12 at the density of a team of 12 (about 0.7 m^2 a sensor): the
/// default workspace (3-5 m) holds about 150, a thousand need
/// `--workspace 12` or more.
pub const MAX_SENSORS: usize = 1_000;
/// The most obstacles.
pub const MAX_OBSTACLES: usize = 1_000;
/// The most targets.
pub const MAX_TARGETS: usize = 100;

/// Teams larger than this get actuator limits ([`LARGE_TEAM_LIMITS`])
/// unless the knobs set `v_max`: without them the paper's gains fling a
/// team of 20 sensors to 1e24 m (docs/model.md §10).
pub const LARGE_TEAM: usize = crate::scenario::LARGE_TEAM;

/// The limits of a large generated team: 0.3 m/s, 0.5 m/s^2, 2 rad/s.
pub const LARGE_TEAM_LIMITS: crate::sensor::ActuatorLimits =
    crate::sensor::ActuatorLimits { v_max: Some(0.3), a_max: Some(0.5), omega_max: Some(2.0) };

/// Checks the counts before anything is drawn.
fn check(count: usize, counts: &Counts) -> Result<(), GenerateError> {
    if count > MAX_COUNT {
        return Err(GenerateError::BadCounts(format!("--count {count} is more than {MAX_COUNT}")));
    }
    let ranges = [
        ("--sensors", &counts.sensors, MAX_SENSORS),
        ("--obstacles", &counts.obstacles, MAX_OBSTACLES),
        ("--targets", &counts.targets, MAX_TARGETS),
    ];
    for (what, r, max) in ranges {
        if r.is_empty() {
            return Err(GenerateError::BadCounts(format!("{what} {}..{} is an empty range", r.start(), r.end())));
        }
        if *r.end() > max {
            return Err(GenerateError::BadCounts(format!(
                "{what} {}..{} asks for more than {max}, the most a generated workspace holds",
                r.start(),
                r.end()
            )));
        }
    }
    if let Some(n) = &counts.network {
        let checks = [("--routers", &n.routers, crate::scenario::MAX_ROUTERS), ("--groups", &n.groups, MAX_SENSORS)];
        for (what, r, max) in checks {
            if r.is_empty() || *r.start() == 0 || *r.end() > max {
                return Err(GenerateError::BadCounts(format!(
                    "{what} {}..{}, expected a range within 1..{max}",
                    r.start(),
                    r.end()
                )));
            }
        }
    }
    if counts.layout == Layout::Traps && counts.knobs.workspace.is_some() {
        return Err(GenerateError::BadCounts(
            "--workspace does not apply to --layout traps, which draws its own (4-5 m square)".into(),
        ));
    }
    if *counts.sensors.start() == 0 {
        return Err(GenerateError::BadCounts("--sensors must start at 1 or more".into()));
    }
    for (name, range, min) in counts.knobs.ranges() {
        let Some(r) = range else { continue };
        let (a, b) = (*r.start(), *r.end());
        if !(a.is_finite() && b.is_finite() && a <= b) {
            return Err(GenerateError::BadCounts(format!("--{name} {a}..{b} is not a range, expected A <= B")));
        }
        if a < min || b > 1e4 {
            return Err(GenerateError::BadCounts(format!("--{name} {a}..{b} must lie in [{min}, 10000]")));
        }
    }
    Ok(())
}

/// `count` validated scenarios, named `{prefix}-0001`..., drawn one at a
/// time as the iterator is advanced (so a caller can write each before
/// the next is drawn).
pub fn each(
    count: usize,
    seed: u64,
    counts: &Counts,
    prefix: &str,
) -> Result<impl Iterator<Item = Result<Scenario, GenerateError>>, GenerateError> {
    check(count, counts)?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let width = count.to_string().len().max(4);
    let (counts, prefix) = (counts.clone(), prefix.to_string());
    Ok((1..=count).map(move |i| {
        let name = format!("{prefix}-{i:0width$}");
        let mut last = "nothing";
        for _ in 0..TRIES {
            let seed_i = rng.random::<u32>();
            let drawn = match counts.layout {
                Layout::Random => draw(&mut rng, &counts, &name, seed_i),
                Layout::Traps => draw_trap(&mut rng, &counts, &name, seed_i),
            };
            // The network is drawn from a generator of its own, so that the
            // rest of the scenario is the one without it.
            let drawn = match &counts.network {
                Some(knobs) => drawn.map(|s| with_network(s, knobs, seed_i)),
                None => drawn,
            };
            // Never a target some sensor may be unable to reach.
            let valid = drawn.and_then(|s| s.validate().map_err(|_| "validation")).and_then(|s| {
                let reachable = crate::guidance::reachability(&s).is_empty();
                if reachable { Ok(s) } else { Err("reachability (a target some sensor cannot reach)") }
            });
            match valid {
                Ok(valid) => return Ok(valid),
                Err(why) => last = why,
            }
        }
        Err(GenerateError::Crowded { what: "a valid scenario", tries: TRIES, last })
    }))
}

/// `s` with the routers, groups and `[comms]` table of `knobs`, drawn
/// with a generator seeded from the scenario's own seed: routers 2.. near
/// the team at router 1's altitude, radius and controller; groups `g1`,
/// `g2`, ... dealt to sensors and targets in turn, each group with a router
/// when there are enough (router `k` serves group `k mod G`).
fn with_network(mut s: Scenario, knobs: &NetworkKnobs, seed: u32) -> Scenario {
    use crate::network::{BaseLink, CommsParams, LinkModel, PathLoss};
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(u64::from(seed) ^ 0x6e65_7477_6f72_6b00);
    let k = count(&mut rng, &knobs.routers).clamp(1, crate::scenario::MAX_ROUTERS);
    let groups = count(&mut rng, &knobs.groups).clamp(1, s.sensor_starts.len());
    let first = s.router().clone();
    let (lo, hi) = (s.workspace.min.truncate() + 0.05, s.workspace.max.truncate() - 0.05);
    let (centroid, _) = crate::agent::team_mean(&crate::world::World::new(&s).sensors);
    for _ in 1..k {
        let offset = DVec2::new(uniform(&mut rng, -1.0, 1.0), uniform(&mut rng, -1.0, 1.0));
        let p = (centroid + offset).clamp(lo, hi);
        let position = DVec2::new(r4(p.x), r4(p.y)).extend(first.position.z);
        s.routers.push(RouterParams { position, velocity: DVec3::ZERO, ..first.clone() });
    }
    if groups > 1 {
        let name = |g: usize| format!("g{}", g + 1);
        for (i, start) in s.sensor_starts.iter_mut().enumerate() {
            start.group = Some(name(i % groups));
        }
        for (j, t) in s.targets.iter_mut().enumerate() {
            t.group = Some(name(j % groups));
        }
        if k >= groups {
            for (r, router) in s.routers.iter_mut().enumerate() {
                router.group = Some(name(r % groups));
            }
        }
    }
    let reach = r4(((s.workspace.max - s.workspace.min).truncate().length() / 2.0).max(1.0));
    s.comms = Some(match knobs.comms {
        CommsKind::Disk => CommsParams::DEFAULT,
        CommsKind::Los => CommsParams {
            line_of_sight: true,
            router_range: reach,
            base_link: BaseLink::Range(reach),
            ..CommsParams::DEFAULT
        },
        CommsKind::PathLoss => CommsParams {
            model: LinkModel::PathLoss(PathLoss { tx_power_dbm: -20.0, ..PathLoss::DEFAULT }),
            ..CommsParams::DEFAULT
        },
    });
    s
}

/// `count` validated scenarios, named `{prefix}-0001`... (see [`each`]).
pub fn scenarios(count: usize, seed: u64, counts: &Counts, prefix: &str) -> Result<Vec<Scenario>, GenerateError> {
    each(count, seed, counts, prefix)?.collect()
}

/// The text of a generated scenario's file: a comment saying where it
/// came from, then [`Scenario::to_toml`].
pub fn file_text(scenario: &Scenario) -> String {
    format!("# Generated by `skyrelay generate` (skyrelay {}).\n\n{}", env!("CARGO_PKG_VERSION"), scenario.to_toml())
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

/// One footprint: `shape` for placing it, `file` for the scenario (`None`
/// when the drawn polygon is not strictly convex; the draw is then
/// rejected, after every value has been drawn as usual).
struct Footprint {
    shape: Shape,
    file: Option<Shape>,
}

impl Footprint {
    fn of(shape: Shape) -> Self {
        Footprint { file: Some(shape.clone()), shape }
    }
}

fn obstacle(rng: &mut Xoshiro256PlusPlus, c: DVec2) -> Footprint {
    match rng.random_range(0..3u32) {
        0 => {
            let size = DVec2::new(r4(uniform(rng, 0.2, 0.6)), r4(uniform(rng, 0.2, 0.6)));
            let yaw = r4(uniform(rng, -PI / 2.0, PI / 2.0));
            Footprint::of(Shape::Box(OrientedBox::new(c, size, yaw)))
        }
        1 => {
            let radius = r4(uniform(rng, 0.1, 0.3));
            Footprint::of(Shape::Circle { center: c, radius })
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
    // distinct, increasing, so the polygon is strictly convex and CCW
    // (up to the rounding of its vertices, which the check below catches).
    let gap = 2.0 * PI / n as f64;
    let vertices: Vec<DVec2> = (0..n)
        .map(|k| {
            let a = offset + gap * (k as f64 + uniform(rng, -0.3, 0.3));
            DVec2::new(r4(c.x + radius * a.cos()), r4(c.y + radius * a.sin()))
        })
        .collect();
    match ConvexPolygon::new(vertices) {
        Ok(p) => Footprint::of(Shape::Polygon(p)),
        Err(_) => Footprint { shape: Shape::Circle { center: c, radius }, file: None },
    }
}

fn target(rng: &mut Xoshiro256PlusPlus, c: DVec2) -> Footprint {
    match rng.random_range(0..3u32) {
        0 => Footprint::of(Shape::Box(OrientedBox::new(c, DVec2::splat(0.2), 0.0))),
        1 => Footprint::of(Shape::Circle { center: c, radius: 0.1 }),
        _ => polygon(rng, c, 0.12, 3),
    }
}

/// `n` things from `draw` (given the generator and those placed so far;
/// `None` rejects a candidate), within [`TRIES`] candidates or
/// [`CANDIDATES_PER_ITEM`] per thing, whichever is more; `None` if they did
/// not all fit. Candidates beyond the `n`-th success are never drawn, so
/// more tries change only draws that would otherwise have failed.
fn place<T>(
    rng: &mut Xoshiro256PlusPlus,
    n: usize,
    mut draw: impl FnMut(&mut Xoshiro256PlusPlus, &[T]) -> Option<T>,
) -> Option<Vec<T>> {
    let mut placed = Vec::with_capacity(n);
    for _ in 0..TRIES.max(CANDIDATES_PER_ITEM * n) {
        if placed.len() == n {
            break;
        }
        if let Some(x) = draw(rng, &placed) {
            placed.push(x);
        }
    }
    (placed.len() == n).then_some(placed)
}

/// Half the side (m) of the square a team of `n` is drawn in, about its
/// centre: `0.25 + 0.1 n` up to [`LARGE_TEAM`] sensors (as it has always
/// been, so those files are unchanged), then growing as `sqrt(n)` from
/// there, so that a large team keeps the density of a team of
/// [`LARGE_TEAM`] (about 0.7 m^2 a sensor) instead of spreading over the
/// whole workspace: 1.45 m at 12 sensors, 4.2 m at 100, 13.2 m at 1,000.
fn cluster_spread(n: usize) -> f64 {
    let linear = |n: usize| 0.25 + 0.1 * n as f64;
    if n <= LARGE_TEAM { linear(n) } else { linear(LARGE_TEAM) * (n as f64 / LARGE_TEAM as f64).sqrt() }
}

/// One draw; the error names what could not be placed.
fn draw(rng: &mut Xoshiro256PlusPlus, counts: &Counts, name: &str, seed: u32) -> Result<Scenario, &'static str> {
    let (lo, hi) = counts.knobs.workspace.as_ref().map_or((1.5, 2.5), |r| (r.start() / 2.0, r.end() / 2.0));
    let (hx, hy) = (r4(uniform(rng, lo, hi)), r4(uniform(rng, lo, hi)));
    let n_sensors = count(rng, &counts.sensors);
    let n_obstacles = count(rng, &counts.obstacles);
    let n_targets = count(rng, &counts.targets);

    let start = point(rng, hx, hy, 0.5);
    let spread = cluster_spread(n_sensors);
    let sensors = place(rng, n_sensors, |rng, placed: &[(DVec2, f64)]| {
        let p = start + DVec2::new(uniform(rng, -spread, spread), uniform(rng, -spread, spread));
        let p = DVec2::new(r4(p.x), r4(p.y));
        let inside = p.x.abs() < hx - 0.2 && p.y.abs() < hy - 0.2;
        (inside && placed.iter().all(|(q, _)| q.distance(p) >= 0.25)).then(|| (p, r4(uniform(rng, -PI, PI))))
    })
    .ok_or("its sensors (0.25 m apart, inside the workspace)")?;
    let obstacles = place(rng, n_obstacles, |rng, placed: &[Footprint]| {
        let at = point(rng, hx, hy, 0.3);
        let o = obstacle(rng, at);
        let clear = sensors.iter().all(|(p, _)| o.shape.proximity(*p).distance >= 0.3);
        (clear && placed.iter().all(|q| !q.shape.overlaps(&o.shape))).then_some(o)
    })
    .ok_or("its obstacles (0.3 m clear of the sensors, not overlapping)")?;
    let targets = place(rng, n_targets, |rng, _: &[Footprint]| {
        let c = point(rng, hx, hy, 0.4);
        let t = target(rng, c);
        let far = c.distance(start) >= 0.8;
        let clear = obstacles.iter().all(|o| o.shape.proximity(c).distance >= 0.45);
        (far && clear).then_some(t)
    })
    .ok_or("its targets (0.8 m from the team, clear of the obstacles)")?;

    let centroid = sensors.iter().map(|(p, _)| *p).sum::<DVec2>() / n_sensors as f64;
    let router = centroid + DVec2::new(uniform(rng, -1.0, 1.0), uniform(rng, -1.0, 1.0));
    let router = DVec2::new(r4(router.x.clamp(-hx + 0.05, hx - 0.05)), r4(router.y.clamp(-hy + 0.05, hy - 0.05)));
    let altitude = r4(uniform(rng, 0.8, 1.4));
    let (vx, vy) = (r4(uniform(rng, -0.4, 0.4)), r4(uniform(rng, -0.4, 0.4)));
    let (bx, by) = (
        if rng.random::<bool>() { hx - 0.25 } else { -hx + 0.25 },
        if rng.random::<bool>() { hy - 0.25 } else { -hy + 0.25 },
    );
    // Drawn last, after everything else, as the files have always had it.
    let heights: Vec<f64> = obstacles.iter().map(|_| r4(uniform(rng, 0.3, 1.0))).collect();
    let workspace = Workspace { min: DVec3::new(-hx, -hy, 0.0), max: DVec3::new(hx, hy, 1.5), walls: true };
    let starts =
        sensors.iter().map(|(p, heading)| SensorStart { position: *p, heading: *heading, speed: 0.0, group: None });
    let router = RouterParams {
        position: router.extend(altitude),
        velocity: DVec3::new(vx, vy, 0.0),
        coverage_radius: 1.0,
        controller: RouterSpec::Potential(PotentialGains::PAPER),
        group: None,
    };
    let mut s = Scenario::new(name, workspace, starts.collect(), router);
    apply_knobs(rng, &counts.knobs, &mut s);
    s.seed = u64::from(seed);
    s.base_station = DVec3::new(r4(bx), r4(by), 0.0);
    for (o, height) in obstacles.iter().zip(heights) {
        s.obstacles.push(Prism { footprint: o.file_shape()?, height });
    }
    for t in &targets {
        s.targets.push(Target::new(Prism { footprint: t.file_shape()?, height: 0.3 }));
    }
    Ok(s)
}

/// Draws the knobs other than `workspace` (in the order of [`Knobs`]'s
/// fields, after everything else, as the files have always had it) and
/// sets them on `s`; a team larger than [`LARGE_TEAM`] gets
/// [`LARGE_TEAM_LIMITS`] (with the `v_max` knob's limit when drawn), and
/// one of 422 or more a potential router with a smaller `eta_r`.
fn apply_knobs(rng: &mut Xoshiro256PlusPlus, k: &Knobs, s: &mut Scenario) {
    let mut knob = |r: &Option<RangeInclusive<f64>>| r.as_ref().map(|r| r4(uniform(rng, *r.start(), *r.end())));
    let (coverage_radius, duration, sensing_distance, v_max) =
        (knob(&k.coverage_radius), knob(&k.duration), knob(&k.sensing_distance), knob(&k.v_max));
    if let Some(r) = coverage_radius {
        s.router_mut().coverage_radius = r;
    }
    if let Some(d) = duration {
        s.duration = d.max(s.dt);
    }
    if let Some(d) = sensing_distance {
        s.sensors.sensing_distance = d;
    }
    s.sensors.limits.v_max = v_max;
    if s.sensor_starts.len() > LARGE_TEAM {
        let l = LARGE_TEAM_LIMITS;
        s.sensors.limits =
            crate::sensor::ActuatorLimits { v_max: v_max.or(l.v_max), a_max: l.a_max, omega_max: l.omega_max };
    }
    // A team the potential router's loop cannot hold at the paper's gains
    // (docs/model.md, "The router too") gets half the eta_r that would
    // hold it, as `skyrelay check` advises; smaller teams keep the paper's.
    let (n, dt) = (s.sensor_starts.len(), s.dt);
    if let RouterSpec::Potential(gains) = &mut s.router_mut().controller
        && n as f64 >= gains.loop_bound(dt)
    {
        gains.eta = r4(0.5 * gains.eta_holding(n, dt));
    }
}

/// A box obstacle of a trap, at `c` with `size` (m), turned by `turn`
/// quarter turns about the origin.
fn trap_box(c: DVec2, size: DVec2, turn: u32) -> Shape {
    let (mut c, mut size) = (c, size);
    for _ in 0..turn {
        c = c.perp();
        size = DVec2::new(size.y, size.x);
    }
    Shape::Box(OrientedBox::new(DVec2::new(r4(c.x), r4(c.y)), DVec2::new(r4(size.x), r4(size.y)), 0.0))
}

/// One trap layout (docs/guidance.md, "Trap layouts"): a square workspace
/// of half-side 2-2.5 m, the team near one side and the targets near the
/// opposite one, a trap between (kind, size and place drawn), the whole
/// turned by a random multiple of 90 degrees; then `counts.obstacles`
/// random obstacles placed clear of the trap, the team and the targets;
/// 120 s, and the knobs but `workspace` as in [`each`].
/// The caller keeps only draws whose targets are proven reachable.
pub fn draw_trap(
    rng: &mut Xoshiro256PlusPlus,
    counts: &Counts,
    name: &str,
    seed: u32,
) -> Result<Scenario, &'static str> {
    let h = r4(uniform(rng, 2.0, 2.5));
    let turn = rng.random_range(0..4u32);
    let rotate = |p: DVec2| (0..turn).fold(p, |q, _| q.perp());
    let n_sensors = count(rng, &counts.sensors);
    let n_obstacles = count(rng, &counts.obstacles);
    let n_targets = count(rng, &counts.targets).max(1);
    let team_y = uniform(rng, -0.5 * h, 0.5 * h);
    let team = DVec2::new(-h + 0.6, team_y);
    let thick = 0.2;
    let mut walls: Vec<(DVec2, DVec2)> = Vec::new();
    match rng.random_range(0..3u32) {
        0 => {
            // A U pocket opening toward the team: back wall and two arms.
            let (depth, half) = (uniform(rng, 0.8, 1.4), uniform(rng, 0.6, 1.0));
            let (back, y) = (uniform(rng, -0.2, 0.6), team_y.clamp(-h + half + 0.7, h - half - 0.7));
            walls.push((DVec2::new(back, y), DVec2::new(thick, 2.0 * half + thick)));
            for side in [-1.0, 1.0] {
                walls.push((DVec2::new(back - depth / 2.0, y + side * half), DVec2::new(depth, thick)));
            }
        }
        1 => {
            // A wall across the workspace with one passage off the line.
            let (x, gap) = (uniform(rng, -0.3, 0.3), uniform(rng, 0.6, 0.8));
            let centre = if team_y > 0.0 { uniform(rng, -h + 0.6, -0.2) } else { uniform(rng, 0.2, h - 0.6) };
            let (lo, hi) = (centre - gap / 2.0, centre + gap / 2.0);
            walls.push((DVec2::new(x, (-h + lo) / 2.0), DVec2::new(thick, lo + h)));
            walls.push((DVec2::new(x, (hi + h) / 2.0), DVec2::new(thick, h - hi)));
        }
        _ => {
            // A corridor toward the targets closed at its far end; a screen
            // beyond it so that the way round is longer.
            let (length, half) = (uniform(rng, 1.6, 2.6), uniform(rng, 0.35, 0.5));
            let (start, y) = (-h + 1.3, team_y.clamp(-h + half + 0.8, h - half - 0.8));
            for side in [-1.0, 1.0] {
                walls.push((DVec2::new(start + length / 2.0, y + side * half), DVec2::new(length, thick)));
            }
            walls.push((DVec2::new(start + length, y), DVec2::new(thick, 2.0 * half + thick)));
        }
    }
    let trap: Vec<Shape> = walls.iter().map(|(c, size)| trap_box(*c, *size, turn)).collect();
    let spread = cluster_spread(n_sensors);
    let sensors = place(rng, n_sensors, |rng, placed: &[(DVec2, f64)]| {
        let local = team + DVec2::new(uniform(rng, -0.3, 0.3), uniform(rng, -spread, spread));
        let p = rotate(local);
        let p = DVec2::new(r4(p.x), r4(p.y));
        let inside = p.x.abs() < h - 0.2 && p.y.abs() < h - 0.2;
        let clear = trap.iter().all(|o| o.proximity(p).distance >= 0.3);
        (inside && clear && placed.iter().all(|(q, _)| q.distance(p) >= 0.25)).then(|| (p, r4(uniform(rng, -PI, PI))))
    })
    .ok_or("its sensors (0.25 m apart, clear of the trap)")?;
    let targets = place(rng, n_targets, |rng, placed: &[Footprint]| {
        let local = DVec2::new(h - uniform(rng, 0.4, 0.7), uniform(rng, -h + 0.4, h - 0.4));
        let c = rotate(local);
        let t = target(rng, DVec2::new(r4(c.x), r4(c.y)));
        let clear = trap.iter().all(|o| o.proximity(c).distance >= 0.45);
        (clear && placed.iter().all(|q| !q.shape.overlaps(&t.shape))).then_some(t)
    })
    .ok_or("its targets")?;
    let extra = place(rng, n_obstacles, |rng, placed: &[Footprint]| {
        let at = point(rng, h, h, 0.3);
        let o = obstacle(rng, at);
        let clear = sensors.iter().all(|(p, _)| o.shape.proximity(*p).distance >= 0.3)
            && targets.iter().all(|t| o.shape.proximity(t.shape_centre()).distance >= 0.45)
            && trap.iter().all(|w| w.proximity(at).distance >= 0.9);
        (clear && placed.iter().all(|q| !q.shape.overlaps(&o.shape))).then_some(o)
    })
    .ok_or("its obstacles (clear of the team, the targets and the trap)")?;
    let centroid = sensors.iter().map(|(p, _)| *p).sum::<DVec2>() / n_sensors as f64;
    let workspace = Workspace { min: DVec3::new(-h, -h, 0.0), max: DVec3::new(h, h, 1.5), walls: true };
    let starts =
        sensors.iter().map(|(p, heading)| SensorStart { position: *p, heading: *heading, speed: 0.0, group: None });
    let router = RouterParams {
        position: DVec3::new(r4(centroid.x), r4(centroid.y), 1.0),
        velocity: DVec3::ZERO,
        coverage_radius: 1.0,
        controller: RouterSpec::Potential(PotentialGains::PAPER),
        group: None,
    };
    let mut s = Scenario::new(name, workspace, starts.collect(), router);
    s.duration = 120.0;
    let heights: Vec<f64> = extra.iter().map(|_| r4(uniform(rng, 0.3, 1.0))).collect();
    apply_knobs(rng, &counts.knobs, &mut s);
    s.seed = u64::from(seed);
    let corner = rotate(DVec2::new(-h + 0.25, h - 0.25));
    s.base_station = DVec3::new(r4(corner.x), r4(corner.y), 0.0);
    for w in trap {
        s.obstacles.push(Prism { footprint: w, height: 0.6 });
    }
    for (o, height) in extra.iter().zip(heights) {
        s.obstacles.push(Prism { footprint: o.file_shape()?, height });
    }
    for t in &targets {
        s.targets.push(Target::new(Prism { footprint: t.file_shape()?, height: 0.3 }));
    }
    Ok(s)
}

impl Footprint {
    /// The shape as the scenario file writes it; the error names why a
    /// draw fails without one.
    fn file_shape(&self) -> Result<Shape, &'static str> {
        self.file.clone().ok_or("a shape the scenario file cannot hold")
    }

    /// A point inside the footprint (its reference points' midpoint).
    fn shape_centre(&self) -> DVec2 {
        let [a, b] = Target::default_points(&self.shape);
        0.5 * (a + b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_scenarios_are_valid_varied_and_reproducible() {
        let counts = Counts { sensors: 1..=6, obstacles: 0..=8, targets: 0..=3, ..Counts::default() };
        let a = scenarios(30, 5, &counts, "g").unwrap();
        assert_eq!(a, scenarios(30, 5, &counts, "g").unwrap());
        assert_ne!(a, scenarios(30, 6, &counts, "g").unwrap());
        let parsed: Vec<Scenario> =
            a.iter().map(|s| Scenario::from_toml(&file_text(s), std::path::Path::new(&s.name)).unwrap()).collect();
        assert_eq!(parsed, a, "the files read back to the scenarios");
        let sizes: std::collections::BTreeSet<usize> = parsed.iter().map(|s| s.sensor_starts.len()).collect();
        assert!(sizes.len() >= 4, "team sizes {sizes:?}");
        assert!(parsed.iter().all(|s| (1..=6).contains(&s.sensor_starts.len()) && s.obstacles.len() <= 8));
        let kinds = |s: &Scenario| s.obstacles.iter().map(|o| std::mem::discriminant(&o.footprint)).collect::<Vec<_>>();
        let all: std::collections::HashSet<_> = parsed.iter().flat_map(kinds).collect();
        assert_eq!(all.len(), 3, "boxes, circles and polygons");
        assert_eq!(a[0].name, "g-0001");
    }

    #[test]
    fn knobs_draw_within_their_ranges_and_leave_the_rest() {
        let knobs = Knobs {
            coverage_radius: Some(0.8..=1.2),
            duration: Some(20.0..=30.0),
            workspace: Some(6.0..=8.0),
            sensing_distance: Some(0.3..=0.3),
            v_max: Some(0.2..=0.4),
        };
        let plain = scenarios(20, 9, &Counts::default(), "g").unwrap();
        let tuned = scenarios(20, 9, &Counts { knobs, ..Counts::default() }, "g").unwrap();
        for (p, s) in plain.iter().zip(&tuned) {
            assert!((0.8..=1.2).contains(&s.router().coverage_radius) && (20.0..=30.0).contains(&s.duration));
            let side = s.workspace.max - s.workspace.min;
            assert!((6.0..=8.0).contains(&side.x) && (6.0..=8.0).contains(&side.y), "{side}");
            assert_eq!(s.sensors.sensing_distance, 0.3);
            assert!(s.sensors.limits.v_max.is_some_and(|v| (0.2..=0.4).contains(&v)));
            // Without knobs: the generator's old values.
            assert_eq!((p.router().coverage_radius, p.duration, p.sensors.limits.v_max), (1.0, 60.0, None));
        }
        let bad = Counts { knobs: Knobs { coverage_radius: Some(0.1..=1.0), ..Knobs::default() }, ..Counts::default() };
        assert!(
            scenarios(1, 0, &bad, "x").unwrap_err().to_string().contains("--coverage-radius 0.1..1 must lie in [0.4")
        );
    }

    #[test]
    fn large_teams_get_actuator_limits() {
        let big = Counts { sensors: 13..=20, ..Counts::default() };
        for s in scenarios(3, 4, &big, "g").unwrap() {
            assert_eq!(s.sensors.limits, LARGE_TEAM_LIMITS);
            assert!(
                s.start_warnings()
                    .iter()
                    .all(|w| !matches!(w, crate::scenario::StartWarning::LargeTeamWithoutLimits { .. }))
            );
        }
        let knob = Counts { knobs: Knobs { v_max: Some(0.1..=0.1), ..Knobs::default() }, ..big };
        assert!(scenarios(2, 4, &knob, "g").unwrap().iter().all(|s| s.sensors.limits.v_max == Some(0.1)));
        let small = Counts { sensors: 12..=12, ..Counts::default() };
        assert!(scenarios(2, 4, &small, "g").unwrap().iter().all(|s| s.sensors.limits.v_max.is_none()));
    }

    #[test]
    fn trap_layouts_are_valid_reachable_and_take_the_knobs() {
        let knobs = Knobs { coverage_radius: Some(1.5..=1.5), ..Knobs::default() };
        let counts = Counts { layout: Layout::Traps, obstacles: 0..=3, knobs, ..Counts::default() };
        let traps = scenarios(12, 3, &counts, "t").unwrap();
        assert_eq!(traps, scenarios(12, 3, &counts, "t").unwrap());
        for s in &traps {
            assert!(crate::guidance::reachability(s).is_empty(), "{}", s.name);
            assert_eq!((s.duration, s.router().coverage_radius), (120.0, 1.5));
            // Two or three walls of the trap, up to three obstacles around.
            assert!((2..=3 + 3).contains(&s.obstacles.len()) && !s.targets.is_empty());
            let back = Scenario::from_toml(&file_text(s), std::path::Path::new("t.toml")).unwrap();
            assert_eq!(&back, s);
        }
        let wide = Counts { knobs: Knobs { workspace: Some(6.0..=6.0), ..Knobs::default() }, ..counts };
        assert!(scenarios(1, 0, &wide, "x").unwrap_err().to_string().contains("--workspace does not apply"));
    }

    #[test]
    fn a_team_is_drawn_in_a_square_that_grows_linearly_then_as_its_square_root() {
        // 0.25 + 0.1 n up to LARGE_TEAM = 12 (the files of earlier versions).
        assert_eq!(cluster_spread(1), 0.35);
        assert_eq!(cluster_spread(12), 0.25 + 0.1 * 12.0);
        // 1.45 sqrt(n / 12) beyond: the density of a team of 12.
        assert!((cluster_spread(48) - 2.9).abs() < 1e-12);
        assert!((cluster_spread(1000) - 13.237).abs() < 1e-3, "{}", cluster_spread(1000));
    }

    #[test]
    fn a_thousand_sensors_fit_a_large_workspace_with_a_router_that_holds_them() {
        // Found after the swarm issue: `--sensors 300 --workspace 20` failed
        // (a cluster 0.25 + 0.1 n m either side left nine draws in ten
        // outside the workspace, and 1,000 candidates could never place
        // 300), though MAX_SENSORS is 1,000.
        let knobs = Knobs { workspace: Some(20.0..=20.0), ..Knobs::default() };
        let big = Counts { sensors: MAX_SENSORS..=MAX_SENSORS, obstacles: 0..=4, knobs, ..Counts::default() };
        let s = scenarios(1, 0, &big, "g").unwrap().remove(0);
        assert_eq!(s.sensor_starts.len(), MAX_SENSORS);
        let RouterSpec::Potential(gains) = s.router().controller else { panic!("the potential router") };
        // Half the eta_r that holds 1,000 sensors at dt = 0.01 (0.1789...),
        // to four decimals, so `check` has no loop warning to give.
        assert_eq!(gains.eta, 0.0895);
        assert!(MAX_SENSORS as f64 <= 0.5 * gains.loop_bound(s.dt) + 1.0);
        assert!(
            !s.start_warnings().iter().any(|w| matches!(w, crate::scenario::StartWarning::RouterLoopUnstable { .. }))
        );
        // Teams the loop holds keep the paper's gains.
        let small = scenarios(1, 0, &Counts { sensors: 421..=421, ..big }, "g").unwrap().remove(0);
        assert_eq!(small.router().controller, RouterSpec::Potential(PotentialGains::PAPER));
        // A team the default workspace cannot hold is refused with what
        // failed and what to ask for.
        let e = scenarios(1, 0, &Counts { sensors: 300..=300, ..Counts::default() }, "g").unwrap_err().to_string();
        assert!(e.contains("failed at its sensors") && e.contains("a larger --workspace"), "{e}");
    }

    #[test]
    fn bad_counts_are_refused() {
        let c = Counts { sensors: 0..=2, ..Counts::default() };
        assert!(scenarios(1, 0, &c, "x").is_err());
        #[allow(clippy::reversed_empty_ranges)]
        let c = Counts { targets: 3..=1, ..Counts::default() };
        assert!(scenarios(1, 0, &c, "x").is_err());
        // Found by the robustness audit: huge counts aborted, overflowed or
        // were silently cut; now they are refused before anything is drawn.
        for sensors in [1..=1_000_000_000_000, 1..=usize::MAX, 1..=4_294_967_297] {
            let e = scenarios(1, 0, &Counts { sensors, ..Counts::default() }, "x").unwrap_err();
            assert!(e.to_string().contains("more than 1000"), "{e}");
        }
        assert!(scenarios(MAX_COUNT + 1, 0, &Counts::default(), "x").unwrap_err().to_string().contains("--count"));
    }
}
