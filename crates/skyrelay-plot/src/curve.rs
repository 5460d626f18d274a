//! `learning-curve.png`: how a learning router did episode by episode (the
//! mean reward of eq. (18) and the connected fraction of Def. 3.3), raw and
//! smoothed, beside a baseline router's level on the same scenarios.

use crate::style::{self, Swatch, text};
use crate::{Drawn, OrText, PlotError};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Pixel size of the figure.
pub const SIZE: (u32, u32) = (1300, 900);
/// The legend column on the right (px).
const LEGEND_W: u32 = 360;

/// One episode of a learning curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// Episode number (any increasing count).
    pub episode: u64,
    /// The run's mean reward (eq. 18).
    pub reward: f64,
    /// The run's connected fraction.
    pub connected: f64,
}

/// A router to compare with: its means over the same episodes' scenarios.
#[derive(Debug, Clone, PartialEq)]
pub struct Baseline {
    /// Its name, for the legend (e.g. "potential router").
    pub label: String,
    /// Mean reward.
    pub reward: f64,
    /// Mean connected fraction.
    pub connected: f64,
}

/// The smoothing window for `n` episodes: a tenth of them, 1 to 50.
pub fn window(n: usize) -> usize {
    (n / 10).clamp(1, 50)
}

/// The trailing moving average of `y` over `w` values (fewer at the start).
pub fn smoothed(y: &[f64], w: usize) -> Vec<f64> {
    let w = w.max(1);
    let mut sum = 0.0;
    let mut out = Vec::with_capacity(y.len());
    for (k, v) in y.iter().enumerate() {
        sum += v;
        if k >= w {
            sum -= y[k - w];
        }
        out.push(sum / (k + 1).min(w) as f64);
    }
    out
}

/// Writes the learning curve of `points` to `path` (PNG, atomically): two
/// panels, reward above and connected fraction below, each with the raw
/// values as dots, their moving average (see [`window`]) as a line and the
/// baseline's level dashed.
pub fn write_learning_curve(
    path: &Path,
    title: &str,
    points: &[CurvePoint],
    baseline: Option<&Baseline>,
) -> Result<(), PlotError> {
    crate::write_png(path, SIZE, |root| draw(root, title, points, baseline))
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    points: &[CurvePoint],
    base: Option<&Baseline>,
) -> Drawn {
    root.fill(&WHITE).or_text()?;
    let (w, _) = root.dim_in_pixel();
    let (plot, legend_area) = root.split_horizontally(w - LEGEND_W);
    let plot = plot.titled(title, text(style::TITLE, style::INK)).or_text()?;
    let (top, bottom) = plot.split_vertically(plot.dim_in_pixel().1 / 2);
    let win = window(points.len());
    let reward: Vec<f64> = points.iter().map(|p| p.reward).collect();
    let connected: Vec<f64> = points.iter().map(|p| p.connected).collect();
    panel(&top, points, &reward, base.map(|b| b.reward), "mean reward \u{3d2} (eq. 18)", win)?;
    panel(&bottom, points, &connected, base.map(|b| b.connected), "connected fraction", win)?;
    let mut entries = vec![
        (Swatch::Square(style::sensor(0)), "one episode (dot)".to_string()),
        (Swatch::Line(style::sensor(0), 3), format!("mean of the last {win}")),
    ];
    if let Some(b) = base {
        entries.push((Swatch::Line(style::ROUTER, 2), format!("{} (dashed)", b.label)));
    }
    style::legend(&legend_area.margin(60, 0, 0, 0), "learning curve", &entries)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    points: &[CurvePoint],
    y: &[f64],
    level: Option<f64>,
    y_desc: &str,
    win: usize,
) -> Drawn {
    let x0 = points.first().map_or(0, |p| p.episode) as f64;
    let x1 = (points.last().map_or(1, |p| p.episode) as f64).max(x0 + 1.0);
    let lo = y.iter().copied().chain(level).fold(f64::INFINITY, f64::min);
    let hi = y.iter().copied().chain(level).fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (lo.min(0.0), lo.max(0.0) + 1.0) };
    let pad = 0.05 * (hi - lo);
    let mut chart = ChartBuilder::on(area)
        .margin(20)
        .x_label_area_size(64)
        .y_label_area_size(100)
        .build_cartesian_2d(x0..x1, lo - pad..hi + pad)
        .or_text()?;
    style::line_plot_mesh(&mut chart, "episode", y_desc)?;
    let faint = style::sensor(0).mix(0.35).filled();
    chart.draw_series(points.iter().zip(y).map(|(p, &v)| Circle::new((p.episode as f64, v), 2, faint))).or_text()?;
    let line = smoothed(y, win);
    chart
        .draw_series(LineSeries::new(
            points.iter().zip(&line).map(|(p, &v)| (p.episode as f64, v)),
            style::sensor(0).stroke_width(3),
        ))
        .or_text()?;
    if let Some(level) = level {
        chart
            .draw_series(DashedLineSeries::new([(x0, level), (x1, level)], 10, 6, style::ROUTER.stroke_width(2)))
            .or_text()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_average_by_hand() {
        assert_eq!(smoothed(&[1.0, 3.0, 5.0, 7.0], 2), vec![1.0, 2.0, 4.0, 6.0]);
        assert_eq!(smoothed(&[2.0, 4.0], 1), vec![2.0, 4.0]);
        assert_eq!(window(5), 1);
        assert_eq!(window(200), 20);
        assert_eq!(window(10_000), 50);
    }
}
