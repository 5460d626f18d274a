//! The network of base, routers and sensors (docs/network.md): which links
//! hold, the graph they make, and what it says about connectivity.
//!
//! Nodes are the base station, the routers and the sensors. Sensors talk
//! through routers (Def. 3.1), so every link joins a router to a sensor, to
//! another router or to the base:
//! - **sensor-router**: under the `disk` model, the sensor's xy distance to
//!   the router is below that router's coverage radius (Def. 3.2, open);
//!   under `path_loss`, the received power of the log-distance model
//!   ([`PathLoss::received_dbm`]) reaches the sensitivity;
//! - **router-router**: 3-D distance below `router_range` (and, under
//!   `path_loss`, the received power reaches the sensitivity);
//! - **router-base**: always (the paper's assumption), or like a
//!   router-router link with `base_range`.
//!
//! With `line_of_sight`, any link whose segment passes through an obstacle
//! prism is blocked ([`sight`]). Each step [`Network::evaluate`] records, per
//! sensor, `covered` (a link to at least one router) and `connected` (a path
//! to the base), the number of connected components of the whole graph and
//! its algebraic connectivity `lambda2` ([`spectral`]), unweighted under
//! the disk model and weighted by link quality ([`PathLoss::quality`])
//! under path loss.

pub mod assign;
pub mod relay;
pub mod sight;
pub mod spectral;
pub mod stage;

use crate::agent::{MobileRouter, MobileSensor};
use crate::environment::Prism;
use glam::DVec3;

/// The link model of `[comms] model`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkModel {
    /// Coverage disks, Defs. 3.1-3.3: every link has weight 1.
    Disk,
    /// The log-distance path-loss model, links weighted by quality.
    PathLoss(PathLoss),
}

/// The log-distance path-loss model (Rappaport, *Wireless Communications*,
/// 2nd ed., eq. 4.69, with a per-obstacle attenuation as in the
/// multi-wall model): received power
/// `P = tx_power_dbm - ref_loss_db - 10 exponent log10(d / 1 m) -
/// obstacle_loss_db x (obstacles crossed)` (dBm). Also `scene.json`'s
/// `network.path_loss`, with these keys.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathLoss {
    /// Transmit power (dBm); default 0 dBm, a typical IEEE 802.15.4 radio.
    pub tx_power_dbm: f64,
    /// Loss at the 1 m reference distance (dB); default 40 dB, free space at
    /// 2.4 GHz (`20 log10(4 pi / lambda)`, lambda = 0.125 m).
    pub ref_loss_db: f64,
    /// Path-loss exponent; default 3.0, between free space (2) and an
    /// obstructed building (4-6, Rappaport Table 4.2).
    pub exponent: f64,
    /// Loss per obstacle crossed (dB); default 10 dB, a concrete wall at
    /// 2.4 GHz.
    pub obstacle_loss_db: f64,
    /// Receiver sensitivity (dBm): a link holds when `P >= sensitivity`;
    /// default -85 dBm, the IEEE 802.15.4 (2.4 GHz) requirement.
    pub sensitivity_dbm: f64,
    /// The margin above sensitivity at which a link counts as perfect (dB),
    /// for its quality; default 10 dB.
    pub fade_margin_db: f64,
}

impl PathLoss {
    /// The defaults documented on each field.
    pub const DEFAULT: PathLoss = PathLoss {
        tx_power_dbm: 0.0,
        ref_loss_db: 40.0,
        exponent: 3.0,
        obstacle_loss_db: 10.0,
        sensitivity_dbm: -85.0,
        fade_margin_db: 10.0,
    };

    /// The received power (dBm) over a 3-D distance `d` (m) through
    /// `crossed` obstacles. `d = 0` gives `+inf` (the model's log).
    pub fn received_dbm(&self, d: f64, crossed: usize) -> f64 {
        self.tx_power_dbm - self.ref_loss_db - 10.0 * self.exponent * d.log10() - self.obstacle_loss_db * crossed as f64
    }

