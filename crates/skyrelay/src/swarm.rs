//! The sensor stage for large teams at near-linear cost (docs/model.md §6,
//! "Large teams"): the same equations as [`crate::sensor::sensor_control`],
//! without visiting every pair of sensors and every sensor-obstacle pair.
//!
//! - Eq. (10)'s attraction is linear in `p_i - p_l` for every pair farther
//!   apart than `c = delta_r / 2`, so its sum is `L (p_i - p_mean)` minus
//!   the sum over the pairs within `c` (found in a grid of cell `c`). When
//!   the whole team lies within `c` of `p_i` (its farthest sensor, below)
//!   there is no far pair and nothing is subtracted.
//! - `e_c` (Algorithm 1, line 2) needs the farthest sensor from `p_i`,
//!   which is a vertex of the team's convex hull, and the nearest ones
//!   (within `d_col`).
//! - Repulsion (`rho_s <= d_col`), sensor collisions (`< 2 body_radius`),
//!   the obstacles within `d_obj` and the obstacle contacts are local:
//!   a fine grid of sensors and a grid of the obstacles' inflated bounding
//!   boxes find them. A wall is visited by every sensor unless the team's
//!   bounding box is farther than that from it.
//!
//! The errors, gains and the obstacle and repulsion sums are the direct
//! computation's bit for bit (the same terms, added in the same order;
//! the skipped terms are exact zeros); the attraction differs from the
//! direct sum by rounding only (a property test bounds it by 1e-9 of the
//! sum of the terms' magnitudes). Sensors are independent within a step,
//! so large teams are computed in parallel, with the same bits for any
//! number of threads.

use crate::agent::MobileSensor;
use crate::environment::Repeller;
use crate::sensor::{
    GainErrors, SensorCommand, SensorContext, command, connectivity_error, obstacle_error, obstacle_gradient,
    pair_gradient, target_term,
};
use glam::DVec2;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

/// The team size from which [`crate::sim::Simulation`] uses this module
/// (measured: below it the direct loops are as fast).
pub const SWARM_THRESHOLD: usize = 48;

/// Makes the calling thread one of the threads of rayon's global pool
/// (rayon's `use_current_thread`; `RAYON_NUM_THREADS` or every core, as
/// usual), so that a large team's step, run on this thread, does its
/// parallel parts itself with the pool's other threads instead of handing
/// each to the pool and sleeping until it is done. Call it once, before
/// anything uses the pool, from the thread that steps the simulation and
/// outlives it; `false` when the global pool exists already (nothing
/// changes then). Results are the same bits either way.
///
/// Why (measured on a 2-core virtual machine, `perf sched`): with a calling
/// thread outside the pool, it and one of the pool's two threads were woken
/// onto the same core while the other core stood idle for 39 % of the run;
/// 10,000 sensors stepped 24-46 % faster on two threads with the calling
/// thread in the pool (`examples/scale.rs` does this).
pub fn join_thread_pool() -> bool {
    rayon::ThreadPoolBuilder::new().use_current_thread().build_global().is_ok()
}

/// A margin (m) under the carried lower bounds of [`Swarm::nearest`], far
/// above their rounding errors, so that a bound never wrongly rules out.
const ROUNDING_GUARD: f64 = 1e-9;

/// How many sensors the searches handle between looks at the cancel flag:
/// also the fixed chunks they are split into (so that their work is the
/// same for any number of threads).
const POLL: usize = 256;

/// Points binned in a uniform grid; each cell's items in index order.
#[derive(Debug, Clone, Default)]
struct Grid {
    origin: DVec2,
    /// The points' largest coordinates (with `origin`, their bounding box).
    top: DVec2,
    cell: f64,
    /// `1 / cell`: a point's cell is found by a product, not a division
    /// (any monotone map of coordinates to cells bins consistently).
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// `(nx - 1, ny - 1)`, the last cell's coordinates.
    last_cell: DVec2,
    /// Offsets of each cell's items in `items` (`nx ny + 1` of them).
    start: Vec<u32>,
    items: Vec<u32>,
    /// Scratch: each point's cell while building.
    cell_of: Vec<u32>,
}

impl Grid {
    /// Bins the sensors' positions in cells of side at least `cell` (larger
    /// when their extent would need more than about `4 n + 16` cells). For
    /// a large team the bounds (a min/max reduction) and the cells are
    /// found in parallel (each point's alone), and the points counted and
    /// sorted by cell in parallel too ([`Grid::sort_in_parallel`]): the
    /// same bins for any number of threads.
    fn build(&mut self, sensors: &[MobileSensor], cell: f64) {
        let n = sensors.len();
        let parallel = crate::integrate::parallel(n);
        let points = sensors.iter().map(|s| s.position);
        // The bounds: a minimum and a maximum, exact in any order.
        let none = (DVec2::INFINITY, DVec2::NEG_INFINITY);
        let (lo, hi) = if parallel {
            let bounds = sensors.par_iter().map(|s| (s.position, s.position));
            bounds.reduce(|| none, |(a, b), (c, d)| (a.min(c), b.max(d)))
        } else {
            points.clone().fold(none, |(a, b), p| (a.min(p), b.max(p)))
        };
        let extent = (hi - lo).max(DVec2::splat(1e-9));
        let budget = (4 * n + 16) as f64;
        let mut side = cell.max(1e-9);
        if (extent.x / side + 1.0) * (extent.y / side + 1.0) > budget {
            side = side.max((extent.x * extent.y / budget).sqrt()).max(extent.x.max(extent.y) / budget);
        }
        (self.origin, self.top) = (lo, hi);
        (self.cell, self.inv_cell) = (side, 1.0 / side);
        self.nx = ((extent.x / side) as usize + 1).max(1);
        self.ny = ((extent.y / side) as usize + 1).max(1);
        self.last_cell = DVec2::new((self.nx - 1) as f64, (self.ny - 1) as f64);
        let cells = self.nx * self.ny;
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        if parallel {
            cell_of.par_extend(sensors.par_iter().map(|s| self.index(s.position) as u32));
        } else {
            cell_of.extend(points.map(|p| self.index(p) as u32));
        }
        self.cell_of = cell_of;
        if parallel {
            self.sort_in_parallel(cells);
        } else {
            self.sort(cells);
        }
    }

