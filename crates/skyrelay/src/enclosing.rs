//! The smallest circle enclosing the sensors (Welzl's algorithm), and the
//! physical limit it puts on any single router (docs/model.md §8,
//! "coverage bound").
//!
//! The sensors' motion does not depend on the router: eqs. (7)-(14) use
//! `delta_r` only as a constant, and no sensor sees the router. So at a
//! row one router can cover the whole team only if the sensors' minimum
//! enclosing circle has radius at most `delta_r` (a disk of radius
//! `delta_r` containing them all contains a circle of that radius around
//! them), and the fraction of rows where it does bounds the connected
//! fraction of every single-router controller, whatever it does. The bound
//! ignores the router's own dynamics and where it starts, so it may not be
//! reachable; and it stops being a bound the day sensors react to the
//! router (e.g. sensors that wait for coverage).

use glam::DVec2;

/// A circle in the plane (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Centre (m).
    pub center: DVec2,
    /// Radius (m), >= 0.
    pub radius: f64,
}

impl Circle {
    /// Whether `p` lies in the closed circle, with a relative slack of
    /// `1e-12` for the rounding of the centre.
    fn holds(&self, p: DVec2) -> bool {
        p.distance(self.center) <= self.radius * (1.0 + 1e-12) + 1e-15
    }

    /// The circle with `a` and `b` as a diameter.
    fn of_two(a: DVec2, b: DVec2) -> Circle {
        let center = (a + b) * 0.5;
        Circle { center, radius: a.distance(center).max(b.distance(center)) }
    }

    /// The circle through `a`, `b` and `c` (their circumcircle), or, when
    /// they are (nearly) collinear, the largest of the three diameter
    /// circles, which then encloses all three.
    fn of_three(a: DVec2, b: DVec2, c: DVec2) -> Circle {
        let (ab, ac) = (b - a, c - a);
        let d = 2.0 * ab.perp_dot(ac);
        if d.abs() <= 1e-14 * ab.length_squared().max(ac.length_squared()) {
            let candidates = [Circle::of_two(a, b), Circle::of_two(a, c), Circle::of_two(b, c)];
            return candidates.into_iter().max_by(|x, y| x.radius.total_cmp(&y.radius)).expect("three candidates");
        }
        // The circumcentre relative to `a`.
        let (b2, c2) = (ab.length_squared(), ac.length_squared());
        let u = DVec2::new(ac.y * b2 - ab.y * c2, ab.x * c2 - ac.x * b2) / d;
        let center = a + u;
        Circle { center, radius: a.distance(center).max(b.distance(center)).max(c.distance(center)) }
    }
}

/// The smallest circle containing every point of `points` (Welzl's
/// algorithm in its iterative form: expected linear time over a random
/// order; the order is a fixed pseudo-random shuffle, so the result is
/// deterministic). `None` for no points.
pub fn min_enclosing_circle(points: &[DVec2]) -> Option<Circle> {
    min_enclosing_circle_in_place(&mut points.to_vec())
}

/// [`min_enclosing_circle`] without a copy: `points` is left reordered
/// (for callers that keep a scratch buffer, e.g. once per recorded row).
pub fn min_enclosing_circle_in_place(pts: &mut [DVec2]) -> Option<Circle> {
    shuffle(pts);
    let first = *pts.first()?;
    let mut c = Circle { center: first, radius: 0.0 };
    for i in 1..pts.len() {
        if c.holds(pts[i]) {
            continue;
        }
        // pts[i] is on the boundary of the circle of pts[..=i].
        c = Circle { center: pts[i], radius: 0.0 };
        for j in 0..i {
            if c.holds(pts[j]) {
                continue;
            }
            // pts[i] and pts[j] are on the boundary.
            c = Circle::of_two(pts[i], pts[j]);
            for k in 0..j {
                if !c.holds(pts[k]) {
                    c = Circle::of_three(pts[i], pts[j], pts[k]);
                }
            }
        }
    }
    Some(c)
}

