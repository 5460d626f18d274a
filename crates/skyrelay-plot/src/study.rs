//! The figures of a study: `sweep.png`/`.svg` (each metric against the
//! swept value, one line per router with its confidence band) and
//! `compare.png` (each router's per-scenario distribution of a metric).

use crate::style::{self, Swatch, text};
use crate::{Drawn, Format, OrText, PlotError};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The horizontal axis of a sweep figure.
#[derive(Debug, Clone, PartialEq)]
pub enum XAxis {
    /// Numeric values, in the order of the series' points.
    Numbers(Vec<f64>),
    /// Labels at equal spacing (integrators, router names, or no grid).
    Labels(Vec<String>),
}

impl XAxis {
    fn positions(&self) -> Vec<f64> {
        match self {
            XAxis::Numbers(x) => x.clone(),
            XAxis::Labels(l) => (0..l.len()).map(|i| i as f64).collect(),
        }
    }
}

/// The label of category position `x` (0, 1, ...), empty between them.
fn category(labels: &[String], x: f64) -> String {
    let i = x.round();
    if (x - i).abs() < 1e-6 && i >= 0.0 { labels.get(i as usize).cloned().unwrap_or_default() } else { String::new() }
}

/// One line: a mean and its interval at each x.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Legend text.
    pub label: String,
    /// Mean, low, high at each x (NaN where there is none).
    pub points: Vec<(f64, f64, f64)>,
}

/// One panel: a metric.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The metric's name (y axis).
    pub metric: String,
    /// One band per router (and other grid values).
    pub bands: Vec<Band>,
}

/// A sweep figure.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepFigure {
    /// Title.
    pub title: String,
    /// The swept key (x axis).
    pub x_label: String,
    /// Where the points are.
    pub x: XAxis,
    /// Panels, drawn two per row.
    pub panels: Vec<Panel>,
}

const LEGEND_W: u32 = 320;
const PANEL: (u32, u32) = (620, 420);

/// Writes `figure` to `path` in `format`, atomically.
pub fn write_sweep(path: &Path, format: Format, figure: &SweepFigure) -> Result<(), PlotError> {
    let rows = figure.panels.len().div_ceil(2).max(1) as u32;
    let size = (2 * PANEL.0 + LEGEND_W, rows * PANEL.1 + 60);
    crate::write_with(path, format, size, &SweepPainter(figure))
}

struct SweepPainter<'a>(&'a SweepFigure);

impl crate::Painter for SweepPainter<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let f = self.0;
        root.fill(&WHITE).or_text()?;
        let (w, _) = root.dim_in_pixel();
        let (plot, legend_area) = root.split_horizontally(w - LEGEND_W);
        let plot = plot.titled(&f.title, text(style::TITLE, style::INK)).or_text()?;
        let rows = f.panels.len().div_ceil(2).max(1);
        let areas = plot.split_evenly((rows, 2));
        for (panel, area) in f.panels.iter().zip(&areas) {
            sweep_panel(area, f, panel)?;
        }
        let entries: Vec<(Swatch, String)> = f.panels.first().map_or(Vec::new(), |p| {
            p.bands.iter().enumerate().map(|(i, b)| (Swatch::Line(style::sensor(i), 3), b.label.clone())).collect()
        });
        let mut entries = entries;
        entries.push((Swatch::Square(RGBColor(200, 200, 200)), "95 % interval (band)".into()));
        style::legend(&legend_area.margin(60, 0, 0, 0), "router", &entries)
    }
}

/// The y range of the values, padded; a flat range widened.
fn y_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) * 0.1 };
    (lo - 0.08 * span, hi + 0.08 * span)
}