    /// A link's quality in `(0, 1]`, its weight in the Laplacian:
    /// `min(1, 10^((P - sensitivity - fade_margin) / 10))`, the received
    /// power as a fraction of the power with the full fade margin (1 from
    /// `sensitivity + fade_margin` up; `10^(-fade_margin / 10)` at the
    /// sensitivity itself).
    pub fn quality(&self, received_dbm: f64) -> f64 {
        let excess = received_dbm - self.sensitivity_dbm - self.fade_margin_db;
        if excess >= 0.0 { 1.0 } else { 10f64.powf(excess / 10.0) }
    }
}

/// The router-base link, `[comms] base_link`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BaseLink {
    /// Every router reaches the base at any time (the paper's assumption).
    Always,
    /// A router reaches the base within this 3-D distance (m), and with
    /// line of sight when it is on.
    Range(f64),
}

/// The `[comms]` table (docs/network.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommsParams {
    /// How sensor-router links are decided and weighted.
    pub model: LinkModel,
    /// Obstacle prisms block links whose segment passes through them.
    pub line_of_sight: bool,
    /// Height of the sensors' antennas above the ground (m); default
    /// [`CommsParams::SENSOR_HEIGHT`].
    pub sensor_height: f64,
    /// Router-router links hold within this 3-D distance (m); default
    /// infinite (routers always reach each other, line of sight aside).
    pub router_range: f64,
    /// The router-base link.
    pub base_link: BaseLink,
}

impl CommsParams {
    /// The default antenna height of a sensor: 0.1 m, the top of a small
    /// ground robot (the paper's sensors are 0.12 m across).
    pub const SENSOR_HEIGHT: f64 = 0.1;

    /// The defaults: the paper's disk model, no line of sight, routers
    /// linked to each other and to the base at any distance.
    pub const DEFAULT: CommsParams = CommsParams {
        model: LinkModel::Disk,
        line_of_sight: false,
        sensor_height: Self::SENSOR_HEIGHT,
        router_range: f64::INFINITY,
        base_link: BaseLink::Always,
    };

    /// The model's name, as in the file.
    pub fn model_name(&self) -> &'static str {
        match self.model {
            LinkModel::Disk => "disk",
            LinkModel::PathLoss(_) => "path_loss",
        }
    }
}

/// One link of the network graph, for figures and checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// One end.
    pub a: Node,
    /// The other end.
    pub b: Node,
    /// Its weight in the Laplacian: 1 under the disk model, the quality
    /// under path loss.
    pub weight: f64,
}

/// A node of the network graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Node {
    /// The base station.
    Base,
    /// Router `k` (0-based).
    Router(usize),
    /// Sensor `i` (0-based).
    Sensor(usize),
}

/// What the network looks like at one instant.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NetworkState {
    /// Per sensor: a link to at least one router.
    pub covered: Vec<bool>,
    /// Per sensor: a path to the base.
    pub connected: Vec<bool>,
    /// Per router: a path to the base.
    pub router_connected: Vec<bool>,
    /// Every sensor has a path to the base.
    pub all_connected: bool,
    /// Connected components of the graph of base, routers and sensors.
    pub components: usize,
    /// Algebraic connectivity of that graph (0 when it is disconnected).
    pub lambda2: f64,
    /// The links that hold.
    pub links: Vec<Link>,
}

/// Positions of everything that talks, at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Positions<'a> {
    /// The base station (m).
    pub base: DVec3,
    /// The routers.
    pub routers: &'a [MobileRouter],
    /// Each router's coverage radius `delta_r` (m).
    pub coverage_radii: &'a [f64],
    /// The sensors (their antennas at `sensor_height`).
    pub sensors: &'a [MobileSensor],
    /// The obstacles.
    pub obstacles: &'a [Prism],
}