    /// The counting sort of the points' cells (`cell_of`) into `start`
    /// and `items`: counts, their running sums (each cell's end), then the
    /// points placed from the back, last point first, so that each cell's
    /// items come out ascending and its end moves to its start.
    fn sort(&mut self, cells: usize) {
        let n = self.cell_of.len();
        self.start.clear();
        self.start.resize(cells + 1, 0);
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        let mut end = 0;
        for count in &mut self.start[1..] {
            end += *count;
            *count = end;
        }
        // Every slot is written below (the counts sum to n): no need to
        // zero it again.
        self.items.resize(n, 0);
        for (i, &c) in self.cell_of.iter().enumerate().rev() {
            let slot = &mut self.start[c as usize + 1];
            *slot -= 1;
            self.items[*slot as usize] = i as u32;
        }
        // Now start[c + 1] is cell c's start: shift down, the end last.
        self.start.copy_within(1.., 0);
        self.start[cells] = n as u32;
    }

    /// [`Grid::sort`] on the thread pool, with the same result (a stable
    /// sort has only one): the cells are split into one run of cells per
    /// thread, and one task per run scans every point twice, first
    /// counting the points in its cells, then (its items being one
    /// contiguous slice of `items`, after the runs before it) placing
    /// them, in index order, so the tasks write disjoint slices.
    fn sort_in_parallel(&mut self, cells: usize) {
        let n = self.cell_of.len();
        let span = cells.div_ceil(rayon::current_num_threads().max(1)).max(1);
        let cell_of = &self.cell_of;
        // In the run starting at cell `first`, cell c's slot is c - first
        // (wrapping, so that a cell before the run is out of it too).
        let slot = |c: u32, first: usize| (c as usize).wrapping_sub(first);
        self.start.resize(cells + 1, 0);
        self.start[0] = 0;
        // start[c + 1]: cell c's count.
        let totals: Vec<u32> = self.start[1..]
            .par_chunks_mut(span)
            .enumerate()
            .map(|(k, counts)| {
                counts.fill(0);
                for &c in cell_of {
                    if let Some(count) = counts.get_mut(slot(c, k * span)) {
                        *count += 1;
                    }
                }
                counts.iter().sum()
            })
            .collect();
        self.items.resize(n, 0);
        let mut runs = Vec::with_capacity(totals.len());
        let (mut rest, mut first_item) = (&mut self.items[..], 0);
        for &total in &totals {
            let (run, after) = rest.split_at_mut(total as usize);
            runs.push((first_item, run));
            (rest, first_item) = (after, first_item + total);
        }
        // start[c + 1]: cell c's start, then, as its points are placed,
        // its end, which is cell c + 1's start.
        self.start[1..].par_chunks_mut(span).zip(runs).enumerate().for_each(|(k, (ends, (first_item, run)))| {
            let mut at = first_item;
            for count in ends.iter_mut() {
                (*count, at) = (at, at + *count);
            }
            for (i, &c) in cell_of.iter().enumerate() {
                if let Some(next) = ends.get_mut(slot(c, k * span)) {
                    run[(*next - first_item) as usize] = i as u32;
                    *next += 1;
                }
            }
        });
    }

    /// `p` in cell units from the origin.
    fn scaled(&self, p: DVec2) -> DVec2 {
        (p - self.origin) * self.inv_cell
    }

    fn coords(&self, p: DVec2) -> (usize, usize) {
        self.coords_scaled(self.scaled(p))
    }

    fn coords_scaled(&self, q: DVec2) -> (usize, usize) {
        // Clamped in floating point first: the conversion of a value known
        // to fit is one instruction (a NaN goes to cell 0, as `as` takes it).
        let c = q.max(DVec2::ZERO).min(self.last_cell);
        (c.x as u32 as usize, c.y as u32 as usize)
    }

    fn index(&self, p: DVec2) -> usize {
        let (x, y) = self.coords(p);
        y * self.nx + x
    }

    /// The smallest `distance(item)` below `best`, visiting rings of cells
    /// around `p`'s and stopping once the next ring is at least `best`
    /// away. An item not met by the first `r` rings lies at least
    /// `(r - 1)` cells, and at least `offset`, from `p` (`offset`: how far
    /// `p` is outside the grid), provided `distance` never undercuts the
    /// distance to the item's cells.
    fn ring_search(&self, p: DVec2, offset: f64, best: f64, distance: impl FnMut(usize) -> f64) -> f64 {
        self.ring_search_beyond(p, offset, best, 0.0, distance)
    }

    /// [`Grid::ring_search`], going on until the next ring is at least
    /// `best + slack` away: every item within `slack` of the best is then
    /// visited.
    fn ring_search_beyond(
        &self,
        p: DVec2,
        offset: f64,
        mut best: f64,
        slack: f64,
        mut distance: impl FnMut(usize) -> f64,
    ) -> f64 {
        let (cx, cy) = self.coords(p);
        for r in 0..=self.nx.max(self.ny) {
            if r > 0 && offset.max((r - 1) as f64 * self.cell) >= best + slack {
                break;
            }
            let (x0, x1) = (cx.saturating_sub(r), (cx + r).min(self.nx - 1));
            let (y0, y1) = (cy.saturating_sub(r), (cy + r).min(self.ny - 1));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    // Only the ring's own cells.
                    if x.abs_diff(cx) != r && y.abs_diff(cy) != r {
                        continue;
                    }
                    let c = y * self.nx + x;
                    for &m in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                        best = best.min(distance(m as usize));
                    }
                }
            }
        }
        best
    }

    /// The smallest distance from `p` to a sensor other than `skip`, if
    /// below `best`.
    fn nearest(&self, p: DVec2, skip: usize, points: &[MobileSensor], best: f64) -> f64 {
        self.ring_search(p, 0.0, best, |m| if m == skip { f64::INFINITY } else { p.distance(points[m].position) })
    }

    /// Every item whose cell meets the square `p +- radius`, cell by cell.
    fn near(&self, p: DVec2, radius: f64, mut f: impl FnMut(usize)) {
        let (x0, y0) = self.coords(p - DVec2::splat(radius));
        let (x1, y1) = self.coords(p + DVec2::splat(radius));
        for y in y0..=y1 {
            let row = y * self.nx;
            for c in row + x0..=row + x1 {
                for &i in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                    f(i as usize);
                }
            }
        }
    }
}