/// How a metric or a swept scenario key is written on an axis: words,
/// the paper's symbol and the unit for those skyrelay knows, the key itself
/// otherwise.
pub fn axis_label(key: &str) -> String {
    let known = match key {
        "connected_fraction" => "connected fraction",
        "coverage_bound" => "coverage bound",
        "gap_to_bound" => "gap to the coverage bound",
        "longest_outage" => "longest outage (s)",
        "reward_mean" => "mean reward \u{3d2}",
        "reward_min" => "minimum reward \u{3d2}",
        "router_effort" => "router effort",
        "mission_complete" => "missions complete",
        "completion_time" => "completion time (s)",
        "collisions" => "collisions",
        "min_obstacle_clearance" => "smallest obstacle clearance (m)",
        "min_sensor_separation" => "smallest sensor separation (m)",
        "router.coverage_radius" => "coverage radius \u{3b4}\u{1d63} (m)",
        "sensors.cohesion_radius" => "cohesion radius (m)",
        "sensors.sensing_distance" => "sensing distance (m)",
        "scenario.duration" => "duration (s)",
        "integrator.method" => "integrator",
        _ => return key.to_string(),
    };
    known.to_string()
}

fn sweep_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, f: &SweepFigure, panel: &Panel) -> Drawn {
    let xs = f.x.positions();
    let (x0, x1) = y_range(xs.iter().copied());
    let (x0, x1) = if xs.len() == 1 { (xs[0] - 1.0, xs[0] + 1.0) } else { (x0, x1) };
    let (y0, y1) = y_range(panel.bands.iter().flat_map(|b| b.points.iter().flat_map(|p| [p.0, p.1, p.2])));
    let mut chart = ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(64)
        .y_label_area_size(100)
        .build_cartesian_2d(x0..x1, y0..y1)
        .or_text()?;
    match &f.x {
        XAxis::Numbers(_) => style::line_plot_mesh(&mut chart, &axis_label(&f.x_label), &axis_label(&panel.metric))?,
        XAxis::Labels(labels) => {
            let labels = labels.clone();
            let dy = style::tick_decimals(chart.y_range());
            chart
                .configure_mesh()
                .x_desc(axis_label(&f.x_label))
                .y_desc(axis_label(&panel.metric))
                .x_labels(labels.len().max(2))
                .x_label_formatter(&|x| category(&labels, *x))
                .y_labels(style::TICKS)
                .y_label_formatter(&|v| style::tick_label(*v, dy))
                .label_style(text(style::TICK, style::INK))
                .axis_desc_style(text(style::AXIS, style::INK))
                .max_light_lines(2)
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(220, 220, 220))
                .draw()
                .or_text()?;
        }
    }
    for (i, band) in panel.bands.iter().enumerate() {
        let color = style::sensor(i);
        let pts: Vec<(f64, (f64, f64, f64))> =
            xs.iter().copied().zip(band.points.iter().copied()).filter(|(_, p)| p.0.is_finite()).collect();
        if pts.len() > 1 {
            let mut outline: Vec<(f64, f64)> = pts.iter().map(|(x, p)| (*x, p.2)).collect();
            outline.extend(pts.iter().rev().map(|(x, p)| (*x, p.1)));
            chart.draw_series(std::iter::once(Polygon::new(outline, color.mix(0.18).filled()))).or_text()?;
        }
        for (x, p) in &pts {
            chart.draw_series(LineSeries::new([(*x, p.1), (*x, p.2)], color.mix(0.6).stroke_width(2))).or_text()?;
        }
        chart.draw_series(LineSeries::new(pts.iter().map(|(x, p)| (*x, p.0)), color.stroke_width(3))).or_text()?;
        chart.draw_series(pts.iter().map(|(x, p)| Circle::new((*x, p.0), 4, color.filled()))).or_text()?;
    }
    Ok(())
}

/// One router's per-scenario values of one metric.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    /// The router's name.
    pub label: String,
    /// One value per scenario.
    pub values: Vec<f64>,
}

/// `compare.png`: a panel per metric, a box (quartiles, median, whiskers
/// to the extremes) and the scenarios' values as dots per router.
pub fn write_distributions(
    path: &Path,
    format: Format,
    title: &str,
    panels: &[(String, Vec<Distribution>)],
) -> Result<(), PlotError> {
    let size = (PANEL.0 * panels.len().max(1) as u32, PANEL.1 + 60);
    crate::write_with(path, format, size, &DistributionPainter { title, panels })
}

