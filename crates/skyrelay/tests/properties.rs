//! Properties of the geometry, Algorithm 1 and the closed-form integrator
//! over random inputs (proptest).

use glam::DVec2;
use proptest::prelude::*;
use skyrelay::agent::{MobileSensor, SensorInput};
use skyrelay::geometry::{ConvexPolygon, OrientedBox, Shape};
use skyrelay::integrate::unicycle_exact;
use skyrelay::sensor::{GainErrors, adaptive_gains};

/// A strictly convex polygon: points on an ellipse at sorted, distinct angles.
fn polygon() -> impl Strategy<Value = ConvexPolygon> {
    (prop::collection::btree_set(0u32..360, 3..9), 0.2f64..2.0, 0.2f64..2.0, -1.0f64..1.0, -1.0f64..1.0).prop_map(
        |(degrees, rx, ry, cx, cy)| {
            let vertices = degrees
                .into_iter()
                .map(|d| {
                    let a = f64::from(d).to_radians();
                    DVec2::new(cx + rx * a.cos(), cy + ry * a.sin())
                })
                .collect();
            ConvexPolygon::new(vertices).expect("points on an ellipse in angle order are strictly convex")
        },
    )
}

fn point() -> impl Strategy<Value = DVec2> {
    (-4.0f64..4.0, -4.0f64..4.0).prop_map(|(x, y)| DVec2::new(x, y))
}

proptest! {
    #[test]
    fn polygon_proximity_is_a_true_nearest_point(poly in polygon(), p in point()) {
        let shape = Shape::Polygon(poly.clone());
        let prox = shape.proximity(p);
        prop_assert!(prox.distance >= 0.0);
        // The closest point belongs to the polygon and realises the distance.
        prop_assert!(shape.contains(prox.closest, 1e-12));
        prop_assert!((prox.distance - p.distance(prox.closest)).abs() < 1e-12);
        // No vertex, and no point along an edge, is closer.
        let v = poly.vertices();
        for i in 0..v.len() {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            for s in [0.0, 0.25, 0.5, 0.75] {
                prop_assert!(prox.distance <= p.distance(a.lerp(b, s)) + 1e-12);
            }
        }
        // Points inside get a unit escape normal.
        if prox.distance == 0.0 {
            let n = shape.escape_normal(p);
            prop_assert!((n.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn a_box_and_its_corner_polygon_agree(
        c in point(), sx in 0.1f64..2.0, sy in 0.1f64..2.0, yaw in -3.0f64..3.0, p in point()
    ) {
        let b = OrientedBox::new(c, DVec2::new(sx, sy), yaw);
        let as_polygon = Shape::Polygon(ConvexPolygon::new(b.corners().to_vec()).unwrap());
        let as_box = Shape::Box(b);
        let (pb, pp) = (as_box.proximity(p), as_polygon.proximity(p));
        prop_assert!((pb.distance - pp.distance).abs() < 1e-9, "{} vs {}", pb.distance, pp.distance);
        prop_assert!((pb.closest - pp.closest).length() < 1e-9);
        // Same nearest-edge order (-y, +x, +y, -x are the corner polygon's edges 0..3).
        if pb.distance == 0.0 && pp.distance == 0.0 {
            prop_assert!((as_box.escape_normal(p) - as_polygon.escape_normal(p)).length() < 1e-9);
        }
    }

    #[test]
    fn algorithm1_gains_are_a_permutation_of_beta(et in 0.0f64..1.0, ec in 0.0f64..1.0, eo in 0.0f64..1.0) {
        let beta = [0.295, 0.125, 0.105];
        let g = adaptive_gains(GainErrors { target: et, connectivity: ec, obstacle: eo }, beta);
        let mut got = [g.target, g.connectivity, g.obstacle];
        got.sort_by(f64::total_cmp);
        prop_assert_eq!(got, [0.105, 0.125, 0.295]);
        // The strictly largest error gets beta_1, the strictly smallest beta_3.
        let e = [et, ec, eo];
        let gains = [g.target, g.connectivity, g.obstacle];
        for i in 0..3 {
            if (0..3).all(|j| j == i || e[i] > e[j]) {
                prop_assert_eq!(gains[i], beta[0]);
            }
            if (0..3).all(|j| j == i || e[i] < e[j]) {
                prop_assert_eq!(gains[i], beta[2]);
            }
        }
    }

    #[test]
    fn closed_form_unicycle_matches_fine_integration(
        theta in -3.1f64..3.1, v in -1.0f64..1.0, a in -2.0f64..2.0, omega in -10.0f64..10.0
    ) {
        let s = MobileSensor { position: DVec2::new(0.3, -0.2), heading: theta, speed: v };
        let u = SensorInput { accel: a, omega };
        let dt = 0.05;
        let exact = unicycle_exact(s, u, dt);
        // Midpoint-rule quadrature of x' = v cos(theta), y' = v sin(theta).
        let n = 2000;
        let h = dt / f64::from(n);
        let mut p = s.position;
        for k in 0..n {
            let t = (f64::from(k) + 0.5) * h;
            let (sin, cos) = (theta + omega * t).sin_cos();
            p += DVec2::new(cos, sin) * ((v + a * t) * h);
        }
        prop_assert!((exact.position - p).length() < 1e-8, "{} vs {}", exact.position, p);
        prop_assert!((exact.speed - (v + a * dt)).abs() < 1e-15);
    }
}