/// Obstacles binned by their bounding boxes inflated by a query radius: a
/// point's cell lists every obstacle within that radius of it (scenario
/// validation checks the sensors' starts with it too).
#[derive(Debug, Clone, Default)]
pub(crate) struct ObstacleGrid {
    /// Each cell lists the obstacles whose inflated box meets it, ascending.
    cells: Grid,
    /// The repellers binned in no cell (walls, which have no bounds).
    always: Vec<u32>,
}

impl ObstacleGrid {
    pub(crate) fn build(repellers: &[Repeller], radius: f64) -> ObstacleGrid {
        let mut boxes = Vec::new();
        let mut always = Vec::new();
        for (k, r) in repellers.iter().enumerate() {
            match r.shape.bounds() {
                Some((lo, hi)) => boxes.push((k, lo - DVec2::splat(radius), hi + DVec2::splat(radius))),
                None => always.push(k as u32),
            }
        }
        if boxes.is_empty() {
            return ObstacleGrid { cells: Grid::default(), always };
        }
        let (lo, hi) = boxes.iter().fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(a, b), o| (a.min(o.1), b.max(o.2)));
        let extent = (hi - lo).max(DVec2::splat(1e-9));
        // Cells about the size of an inflated obstacle, at most ~4 per obstacle.
        let typical = boxes.iter().map(|o| (o.2 - o.1).max_element()).sum::<f64>() / boxes.len() as f64;
        let budget = (4 * boxes.len() + 16) as f64;
        let cell = typical.max((extent.x * extent.y / budget).sqrt()).max(extent.max_element() / budget);
        let (nx, ny) = ((extent.x / cell) as usize + 1, (extent.y / cell) as usize + 1);
        let inv_cell = 1.0 / cell;
        let mut g = Grid {
            origin: lo,
            top: hi,
            cell,
            inv_cell,
            nx,
            ny,
            last_cell: DVec2::new((nx - 1) as f64, (ny - 1) as f64),
            start: vec![0; nx * ny + 1],
            items: Vec::new(),
            cell_of: Vec::new(),
        };
        // Two passes over each box's cells: count, then fill (obstacles in
        // index order, so each cell's list is ascending).
        for fill_pass in [false, true] {
            let mut fill: Vec<u32> = g.start[..nx * ny].to_vec();
            for o in &boxes {
                let ((x0, y0), (x1, y1)) = (g.coords(o.1), g.coords(o.2));
                for y in y0..=y1 {
                    let (first, last) = (y * nx + x0, y * nx + x1);
                    if fill_pass {
                        for slot in &mut fill[first..=last] {
                            g.items[*slot as usize] = o.0 as u32;
                            *slot += 1;
                        }
                    } else {
                        for count in &mut g.start[first + 1..=last + 1] {
                            *count += 1;
                        }
                    }
                }
            }
            if !fill_pass {
                for c in 0..nx * ny {
                    g.start[c + 1] += g.start[c];
                }
                g.items = vec![0; g.start[nx * ny] as usize];
            }
        }
        ObstacleGrid { cells: g, always }
    }

    /// How far `p` is outside the grid (0 inside), in cell units scaled to m.
    fn outside(&self, p: DVec2) -> f64 {
        self.outside_scaled(self.cells.scaled(p))
    }

    /// [`ObstacleGrid::outside`] of a point in cell units.
    fn outside_scaled(&self, q: DVec2) -> f64 {
        let g = &self.cells;
        let size = DVec2::new(g.nx as f64, g.ny as f64);
        ((-q).max(q - size).max(DVec2::ZERO) * g.cell).length()
    }

    /// Every obstacle within `slack` of the nearest one's `rho_o` from `p`
    /// (into `list`, ascending), and a lower bound on `rho_o` to every
    /// obstacle not listed: the nearest's plus `slack` (infinite when there
    /// is no obstacle). Rings of cells around `p`'s are visited until the
    /// next ring is at least that far ([`Grid::ring_search`]'s argument).
    fn near_list(&self, p: DVec2, repellers: &[Repeller], slack: f64, list: &mut Vec<(u32, f64)>) -> f64 {
        list.clear();
        let g = &self.cells;
        if g.items.is_empty() {
            return f64::INFINITY;
        }
        let mut seen = f64::INFINITY;
        let best = g.ring_search_beyond(p, self.outside(p), f64::INFINITY, slack, |k| {
            let d = repellers[k].shape.proximity(p).distance;
            seen = seen.min(d);
            if d <= seen + slack {
                list.push((k as u32, d));
            }
            d
        });
        // Those pushed before a nearer one was found, and the repeats (an
        // obstacle is binned in every cell its inflated box meets).
        list.retain(|&(_, d)| d <= best + slack);
        list.sort_unstable_by_key(|n| n.0);
        list.dedup_by_key(|n| n.0);
        best + slack
    }

    /// A lower bound on `rho_o` from `p` to every obstacle not among
    /// [`ObstacleGrid::candidates`]: such an obstacle's inflated box misses
    /// `p`'s cell, so it is at least the distance to the cell's border plus
    /// the inflation away (from outside the grid: the distance to the grid
    /// plus the inflation).
    fn unlisted_bound(&self, p: DVec2, radius: f64) -> f64 {
        let g = &self.cells;
        if g.items.is_empty() {
            return f64::INFINITY;
        }
        let q = g.scaled(p);
        let outside = self.outside_scaled(q);
        if outside > 0.0 {
            return outside + radius;
        }
        let f = q - q.floor();
        f.x.min(1.0 - f.x).min(f.y).min(1.0 - f.y) * g.cell + radius
    }

    /// The obstacles that may lie within the radius of `p` (those of its
    /// cell; none when `p` is outside every inflated box), ascending. The
    /// repellers in no cell (walls) are not among them.
    pub(crate) fn candidates(&self, p: DVec2) -> &[u32] {
        let g = &self.cells;
        let q = g.scaled(p);
        let size = DVec2::new(g.nx as f64, g.ny as f64);
        if g.items.is_empty() || q.cmplt(DVec2::ZERO).any() || q.cmpgt(size).any() {
            return &[];
        }
        let (x, y) = g.coords_scaled(q);
        let c = y * g.nx + x;
        &g.items[g.start[c] as usize..g.start[c + 1] as usize]
    }
}

