//! Line of sight: whether the straight segment between two antennas passes
//! through an obstacle prism (docs/network.md, "Line of sight").
//!
//! A prism is its footprint times `[0, height]`. The segment is blocked when
//! it meets the prism's *open* interior: a segment that only touches a face,
//! an edge or a corner (grazing), or runs along the roof, is clear. The test
//! is exact in the sense that it intersects three open intervals of the
//! segment's parameter `t`: the heights in `(0, height)`, the footprint's
//! interior (a slab per polygon edge, or the disc's chord), and `[0, 1]`.

use crate::environment::Prism;
use crate::geometry::Shape;
use glam::{DVec2, DVec3};

/// An open interval of the segment parameter `t`, `(lo, hi)`; empty when
/// `lo >= hi`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Interval {
    lo: f64,
    hi: f64,
}

impl Interval {
    const ALL: Interval = Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY };
    const EMPTY: Interval = Interval { lo: 0.0, hi: 0.0 };

    fn meet(self, other: Interval) -> Interval {
        Interval { lo: self.lo.max(other.lo), hi: self.hi.min(other.hi) }
    }

    fn is_empty(self) -> bool {
        self.lo >= self.hi
    }
}

/// The `t` where `c0 + t c1 > 0` (an open half-line, all or nothing when
/// `c1 = 0`).
fn positive(c0: f64, c1: f64) -> Interval {
    if c1 == 0.0 {
        return if c0 > 0.0 { Interval::ALL } else { Interval::EMPTY };
    }
    let root = -c0 / c1;
    if c1 > 0.0 { Interval { lo: root, hi: f64::INFINITY } } else { Interval { lo: f64::NEG_INFINITY, hi: root } }
}

/// The `t` where `a + t d` lies strictly inside the convex polygon
/// `vertices` (either orientation).
fn inside_polygon(a: DVec2, d: DVec2, vertices: &[DVec2]) -> Interval {
    let n = vertices.len();
    // Orientation from the signed area: interior on the left of each edge
    // when counter-clockwise.
    let area: f64 = (0..n).map(|i| vertices[i].perp_dot(vertices[(i + 1) % n])).sum();
    let side = if area > 0.0 { 1.0 } else { -1.0 };
    let mut within = Interval::ALL;
    for i in 0..n {
        let (v, e) = (vertices[i], vertices[(i + 1) % n] - vertices[i]);
        // side * cross(e, a + t d - v) > 0.
        within = within.meet(positive(side * e.perp_dot(a - v), side * e.perp_dot(d)));
        if within.is_empty() {
            return Interval::EMPTY;
        }
    }
    within
}

/// The `t` where `a + t d` lies strictly inside the disc.
fn inside_disc(a: DVec2, d: DVec2, center: DVec2, radius: f64) -> Interval {
    let f = a - center;
    let (qa, qb, qc) = (d.length_squared(), 2.0 * f.dot(d), f.length_squared() - radius * radius);
    if qa == 0.0 {
        return if qc < 0.0 { Interval::ALL } else { Interval::EMPTY };
    }
    let disc = qb * qb - 4.0 * qa * qc;
    if disc <= 0.0 {
        // Misses or touches (grazes) the circle.
        return Interval::EMPTY;
    }
    let root = disc.sqrt();
    Interval { lo: (-qb - root) / (2.0 * qa), hi: (-qb + root) / (2.0 * qa) }
}

/// Whether the closed segment from `a` to `b` (m) meets the open interior
/// of `prism` (footprint x `(0, height)`).
pub fn blocks(prism: &Prism, a: DVec3, b: DVec3) -> bool {
    let d = b - a;
    let (a2, d2) = (a.truncate(), d.truncate());
    let footprint = match &prism.footprint {
        Shape::Box(b) => inside_polygon(a2, d2, &b.corners()),
        Shape::Polygon(p) => inside_polygon(a2, d2, p.vertices()),
        Shape::Circle { center, radius } => inside_disc(a2, d2, *center, *radius),
        // Walls are not prisms; nothing else is an obstacle footprint.
        Shape::HalfPlane { .. } => Interval::EMPTY,
    };
    // Heights: 0 < a.z + t d.z < height.
    let open = footprint.meet(positive(a.z, d.z)).meet(positive(prism.height - a.z, -d.z));
    // An open interval meets the closed [0, 1] iff it is not empty, starts
    // before 1 and ends after 0.
    !open.is_empty() && open.lo < 1.0 && open.hi > 0.0
}

