//! Planar geometry of footprints (docs/model.md §1 and §9).
//!
//! Obstacles, targets and walls are vertical prisms; everything the
//! controllers need is planar: the distance `rho_o(p, O_k)` from a point to a
//! footprint (0 inside), the closest point `c_k`, and, for a point inside, the
//! outward normal of the nearest edge (docs/model.md §9, used by the repulsion
//! singularity guard).
//!
//! The geometry is written here rather than taken from a collision library
//! because docs/model.md §9 pins tie rules (nearest-edge order, the circle
//! centre, wall half-planes) that a general library does not promise, and the
//! trajectories must be reproducible to round-off by an independent
//! implementation of the same rules.

use glam::DVec2;
use std::f64::consts::{PI, TAU};

/// Wraps an angle to `(-pi, pi]` (docs/model.md, conventions). Angles already in range are
/// returned unchanged, bit for bit.
pub fn wrap_angle(angle: f64) -> f64 {
    if angle > -PI && angle <= PI {
        return angle;
    }
    let wrapped = (angle + PI).rem_euclid(TAU) - PI;
    if wrapped <= -PI { wrapped + TAU } else { wrapped }
}

/// Rotates `v` by the angle whose cosine and sine are given.
fn rotate(v: DVec2, cos: f64, sin: f64) -> DVec2 {
    DVec2::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y)
}

/// A box footprint: centre, half extents along its local axes, and yaw.
#[derive(Debug, Clone, PartialEq)]
pub struct OrientedBox {
    /// Centre (m).
    pub center: DVec2,
    /// Half extents along the local x and y axes (m); half of the file's `size`.
    pub half: DVec2,
    /// Rotation of the local axes from the world x axis (rad).
    pub yaw: f64,
    cos: f64,
    sin: f64,
}

impl OrientedBox {
    /// A box of full `size` (m) centred at `center`, rotated by `yaw` (rad).
    pub fn new(center: DVec2, size: DVec2, yaw: f64) -> Self {
        let (sin, cos) = if yaw == 0.0 { (0.0, 1.0) } else { yaw.sin_cos() };
        Self { center, half: size * 0.5, yaw, cos, sin }
    }

    /// `p` in the box's local frame.
    fn to_local(&self, p: DVec2) -> DVec2 {
        rotate(p - self.center, self.cos, -self.sin)
    }

    /// `q` (local frame) in the world frame.
    fn to_world(&self, q: DVec2) -> DVec2 {
        self.center + rotate(q, self.cos, self.sin)
    }

    /// The four corners, counter-clockwise, starting at local `(-hx, -hy)`.
    pub fn corners(&self) -> [DVec2; 4] {
        let h = self.half;
        [
            self.to_world(DVec2::new(-h.x, -h.y)),
            self.to_world(DVec2::new(h.x, -h.y)),
            self.to_world(DVec2::new(h.x, h.y)),
            self.to_world(DVec2::new(-h.x, h.y)),
        ]
    }
}

/// A strictly convex polygon, vertices in file order (either orientation).
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPolygon {
    vertices: Vec<DVec2>,
    /// Outward unit normal of edge `i` (from vertex `i` to vertex `i + 1`).
    normals: Vec<DVec2>,
}

/// Why a vertex list is not a valid convex polygon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PolygonError {
    /// Fewer than three vertices.
    TooFewVertices,
    /// Three consecutive vertices are collinear or the turns change direction.
    NotStrictlyConvex,
    /// The boundary crosses itself (it winds around more than once).
    SelfIntersecting,
}

impl std::fmt::Display for PolygonError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::TooFewVertices => "a polygon needs at least 3 vertices",
            Self::NotStrictlyConvex => {
                "polygon is not strictly convex (every turn must bend the same way, no collinear or repeated vertices)"
            }
            Self::SelfIntersecting => "polygon is self-intersecting",
        })
    }
}