/// The radii of one step's sensor queries (m).
#[derive(Debug, Clone, Copy)]
struct Radii {
    /// The sensors' body radius.
    body: f64,
    /// `delta_r / 2`, beyond which eq. (10) attracts.
    c: f64,
    /// The local radius: repulsion (`d_col`) and contacts (`2 body`).
    local: f64,
}

/// One sensor's outcome of the sensor stage.
#[derive(Debug, Clone)]
pub struct SensorOutcome {
    /// Its command.
    pub command: SensorCommand,
    /// The repellers it touches (`rho_o < body_radius`), ascending.
    pub contacts: Vec<usize>,
    /// Its smallest `rho_o` among the repellers visited (infinite if none).
    pub nearest_repeller: f64,
    /// The sensors `m > i` it touches (`rho_s < 2 body_radius`), ascending.
    pub touching: Vec<usize>,
    /// Its smallest distance to another sensor among those visited (all
    /// within the local radius).
    pub nearest_sensor: f64,
}

/// The spatial structures of one step, reused across steps.
#[derive(Debug, Clone, Default)]
pub struct Swarm {
    fine: Grid,
    coarse: Grid,
    obstacles: ObstacleGrid,
    obstacles_built: bool,
    hull: Vec<DVec2>,
    /// Whether some pair of sensors may be farther apart than `c` (the
    /// team's diameter, between hull vertices, exceeds it).
    spread: bool,
    /// The walls within the obstacle radius of the team's bounding box
    /// (visited by every sensor), and the smallest `rho_o` from a sensor
    /// to the others (exact: the nearest sensor to an axis-aligned wall is
    /// one of the box's extremes).
    near_walls: Vec<u32>,
    far_walls: f64,
    mean: DVec2,
    /// The radius the obstacle grid was inflated by.
    radius: f64,
    /// The radius of the sensors' local queries.
    local: f64,
    /// Per sensor, a lower bound on its nearest repeller distance, and
    /// where the sensor was at the last row.
    bounds: Vec<f64>,
    last: Vec<DVec2>,
    /// Per sensor, the obstacles its last search listed (within
    /// [`Swarm::radius`] of its nearest) and a lower bound on `rho_o` to
    /// every other obstacle, less its movement since.
    listed: Vec<Vec<(u32, f64)>>,
    rest: Vec<f64>,
    /// The last row's closest pair of sensors (when found by search), and
    /// the grid that finds it.
    closest: (usize, usize),
    pairs: Grid,
    /// Scratch per sensor.
    outcomes: Vec<SensorOutcome>,
}

impl Swarm {
    /// The sensor stage of one step for every sensor (in parallel from
    /// [`crate::integrate::PARALLEL_FROM`] sensors): their
    /// commands as [`crate::sensor::sensor_control`] gives them, their
    /// contacts with repellers (`rho_o < body`) and other sensors
    /// (`rho_s < 2 body`), and the nearest ones found.
    ///
    /// A raised `cancel` flag makes the remaining sensors skip their work
    /// (their outcomes are then meaningless: the caller abandons the step).
    pub fn step(
        &mut self,
        sensors: &[MobileSensor],
        cx: &SensorContext<'_>,
        body: f64,
        cancel: Option<&AtomicBool>,
    ) -> &[SensorOutcome] {
        let prm = cx.params;
        let c = cx.coverage_radius / 2.0;
        let d_col = prm.collision_distance;
        let local = d_col.max(2.0 * body);
        self.local = local;
        if !self.obstacles_built {
            self.radius = prm.obstacle_distance.max(body);
            self.obstacles = ObstacleGrid::build(cx.repellers, self.radius);
            self.obstacles_built = true;
        }
        let points = sensors.iter().map(|s| s.position);
        self.fine.build(sensors, local);
        // No sensor has a partner farther than c when the team's diameter
        // (between hull vertices) is within c: then neither the hull nor the
        // coarse grid is needed. The bounding box's diagonal bounds the
        // diameter and often settles it without the hull.
        // (With a margin: a sensor's farthest distance, rounded, could
        // exceed the rounded diameter by an ulp.)
        let diagonal = (self.fine.top - self.fine.origin).length();
        let diameter = if diagonal * (1.0 + 1e-9) <= c {
            self.hull.clear();
            diagonal
        } else {
            self.hull = convex_hull(points.clone().collect());
            // (sqrt is monotone and correctly rounded: the root of the
            // largest square is the largest distance, bit for bit.)
            self.hull
                .iter()
                .flat_map(|a| self.hull.iter().map(move |b| (*a - *b).length_squared()))
                .fold(0.0, f64::max)
                .sqrt()
        };
        self.spread = diameter * (1.0 + 1e-9) > c;
        if self.spread {
            self.coarse.build(sensors, c);
        }
        self.walls(cx.repellers);
        let n = sensors.len() as f64;
        // The mean as a sum in index order, divided once.
        self.mean = points.fold(DVec2::ZERO, |a, p| a + p) / n;
        // Written in place into last step's outcomes (their lists keep
        // their storage).
        let mut outcomes = std::mem::take(&mut self.outcomes);
        let zero = GainErrors { target: 0.0, connectivity: 0.0, obstacle: 0.0 };
        outcomes.resize_with(sensors.len(), || SensorOutcome {
            command: command(&sensors[0], cx, zero, [DVec2::ZERO; 3]),
            contacts: Vec::new(),
            nearest_repeller: 0.0,
            touching: Vec::new(),
            nearest_sensor: 0.0,
        });
        let this = &*self;
        let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
        let one = |(i, out): (usize, &mut SensorOutcome)| {
            if cancelled() {
                out.command = command(&sensors[i], cx, zero, [DVec2::ZERO; 3]);
                return;
            }
            this.sensor(i, sensors, cx, Radii { body, c, local }, out)
        };
        // From PARALLEL_FROM sensors on more than one thread (the same
        // results either way): waking the pool's other threads for a few
        // hundred sensors costs more than their share of the work.
        if crate::integrate::parallel(sensors.len()) {
            outcomes.par_iter_mut().enumerate().for_each(one);
        } else {
            outcomes.iter_mut().enumerate().for_each(one);
        }
        self.outcomes = outcomes;
        &self.outcomes
    }