/// Evaluates links and the graph each step, reusing its scratch space.
#[derive(Debug, Clone)]
pub struct Network {
    /// The parameters.
    pub params: CommsParams,
    parent: Vec<usize>,
    hub_edges: Vec<spectral::Edge>,
    leaves: Vec<Vec<(usize, f64)>>,
}

/// Union-find root with path halving.
fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

fn union(parent: &mut [usize], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        // The smaller root wins: deterministic, and the base (0) stays a root.
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi] = lo;
    }
}

impl Network {
    /// A network with `params`.
    pub fn new(params: CommsParams) -> Network {
        Network { params, parent: Vec::new(), hub_edges: Vec::new(), leaves: Vec::new() }
    }

    /// The 3-D position of a sensor's antenna (m).
    pub fn antenna(&self, s: &MobileSensor) -> DVec3 {
        s.position.extend(self.params.sensor_height)
    }

    /// Whether the segment from `a` to `b` is blocked under line of sight
    /// (always `false` with it off), and how many obstacles it crosses
    /// (counted only when the path-loss model needs them, else 0).
    fn obstruction(&self, obstacles: &[Prism], a: DVec3, b: DVec3) -> (bool, usize) {
        let counted = matches!(self.params.model, LinkModel::PathLoss(_));
        if !(self.params.line_of_sight || counted) || obstacles.is_empty() {
            return (false, 0);
        }
        let crossed = sight::crossings(obstacles, a, b);
        (self.params.line_of_sight && crossed > 0, if counted { crossed } else { 0 })
    }

    /// The weight of a link between `a` and `b` that is within its range
    /// (`within`, the disk or the range test), or `None` when it does not
    /// hold: blocked, out of range, or below the sensitivity.
    fn link(&self, obstacles: &[Prism], a: DVec3, b: DVec3, within: bool) -> Option<f64> {
        if !within {
            return None;
        }
        let (blocked, crossed) = self.obstruction(obstacles, a, b);
        if blocked {
            return None;
        }
        match self.params.model {
            LinkModel::Disk => Some(1.0),
            LinkModel::PathLoss(pl) => {
                let p = pl.received_dbm(a.distance(b), crossed);
                (p >= pl.sensitivity_dbm).then(|| pl.quality(p))
            }
        }
    }

