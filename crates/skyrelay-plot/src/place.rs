//! Figure geometry in pixels and metres: labels placed without overlaps,
//! and shapes clipped to the workspace.

use crate::{Drawn, OrText};
use glam::DVec2;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// An axis-aligned box in pixels (y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PxBox {
    pub min: DVec2,
    pub max: DVec2,
}

impl PxBox {
    /// The box of `size` with its centre at `c`.
    pub fn centred(c: DVec2, size: DVec2) -> PxBox {
        PxBox { min: c - 0.5 * size, max: c + 0.5 * size }
    }

    fn overlaps(&self, o: &PxBox) -> bool {
        self.min.x < o.max.x && o.min.x < self.max.x && self.min.y < o.max.y && o.min.y < self.max.y
    }

    fn inside(&self, o: &PxBox) -> bool {
        self.min.x >= o.min.x && self.min.y >= o.min.y && self.max.x <= o.max.x && self.max.y <= o.max.y
    }
}

/// Where a label went: its centre's offset from its point (px) and whether
/// it needs a leader line back to the point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Placed {
    pub offset: DVec2,
    pub leader: bool,
}

/// Places one label of `size` px for each of `points` (px), in order:
/// each at the first free spot of a ring of candidates around its point
/// (the upper right first, then round the clock), farther out with a
/// leader line when the near ring is full. A spot is free when the label
/// stays inside `frame` and overlaps neither a label placed before, nor
/// any of `keep_clear` (the agents' bodies and markers). When nothing is
/// free the least-overlapping far spot is taken, so every point gets a
/// label. Each point comes with its gap: the near ring's distance from
/// the point to its label's box (px: the body's radius and a little).
/// Deterministic.
pub(crate) fn place_labels(points: &[(DVec2, f64)], size: DVec2, keep_clear: &[PxBox], frame: PxBox) -> Vec<Placed> {
    let mut taken: Vec<PxBox> = Vec::with_capacity(points.len());
    let mut out = Vec::with_capacity(points.len());
    for &(p, gap) in points {
        let mut best: Option<(usize, Placed, PxBox)> = None;
        'rings: for (ring, leader) in [(1.0, false), (2.2, true), (3.6, true)] {
            for k in 0..8 {
                // Angles from 45 degrees (upper right, y down), clockwise
                // away from it in steps of 45 degrees.
                let a = std::f64::consts::FRAC_PI_4 * (1.0 - k as f64);
                let dir = DVec2::new(a.cos(), -a.sin());
                // Far enough that the box clears the point's body in that
                // direction.
                let reach = ring * (gap + 0.5 * (size.x * dir.x.abs() + size.y * dir.y.abs()));
                let offset = dir * reach;
                let b = PxBox::centred(p + offset, size);
                let clashes = taken.iter().chain(keep_clear).filter(|o| o.overlaps(&b)).count()
                    + usize::from(!b.inside(&frame)) * 100;
                let here = Placed { offset, leader };
                if clashes == 0 {
                    best = Some((0, here, b));
                    break 'rings;
                }
                if best.as_ref().is_none_or(|(c, _, _)| clashes < *c) {
                    best = Some((clashes, here, b));
                }
            }
        }
        let (_, placed, b) = best.unwrap_or_else(|| unreachable!("24 candidates were tried"));
        taken.push(b);
        out.push(placed);
    }
    out
}

/// Draws `labels` at the spots [`place_labels`] found for `points` (px in
/// `area`'s frame, offset by `origin`), each centred in its box of `size`,
/// with a leader line from the point's body (its gap, less 1 px) to the
/// box where one is needed.
pub(crate) fn draw_labels<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    origin: DVec2,
    labels: Vec<String>,
    points: &[(DVec2, f64)],
    placed: &[Placed],
    (size, style): (DVec2, &TextStyle<'_>),
) -> Drawn {
    let to = |v: DVec2| ((v.x - origin.x).round() as i32, (v.y - origin.y).round() as i32);
    let centre = Pos::new(HPos::Center, VPos::Center);
    for ((label, &(p, gap)), spot) in labels.into_iter().zip(points).zip(placed) {
        if spot.leader {
            let dir = spot.offset.normalize_or_zero();
            let into_box = 0.5 * (size.x * dir.x.abs() + size.y * dir.y.abs());
            let ends = vec![to(p + dir * (gap - 1.0)), to(p + spot.offset - dir * into_box)];
            area.draw(&PathElement::new(ends, crate::style::INK.mix(0.7).stroke_width(1))).or_text()?;
        }
        area.draw(&Text::new(label, to(p + spot.offset), style.pos(centre))).or_text()?;
    }
    Ok(())
}

