//! The relay term (docs/network.md, "Serving and relaying"): what keeps the
//! routers' chain to the base when the base is reached by range.
//!
//! For each link of router `r` in the relay tree ([`super::assign::relay_tree`])
//! of range `R` (`base_range` to the base, `router_range` to a router), a
//! spring pulls the router back once the link is longer than
//! [`RELAY_MARGIN`]` R`: `-k_relay (d - margin R)^+ e`, with `e` the unit xy
//! direction from the other end to the router. A router that serves no
//! sensor flies to the mean xy position of its tree neighbours,
//! `k_relay (m - q_r) - k_damp q_r'`, so that it sits between the base and
//! the routers it carries; with the base link that always holds it hovers
//! (`-k_damp q_r'`).
//!
//! Under line of sight the mean may be hidden: the router then flies to
//! the point of a grid over the workspace (at its altitude, [`RELAY_GRID`]
//! cells a side) that sees every tree neighbour within range and keeps the
//! most stretched link shortest, relative to its range ([`relay_goal`]),
//! when there is such a point.
//!
//! The term is added to the command of every controller that does not keep
//! its links itself ([`crate::router::RouterController::keeps_links`]: the
//! lambda2 router does). Apart from the goal above it sees no obstacles.

use super::assign::Hub;
use super::{BaseLink, CommsParams};
use crate::agent::MobileRouter;
use glam::{DVec2, DVec3};

/// A tree link pulls once it is longer than this fraction of its range.
pub const RELAY_MARGIN: f64 = 0.8;
/// `k_relay` (1/s^2).
pub const RELAY_GAIN: f64 = 2.0;
/// `k_damp` (1/s), for routers that serve nobody.
pub const RELAY_DAMPING: f64 = 2.0;
/// Cells a side of the grid [`relay_goal`] searches.
pub const RELAY_GRID: usize = 48;

/// The range of a tree link to `h` (m).
fn range_to(h: Hub, comms: &CommsParams) -> f64 {
    match (h, comms.base_link) {
        (Hub::Base, BaseLink::Always) => f64::INFINITY,
        (Hub::Base, BaseLink::Range(range)) => range,
        (Hub::Router(_), _) => comms.router_range,
    }
}

/// Under line of sight, where idle router `r` should relay from: the grid
/// point over the workspace's xy box `[lo, hi]` (at the router's altitude)
/// that sees every tree neighbour within range and minimises the largest
/// `distance / range`; `None` when no point does (or the tree is empty).
pub fn relay_goal(
    r: usize,
    routers: &[MobileRouter],
    base: DVec3,
    comms: &CommsParams,
    tree: &[Hub],
    obstacles: &[crate::environment::Prism],
    (lo, hi): (DVec2, DVec2),
) -> Option<DVec2> {
    if tree.is_empty() {
        return None;
    }
    let z = routers[r].position.z;
    let ends: Vec<(DVec3, f64)> = tree
        .iter()
        .map(|&h| match h {
            Hub::Base => (base, range_to(h, comms)),
            Hub::Router(s) => (routers[s].position, range_to(h, comms)),
        })
        .collect();
    let mut best: Option<(f64, DVec2)> = None;
    for a in 0..RELAY_GRID {
        for b in 0..RELAY_GRID {
            let t = DVec2::new((a as f64 + 0.5) / RELAY_GRID as f64, (b as f64 + 0.5) / RELAY_GRID as f64);
            let c = (lo + (hi - lo) * t).extend(z);
            let mut worst = 0.0_f64;
            for &(p, range) in &ends {
                let stretch = c.distance(p) / range;
                if stretch >= 1.0 || super::sight::crossings(obstacles, c, p) > 0 {
                    worst = f64::INFINITY;
                    break;
                }
                worst = worst.max(stretch);
            }
            if worst.is_finite() && best.is_none_or(|(w, _)| worst < w) {
                best = Some((worst, c.truncate()));
            }
        }
    }
    best.map(|(_, c)| c)
}