    /// Every link at one instant, and what the graph says (module docs).
    /// Node indices inside: base 0, router `k` at `1 + k`, sensor `i` at
    /// `1 + K + i`.
    pub fn evaluate(&mut self, at: &Positions<'_>, out: &mut NetworkState) {
        let (k, l) = (at.routers.len(), at.sensors.len());
        let n = 1 + k + l;
        out.links.clear();
        self.hub_edges.clear();
        self.leaves.resize_with(l, Vec::new);
        self.parent.clear();
        self.parent.extend(0..n);
        let pl = matches!(self.params.model, LinkModel::PathLoss(_));
        for (r, router) in at.routers.iter().enumerate() {
            let q = router.position;
            // Router-base.
            let base = match self.params.base_link {
                BaseLink::Always => Some(1.0),
                BaseLink::Range(range) => self.link(at.obstacles, q, at.base, q.distance(at.base) < range),
            };
            if let Some(w) = base {
                self.hub_edges.push((0, 1 + r, w));
                out.links.push(Link { a: Node::Base, b: Node::Router(r), weight: w });
                union(&mut self.parent, 0, 1 + r);
            }
            // Router-router, each pair once.
            for (s, other) in at.routers.iter().enumerate().skip(r + 1) {
                let p = other.position;
                if let Some(w) = self.link(at.obstacles, q, p, q.distance(p) < self.params.router_range) {
                    self.hub_edges.push((1 + r, 1 + s, w));
                    out.links.push(Link { a: Node::Router(r), b: Node::Router(s), weight: w });
                    union(&mut self.parent, 1 + r, 1 + s);
                }
            }
        }
        out.covered.clear();
        let mut leaves = std::mem::take(&mut self.leaves);
        for (i, (sensor, links)) in at.sensors.iter().zip(leaves.iter_mut()).enumerate() {
            let antenna = self.antenna(sensor);
            links.clear();
            for (r, router) in at.routers.iter().enumerate() {
                let q = router.position;
                // Def. 3.2 (open disk, xy distance) under the disk model; the
                // path-loss model decides by received power alone.
                let within = pl || q.truncate().distance(sensor.position) < at.coverage_radii[r];
                if let Some(w) = self.link(at.obstacles, antenna, q, within) {
                    links.push((1 + r, w));
                    out.links.push(Link { a: Node::Router(r), b: Node::Sensor(i), weight: w });
                    union(&mut self.parent, 1 + r, 1 + k + i);
                }
            }
            out.covered.push(!links.is_empty());
        }
        self.leaves = leaves;
        let base_root = find(&mut self.parent, 0);
        out.connected.clear();
        out.router_connected.clear();
        for r in 0..k {
            let root = find(&mut self.parent, 1 + r);
            out.router_connected.push(root == base_root);
        }
        for i in 0..l {
            let root = find(&mut self.parent, 1 + k + i);
            out.connected.push(root == base_root);
        }
        out.all_connected = out.connected.iter().all(|c| *c);
        out.components = (0..n).filter(|&x| find(&mut self.parent, x) == x).count();
        out.lambda2 = if out.components == 1 {
            spectral::lambda2_hub_leaf(1 + k, &self.hub_edges, &self.leaves[..l])
        } else {
            0.0
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{OrientedBox, Shape};
    use glam::DVec2;

    fn sensor(x: f64, y: f64) -> MobileSensor {
        MobileSensor { position: DVec2::new(x, y), heading: 0.0, speed: 0.0 }
    }

    fn router(x: f64, y: f64, z: f64) -> MobileRouter {
        MobileRouter { position: DVec3::new(x, y, z), velocity: DVec3::ZERO }
    }

    fn evaluate(
        params: CommsParams,
        routers: &[MobileRouter],
        radii: &[f64],
        sensors: &[MobileSensor],
        obstacles: &[Prism],
    ) -> NetworkState {
        let mut out = NetworkState::default();
        let at = Positions { base: DVec3::ZERO, routers, coverage_radii: radii, sensors, obstacles };
        Network::new(params).evaluate(&at, &mut out);
        out
    }

    #[test]
    fn one_router_always_linked_is_the_papers_model() {
        let sensors = [sensor(1.0, 0.0), sensor(1.5, 0.0), sensor(3.0, 0.0)];
        let out = evaluate(CommsParams::DEFAULT, &[router(1.0, 0.0, 1.0)], &[1.0], &sensors, &[]);
        assert_eq!(out.covered, [true, true, false]);
        assert_eq!(out.connected, [true, true, false]);
        assert!(!out.all_connected);
        // {base, router, s1, s2} and {s3}.
        assert_eq!((out.components, out.lambda2), (2, 0.0));
        // All covered: a star of 4 leaves (base and 3 sensors) round the router: lambda2 = 1.
        let out = evaluate(CommsParams::DEFAULT, &[router(1.0, 0.0, 1.0)], &[2.5], &sensors, &[]);
        assert!(out.all_connected);
        assert_eq!(out.components, 1);
        assert!((out.lambda2 - 1.0).abs() < 1e-12, "{}", out.lambda2);
    }

    #[test]
    fn a_relay_chain_carries_the_team_to_the_base() {
        // Base at the origin, relay router at x = 2, serving router at x = 4,
        // one sensor under it; ranges 2.5 m.
        let params = CommsParams { router_range: 2.5, base_link: BaseLink::Range(2.5), ..CommsParams::DEFAULT };
        let routers = [router(2.0, 0.0, 0.0), router(4.0, 0.0, 0.0)];
        let out = evaluate(params, &routers, &[1.0, 1.0], &[sensor(4.5, 0.0)], &[]);
        // A path of 4 nodes: base - r1 - r2 - s1, lambda2 = 2 - sqrt 2.
        assert!(out.all_connected);
        assert_eq!(out.router_connected, [true, true]);
        assert!((out.lambda2 - (2.0 - 2f64.sqrt())).abs() < 1e-12);
        // Without the relay the serving router is out of the base's reach.
        let out = evaluate(params, &routers[1..], &[1.0], &[sensor(4.5, 0.0)], &[]);
        assert_eq!((out.covered[0], out.connected[0], out.components), (true, false, 2));
    }

    #[test]
    fn an_obstacle_blocks_a_link_under_line_of_sight() {
        let wall = Prism {
            footprint: Shape::Box(OrientedBox::new(DVec2::new(1.0, 0.0), DVec2::new(0.2, 2.0), 0.0)),
            height: 2.0,
        };
        let sensors = [sensor(0.5, 0.0), sensor(1.5, 0.0)];
        let routers = [router(1.6, 0.0, 1.0)];
        let off = evaluate(CommsParams::DEFAULT, &routers, &[2.0], &sensors, std::slice::from_ref(&wall));
        assert_eq!(off.covered, [true, true]);
        let on = CommsParams { line_of_sight: true, ..CommsParams::DEFAULT };
        let out = evaluate(on, &routers, &[2.0], &sensors, std::slice::from_ref(&wall));
        assert_eq!(out.covered, [false, true]);
        // The same wall 0.5 m tall, the router raised to 3 m: the segment
        // from (0.5, 0, 0.1) to (1.6, 0, 3) is at z = 1.15 where it meets
        // the wall (x = 0.9), above its roof: clear.
        let low = Prism { height: 0.5, ..wall };
        let out = evaluate(on, &[router(1.6, 0.0, 3.0)], &[2.0], &sensors, std::slice::from_ref(&low));
        assert_eq!(out.covered, [true, true]);
    }

    #[test]
    fn path_loss_by_hand() {
        let pl = PathLoss::DEFAULT;
        // 10 m, one obstacle: 0 - 40 - 30 - 10 = -80 dBm.
        assert!((pl.received_dbm(10.0, 1) - -80.0).abs() < 1e-12);
        // 5 above the sensitivity, 5 below the margin: 10^-0.5.
        assert!((pl.quality(-80.0) - 10f64.powf(-0.5)).abs() < 1e-15);
        assert_eq!(pl.quality(-75.0), 1.0);
        assert_eq!(pl.quality(-60.0), 1.0);
        // 1 m: -40 dBm; 100 m: -100 dBm, below sensitivity.
        assert!((pl.received_dbm(1.0, 0) - -40.0).abs() < 1e-12);
        assert!(pl.received_dbm(100.0, 0) < pl.sensitivity_dbm);
        // A sensor 10 m from the router, 0.1 m antenna, router at z = 0.1:
        // -70 dBm, quality 1; with a tx power of -12 dBm: -82 dBm,
        // quality 10^-0.7.
        let params =
            CommsParams { model: LinkModel::PathLoss(PathLoss { tx_power_dbm: -12.0, ..pl }), ..CommsParams::DEFAULT };
        let out = evaluate(params, &[router(10.0, 0.0, 0.1)], &[1.0], &[sensor(0.0, 0.0)], &[]);
        assert_eq!(out.covered, [true]);
        let w = out.links.iter().find(|l| l.b == Node::Sensor(0)).unwrap().weight;
        assert!((w - 10f64.powf(-0.7)).abs() < 1e-12);
        // Base - router (1) - sensor (w): lambda2 of the weighted path.
        let l = spectral::lambda2_dense(3, &[(0, 1, 1.0), (1, 2, w)]);
        assert!((out.lambda2 - l).abs() < 1e-12);
    }
}