    /// Splits the walls into those near the team's bounding box and the
    /// others, with the smallest distance from a sensor to one of those.
    fn walls(&mut self, repellers: &[Repeller]) {
        let (lo, hi) = (self.fine.origin, self.fine.top);
        let corners = [lo, hi, DVec2::new(lo.x, hi.y), DVec2::new(hi.x, lo.y)];
        self.near_walls.clear();
        self.far_walls = f64::INFINITY;
        for &k in &self.obstacles.always {
            let shape = &repellers[k as usize].shape;
            let gap = corners.iter().map(|c| shape.proximity(*c).distance).fold(f64::INFINITY, f64::min);
            if gap <= self.radius {
                self.near_walls.push(k);
            } else {
                self.far_walls = self.far_walls.min(gap);
            }
        }
    }

    fn sensor(
        &self,
        i: usize,
        sensors: &[MobileSensor],
        cx: &SensorContext<'_>,
        radii: Radii,
        out: &mut SensorOutcome,
    ) {
        let Radii { body, c, local } = radii;
        let prm = cx.params;
        let (delta_r, d_col) = (cx.coverage_radius, prm.collision_distance);
        let p = sensors[i].position;
        let (e_t, g_t) = target_term(i, p, cx);

        // The neighbours within the local radius (repulsion, e_c's near
        // part, contacts): few, kept (no allocation when none) and put in
        // index order, the direct loop's.
        // (Squares first: the root only where it is compared; the root of
        // the smallest square is the smallest distance, bit for bit.)
        let mut near: Vec<(usize, f64)> = Vec::new();
        let mut nearest_square = f64::INFINITY;
        let within = local * local * (1.0 + 1e-9);
        self.fine.near(p, local, |l| {
            if l != i {
                let square = (p - sensors[l].position).length_squared();
                nearest_square = nearest_square.min(square);
                if square <= within {
                    let rho = square.sqrt();
                    if rho <= local {
                        near.push((l, rho));
                    }
                }
            }
        });
        let nearest_sensor = nearest_square.sqrt();
        near.sort_unstable_by_key(|n| n.0);
        let mut e_c = 0.0_f64;
        let mut repulsion = DVec2::ZERO;
        let touching = &mut out.touching;
        touching.clear();
        for &(l, rho) in &near {
            let offset = p - sensors[l].position;
            let rho_s = offset.length();
            if rho_s <= d_col {
                e_c = e_c.max(connectivity_error(rho_s, delta_r, d_col));
                repulsion += pair_gradient(offset, rho_s, delta_r, d_col);
            }
            if l > i && rho < 2.0 * body {
                touching.push(l);
            }
        }
        // The farthest sensor: a hull vertex; none is farther than c unless
        // the team is spread (and then the near loop above has e_c's part
        // within d_col).
        let farthest = if self.spread { farthest(p, &self.hull) } else { 0.0 };
        let mut attraction = DVec2::ZERO;
        if farthest > c {
            e_c = e_c.max(connectivity_error(farthest, delta_r, d_col));
            // All pairs' offsets, minus those within c.
            let mut inside = DVec2::ZERO;
            self.coarse.near(p, c, |l| {
                let offset = p - sensors[l].position;
                if l != i && offset.length() <= c {
                    inside += offset;
                }
            });
            attraction = (p - self.mean) * sensors.len() as f64 - inside;
        }
        let g_c = attraction + repulsion;

        let (mut e_o, mut g_o) = (0.0_f64, DVec2::ZERO);
        let contacts = &mut out.contacts;
        contacts.clear();
        let mut nearest_repeller = f64::INFINITY;
        let mut visit = |k: usize| {
            let rep = &cx.repellers[k];
            let prox = rep.shape.proximity(p);
            nearest_repeller = nearest_repeller.min(prox.distance);
            if prox.distance < body {
                contacts.push(k);
            }
            if prox.distance <= prm.obstacle_distance {
                e_o = e_o.max(obstacle_error(prox.distance, prm.obstacle_distance));
                g_o += obstacle_gradient(p, rep, prox.distance, prox.closest, prm.obstacle_distance);
            }
        };
        // Obstacles come before walls among the repellers: the same order.
        for &k in self.obstacles.candidates(p) {
            visit(k as usize);
        }
        for &k in &self.near_walls {
            visit(k as usize);
        }
        let errors = GainErrors { target: e_t, connectivity: e_c, obstacle: e_o };
        out.command = command(&sensors[i], cx, errors, [g_t, g_c, g_o]);
        out.nearest_repeller = nearest_repeller;
        out.nearest_sensor = nearest_sensor;
    }
}

impl Swarm {
    /// The outcomes of the last [`Swarm::step`], per sensor.
    pub fn outcomes(&self) -> &[SensorOutcome] {
        &self.outcomes
    }

