//! The connectivity-maintenance router (`controller = "lambda2"`): each
//! router climbs the algebraic connectivity of a smooth version of the
//! network's graph, after Sabattini, Chopra and Secchi, "Decentralized
//! connectivity maintenance for cooperative control of mobile robotic
//! systems", IJRR 32(12), 2013 (docs/network.md, "Controllers").
//!
//! The graph: the base, every router, and every sensor linked to the router
//! that serves it ([`crate::network::assign`]). A link of range `R` (the
//! serving router's coverage radius for a sensor, xy distance; `router_range`
//! and, with `base_link = "range"`, `base_range` for the others, 3-D
//! distance) has the smooth weight
//! `w(rho) = 1 / (1 + exp((rho - reach R) / (softness R)))`: 1 well inside,
//! 1/2 at `reach R`, vanishing beyond `R`. An unlimited range, and the base
//! link that always holds, weigh 1.
//!
//! With `lambda2~` and the unit Fiedler vector `v` of that graph, the
//! gradient with respect to router `r`'s xy position is
//! `d lambda2~ / d q_r = sum_j (d w_rj / d q_r) (v_r - v_j)^2` (the
//! eigenvalue's first-order perturbation), and the control
//! `u_r = k_p grad ln lambda2~ - k_d q_r'` in the xy plane, scaled down to
//! `|u_r| <= accel`, `u_z = 0`. Ascending `ln lambda2~` is Sabattini's
//! barrier idea in its simplest form: the pull grows as the graph weakens,
//! whatever the team's size.
//!
//! Unlike the paper's decentralised estimator, the Fiedler vector is
//! computed exactly each step from the whole state (the simulator is
//! centralised); the smooth graph sees no obstacles, so under line of sight
//! it may hold a link that a prism blocks.

use super::{Gain, RouterContext, RouterController};
use crate::network::BaseLink;
use crate::network::spectral::{Edge, fiedler};
use glam::{DVec2, DVec3};

/// Gains of the lambda2 router (`lambda2 = { ... }`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lambda2Gains {
    /// `k_p` (m^2/s^2): gain on `grad ln lambda2~`; default 0.3.
    pub kp: f64,
    /// `k_d` (1/s): velocity damping; default 1.5.
    pub kd: f64,
    /// Where a link's weight is 1/2, as a fraction of its range; default
    /// 0.7.
    pub reach: f64,
    /// The width of the weight's fall, as a fraction of its range; default
    /// 0.06.
    pub softness: f64,
    /// The largest acceleration (m/s^2); default 5.
    pub accel: f64,
}

impl Lambda2Gains {
    /// The defaults documented on each field.
    pub const DEFAULT: Lambda2Gains = Lambda2Gains { kp: 0.3, kd: 1.5, reach: 0.7, softness: 0.06, accel: 5.0 };

    /// The keys of `lambda2 = { ... }`, defaulting to [`Self::DEFAULT`].
    pub const KEYS: [Gain; 5] = [
        Gain { key: "kp", default: 0.3 },
        Gain { key: "kd", default: 1.5 },
        Gain { key: "reach", default: 0.7 },
        Gain { key: "softness", default: 0.06 },
        Gain { key: "accel", default: 5.0 },
    ];

    /// The gains from their values in the order of [`Self::KEYS`].
    pub fn from_values([kp, kd, reach, softness, accel]: [f64; 5]) -> Self {
        Lambda2Gains { kp, kd, reach, softness, accel }
    }

    /// The values in the order of [`Self::KEYS`].
    pub fn values(&self) -> [f64; 5] {
        [self.kp, self.kd, self.reach, self.softness, self.accel]
    }

    /// The smooth weight of a link of `range` at distance `rho` (m), and
    /// its derivative `dw / d rho` (1/m).
    pub fn weight(&self, rho: f64, range: f64) -> (f64, f64) {
        if !range.is_finite() {
            return (1.0, 0.0);
        }
        let s = self.softness * range;
        let w = 1.0 / (1.0 + ((rho - self.reach * range) / s).exp());
        (w, -w * (1.0 - w) / s)
    }
}

/// The lambda2 router as a [`RouterController`].
#[derive(Debug, Clone, PartialEq)]
pub struct Lambda2Router {
    /// Its gains.
    pub gains: Lambda2Gains,
    edges: Vec<Edge>,
}

impl Lambda2Router {
    /// A router with `gains`.
    pub fn new(gains: Lambda2Gains) -> Self {
        Lambda2Router { gains, edges: Vec::new() }
    }
}

/// One link of the smooth graph: its ends and the gradient of its weight
/// with respect to the xy position of its router end `r` (if it has one
/// of interest).
struct SmoothLink {
    a: usize,
    b: usize,
    w: f64,
    /// `(router, d w / d q_router)` for each router end.
    grads: [(usize, DVec2); 2],
}