struct DistributionPainter<'a> {
    title: &'a str,
    panels: &'a [(String, Vec<Distribution>)],
}

/// The `q`-quantile of sorted `v` (linear between order statistics).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let h = q * (v.len() - 1) as f64;
    let (i, frac) = (h.floor() as usize, h - h.floor());
    if i + 1 < v.len() { v[i] + frac * (v[i + 1] - v[i]) } else { v[i] }
}

impl crate::Painter for DistributionPainter<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        root.fill(&WHITE).or_text()?;
        let plot = root.titled(self.title, text(style::TITLE, style::INK)).or_text()?;
        let areas = plot.split_evenly((1, self.panels.len().max(1)));
        for ((metric, routers), area) in self.panels.iter().zip(&areas) {
            let (y0, y1) = y_range(routers.iter().flat_map(|r| r.values.iter().copied()));
            let n = routers.len();
            let names: Vec<String> = routers.iter().map(|r| r.label.clone()).collect();
            let mut chart = ChartBuilder::on(area)
                .margin(15)
                .x_label_area_size(64)
                .y_label_area_size(100)
                .build_cartesian_2d(-0.6..(n as f64 - 0.4), y0..y1)
                .or_text()?;
            let dy = style::tick_decimals(chart.y_range());
            chart
                .configure_mesh()
                .y_desc(axis_label(metric))
                .x_labels(n.max(2))
                .x_label_formatter(&|x| category(&names, *x))
                .y_labels(style::TICKS)
                .y_label_formatter(&|v| style::tick_label(*v, dy))
                .label_style(text(style::TICK, style::INK))
                .axis_desc_style(text(style::AXIS, style::INK))
                .disable_x_mesh()
                .max_light_lines(2)
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(220, 220, 220))
                .draw()
                .or_text()?;
            for (i, r) in routers.iter().enumerate() {
                let x = i as f64;
                let color = style::sensor(i);
                let mut v: Vec<f64> = r.values.iter().copied().filter(|v| v.is_finite()).collect();
                v.sort_by(f64::total_cmp);
                if v.is_empty() {
                    continue;
                }
                let (q1, med, q3) = (quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75));
                let (lo, hi) = (v[0], v[v.len() - 1]);
                chart.draw_series(LineSeries::new([(x, lo), (x, hi)], BLACK.mix(0.6).stroke_width(1))).or_text()?;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x - 0.3, q1), (x + 0.3, q3)],
                        color.mix(0.25).filled(),
                    )))
                    .or_text()?;
                chart
                    .draw_series(std::iter::once(Rectangle::new([(x - 0.3, q1), (x + 0.3, q3)], color.stroke_width(2))))
                    .or_text()?;
                chart
                    .draw_series(LineSeries::new([(x - 0.3, med), (x + 0.3, med)], BLACK.stroke_width(3)))
                    .or_text()?;
                // Dots spread across the box by a fixed pattern (no randomness).
                chart
                    .draw_series(r.values.iter().enumerate().filter(|(_, y)| y.is_finite()).map(|(k, y)| {
                        let dx = ((k * 37) % 23) as f64 / 22.0 * 0.4 - 0.2;
                        Circle::new((x + dx, *y), 3, color.mix(0.7).filled())
                    }))
                    .or_text()?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_labels_name_known_keys_and_keep_the_others() {
        assert_eq!(axis_label("router.coverage_radius"), "coverage radius \u{3b4}\u{1d63} (m)");
        assert_eq!(axis_label("reward_mean"), "mean reward \u{3d2}");
        assert_eq!(axis_label("sensors.beta"), "sensors.beta");
    }

    #[test]
    fn quantiles_by_hand() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!((quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75)), (2.0, 3.0, 4.0));
        assert_eq!(quantile(&[1.0, 2.0], 0.5), 1.5);
        assert!(quantile(&[], 0.5).is_nan());
    }
}