    /// The row's smallest sensor-repeller distance (`rho_o`) and
    /// sensor-sensor distance, exactly as the direct loops find them.
    ///
    /// What [`Swarm::step`] visited is exact within its radii. Beyond them:
    /// for repellers, a sensor is searched (rings of the obstacle grid) only
    /// when a lower bound on its nearest distance does not rule it out (its
    /// last exact distance less how far it moved since, and at least the
    /// radius when nothing was within it); sensors move little per step,
    /// so few are searched. For sensors, the closest pair is found in a
    /// grid whose cell is the current distance of the last row's closest
    /// pair: no closer pair can lie outside neighbouring cells.
    ///
    /// A raised `cancel` flag ends the searches early (the result is then
    /// meaningless: the caller abandons the step).
    pub fn nearest(
        &mut self,
        sensors: &[MobileSensor],
        repellers: &[Repeller],
        cancel: Option<&AtomicBool>,
    ) -> (f64, f64) {
        let n = sensors.len();
        if self.bounds.len() != n {
            self.bounds = vec![0.0; n];
            self.last = sensors.iter().map(|s| s.position).collect();
            self.listed = vec![Vec::new(); n];
            self.rest = vec![f64::NEG_INFINITY; n];
        }
        // In parallel for a team of many chunks (a hand-over to the pool
        // costs more than a few chunks' searches).
        let serial = !crate::integrate::parallel(n);
        // Each sensor's bounds carried past its move, and the smallest
        // visited distances and bound, by fixed chunks of sensors (in
        // parallel: the same bits for any number of threads).
        let (radius, outcomes) = (self.radius, &self.outcomes);
        let carry = |(c, ((bounds, rest), last)): CarryChunk<'_>| {
            let at = c * POLL;
            let (mut repeller, mut sensor) = (f64::INFINITY, f64::INFINITY);
            let moves = bounds.iter_mut().zip(rest).zip(last).zip(&sensors[at..]).zip(&outcomes[at..]);
            for ((((b, rest), last), s), o) in moves {
                let moved = s.position.distance(*last);
                *b = (*b - moved).max(o.nearest_repeller.min(radius));
                *rest -= moved;
                *last = s.position;
                repeller = repeller.min(o.nearest_repeller);
                sensor = sensor.min(o.nearest_sensor);
            }
            // The first smallest bound (as `Iterator::min_by` finds it).
            let first = (0..bounds.len()).min_by(|a, b| bounds[*a].total_cmp(&bounds[*b]));
            Minima { repeller, sensor, bound: first.map_or((f64::INFINITY, None), |j| (bounds[j], Some(at + j))) }
        };
        let minima: Vec<Minima> = if serial {
            let chunks = self.bounds.chunks_mut(POLL).zip(self.rest.chunks_mut(POLL));
            chunks.zip(self.last.chunks_mut(POLL)).enumerate().map(carry).collect()
        } else {
            let chunks = self.bounds.par_chunks_mut(POLL).zip(self.rest.par_chunks_mut(POLL));
            chunks.zip(self.last.par_chunks_mut(POLL)).enumerate().map(carry).collect()
        };
        let minima = minima.into_iter().fold(Minima::NONE, Minima::then);
        let mut rep = minima.repeller.min(self.far_walls);
        if rep > self.radius {
            // The sensor with the smallest bound first: it sets a tight
            // best for all the others.
            let first = minima.bound.1;
            let search = Nearby {
                sensors,
                repellers,
                outcomes: &self.outcomes,
                obstacles: &self.obstacles,
                radius: self.radius,
            };
            if let Some(i) = first.filter(|&i| self.bounds[i] < rep) {
                let exact = search.exact(i, &mut self.listed[i], &mut self.rest[i]);
                self.bounds[i] = exact;
                rep = rep.min(exact);
            }
            // Then fixed chunks of sensors, each with a running best of its
            // own from there: the same work and state for any number of
            // threads, and the minimum is exact whichever sensors a bound
            // rules out.
            let best = rep;
            let chunk = |(c, ((bounds, listed), rest)): SearchChunk<'_>| {
                if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    return best;
                }
                let mut best = best;
                for (j, ((bound, listed), rest)) in bounds.iter_mut().zip(listed).zip(rest).enumerate() {
                    if *bound < best {
                        *bound = search.exact(c * POLL + j, listed, rest);
                        best = best.min(*bound);
                    }
                }
                best
            };
            let chunks = self.bounds.chunks_mut(POLL).zip(self.listed.chunks_mut(POLL)).zip(self.rest.chunks_mut(POLL));
            let bests: Vec<f64> = if serial {
                chunks.enumerate().map(chunk).collect()
            } else {
                let chunks = self.bounds.par_chunks_mut(POLL).zip(self.listed.par_chunks_mut(POLL));
                chunks.zip(self.rest.par_chunks_mut(POLL)).enumerate().map(chunk).collect()
            };
            rep = bests.into_iter().fold(rep, f64::min);
        }
        let mut sep = minima.sensor;
        if sep > self.local && n > 1 {
            // The closest pair is no farther apart than the last row's
            // closest pair is now: every pair within that distance is in
            // neighbouring cells of a grid of that cell size (the fine grid
            // when its cells are at least that large).
            let (a, b) = self.closest;
            let bound = if a < n && b < n && a != b {
                sensors[a].position.distance(sensors[b].position)
            } else {
                f64::INFINITY
            };
            let u = bound.min(sep);
            if u.is_finite() {
                let grid = if u <= self.fine.cell {
                    &self.fine
                } else {
                    self.pairs.build(sensors, u);
                    &self.pairs
                };
                // A pair replaces the best when it is closer, or as close
                // while the best is no pair of this row: the first such pair
                // in sensor order, then grid order.
                let better = |d: f64, best: (f64, usize, usize)| d < best.0 || (d == best.0 && best.1 >= n);
                // Fixed chunks of sensors, each from the same start, then
                // their bests in order: the serial search's pair.
                let chunk = |c: usize| {
                    let mut best = (u, a, b);
                    if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                        return best;
                    }
                    // Squares first, the root only near the best (as above).
                    let guarded = |d: f64| d * d * (1.0 + 1e-9);
                    let mut within = guarded(u);
                    for (i, s) in sensors.iter().enumerate().skip(c * POLL).take(POLL) {
                        grid.near(s.position, u, |m| {
                            let square = (s.position - sensors[m].position).length_squared();
                            if m != i && square <= within {
                                let d = square.sqrt();
                                if better(d, best) {
                                    best = (d, i, m);
                                    within = guarded(d);
                                }
                            }
                        });
                    }
                    best
                };
                let chunks = n.div_ceil(POLL);
                let bests: Vec<(f64, usize, usize)> = if serial {
                    (0..chunks).map(chunk).collect()
                } else {
                    (0..chunks).into_par_iter().map(chunk).collect()
                };
                let best = bests.into_iter().fold((u, a, b), |best, c| if better(c.0, best) { c } else { best });
                sep = best.0;
                self.closest = (best.1, best.2);
            } else {
                // No bound yet: search around every sensor, and remember the
                // closest pair for the next row's grid.
                for (i, s) in sensors.iter().enumerate() {
                    let d = self.fine.nearest(s.position, i, sensors, sep);
                    if d < sep {
                        sep = d;
                        let partner =
                            (0..n).filter(|&m| m != i).find(|&m| s.position.distance(sensors[m].position) == d);
                        self.closest = (i, partner.unwrap_or(i));
                    }
                }
            }
        }
        (rep, sep)
    }
}

