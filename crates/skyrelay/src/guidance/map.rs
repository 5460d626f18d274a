//! The clearance map: a grid over the workspace holding, at each cell's
//! centre, the distance `rho` (m) to the nearest obstacle (and wall, when
//! walls are on), capped. `rho` is 1-Lipschitz, so a cell's value bounds
//! the clearance of every point in it from below and above by half the
//! cell's diagonal; the planner and the reachability check use those
//! bounds, never an unchecked sample (docs/guidance.md, "The map").

use crate::environment::{Prism, Workspace};
use glam::DVec2;

/// The most cells a map has: a finer `resolution` than this allows over a
/// large workspace is coarsened to fit (about 32 MB of distances).
pub const MAX_CELLS: usize = 1 << 22;

/// The most obstacle-cell distance evaluations a map costs (about a
/// second): beyond, its cells are coarsened until they fit.
pub const MAX_WORK: f64 = 5e7;

/// A cell's index, `iy * nx + ix`.
pub type Cell = usize;

/// The capped distance field of the obstacles over the workspace.
#[derive(Debug, Clone, PartialEq)]
pub struct ClearanceMap {
    origin: DVec2,
    /// Cell side along x and y (m): the workspace's extent divided evenly.
    step: DVec2,
    nx: usize,
    ny: usize,
    /// Half of a cell's diagonal (m): the most a point lies from its
    /// cell's centre.
    half_diagonal: f64,
    /// `min(rho(centre), cap)` per cell (m).
    rho: Vec<f64>,
    cap: f64,
}