/// Whether the smallest circle enclosing `pts` has radius at most `r`
/// (true for no points): `min_enclosing_circle_in_place(pts).is_none_or(|c|
/// c.radius <= r)`, which it calls only where two cheaper bounds leave the
/// answer open. A point farther than `2 r (1 + 1e-9)` from the first: no
/// (tried first: a wide team is decided at its first far point). All
/// points within `r (1 - 1e-9)` of their centroid, less the centroid's
/// rounding: yes. The two never disagree (points within `r` of one point
/// are within `2 r` of each other). The margin is a thousand times the
/// slack with which the circle holds its points (`1e-12`), so where a
/// bound decides, the circle's computed radius would have answered the
/// same; `pts` is left reordered only when the circle is computed.
pub fn fits_in_radius(pts: &mut [DVec2], r: f64) -> bool {
    const MARGIN: f64 = 1e-9;
    let Some(&first) = pts.first() else { return true };
    if pts.iter().any(|p| p.distance(first) > 2.0 * r * (1.0 + MARGIN)) {
        return false;
    }
    let n = pts.len() as f64;
    let centroid = pts.iter().fold(DVec2::ZERO, |s, &p| s + p) / n;
    let (mut from_centroid, mut magnitude) = (0.0_f64, 0.0_f64);
    for &p in pts.iter() {
        from_centroid = from_centroid.max(p.distance(centroid));
        magnitude = magnitude.max(p.abs().max_element());
    }
    // The centroid's sum of n terms is off by at most n ulps of the largest.
    let rounding = 4.0 * n * f64::EPSILON * magnitude;
    if from_centroid + rounding <= r * (1.0 - MARGIN) {
        return true;
    }
    min_enclosing_circle_in_place(pts).is_none_or(|c| c.radius <= r)
}