impl ConvexPolygon {
    /// Checks strict convexity and simplicity (docs/model.md §9) and builds the
    /// polygon.
    pub fn new(vertices: Vec<DVec2>) -> Result<Self, PolygonError> {
        let n = vertices.len();
        if n < 3 {
            return Err(PolygonError::TooFewVertices);
        }
        let mut sign = 0.0_f64;
        let mut turning = 0.0_f64;
        for i in 0..n {
            let a = vertices[i];
            let b = vertices[(i + 1) % n];
            let c = vertices[(i + 2) % n];
            let (e1, e2) = (b - a, c - b);
            let cross = e1.perp_dot(e2);
            if cross == 0.0 || (sign != 0.0 && cross.signum() != sign) || e1 == DVec2::ZERO {
                return Err(PolygonError::NotStrictlyConvex);
            }
            sign = cross.signum();
            turning += cross.atan2(e1.dot(e2));
        }
        // A simple convex polygon turns exactly once around; a star turns more.
        if (turning.abs() - TAU).abs() > 1e-6 {
            return Err(PolygonError::SelfIntersecting);
        }
        let normals = (0..n)
            .map(|i| {
                let e = vertices[(i + 1) % n] - vertices[i];
                // Counter-clockwise (sign > 0): outward is the edge turned clockwise.
                let outward = if sign > 0.0 { DVec2::new(e.y, -e.x) } else { DVec2::new(-e.y, e.x) };
                outward / outward.length()
            })
            .collect();
        Ok(Self { vertices, normals })
    }

    /// Vertices in file order.
    pub fn vertices(&self) -> &[DVec2] {
        &self.vertices
    }
}

/// Which face of the workspace a wall stands on (docs/model.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Wall {
    /// The closed half-plane `x <= x_min`.
    XMin,
    /// The closed half-plane `x >= x_max`.
    XMax,
    /// The closed half-plane `y <= y_min`.
    YMin,
    /// The closed half-plane `y >= y_max`.
    YMax,
}

impl Wall {
    /// The name used in events and messages.
    pub fn name(self) -> &'static str {
        match self {
            Wall::XMin => "x_min",
            Wall::XMax => "x_max",
            Wall::YMin => "y_min",
            Wall::YMax => "y_max",
        }
    }
}

/// A planar region that repels sensors: an obstacle footprint or a wall.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A box with centre, size and yaw.
    Box(OrientedBox),
    /// A disc.
    Circle {
        /// Centre (m).
        center: DVec2,
        /// Radius (m).
        radius: f64,
    },
    /// A strictly convex polygon.
    Polygon(ConvexPolygon),
    /// A wall: the closed half-plane beyond one face of the workspace.
    HalfPlane {
        /// Which face.
        wall: Wall,
        /// The face's coordinate (m): `x_min`, `x_max`, `y_min` or `y_max`.
        bound: f64,
    },
}

/// Distance from a point to a shape and the closest point of the shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proximity {
    /// `rho_o` (m): Euclidean distance to the closed region, 0 inside it.
    pub distance: f64,
    /// `c_k`: the point of the region closest to the query (the query itself
    /// when it is inside).
    pub closest: DVec2,
}

impl Shape {
    /// `rho_o(p, O_k)` and `c_k` (docs/model.md §1 and §4). Marked inline:
    /// it is called for every obstacle at every step (the whole paper run:
    /// 1 % fewer instructions).
    #[inline]
    pub fn proximity(&self, p: DVec2) -> Proximity {
        match self {
            Shape::Box(b) => {
                let q = b.to_local(p);
                let clamped = q.clamp(-b.half, b.half);
                if clamped == q {
                    return Proximity { distance: 0.0, closest: p };
                }
                Proximity { distance: (q - clamped).length(), closest: b.to_world(clamped) }
            }
            Shape::Circle { center, radius } => {
                let d = p - *center;
                let r = d.length();
                if r <= *radius {
                    return Proximity { distance: 0.0, closest: p };
                }
                Proximity { distance: r - radius, closest: *center + d * (radius / r) }
            }
            Shape::Polygon(poly) => polygon_proximity(poly, p),
            Shape::HalfPlane { wall, bound } => {
                let (gap, closest) = match wall {
                    Wall::XMin => (p.x - bound, DVec2::new(*bound, p.y)),
                    Wall::XMax => (bound - p.x, DVec2::new(*bound, p.y)),
                    Wall::YMin => (p.y - bound, DVec2::new(p.x, *bound)),
                    Wall::YMax => (bound - p.y, DVec2::new(p.x, *bound)),
                };
                if gap <= 0.0 { Proximity { distance: 0.0, closest: p } } else { Proximity { distance: gap, closest } }
            }
        }
    }