impl RouterController for Lambda2Router {
    fn name(&self) -> &str {
        "lambda2"
    }

    fn keeps_links(&self) -> bool {
        true
    }

    fn control(&mut self, cx: &RouterContext<'_>) -> DVec3 {
        let me = cx.id.0;
        let router = cx.router();
        let g = &self.gains;
        let links = smooth_links(cx, g);
        self.edges.clear();
        self.edges.extend(links.iter().map(|l| (l.a, l.b, l.w)));
        let n = 1 + cx.routers.len() + cx.network.map_or(cx.sensors.len(), |n| n.all_sensors.len());
        let mut grad = DVec2::ZERO;
        if let Some((lambda, v)) = fiedler(n, &self.edges)
            && lambda > f64::MIN_POSITIVE
        {
            for l in &links {
                let diff = v[l.a] - v[l.b];
                for &(r, dw) in &l.grads {
                    if r == me {
                        grad += dw * (diff * diff);
                    }
                }
            }
            grad /= lambda;
        }
        let u = grad * g.kp - router.velocity.truncate() * g.kd;
        let u = if u.length() > g.accel { u * (g.accel / u.length()) } else { u };
        u.extend(0.0)
    }
}

/// The smooth graph's links (nodes: base 0, router `k` at `1 + k`, sensor
/// `i` at `1 + K + i`).
fn smooth_links(cx: &RouterContext<'_>, g: &Lambda2Gains) -> Vec<SmoothLink> {
    let k = cx.routers.len();
    let none = (usize::MAX, DVec2::ZERO);
    let mut links = Vec::new();
    let (base, router_range, base_range) = match cx.network {
        Some(n) => (
            n.base_station,
            n.comms.router_range,
            match n.comms.base_link {
                BaseLink::Always => f64::INFINITY,
                BaseLink::Range(r) => r,
            },
        ),
        None => (DVec3::ZERO, f64::INFINITY, f64::INFINITY),
    };
    for (r, router) in cx.routers.iter().enumerate() {
        let q = router.position;
        let d = q.distance(base);
        let (w, dw) = g.weight(d, base_range);
        let dir = if d > 0.0 { (q - base).truncate() / d } else { DVec2::ZERO };
        links.push(SmoothLink { a: 0, b: 1 + r, w, grads: [(r, dir * dw), none] });
        for (s, other) in cx.routers.iter().enumerate().skip(r + 1) {
            let p = other.position;
            let d = q.distance(p);
            let (w, dw) = g.weight(d, router_range);
            let dir = if d > 0.0 { (q - p).truncate() / d } else { DVec2::ZERO };
            links.push(SmoothLink { a: 1 + r, b: 1 + s, w, grads: [(r, dir * dw), (s, -dir * dw)] });
        }
    }
    // Sensors, each with its serving router.
    let mut sensor_link = |i: usize, r: usize, p: DVec2, radius: f64| {
        let q = cx.routers[r].position.truncate();
        let d = q.distance(p);
        let (w, dw) = g.weight(d, radius);
        let dir = if d > 0.0 { (q - p) / d } else { DVec2::ZERO };
        // A weight that underflows to 0 would cut the graph: keep a floor.
        links.push(SmoothLink { a: 1 + r, b: 1 + k + i, w: w.max(1e-12), grads: [(r, dir * dw), none] });
    };
    match cx.network {
        Some(n) => {
            for (i, (s, &r)) in n.all_sensors.iter().zip(n.serving).enumerate() {
                sensor_link(i, r, s.position, n.coverage_radii[r]);
            }
        }
        None => {
            for (i, s) in cx.sensors.iter().enumerate() {
                sensor_link(i, cx.id.0, s.position, cx.coverage_radius);
            }
        }
    }
    for l in &mut links {
        l.w = l.w.max(1e-12);
    }
    links
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_weight_falls_smoothly_through_one_half() {
        let g = Lambda2Gains::DEFAULT;
        let (w, dw) = g.weight(0.7, 1.0);
        assert!((w - 0.5).abs() < 1e-15);
        // dw/drho = -w (1 - w) / s = -0.25 / 0.06.
        assert!((dw + 0.25 / 0.06).abs() < 1e-12);
        assert!(g.weight(0.0, 1.0).0 > 0.9999);
        assert!(g.weight(1.0, 1.0).0 < 0.01);
        assert_eq!(g.weight(5.0, f64::INFINITY), (1.0, 0.0));
        // The derivative against a central difference.
        let h = 1e-6;
        let numeric = (g.weight(0.75 + h, 1.0).0 - g.weight(0.75 - h, 1.0).0) / (2.0 * h);
        assert!((numeric - g.weight(0.75, 1.0).1).abs() < 1e-6);
    }
}