/// A fixed Fisher-Yates shuffle (a 64-bit LCG): the expected-time
/// guarantee of Welzl's algorithm without a random generator's state.
fn shuffle(pts: &mut [DVec2]) {
    let mut state: u64 = 0x853c_49e6_748f_ea9b;
    for i in (1..pts.len()).rev() {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let j = ((state >> 33) % (i as u64 + 1)) as usize;
        pts.swap(i, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_force(points: &[DVec2]) -> f64 {
        // The smallest of all circles on 2 or 3 points that hold every point.
        let holds = |c: &Circle| points.iter().all(|&p| c.holds(p));
        let mut best = f64::INFINITY;
        let n = points.len();
        for i in 0..n {
            for j in i + 1..n {
                let c = Circle::of_two(points[i], points[j]);
                if holds(&c) {
                    best = best.min(c.radius);
                }
                for k in j + 1..n {
                    let c = Circle::of_three(points[i], points[j], points[k]);
                    if holds(&c) {
                        best = best.min(c.radius);
                    }
                }
            }
        }
        if n == 1 { 0.0 } else { best }
    }

    #[test]
    fn by_hand() {
        assert!(min_enclosing_circle(&[]).is_none());
        let one = min_enclosing_circle(&[DVec2::new(1.0, 2.0)]).unwrap();
        assert_eq!((one.center, one.radius), (DVec2::new(1.0, 2.0), 0.0));
        // Two points: their midpoint.
        let two = min_enclosing_circle(&[DVec2::new(-1.0, 0.0), DVec2::new(3.0, 0.0)]).unwrap();
        assert_eq!((two.center, two.radius), (DVec2::new(1.0, 0.0), 2.0));
        // A right triangle: the hypotenuse is a diameter.
        let tri = [DVec2::new(0.0, 0.0), DVec2::new(4.0, 0.0), DVec2::new(0.0, 3.0)];
        let c = min_enclosing_circle(&tri).unwrap();
        assert!((c.radius - 2.5).abs() < 1e-15 && c.center.distance(DVec2::new(2.0, 1.5)) < 1e-15);
        // An equilateral triangle of side 1: circumradius 1 / sqrt(3).
        let eq = [DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0), DVec2::new(0.5, 3f64.sqrt() / 2.0)];
        assert!((min_enclosing_circle(&eq).unwrap().radius - 1.0 / 3f64.sqrt()).abs() < 1e-15);
        // An obtuse triangle: the longest side is a diameter, the third
        // point inside.
        let obtuse = [DVec2::new(0.0, 0.0), DVec2::new(4.0, 0.0), DVec2::new(2.0, 0.5)];
        assert!((min_enclosing_circle(&obtuse).unwrap().radius - 2.0).abs() < 1e-15);
        // Collinear and repeated points.
        let line = [DVec2::ZERO, DVec2::new(1.0, 1.0), DVec2::new(2.0, 2.0), DVec2::new(1.0, 1.0)];
        assert!((min_enclosing_circle(&line).unwrap().radius - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn matches_brute_force_and_holds_every_point() {
        let mut s: u64 = 42;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        };
        for n in 1..=12 {
            for _ in 0..40 {
                let pts: Vec<DVec2> = (0..n).map(|_| DVec2::new(next(), next())).collect();
                let c = min_enclosing_circle(&pts).unwrap();
                assert!(pts.iter().all(|&p| c.holds(p)));
                let b = brute_force(&pts);
                assert!((c.radius - b).abs() <= 1e-12 * b.max(1.0), "n = {n}: {} vs {b}", c.radius);
            }
        }
    }

    #[test]
    fn fits_in_radius_answers_as_the_circle_does() {
        let mut s: u64 = 7;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        assert!(fits_in_radius(&mut [], 0.5));
        let (mut by_centroid, mut by_spread, mut by_circle) = (0, 0, 0);
        for n in 1..=40 {
            for _ in 0..50 {
                // Teams far from the origin too, where the centroid rounds.
                let offset = DVec2::new(next() - 0.5, next() - 0.5) * 1e4 * next().powi(8);
                let pts: Vec<DVec2> = if n % 2 == 0 {
                    (0..n).map(|_| offset + DVec2::new(next(), next()) * 2.0 - 1.0).collect()
                } else {
                    // A regular polygon: its centroid is its circle's centre
                    // up to rounding, where a bound without margin errs.
                    let turn = next() * std::f64::consts::TAU;
                    let k = n / 2 + 3;
                    let angle = |i: usize| turn + i as f64 * std::f64::consts::TAU / k as f64;
                    (0..k).map(|i| offset + DVec2::from_angle(angle(i)) * 0.7).collect()
                };
                let n = pts.len();
                let radius = min_enclosing_circle(&pts).unwrap().radius;
                // Radii around the circle's own, down to exactly it and its
                // neighbouring doubles, and far from it.
                let exact = [radius, radius.next_up(), radius.next_down()];
                let scaled = [0.3, 0.9, 0.999_999, 1.0 - 1e-10, 1.0 + 1e-10, 1.000_001, 1.1, 2.5].map(|k| radius * k);
                for r in exact.into_iter().chain(scaled) {
                    let expected = radius <= r;
                    let from_centroid = pts.iter().map(|p| p.distance(pts.iter().sum::<DVec2>() / n as f64));
                    let from_first = pts.iter().map(|p| p.distance(pts[0]));
                    if from_centroid.fold(0.0, f64::max) < r * (1.0 - 2e-9) {
                        by_centroid += 1;
                    } else if from_first.fold(0.0, f64::max) > 2.0 * r * (1.0 + 2e-9) {
                        by_spread += 1;
                    } else {
                        by_circle += 1;
                    }
                    assert_eq!(fits_in_radius(&mut pts.clone(), r), expected, "n = {n}, r = {r}, circle {radius}");
                }
            }
        }
        // Each way of answering was taken many times.
        assert!(by_centroid > 1000 && by_spread > 1000 && by_circle > 1000, "{by_centroid} {by_spread} {by_circle}");
    }
}