/// The relay term of router `r` (m/s^2): the springs of its tree links,
/// plus, when `idle` (it serves no sensor), the flight to `goal` (from
/// [`relay_goal`]) or else its neighbours' mean, and the damping. `u_z = 0`.
pub fn relay_command(
    r: usize,
    routers: &[MobileRouter],
    base: DVec3,
    comms: &CommsParams,
    tree: &[Hub],
    idle: Option<Option<DVec2>>,
) -> DVec3 {
    let q = routers[r].position;
    let mut u = DVec2::ZERO;
    let mut mean = DVec2::ZERO;
    for &h in tree {
        let range = range_to(h, comms);
        let p = match h {
            Hub::Base => base,
            Hub::Router(s) => routers[s].position,
        };
        mean += p.truncate();
        let d = q.distance(p);
        let xy = (q - p).truncate();
        if range.is_finite() && d > RELAY_MARGIN * range && xy.length() > 0.0 {
            u -= xy / xy.length() * (RELAY_GAIN * (d - RELAY_MARGIN * range));
        }
    }
    if let Some(goal) = idle {
        if let Some(goal) = goal.or((!tree.is_empty()).then(|| mean / tree.len() as f64)) {
            u += (goal - q.truncate()) * RELAY_GAIN;
        }
        u -= routers[r].velocity.truncate() * RELAY_DAMPING;
    }
    u.extend(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, vx: f64) -> MobileRouter {
        MobileRouter { position: DVec3::new(x, 0.0, 1.0), velocity: DVec3::new(vx, 0.0, 0.0) }
    }

    #[test]
    fn springs_pull_only_beyond_the_margin_and_idle_routers_sit_between() {
        let comms = CommsParams { router_range: 2.0, base_link: BaseLink::Range(2.0), ..CommsParams::DEFAULT };
        let base = DVec3::new(0.0, 0.0, 1.0);
        // Router 0 at x = 1 (idle, between base and router 1 at x = 3).
        let routers = [at(1.0, 0.5), at(3.0, 0.0)];
        let tree0 = [Hub::Base, Hub::Router(1)];
        // Links of 1 m and 2 m: the second is 0.4 m past 0.8 * 2 m, pulling
        // toward +x by 2 * 0.4; the mean of neighbours is x = 1.5, 0.5 away:
        // 2 * 0.5; damping -2 * 0.5.
        let u = relay_command(0, &routers, base, &comms, &tree0, Some(None));
        assert!((u - DVec3::new(0.8 + 1.0 - 1.0, 0.0, 0.0)).length() < 1e-12, "{u}");
        // Router 1 serves sensors: only its spring, toward router 0.
        let u = relay_command(1, &routers, base, &comms, &[Hub::Router(0)], None);
        assert!((u - DVec3::new(-0.8, 0.0, 0.0)).length() < 1e-12, "{u}");
        // Within the margin: nothing.
        assert_eq!(relay_command(1, &[at(1.0, 0.0), at(2.5, 0.0)], base, &comms, &[Hub::Router(0)], None), DVec3::ZERO);
    }

    #[test]
    fn under_line_of_sight_the_relay_goes_round_the_wall() {
        use crate::environment::Prism;
        use crate::geometry::{OrientedBox, Shape};
        // A tall wall at x = 0 from y = -1 up; base at (-1, 0.5), router 1
        // at (1, 0.5): the mean (0, 0.5) is inside the wall's shadow; the
        // goal must see both ends, through the open side y < -1.
        let wall = Prism {
            footprint: Shape::Box(OrientedBox::new(DVec2::new(0.0, 1.0), DVec2::new(0.1, 4.0), 0.0)),
            height: 3.0,
        };
        let comms = CommsParams {
            line_of_sight: true,
            router_range: 3.0,
            base_link: BaseLink::Range(3.0),
            ..CommsParams::DEFAULT
        };
        let routers = [at(0.0, 0.0), MobileRouter { position: DVec3::new(1.0, 0.5, 1.0), velocity: DVec3::ZERO }];
        let base = DVec3::new(-1.0, 0.5, 1.0);
        let goal = relay_goal(
            0,
            &routers,
            base,
            &comms,
            &[Hub::Base, Hub::Router(1)],
            std::slice::from_ref(&wall),
            (DVec2::splat(-2.0), DVec2::splat(2.0)),
        )
        .unwrap();
        assert!(goal.y < -1.0, "{goal}");
        let g3 = goal.extend(1.0);
        assert!(
            !super::super::sight::blocks(&wall, g3, base)
                && !super::super::sight::blocks(&wall, g3, routers[1].position)
        );
    }
}
