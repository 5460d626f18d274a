//! The navigation field of one target: Dijkstra's shortest paths over the
//! clearance map's surely-free cells, from every cell to the cells that
//! measure the target (docs/guidance.md, "The planner").
//!
//! Moves go to the 8 neighbours, so the path between two free cells' centres
//! stays inside the two cells and keeps the clearance everywhere. A move
//! into a cell closer than `prefer` (m) to an obstacle costs more, so that
//! paths run down the middle of passages where the obstacles' repulsion of
//! eq. (12) balances, rather than along their faces.

use super::map::{Cell, ClearanceMap};
use glam::DVec2;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// How much a move into a cell at clearance 0 costs beyond its length, as
/// a multiple of it: the penalty falls quadratically to 0 at `prefer`.
pub const PROXIMITY_WEIGHT: f64 = 50.0;

/// No path: the cost of a cell that cannot reach the goal.
const UNREACHED: f64 = f64::INFINITY;
const NONE: u32 = u32::MAX;

/// Shortest paths to one goal region.
#[derive(Debug, Clone, PartialEq)]
pub struct NavField {
    /// Cost to go from each cell (m, weighted), infinite when unreachable.
    cost: Vec<f64>,
    /// The next cell toward the goal, [`NONE`] at the goal or unreachable.
    next: Vec<u32>,
    /// Whether any goal cell exists.
    has_goal: bool,
}

impl NavField {
    /// The field over the cells of `map` surely free at `clearance` (m), the
    /// goal being the free cells whose centre satisfies `goal`, each move's
    /// length weighted by `1 + PROXIMITY_WEIGHT ((prefer - rho) / (prefer -
    /// clearance))^2` below `prefer` (m), and by `extra` (a per-cell multiplier, e.g. the
    /// penalties of a replan; empty for none).
    pub fn build(
        map: &ClearanceMap,
        clearance: f64,
        prefer: f64,
        extra: &[f64],
        goal: impl Fn(DVec2) -> bool,
    ) -> NavField {
        let n = map.len();
        let mut cost = vec![UNREACHED; n];
        let mut next = vec![NONE; n];
        // Ties between equal costs pop the lower cell first: deterministic.
        let mut heap = BinaryHeap::new();
        let mut has_goal = false;
        for (c, cost_c) in cost.iter_mut().enumerate() {
            if map.surely_free(c, clearance) && goal(map.centre(c)) {
                *cost_c = 0.0;
                has_goal = true;
                heap.push(Reverse((0u64, c)));
            }
        }
        // Each cell's move weight, infinite where not free: computed once.
        let scale = 1.0 / (prefer - clearance).max(f64::MIN_POSITIVE);
        let weight: Vec<f64> = (0..n)
            .map(|c| {
                if !map.surely_free(c, clearance) {
                    return f64::INFINITY;
                }
                let rho = map.rho(c);
                let near = if rho < prefer { (prefer - rho) * scale } else { 0.0 };
                (1.0 + PROXIMITY_WEIGHT * near * near) * extra.get(c).copied().unwrap_or(1.0)
            })
            .collect();
        while let Some(Reverse((bits, c))) = heap.pop() {
            let d = f64::from_bits(bits);
            if d > cost[c] {
                continue;
            }
            map.for_each_neighbour(c, |m, length| {
                // The move from m to c, weighted by where it starts.
                let candidate = d + length * weight[m];
                if candidate < cost[m] {
                    cost[m] = candidate;
                    next[m] = c as u32;
                    // Non-negative doubles order as their bits.
                    heap.push(Reverse((candidate.to_bits(), m)));
                }
            });
        }
        NavField { cost, next, has_goal }
    }

    /// Whether some free cell measures the target.
    pub fn has_goal(&self) -> bool {
        self.has_goal
    }

    /// The cost to go from cell `c` (weighted m), infinite when no path.
    pub fn cost(&self, c: Cell) -> f64 {
        self.cost[c]
    }

    /// Whether cell `c` has a path to the goal.
    pub fn reaches(&self, c: Cell) -> bool {
        self.cost[c].is_finite()
    }

    /// The cells from `c` to the goal, `c` first.
    pub fn path(&self, mut c: Cell) -> Vec<Cell> {
        let mut out = vec![c];
        while self.next[c] != NONE {
            c = self.next[c] as usize;
            out.push(c);
        }
        out
    }

    /// The reached cell nearest `p` (within `max_rings` rings of cells
    /// around its cell, nearest centre first, lower index on ties), `None`
    /// when there is none that close.
    pub fn nearest_reached(&self, map: &ClearanceMap, p: DVec2, max_rings: usize) -> Option<Cell> {
        let c = map.cell(p)?;
        if self.reaches(c) {
            return Some(c);
        }
        let (nx, ny) = map.dims();
        let (cx, cy) = ((c % nx) as isize, (c / nx) as isize);
        for ring in 1..=max_rings as isize {
            let mut best: Option<(f64, Cell)> = None;
            for y in (cy - ring)..=(cy + ring) {
                for x in (cx - ring)..=(cx + ring) {
                    let on_ring = (x - cx).abs() == ring || (y - cy).abs() == ring;
                    if !on_ring || x < 0 || y < 0 || x as usize >= nx || y as usize >= ny {
                        continue;
                    }
                    let m = y as usize * nx + x as usize;
                    if self.reaches(m) {
                        let d = map.centre(m).distance_squared(p);
                        if best.is_none_or(|(bd, bm)| d < bd || (d == bd && m < bm)) {
                            best = Some((d, m));
                        }
                    }
                }
            }
            if let Some((_, m)) = best {
                return Some(m);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::environment::{Prism, Workspace};
    use crate::geometry::{OrientedBox, Shape};
    use glam::DVec3;

    #[test]
    fn the_path_goes_around_a_wall_and_keeps_its_clearance() {
        let w = Workspace { min: DVec3::new(-2.0, -2.0, 0.0), max: DVec3::new(2.0, 2.0, 1.0), walls: true };
        // A wall across the middle with a gap near y = +1.5.
        let wall = Prism {
            footprint: Shape::Box(OrientedBox::new(DVec2::new(0.0, -0.5), DVec2::new(0.2, 3.0), 0.0)),
            height: 1.0,
        };
        let map = ClearanceMap::build(&w, std::slice::from_ref(&wall), 0.05, 0.6);
        let goal = DVec2::new(1.5, -1.0);
        let field = NavField::build(&map, 0.1, 0.3, &[], |p| p.distance(goal) < 0.2);
        let start = map.cell(DVec2::new(-1.5, -1.0)).unwrap();
        assert!(field.reaches(start));
        let path: Vec<DVec2> = field.path(start).into_iter().map(|c| map.centre(c)).collect();
        assert!(path.iter().any(|p| p.y > 1.0), "goes through the gap");
        for pair in path.windows(2) {
            // Exact distance to the wall along each move: at least the clearance.
            for k in 0..=10 {
                let q = pair[0].lerp(pair[1], k as f64 / 10.0);
                assert!(wall.footprint.proximity(q).distance >= 0.1 - 1e-12, "{q}");
            }
        }
        assert!(path.last().unwrap().distance(goal) < 0.2);
    }
}