/// Numbers the sensors 1, 2, ... : each sensor's `(pixel, radius)` of
/// `bodies` (its body, and the ring round it where drawn) gets its label
/// placed by [`place_labels`] clear of the other labels, every body and
/// `others` (the router, the base, ...), inside `frame`, and drawn by
/// [`draw_labels`] on `area` (whose pixel `(0, 0)` is `origin`).
pub(crate) fn number_sensors<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    origin: DVec2,
    bodies: &[(DVec2, f64)],
    others: &[PxBox],
    frame: PxBox,
) -> Drawn {
    let style = crate::style::text(crate::style::NOTE, crate::style::INK);
    let labels: Vec<String> = (1..=bodies.len()).map(|i| i.to_string()).collect();
    let widest = labels.last().map_or(Ok((8, 14)), |l| area.estimate_text_size(l, &style)).or_text()?;
    let size = DVec2::new(f64::from(widest.0) + 2.0, f64::from(widest.1));
    let mut keep_clear: Vec<PxBox> = bodies.iter().map(|&(p, r)| PxBox::centred(p, DVec2::splat(2.0 * r))).collect();
    keep_clear.extend_from_slice(others);
    let points: Vec<(DVec2, f64)> = bodies.iter().map(|&(p, r)| (p, r + 2.0)).collect();
    let placed = place_labels(&points, size, &keep_clear, frame);
    draw_labels(area, origin, labels, &points, &placed, (size, &style))
}

/// `polygon` clipped to the rectangle `[lo, hi]` (Sutherland-Hodgman
/// against its four sides; the rectangle is convex, so any polygon clips
/// correctly). Empty when the polygon lies outside.
pub(crate) fn clip_to_rect(polygon: &[DVec2], lo: DVec2, hi: DVec2) -> Vec<DVec2> {
    let mut pts = polygon.to_vec();
    // Each side as (axis, bound, keep when coordinate >= bound?).
    for (axis, bound, above) in [(0, lo.x, true), (0, hi.x, false), (1, lo.y, true), (1, hi.y, false)] {
        if pts.is_empty() {
            break;
        }
        let inside = |p: DVec2| if above { p[axis] >= bound } else { p[axis] <= bound };
        let mut next = Vec::with_capacity(pts.len() + 4);
        for (n, &b) in pts.iter().enumerate() {
            let a = pts[(n + pts.len() - 1) % pts.len()];
            let cross = |a: DVec2, b: DVec2| a + (b - a) * ((bound - a[axis]) / (b[axis] - a[axis]));
            match (inside(a), inside(b)) {
                (true, true) => next.push(b),
                (true, false) => next.push(cross(a, b)),
                (false, true) => {
                    next.push(cross(a, b));
                    next.push(b);
                }
                (false, false) => {}
            }
        }
        pts = next;
    }
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> PxBox {
        PxBox { min: DVec2::ZERO, max: DVec2::splat(600.0) }
    }

    #[test]
    fn a_lone_label_sits_up_and_right_without_a_leader() {
        let placed = place_labels(&[(DVec2::new(300.0, 300.0), 8.0)], DVec2::new(10.0, 16.0), &[], frame());
        assert!(!placed[0].leader);
        assert!(placed[0].offset.x > 0.0 && placed[0].offset.y < 0.0, "{:?}", placed[0]);
    }

    #[test]
    fn labels_of_a_tight_cluster_never_overlap() {
        // Twelve sensors 6 px apart, and their bodies to keep clear.
        let points: Vec<DVec2> =
            (0..12).map(|k| DVec2::new(300.0 + 6.0 * (k % 4) as f64, 300.0 + 6.0 * (k / 4) as f64)).collect();
        let bodies: Vec<PxBox> = points.iter().map(|&p| PxBox::centred(p, DVec2::splat(10.0))).collect();
        let size = DVec2::new(16.0, 16.0);
        let placed = place_labels(&points.iter().map(|&p| (p, 7.0)).collect::<Vec<_>>(), size, &bodies, frame());
        let boxes: Vec<PxBox> = points.iter().zip(&placed).map(|(&p, l)| PxBox::centred(p + l.offset, size)).collect();
        for (a, ba) in boxes.iter().enumerate() {
            assert!(bodies.iter().all(|b| !b.overlaps(ba)), "label {a} covers a body");
            for bb in &boxes[a + 1..] {
                assert!(!ba.overlaps(bb), "labels overlap: {ba:?} {bb:?}");
            }
        }
        assert!(placed.iter().any(|l| l.leader), "a cluster this tight needs leader lines");
    }

    #[test]
    fn labels_stay_inside_the_frame() {
        let placed = place_labels(&[(DVec2::new(598.0, 2.0), 8.0)], DVec2::new(10.0, 16.0), &[], frame());
        let b = PxBox::centred(DVec2::new(598.0, 2.0) + placed[0].offset, DVec2::new(10.0, 16.0));
        assert!(b.inside(&frame()), "{b:?}");
    }

    #[test]
    fn clipping_keeps_the_inside_of_a_disc_on_a_wall() {
        // A unit square's half-disc: a 4-gon straddling x = 0.
        let square = [DVec2::new(-1.0, -1.0), DVec2::new(1.0, -1.0), DVec2::new(1.0, 1.0), DVec2::new(-1.0, 1.0)];
        let clipped = clip_to_rect(&square, DVec2::new(0.0, -5.0), DVec2::splat(5.0));
        let area = |p: &[DVec2]| 0.5 * (0..p.len()).map(|n| p[n].perp_dot(p[(n + 1) % p.len()])).sum::<f64>();
        assert!((area(&clipped) - 2.0).abs() < 1e-12, "{clipped:?}");
        assert!(clipped.iter().all(|p| p.x >= 0.0));
        assert!(clip_to_rect(&square, DVec2::splat(3.0), DVec2::splat(4.0)).is_empty());
        assert_eq!(clip_to_rect(&square, DVec2::splat(-5.0), DVec2::splat(5.0)), square.to_vec());
    }
}