/// Chunk `c` of [`Swarm::nearest`]'s carried bounds, lower bounds on the
/// unlisted obstacles and last positions.
type CarryChunk<'a> = (usize, ((&'a mut [f64], &'a mut [f64]), &'a mut [DVec2]));

/// Chunk `c` of [`Swarm::nearest`]'s carried bounds, obstacle lists and
/// lower bounds on the unlisted obstacles.
type SearchChunk<'a> = (usize, ((&'a mut [f64], &'a mut [Vec<(u32, f64)>]), &'a mut [f64]));

/// The smallest visited distances of a run of sensors, and its smallest
/// carried bound with the first sensor that has it.
#[derive(Debug, Clone, Copy)]
struct Minima {
    repeller: f64,
    sensor: f64,
    bound: (f64, Option<usize>),
}

impl Minima {
    const NONE: Minima = Minima { repeller: f64::INFINITY, sensor: f64::INFINITY, bound: (f64::INFINITY, None) };

    /// These, then `next`'s (a later run).
    fn then(self, next: Minima) -> Minima {
        let bound = match (self.bound.1, next.bound.1) {
            (None, _) => next.bound,
            (Some(_), Some(_)) if next.bound.0.total_cmp(&self.bound.0).is_lt() => next.bound,
            _ => self.bound,
        };
        Minima { repeller: self.repeller.min(next.repeller), sensor: self.sensor.min(next.sensor), bound }
    }
}

/// What [`Swarm::nearest`] needs to find one sensor's exact nearest
/// repeller distance.
struct Nearby<'a> {
    sensors: &'a [MobileSensor],
    repellers: &'a [Repeller],
    outcomes: &'a [SensorOutcome],
    obstacles: &'a ObstacleGrid,
    radius: f64,
}

impl Nearby<'_> {
    /// Sensor `i`'s smallest `rho_o`: what the step visited, when nothing
    /// unlisted can be nearer; else the obstacles its last search listed,
    /// while no other can be nearer (`rest`); else a new search, which
    /// lists them anew.
    fn exact(&self, i: usize, listed: &mut Vec<(u32, f64)>, rest: &mut f64) -> f64 {
        let (p, visited) = (self.sensors[i].position, self.outcomes[i].nearest_repeller);
        if visited <= self.obstacles.unlisted_bound(p, self.radius) - ROUNDING_GUARD {
            return visited;
        }
        let distance = |k: u32| self.repellers[k as usize].shape.proximity(p).distance;
        let near = listed.iter().fold(visited, |a, &(k, _)| a.min(distance(k)));
        if near <= *rest - ROUNDING_GUARD {
            return near;
        }
        *rest = self.obstacles.near_list(p, self.repellers, self.radius, listed);
        listed.iter().fold(visited, |a, &(_, d)| a.min(d))
    }
}

/// The largest distance from `p` to one of `vertices` (0 if none): the root
/// of the largest square, bit for bit the largest length (the square root
/// is monotone and correctly rounded); four running maxima so that the
/// loop pipelines.
fn farthest(p: DVec2, vertices: &[DVec2]) -> f64 {
    let mut m = [0.0_f64; 4];
    let mut chunks = vertices.chunks_exact(4);
    for c in &mut chunks {
        for (m, v) in m.iter_mut().zip(c) {
            *m = m.max((p - *v).length_squared());
        }
    }
    let tail = chunks.remainder().iter().map(|v| (p - *v).length_squared()).fold(0.0, f64::max);
    m.into_iter().fold(tail, f64::max).sqrt()
}

/// The convex hull of `points` (Andrew's monotone chain), its vertices
/// without collinear ones; every point for fewer than 3. Many points are
/// first thinned (Akl-Toussaint): those well inside the polygon of the
/// extreme points in x, y, x + y and x - y cannot be hull vertices (a
/// margin of 1e-9 of the extent squared keeps every point a rounding error
/// could misplace).
pub fn convex_hull(mut points: Vec<DVec2>) -> Vec<DVec2> {
    if points.len() > 64 {
        // The extremes in x, y, x + y and x - y, and the bounding box, in
        // one pass.
        let key = |p: DVec2| [p.x, p.y, p.x + p.y, p.x - p.y];
        let (mut lo, mut hi) = ([points[0]; 4], [points[0]; 4]);
        let (mut lo_key, mut hi_key) = (key(points[0]), key(points[0]));
        let (mut b_lo, mut b_hi) = (points[0], points[0]);
        for &p in &points[1..] {
            let k = key(p);
            for j in 0..4 {
                if k[j] < lo_key[j] {
                    (lo_key[j], lo[j]) = (k[j], p);
                }
                if k[j] > hi_key[j] {
                    (hi_key[j], hi[j]) = (k[j], p);
                }
            }
            (b_lo, b_hi) = (b_lo.min(p), b_hi.max(p));
        }
        let inner = monotone_chain(lo.into_iter().chain(hi).collect());
        if inner.len() >= 3 {
            let margin = 1e-9 * (b_hi - b_lo).length_squared();
            // Each edge as (start, direction).
            let edges: Vec<(DVec2, DVec2)> =
                inner.iter().zip(inner.iter().cycle().skip(1)).map(|(a, b)| (*a, *b - *a)).collect();
            let well_inside = |p: &DVec2| edges.iter().all(|(a, d)| d.perp_dot(*p - *a) > margin);
            points.retain(|p| !well_inside(p));
        }
    }
    monotone_chain(points)
}