    /// Outward unit normal of the edge nearest to `p`, for `p` inside or on the
    /// boundary (docs/model.md §9). Ties go to the first edge: box local `-y`,
    /// `+x`, `+y`, `-x`; polygon edges in file order; at a circle's exact
    /// centre the normal is `+x`; a wall's normal points into the workspace.
    pub fn escape_normal(&self, p: DVec2) -> DVec2 {
        match self {
            Shape::Box(b) => {
                let q = b.to_local(p);
                let h = b.half;
                let gaps = [h.y + q.y, h.x - q.x, h.y - q.y, h.x + q.x];
                let normals = [DVec2::NEG_Y, DVec2::X, DVec2::Y, DVec2::NEG_X];
                let nearest = first_min_index(&gaps);
                rotate(normals[nearest], b.cos, b.sin)
            }
            Shape::Circle { center, .. } => {
                let d = p - *center;
                if d == DVec2::ZERO { DVec2::X } else { d / d.length() }
            }
            Shape::Polygon(poly) => {
                // Distance from p to each edge line (non-negative inside);
                // the nearest edge has the smallest.
                let gaps: Vec<f64> = poly.vertices.iter().zip(&poly.normals).map(|(v, n)| -n.dot(p - *v)).collect();
                poly.normals[first_min_index(&gaps)]
            }
            Shape::HalfPlane { wall, .. } => match wall {
                Wall::XMin => DVec2::X,
                Wall::XMax => DVec2::NEG_X,
                Wall::YMin => DVec2::Y,
                Wall::YMax => DVec2::NEG_Y,
            },
        }
    }

    /// The footprint's axis-aligned bounding box `(min, max)` (m), `None`
    /// for a wall.
    pub fn bounds(&self) -> Option<(DVec2, DVec2)> {
        match self {
            Shape::Box(b) => {
                let (s, c) = b.yaw.sin_cos();
                let e = DVec2::new(c.abs() * b.half.x + s.abs() * b.half.y, s.abs() * b.half.x + c.abs() * b.half.y);
                Some((b.center - e, b.center + e))
            }
            Shape::Circle { center, radius } => {
                Some((*center - DVec2::splat(*radius), *center + DVec2::splat(*radius)))
            }
            Shape::Polygon(p) => Some(
                p.vertices().iter().fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v))),
            ),
            Shape::HalfPlane { .. } => None,
        }
    }

    /// Whether `p` lies in the closed region, within `slack` (m).
    pub fn contains(&self, p: DVec2, slack: f64) -> bool {
        self.proximity(p).distance <= slack
    }

    /// The vertices of a box or polygon footprint, `None` for other shapes.
    pub fn polygon_vertices(&self) -> Option<Vec<DVec2>> {
        match self {
            Shape::Box(b) => Some(b.corners().to_vec()),
            Shape::Polygon(p) => Some(p.vertices.clone()),
            _ => None,
        }
    }

    /// Whether two closed footprints intersect; touching counts (docs/model.md
    /// §1: `O ∩ T = ∅`). Defined for boxes, circles and polygons.
    pub fn overlaps(&self, other: &Shape) -> bool {
        match (self, other) {
            (Shape::Circle { center: c1, radius: r1 }, Shape::Circle { center: c2, radius: r2 }) => {
                c1.distance(*c2) <= r1 + r2
            }
            (Shape::Circle { center, radius }, poly) | (poly, Shape::Circle { center, radius }) => {
                poly.proximity(*center).distance <= *radius
            }
            (a, b) => match (a.polygon_vertices(), b.polygon_vertices()) {
                (Some(va), Some(vb)) => !separated(&va, &vb) && !separated(&vb, &va),
                _ => false,
            },
        }
    }
}

/// Separating-axis test on the edge normals of `a`: true when some edge of `a`
/// has all of `b` strictly on its far side.
fn separated(a: &[DVec2], b: &[DVec2]) -> bool {
    let n = a.len();
    (0..n).any(|i| {
        let e = a[(i + 1) % n] - a[i];
        let axis = DVec2::new(e.y, -e.x);
        let project = |v: &DVec2| axis.dot(*v);
        let (amin, amax) = min_max(a.iter().map(project));
        let (bmin, bmax) = min_max(b.iter().map(project));
        amax < bmin || bmax < amin
    })
}

fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// Index of the first smallest value.
fn first_min_index(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate() {
        if *v < values[best] {
            best = i;
        }
    }
    best
}

fn polygon_proximity(poly: &ConvexPolygon, p: DVec2) -> Proximity {
    let n = poly.vertices.len();
    let inside = poly.vertices.iter().zip(&poly.normals).all(|(v, normal)| normal.dot(p - *v) <= 0.0);
    if inside {
        return Proximity { distance: 0.0, closest: p };
    }
    let mut best = Proximity { distance: f64::INFINITY, closest: p };
    for i in 0..n {
        let a = poly.vertices[i];
        let e = poly.vertices[(i + 1) % n] - a;
        let s = ((p - a).dot(e) / e.length_squared()).clamp(0.0, 1.0);
        let c = a + e * s;
        let d = p.distance(c);
        if d < best.distance {
            best = Proximity { distance: d, closest: c };
        }
    }
    best
}

/// The two points of a polygon farthest apart: pairs `(i, j)`, `i < j`, in
/// lexicographic order; the first strictly largest wins (docs/model.md §9).
pub fn farthest_vertex_pair(vertices: &[DVec2]) -> (DVec2, DVec2) {
    let mut best = (vertices[0], vertices[0], -1.0);
    for (i, a) in vertices.iter().enumerate() {
        for b in &vertices[i + 1..] {
            let d = a.distance(*b);
            if d > best.2 {
                best = (*a, *b, d);
            }
        }
    }
    (best.0, best.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    #[test]
    fn wrap_keeps_in_range_values_and_maps_to_half_open_interval() {
        assert_eq!(wrap_angle(0.1), 0.1);
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap_angle(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-15);
        assert!((wrap_angle(7.0 * PI) - PI).abs() < 1e-12);
    }

    #[test]
    fn box_distance_outside_and_corner() {
        let b = Shape::Box(OrientedBox::new(v(0.0, 0.0), v(2.0, 1.0), 0.0));
        let side = b.proximity(v(2.0, 0.2));
        assert_eq!(side.distance, 1.0);
        assert_eq!(side.closest, v(1.0, 0.2));
        let corner = b.proximity(v(4.0, 4.5));
        assert_eq!(corner.distance, 5.0); // (3, 4) from the corner (1, 0.5)
        assert_eq!(corner.closest, v(1.0, 0.5));
        assert_eq!(b.proximity(v(0.3, -0.1)).distance, 0.0);
    }

    #[test]
    fn rotated_box_distance() {
        // A 2x2 square turned 45 degrees has its corner at distance sqrt(2).
        let b = Shape::Box(OrientedBox::new(v(0.0, 0.0), v(2.0, 2.0), PI / 4.0));
        let p = b.proximity(v(3.0, 0.0));
        assert!((p.distance - (3.0 - 2f64.sqrt())).abs() < 1e-12);
        assert!((p.closest - v(2f64.sqrt(), 0.0)).length() < 1e-12);
    }

    #[test]
    fn box_escape_normal_nearest_edge_with_ties_in_spec_order() {
        let b = Shape::Box(OrientedBox::new(v(0.0, 0.0), v(2.0, 2.0), 0.0));
        assert_eq!(b.escape_normal(v(0.9, 0.0)), DVec2::X);
        assert_eq!(b.escape_normal(v(0.0, 0.9)), DVec2::Y);
        // Centre: all four tie; the first is local -y.
        assert_eq!(b.escape_normal(v(0.0, 0.0)), DVec2::NEG_Y);
        // Tie between +x and +y goes to +x (listed first).
        assert_eq!(b.escape_normal(v(0.5, 0.5)), DVec2::X);
        // Tie between +y and -x goes to +y.
        assert_eq!(b.escape_normal(v(-0.5, 0.5)), DVec2::Y);
    }

    #[test]
    fn circle_distance_and_centre_normal() {
        let c = Shape::Circle { center: v(1.0, 1.0), radius: 0.5 };
        let p = c.proximity(v(1.0, 3.0));
        assert_eq!(p.distance, 1.5);
        assert_eq!(p.closest, v(1.0, 1.5));
        assert_eq!(c.proximity(v(1.2, 1.0)).distance, 0.0);
        assert_eq!(c.escape_normal(v(1.0, 1.0)), DVec2::X);
        assert_eq!(c.escape_normal(v(1.0, 0.8)), DVec2::NEG_Y);
    }

    #[test]
    fn polygon_distance_both_orientations() {
        let ccw = vec![v(0.0, 0.0), v(2.0, 0.0), v(0.0, 2.0)];
        let mut cw = ccw.clone();
        cw.reverse();
        for verts in [ccw, cw] {
            let poly = Shape::Polygon(ConvexPolygon::new(verts).unwrap());
            let p = poly.proximity(v(2.0, 2.0));
            assert!((p.distance - 2f64.sqrt()).abs() < 1e-15);
            assert!((p.closest - v(1.0, 1.0)).length() < 1e-15);
            assert_eq!(poly.proximity(v(-1.0, -1.0)).distance, 2f64.sqrt());
            assert_eq!(poly.proximity(v(0.2, 0.2)).distance, 0.0);
            // Nearest edge to (0.1, 0.5) is the x = 0 edge: outward -x.
            let n = poly.escape_normal(v(0.1, 0.5));
            assert!((n - DVec2::NEG_X).length() < 1e-15);
        }
    }

    #[test]
    fn polygon_validation() {
        assert_eq!(ConvexPolygon::new(vec![v(0.0, 0.0), v(1.0, 0.0)]), Err(PolygonError::TooFewVertices));
        let collinear = vec![v(0.0, 0.0), v(1.0, 0.0), v(2.0, 0.0), v(1.0, 1.0)];
        assert_eq!(ConvexPolygon::new(collinear), Err(PolygonError::NotStrictlyConvex));
        let concave = vec![v(0.0, 0.0), v(2.0, 0.0), v(1.0, 0.5), v(2.0, 2.0), v(0.0, 2.0)];
        assert_eq!(ConvexPolygon::new(concave), Err(PolygonError::NotStrictlyConvex));
        // A pentagram: every turn bends the same way but it winds twice.
        let star: Vec<DVec2> = (0..5).map(|k| DVec2::from_angle(PI / 2.0 + k as f64 * 4.0 * PI / 5.0)).collect();
        assert_eq!(ConvexPolygon::new(star), Err(PolygonError::SelfIntersecting));
    }

    #[test]
    fn walls_are_closed_half_planes() {
        let w = Shape::HalfPlane { wall: Wall::XMax, bound: 2.0 };
        let p = w.proximity(v(1.5, 0.3));
        assert_eq!(p.distance, 0.5);
        assert_eq!(p.closest, v(2.0, 0.3));
        assert_eq!(w.proximity(v(2.0, 0.3)).distance, 0.0);
        assert_eq!(w.escape_normal(v(2.5, 0.0)), DVec2::NEG_X);
        let w = Shape::HalfPlane { wall: Wall::YMin, bound: -2.0 };
        assert_eq!(w.proximity(v(0.0, -1.0)).distance, 1.0);
    }

    #[test]
    fn overlap_counts_touching() {
        let a = Shape::Box(OrientedBox::new(v(0.0, 0.0), v(2.0, 2.0), 0.0));
        let touching = Shape::Box(OrientedBox::new(v(2.0, 0.0), v(2.0, 2.0), 0.0));
        let apart = Shape::Box(OrientedBox::new(v(2.01, 0.0), v(2.0, 2.0), 0.0));
        assert!(a.overlaps(&touching));
        assert!(!a.overlaps(&apart));
        let circle = Shape::Circle { center: v(2.0, 0.0), radius: 1.0 };
        assert!(a.overlaps(&circle) && circle.overlaps(&a));
        let far_circle = Shape::Circle { center: v(2.0, 2.0), radius: 1.0 };
        assert!(!a.overlaps(&far_circle)); // corner (1,1) is sqrt(2) away
        assert!(circle.overlaps(&Shape::Circle { center: v(4.0, 0.0), radius: 1.0 }));
    }

    #[test]
    fn farthest_pair_first_strict_maximum() {
        // A square: both diagonals are equally long; the first pair (0, 2) wins.
        let sq = [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)];
        assert_eq!(farthest_vertex_pair(&sq), (v(0.0, 0.0), v(1.0, 1.0)));
    }
}