impl ClearanceMap {
    /// The map of `obstacles` (and the walls when `workspace.walls`) over the
    /// footprint of `workspace`, with cells of side about `resolution` (m)
    /// (coarser when [`MAX_CELLS`] or [`MAX_WORK`] requires) and distances exact up to `cap`
    /// (m) plus a cell's diagonal (so that a cell at `cap` is known to be
    /// free at `cap`). Each obstacle touches only the cells within `cap` of its
    /// bounding box, so the cost is the cells near obstacles, not cells x
    /// obstacles.
    pub fn build(workspace: &Workspace, obstacles: &[Prism], resolution: f64, cap: f64) -> ClearanceMap {
        let origin = workspace.min.truncate();
        let size = workspace.max.truncate() - origin;
        let coarsest = (size.x * size.y / MAX_CELLS as f64).sqrt() * 1.001;
        let mut h = resolution.max(coarsest);
        // Coarser still while the obstacles' cells would cost more than
        // MAX_WORK distance evaluations (many large obstacles).
        for _ in 0..8 {
            let work: f64 = obstacles
                .iter()
                .filter_map(|o| o.footprint.bounds())
                .map(|(lo, hi)| {
                    let e = (hi - lo + DVec2::splat(2.0 * cap)).min(size) / h + 2.0;
                    e.x * e.y
                })
                .sum();
            if work <= MAX_WORK {
                break;
            }
            h *= (work / MAX_WORK).sqrt() * 1.01;
        }
        let nx = ((size.x / h).ceil() as usize).clamp(1, MAX_CELLS);
        let ny = ((size.y / h).ceil() as usize).clamp(1, MAX_CELLS / nx);
        let step = DVec2::new(size.x / nx as f64, size.y / ny as f64);
        let cap = cap + step.length();
        let mut map =
            ClearanceMap { origin, step, nx, ny, half_diagonal: 0.5 * step.length(), rho: vec![cap; nx * ny], cap };
        if workspace.walls {
            let (lo, hi) = (origin, workspace.max.truncate());
            for c in 0..map.rho.len() {
                let p = map.centre(c);
                let wall = (p.x - lo.x).min(hi.x - p.x).min(p.y - lo.y).min(hi.y - p.y);
                map.rho[c] = wall.min(cap);
            }
        }
        for o in obstacles {
            let Some((lo, hi)) = o.footprint.bounds() else { continue };
            let (x0, y0) = map.clamped(lo - DVec2::splat(cap));
            let (x1, y1) = map.clamped(hi + DVec2::splat(cap));
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    let c = iy * nx + ix;
                    let d = o.footprint.proximity(map.centre(c)).distance;
                    if d < map.rho[c] {
                        map.rho[c] = d;
                    }
                }
            }
        }
        map
    }

    /// Columns and rows.
    pub fn dims(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Cell side along x and y (m).
    pub fn step(&self) -> DVec2 {
        self.step
    }

    /// Half a cell's diagonal (m).
    pub fn half_diagonal(&self) -> f64 {
        self.half_diagonal
    }

    /// The distance cap (m).
    pub fn cap(&self) -> f64 {
        self.cap
    }

    /// The number of cells.
    pub fn len(&self) -> usize {
        self.rho.len()
    }

    /// Whether the map has no cell (never: at least one).
    pub fn is_empty(&self) -> bool {
        self.rho.is_empty()
    }

    /// The centre of cell `c` (m).
    pub fn centre(&self, c: Cell) -> DVec2 {
        let (ix, iy) = (c % self.nx, c / self.nx);
        self.origin + DVec2::new((ix as f64 + 0.5) * self.step.x, (iy as f64 + 0.5) * self.step.y)
    }

    /// `min(rho, cap)` at the centre of cell `c` (m).
    pub fn rho(&self, c: Cell) -> f64 {
        self.rho[c]
    }

    /// Column and row of the cell holding `p`, clamped to the grid.
    fn clamped(&self, p: DVec2) -> (usize, usize) {
        let q = (p - self.origin) / self.step;
        let ix = (q.x.floor().max(0.0) as usize).min(self.nx - 1);
        let iy = (q.y.floor().max(0.0) as usize).min(self.ny - 1);
        (ix, iy)
    }

    /// The cell holding `p`, `None` outside the workspace's footprint.
    pub fn cell(&self, p: DVec2) -> Option<Cell> {
        let q = (p - self.origin) / self.step;
        let inside = q.x >= 0.0 && q.y >= 0.0 && q.x <= self.nx as f64 && q.y <= self.ny as f64;
        inside.then(|| {
            let (ix, iy) = self.clamped(p);
            iy * self.nx + ix
        })
    }

    /// Calls `visit` with each of the 8 neighbours of `c` and the distance
    /// between the centres (m) (a loop, not an iterator: Dijkstra's inner
    /// loop, 15 % faster so).
    #[inline]
    pub fn for_each_neighbour(&self, c: Cell, mut visit: impl FnMut(Cell, f64)) {
        const MOVES: [(isize, isize); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, 1), (1, -1), (-1, -1)];
        let (sx, sy, diagonal) = (self.step.x, self.step.y, self.step.length());
        let lengths = [sx, sx, sy, sy, diagonal, diagonal, diagonal, diagonal];
        let (ix, iy) = ((c % self.nx) as isize, (c / self.nx) as isize);
        for (&(dx, dy), &length) in MOVES.iter().zip(&lengths) {
            let (x, y) = (ix + dx, iy + dy);
            if x >= 0 && y >= 0 && (x as usize) < self.nx && (y as usize) < self.ny {
                visit(y as usize * self.nx + x as usize, length);
            }
        }
    }

    /// Whether every point of cell `c` has clearance at least `clearance`
    /// (m): `rho(centre) - half diagonal >= clearance` (Lipschitz).
    pub fn surely_free(&self, c: Cell, clearance: f64) -> bool {
        self.rho[c] - self.half_diagonal >= clearance
    }

    /// Whether some point of cell `c` may have clearance `clearance`: false
    /// proves that none has (`rho(centre) + half diagonal < clearance`).
    pub fn possibly_free(&self, c: Cell, clearance: f64) -> bool {
        self.rho[c] + self.half_diagonal >= clearance
    }

    /// A lower bound of `rho(p)` (m), 0 outside the workspace.
    pub fn lower_bound(&self, p: DVec2) -> f64 {
        self.cell(p).map_or(0.0, |c| self.rho[c] - self.half_diagonal)
    }

    /// Whether every point of the segment `a`-`b` has clearance at least
    /// `clearance` (m), proved from samples half a cell apart: a point of
    /// the segment lies within half a spacing of a sample, so there `rho` is
    /// at least the sample's bound less half the spacing. May say no to a
    /// segment that is clear by less than about a cell.
    pub fn segment_clear(&self, a: DVec2, b: DVec2, clearance: f64) -> bool {
        let length = a.distance(b);
        let n = (2.0 * length / self.step.min_element()).ceil().max(1.0);
        let spacing = length / n;
        let n = n as usize;
        (0..=n).all(|k| self.lower_bound(a.lerp(b, k as f64 / n as f64)) - 0.5 * spacing >= clearance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;
    use glam::DVec3;

    fn square_room() -> Workspace {
        Workspace { min: DVec3::new(-1.0, -1.0, 0.0), max: DVec3::new(1.0, 1.0, 1.0), walls: true }
    }

    #[test]
    fn distances_at_centres_are_exact_up_to_the_cap() {
        let disc = Prism { footprint: Shape::Circle { center: DVec2::ZERO, radius: 0.2 }, height: 1.0 };
        let map = ClearanceMap::build(&square_room(), &[disc], 0.1, 0.5);
        let cap = 0.5 + 0.1 * 2f64.sqrt();
        assert!((map.cap() - cap).abs() < 1e-12);
        assert_eq!(map.dims(), (20, 20));
        for c in 0..map.len() {
            let p = map.centre(c);
            let wall = (1.0 - p.x.abs()).min(1.0 - p.y.abs());
            let expected = (p.length() - 0.2).max(0.0).min(wall).min(cap);
            assert!((map.rho(c) - expected).abs() < 1e-12, "{p}: {} vs {expected}", map.rho(c));
        }
    }

    #[test]
    fn segments_are_clear_only_when_every_point_is() {
        let disc = Prism { footprint: Shape::Circle { center: DVec2::ZERO, radius: 0.2 }, height: 1.0 };
        let map = ClearanceMap::build(&square_room(), &[disc], 0.02, 1.0);
        // Through the disc: blocked; beside it at 0.4 m from the centre: 0.2 m clear.
        assert!(!map.segment_clear(DVec2::new(-0.7, 0.0), DVec2::new(0.7, 0.0), 0.05));
        assert!(map.segment_clear(DVec2::new(-0.7, 0.4), DVec2::new(0.7, 0.4), 0.1));
        assert!(!map.segment_clear(DVec2::new(-0.7, 0.4), DVec2::new(0.7, 0.4), 0.25));
        // Outside the workspace nothing is clear.
        assert!(!map.segment_clear(DVec2::new(-0.5, 0.5), DVec2::new(-1.5, 0.5), 0.0));
    }

    #[test]
    fn many_large_obstacles_are_coarsened_to_the_work_budget() {
        let w = Workspace { min: DVec3::ZERO, max: DVec3::new(1e3, 1e3, 1.0), walls: true };
        let big = Prism { footprint: Shape::Circle { center: DVec2::splat(500.0), radius: 800.0 }, height: 1.0 };
        let started = std::time::Instant::now();
        let map = ClearanceMap::build(&w, &vec![big; 10_000], 0.05, 0.3);
        // 10,000 obstacles over the whole map: each visits every cell, so
        // the cells number at most MAX_WORK / 10,000.
        assert!(map.len() as f64 * 10_000.0 <= 1.1 * MAX_WORK, "{} cells", map.len());
        assert!(started.elapsed().as_secs_f64() < 30.0);
    }

    #[test]
    fn a_huge_workspace_is_coarsened_to_the_cell_budget() {
        let w = Workspace { min: DVec3::ZERO, max: DVec3::new(1e4, 1e4, 1.0), walls: false };
        let map = ClearanceMap::build(&w, &[], 0.01, 1.0);
        assert!(map.len() <= MAX_CELLS && map.len() > MAX_CELLS / 2, "{}", map.len());
    }
}
