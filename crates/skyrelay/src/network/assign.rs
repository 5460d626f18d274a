//! Which router serves which sensor, and which links the routers keep to
//! carry them to the base (docs/network.md, "Serving and relaying").
//!
//! - **Serving.** A sensor may be served by the routers of its group; a
//!   group no router names is served by the routers without a group; with
//!   none of those either, by every router. Among them it stays with its
//!   router until another is nearer (xy) by more than
//!   [`Assignment::HYSTERESIS`] of the current router's coverage radius,
//!   so that two routers near the team do not trade a sensor back and forth
//!   every step. At `t = 0` each sensor takes its nearest (the lower index
//!   on a tie).
//! - **Relaying.** When the base is reached by range, the links to keep
//!   are a minimum spanning tree of the base and the routers (3-D
//!   distance, Prim's algorithm from the base, the lower index on ties).
//!   The tree is rebuilt each step; its edges change only where two
//!   layouts' total lengths cross.

use crate::agent::MobileRouter;
use glam::DVec3;

/// The serving router of each sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Per sensor, the routers that may serve it.
    eligible: Vec<Vec<usize>>,
    /// Per sensor, its router (index into the routers).
    pub serving: Vec<usize>,
}

impl Assignment {
    /// A sensor changes router when another is nearer by this fraction of
    /// its current router's coverage radius.
    pub const HYSTERESIS: f64 = 0.25;

    /// The assignment of sensors of groups `sensor_groups` (group index per
    /// sensor) to routers of groups `router_groups` (`None`: no group), at
    /// the start; call [`Assignment::update`] before each use.
    pub fn new(sensor_groups: &[usize], router_groups: &[Option<usize>]) -> Assignment {
        let eligible = sensor_groups
            .iter()
            .map(|&g| {
                let own: Vec<usize> = (0..router_groups.len()).filter(|&r| router_groups[r] == Some(g)).collect();
                if !own.is_empty() {
                    return own;
                }
                let free: Vec<usize> = (0..router_groups.len()).filter(|&r| router_groups[r].is_none()).collect();
                if !free.is_empty() { free } else { (0..router_groups.len()).collect() }
            })
            .collect();
        Assignment { eligible, serving: vec![usize::MAX; sensor_groups.len()] }
    }

    /// Updates the serving routers from the xy distances `distances[r * L +
    /// i]` (m) and each router's coverage radius (m).
    pub fn update(&mut self, distances: &[f64], coverage_radii: &[f64]) {
        let l = self.serving.len();
        for (i, (serving, eligible)) in self.serving.iter_mut().zip(&self.eligible).enumerate() {
            let d = |r: usize| distances[r * l + i];
            // The nearest eligible router, the lower index on a tie.
            let nearest = eligible.iter().copied().fold(eligible[0], |best, r| if d(r) < d(best) { r } else { best });
            // Unassigned (the start), or another clearly nearer.
            if *serving == usize::MAX || d(nearest) < d(*serving) - Self::HYSTERESIS * coverage_radii[*serving] {
                *serving = nearest;
            }
        }
    }

    /// The routers that may serve sensor `i`.
    pub fn eligible(&self, i: usize) -> &[usize] {
        &self.eligible[i]
    }

    /// The sensors router `r` serves, in order.
    pub fn served_by(&self, r: usize) -> impl Iterator<Item = usize> + '_ {
        self.serving.iter().enumerate().filter(move |(_, s)| **s == r).map(|(i, _)| i)
    }
}

/// A node of the backbone: the base or a router.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hub {
    /// The base station.
    Base,
    /// Router `k` (0-based).
    Router(usize),
}

/// The minimum spanning tree of the base and the routers (3-D distance,
/// Prim from the base, the lower index on ties): for each router, its
/// neighbours in the tree.
pub fn relay_tree(base: DVec3, routers: &[MobileRouter]) -> Vec<Vec<Hub>> {
    let k = routers.len();
    let pos = |h: Hub| match h {
        Hub::Base => base,
        Hub::Router(r) => routers[r].position,
    };
    let mut neighbours = vec![Vec::new(); k];
    let mut in_tree = vec![false; k];
    // Best link of each router to the tree so far.
    let mut best: Vec<(f64, Hub)> = routers.iter().map(|r| (r.position.distance(base), Hub::Base)).collect();
    for _ in 0..k {
        let next = (0..k).filter(|&r| !in_tree[r]).fold(None, |acc: Option<usize>, r| match acc {
            Some(a) if best[a].0 <= best[r].0 => Some(a),
            _ => Some(r),
        });
        let Some(r) = next else { break };
        in_tree[r] = true;
        let parent = best[r].1;
        neighbours[r].push(parent);
        if let Hub::Router(p) = parent {
            neighbours[p].push(Hub::Router(r));
        }
        for s in 0..k {
            let d = routers[s].position.distance(pos(Hub::Router(r)));
            if !in_tree[s] && d < best[s].0 {
                best[s] = (d, Hub::Router(r));
            }
        }
    }
    neighbours
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensors_stay_with_their_router_until_another_is_clearly_nearer() {
        let mut a = Assignment::new(&[0, 0], &[None, None]);
        // Router 0 at distance 1.0 / 2.0 from sensors 0 / 1; router 1 at 1.1 / 0.5.
        a.update(&[1.0, 2.0, 1.1, 0.5], &[1.0, 1.0]);
        assert_eq!(a.serving, [0, 1]);
        // Router 1 comes nearer to sensor 0 by 0.2 m < 0.25 m: it stays.
        a.update(&[1.0, 2.0, 0.8, 0.5], &[1.0, 1.0]);
        assert_eq!(a.serving, [0, 1]);
        // By 0.3 m: it moves.
        a.update(&[1.0, 2.0, 0.7, 0.5], &[1.0, 1.0]);
        assert_eq!(a.serving, [1, 1]);
        assert_eq!(a.served_by(1).collect::<Vec<_>>(), [0, 1]);
    }

    #[test]
    fn groups_are_served_by_their_own_routers() {
        // Sensor 0 in group 0, sensor 1 in group 1, sensor 2 in group 2 (no router).
        let mut a = Assignment::new(&[0, 1, 2], &[Some(1), Some(0), None]);
        // Distances router-major: router 0 nearest to everyone.
        a.update(&[0.1, 0.1, 0.1, 5.0, 5.0, 5.0, 9.0, 9.0, 9.0], &[1.0; 3]);
        assert_eq!(a.serving, [1, 0, 2]);
    }

    #[test]
    fn the_relay_tree_chains_routers_to_the_base() {
        let at = |x: f64| MobileRouter { position: DVec3::new(x, 0.0, 1.0), velocity: DVec3::ZERO };
        let tree = relay_tree(DVec3::ZERO, &[at(4.0), at(2.0)]);
        assert_eq!(tree[1], [Hub::Base, Hub::Router(0)]);
        assert_eq!(tree[0], [Hub::Router(1)]);
    }
}