/// How many of `obstacles` the segment from `a` to `b` passes through.
pub fn crossings(obstacles: &[Prism], a: DVec3, b: DVec3) -> usize {
    obstacles.iter().filter(|o| blocks(o, a, b)).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{ConvexPolygon, OrientedBox};

    /// The unit square [0, 1]^2, 1 m tall.
    fn square() -> Prism {
        Prism { footprint: Shape::Box(OrientedBox::new(DVec2::splat(0.5), DVec2::ONE, 0.0)), height: 1.0 }
    }

    fn v(x: f64, y: f64, z: f64) -> DVec3 {
        DVec3::new(x, y, z)
    }

    #[test]
    fn through_the_middle_is_blocked() {
        assert!(blocks(&square(), v(-1.0, 0.5, 0.5), v(2.0, 0.5, 0.5)));
        // Diagonal through the inside, rising from the ground to above the
        // roof: over the footprint for t in (1/3, 2/3), below the roof there.
        assert!(blocks(&square(), v(-1.0, -1.0, 0.0), v(2.0, 2.0, 1.5)));
        // Rising twice as fast, it reaches the roof's height (z = 1) exactly
        // where it enters the footprint, at the corner (0, 0): clear.
        assert!(!blocks(&square(), v(-1.0, -1.0, 0.0), v(2.0, 2.0, 3.0)));
    }

    #[test]
    fn along_a_face_or_an_edge_is_clear() {
        // Along the face x = 0 (grazing).
        assert!(!blocks(&square(), v(0.0, -1.0, 0.5), v(0.0, 2.0, 0.5)));
        // Along the top edge y = 1, z = 1.
        assert!(!blocks(&square(), v(-1.0, 1.0, 1.0), v(2.0, 1.0, 1.0)));
        // Through the corner (1, 1) only, diagonally.
        assert!(!blocks(&square(), v(0.0, 2.0, 0.5), v(2.0, 0.0, 0.5)));
        // Just inside that corner: blocked.
        assert!(blocks(&square(), v(0.0, 1.999, 0.5), v(1.999, 0.0, 0.5)));
    }

    #[test]
    fn above_the_roof_is_clear() {
        assert!(!blocks(&square(), v(-1.0, 0.5, 1.5), v(2.0, 0.5, 1.0)));
        // Resting on the roof.
        assert!(!blocks(&square(), v(0.2, 0.5, 1.0), v(0.8, 0.5, 1.0)));
        // Dipping just below it over the footprint.
        assert!(blocks(&square(), v(-1.0, 0.5, 1.5), v(2.0, 0.5, 0.7)));
        // Descending to the ground beside the footprint, the roof's corner
        // passed above: from (-1, 0.5, 3) to (2, 0.5, 0) crosses x = 0 at z = 2
        // and x = 1 at z = 1: touches the roof edge only.
        assert!(!blocks(&square(), v(-1.0, 0.5, 3.0), v(2.0, 0.5, 0.0)));
    }

    #[test]
    fn segments_that_stop_short_or_start_inside() {
        assert!(!blocks(&square(), v(-2.0, 0.5, 0.5), v(-0.1, 0.5, 0.5)));
        // Ends exactly on the face: touches only.
        assert!(!blocks(&square(), v(-2.0, 0.5, 0.5), v(0.0, 0.5, 0.5)));
        // Starts inside.
        assert!(blocks(&square(), v(0.5, 0.5, 0.5), v(3.0, 3.0, 3.0)));
        // A point segment inside and outside.
        assert!(blocks(&square(), v(0.5, 0.5, 0.5), v(0.5, 0.5, 0.5)));
        assert!(!blocks(&square(), v(1.5, 0.5, 0.5), v(1.5, 0.5, 0.5)));
    }

    #[test]
    fn vertical_segments_and_the_ground() {
        // Straight down through the roof to the ground.
        assert!(blocks(&square(), v(0.5, 0.5, 2.0), v(0.5, 0.5, 0.0)));
        // On the ground plane z = 0: the prism's open interior starts above it.
        assert!(!blocks(&square(), v(-1.0, 0.5, 0.0), v(2.0, 0.5, 0.0)));
    }

    #[test]
    fn discs_and_polygons() {
        let disc = Prism { footprint: Shape::Circle { center: DVec2::ZERO, radius: 1.0 }, height: 1.0 };
        assert!(blocks(&disc, v(-2.0, 0.0, 0.5), v(2.0, 0.0, 0.5)));
        // Tangent at (0, 1): grazing.
        assert!(!blocks(&disc, v(-2.0, 1.0, 0.5), v(2.0, 1.0, 0.5)));
        assert!(blocks(&disc, v(-2.0, 0.999, 0.5), v(2.0, 0.999, 0.5)));
        let tri = ConvexPolygon::new(vec![DVec2::new(0.0, 0.0), DVec2::new(0.0, 2.0), DVec2::new(2.0, 0.0)]).unwrap();
        let tri = Prism { footprint: Shape::Polygon(tri), height: 0.5 };
        // Clockwise vertices; the hypotenuse x + y = 2.
        assert!(blocks(&tri, v(0.5, -1.0, 0.25), v(0.5, 3.0, 0.25)));
        assert!(!blocks(&tri, v(3.0, 0.0, 0.25), v(0.0, 3.0, 0.25)));
        assert!(!blocks(&tri, v(2.0, 0.0, 0.25), v(0.0, 2.0, 0.25)));
        assert_eq!(crossings(&[square(), disc, tri], v(-3.0, 0.5, 0.25), v(3.0, 0.5, 0.25)), 3);
    }
}