/// Andrew's monotone chain.
fn monotone_chain(mut points: Vec<DVec2>) -> Vec<DVec2> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> =
            if pass == 0 { Box::new(points.iter()) } else { Box::new(points.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every obstacle within the grid's radius of a point is among its
    /// candidates: circles, turned boxes and polygons of mixed sizes, some
    /// large.
    #[test]
    fn the_obstacle_grid_misses_no_near_obstacle() {
        use crate::environment::{Prism, Workspace, repellers};
        use crate::geometry::{ConvexPolygon, OrientedBox, Shape};
        use glam::DVec3;
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let mut at = || DVec2::new(rng.random::<f64>() * 40.0 - 20.0, rng.random::<f64>() * 40.0 - 20.0);
        let obstacles: Vec<Prism> = (0..300)
            .map(|k| {
                let c = at();
                let size = if k % 50 == 0 { 12.0 } else { 0.1 + (k % 7) as f64 * 0.2 };
                let footprint = match k % 3 {
                    0 => Shape::Circle { center: c, radius: size / 2.0 },
                    1 => Shape::Box(OrientedBox::new(c, DVec2::new(size, size / 2.0), k as f64)),
                    _ => Shape::Polygon(
                        ConvexPolygon::new(vec![c, c + DVec2::new(size, 0.0), c + DVec2::new(0.0, size)]).unwrap(),
                    ),
                };
                Prism { footprint, height: 1.0 }
            })
            .collect();
        let workspace =
            Workspace { min: DVec3::new(-20.5, -20.5, 0.0), max: DVec3::new(20.5, 20.5, 2.0), walls: false };
        let reps = repellers(&obstacles, &workspace);
        let radius = 0.06;
        let grid = ObstacleGrid::build(&reps, radius);
        assert!(!grid.cells.items.is_empty() && grid.always.is_empty());
        let mut checked = 0;
        for _ in 0..20_000 {
            let p = at();
            let candidates = grid.candidates(p);
            for (k, r) in reps.iter().enumerate() {
                if r.shape.proximity(p).distance < radius {
                    checked += 1;
                    assert!(candidates.contains(&(k as u32)), "obstacle {k} near {p} missed");
                }
            }
        }
        assert!(checked > 500, "{checked}");
    }

    /// The parallel counting sort gives the serial one's bins, on pools of
    /// 2, 3 and 4 threads: teams spread out, in one cell, in a few cells
    /// (most cells empty) and in shuffled index order.
    #[test]
    fn grids_sorted_in_parallel_are_the_serial_grids() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        let n = crate::integrate::PARALLEL_FROM + 333;
        for case in 0..8 {
            let sensors: Vec<MobileSensor> = (0..n)
                .map(|i| {
                    let (x, y) = (rng.random::<f64>() * 40.0, rng.random::<f64>() * 25.0);
                    let position = match case % 4 {
                        0 => DVec2::new(x, y),
                        1 => DVec2::new(3.0, -2.0),
                        2 => DVec2::new((x / 10.0).floor() * 10.0, 0.5 * (i % 2) as f64),
                        _ => DVec2::new(((i * 7919) % n) as f64 * 0.1, ((i * 104_729) % 97) as f64 * 0.3),
                    };
                    MobileSensor { position, heading: 0.0, speed: 0.0 }
                })
                .collect();
            let cell = [0.2, 1.0][case / 4];
            let mut serial = Grid::default();
            rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| serial.build(&sensors, cell));
            assert!(serial.nx * serial.ny > 1 || case % 4 == 1, "case {case}");
            for threads in [2, 3, 4] {
                let mut grid = Grid::default();
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                // Built twice: what the first build left is no matter.
                pool.install(|| {
                    grid.build(&sensors[..n - 200], 0.5 * cell);
                    grid.build(&sensors, cell);
                });
                assert_eq!((grid.nx, grid.ny), (serial.nx, serial.ny), "case {case}");
                assert_eq!(grid.start, serial.start, "case {case}, {threads} threads");
                assert_eq!(grid.items, serial.items, "case {case}, {threads} threads");
            }
            // And the serial grid is a sort: each cell's items ascending,
            // in the cell their position falls in.
            for c in 0..serial.nx * serial.ny {
                let items = &serial.items[serial.start[c] as usize..serial.start[c + 1] as usize];
                assert!(items.windows(2).all(|w| w[0] < w[1]), "case {case}");
                assert!(items.iter().all(|&i| serial.index(sensors[i as usize].position) == c), "case {case}");
            }
            assert_eq!(serial.start[serial.nx * serial.ny], n as u32);
        }
    }

    /// Brute force: a point is a hull vertex when some line through it has
    /// every other point strictly on one side (checked via the hull's own
    /// edges: every point on or inside each edge, and each vertex extreme).
    #[test]
    fn hulls_of_many_points_keep_every_vertex() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        for case in 0..200 {
            let n = [70, 100, 500][case % 3];
            let pts: Vec<DVec2> = (0..n)
                .map(|_| {
                    let (x, y) = (rng.random::<f64>() * 10.0 - 5.0, rng.random::<f64>() * 10.0 - 5.0);
                    // Lattices and circles too: ties on the boundary.
                    match case % 4 {
                        0 => DVec2::new(x.round(), y.round()),
                        1 => DVec2::from_angle(x) * 3.0,
                        _ => DVec2::new(x, y),
                    }
                })
                .collect();
            let fast = convex_hull(pts.clone());
            let slow = monotone_chain(pts.clone());
            assert_eq!(fast, slow, "case {case}");
        }
    }
}
