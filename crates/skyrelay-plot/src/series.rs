//! `reward.png` (the paper's Figure 5 a: the router reward `Upsilon`,
//! eq. 18, over time) and `distances.png` (Figure 5 b: the distance from
//! the router to each sensor, with the coverage radius). Both mark the
//! times the team advanced past a target and shade the time spans in which
//! some sensor was not covered.

use crate::style::{self, Area, Layout, Swatch, sensor, text};
use crate::{Drawn, OrText};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use skyrelay::rundir::{RunData, Trajectory};

/// Pixel size of both plots.
pub const SIZE: (u32, u32) = (1300, 680);
/// The legend column on the right (px).
const LEGEND_W: u32 = 360;
/// A line keeps its minimum and maximum within each of this many time
/// buckets (so short spikes stay visible); below twice as many rows every
/// row is drawn.
const BUCKETS: usize = 1500;

/// The points drawn of the series `y(row)`: every row, or the first-seen of
/// each bucket's minimum and maximum, in time order.
pub(crate) fn envelope(t: &[f64], y: impl Fn(usize) -> f64) -> Vec<(f64, f64)> {
    let n = t.len();
    if n <= 2 * BUCKETS {
        return (0..n).map(|k| (t[k], y(k))).collect();
    }
    let mut out = Vec::with_capacity(2 * BUCKETS + 1);
    for b in 0..BUCKETS {
        let (lo, hi) = (b * n / BUCKETS, (b + 1) * n / BUCKETS);
        let (mut kmin, mut kmax) = (lo, lo);
        for k in lo..hi {
            let v = y(k);
            if v < y(kmin) {
                kmin = k;
            }
            if v > y(kmax) {
                kmax = k;
            }
        }
        let (a, c) = (kmin.min(kmax), kmin.max(kmax));
        out.push((t[a], y(a)));
        if c != a {
            out.push((t[c], y(c)));
        }
    }
    out.push((t[n - 1], y(n - 1)));
    out
}

/// The time spans (s) in which some sensor is not covered: runs of such
/// rows, each lasting until the next row.
pub(crate) fn uncovered_spans(tr: &Trajectory) -> Vec<(f64, f64)> {
    let n = tr.len();
    let dt = if n > 1 { tr.t[1] - tr.t[0] } else { 0.0 };
    let uncovered = |k: usize| tr.sensors.iter().any(|s| !s.covered[k]);
    let mut spans = Vec::new();
    let mut start = None;
    for k in 0..n {
        match (uncovered(k), start) {
            (true, None) => start = Some(tr.t[k]),
            (false, Some(s)) => {
                spans.push((s, tr.t[k]));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        spans.push((s, tr.t[n - 1] + dt));
    }
    spans
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A time-series chart of `y_range` over `t0..t1` (s) in `area`.
fn time_axes<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    (t0, t1): (f64, f64),
    (title, y_desc): (&str, &str),
    y_range: std::ops::Range<f64>,
) -> Result<Chart<'a, DB>, String> {
    let caption = style::fitted(area, title, style::TITLE, area.dim_in_pixel().0.saturating_sub(20))?;
    let mut chart = ChartBuilder::on(area)
        .caption(title, caption)
        .margin(20)
        .x_label_area_size(66)
        .y_label_area_size(100)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-9), y_range)
        .or_text()?;
    style::line_plot_mesh(&mut chart, "time t (s)", y_desc)?;
    Ok(chart)
}

/// A time-series chart of `y_range` in `area`, with the run's outage
/// shading and target-advance markers drawn under the data; their legend
/// entries are added to `legend`.
fn time_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    run: &RunData,
    titles: (&str, &str),
    y_range: std::ops::Range<f64>,
    legend: &mut Vec<(Swatch, String)>,
) -> Result<Chart<'a, DB>, String> {
    let tr = &run.trajectory;
    let mut chart = time_axes(area, (tr.t[0], tr.t[tr.len() - 1]), titles, y_range.clone())?;
    let spans = uncovered_spans(tr);
    let shade = style::OUTAGE.filled();
    chart
        .draw_series(spans.iter().map(|&(a, b)| Rectangle::new([(a, y_range.start), (b, y_range.end)], shade)))
        .or_text()?;
    let plural = if spans.len() == 1 { "" } else { "s" };
    legend.push((Swatch::Fill(style::OUTAGE), format!("a sensor not covered ({} span{plural})", spans.len())));
    target_markers(&mut chart, &run.summary.target_times, y_range, legend)?;
    Ok(chart)
}

/// A vertical line and label at each time the team advanced past a target.
fn target_markers<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    target_times: &[Option<f64>],
    y_range: std::ops::Range<f64>,
    legend: &mut Vec<(Swatch, String)>,
) -> Drawn {
    let times: Vec<_> = target_times.iter().enumerate().filter_map(|(j, t)| t.map(|t| (j + 1, t))).collect();
    let marker = style::TARGET_CURRENT.stroke_width(2);
    chart
        .draw_series(times.iter().map(|&(_, t)| PathElement::new(vec![(t, y_range.start), (t, y_range.end)], marker)))
        .or_text()?;
    // Each label right of its line, in the first row where it clears the
    // labels before it.
    let note = text(style::NOTE, style::INK);
    let mut row_ends: Vec<i32> = Vec::new();
    for &(j, t) in &times {
        let label = format!("T{j} {t:.2} s");
        let x = chart.backend_coord(&(t, y_range.end)).0 + 5;
        let width = chart.plotting_area().estimate_text_size(&label, &note).or_text()?.0 as i32;
        let row = match row_ends.iter().position(|&end| x > end + 6) {
            Some(r) => r,
            None => {
                row_ends.push(i32::MIN);
                row_ends.len() - 1
            }
        };
        row_ends[row] = x + width;
        let dy = 6 + row as i32 * (style::NOTE as i32 + 4);
        chart.draw_series([EmptyElement::at((t, y_range.end)) + Text::new(label, (5, dy), note.clone())]).or_text()?;
    }
    if !times.is_empty() {
        legend.push((Swatch::Line(style::TARGET_CURRENT, 2), "team advanced past target Tj".into()));
    }
    Ok(())
}

/// The time span covered by all of `runs` (s).
fn span_of(runs: &[RunData]) -> (f64, f64) {
    let first = runs.iter().map(|r| r.trajectory.t[0]).fold(f64::INFINITY, f64::min);
    let last = runs.iter().map(|r| r.trajectory.t[r.trajectory.len() - 1]).fold(f64::NEG_INFINITY, f64::max);
    (first, last)
}

/// The target-advance times the runs share (all of them, when they agree:
/// the sensors' paths do not depend on the router), else none.
fn shared_target_times(runs: &[RunData]) -> Vec<Option<f64>> {
    let first = &runs[0].summary.target_times;
    if runs.iter().all(|r| &r.summary.target_times == first) { first.clone() } else { Vec::new() }
}

/// Draws the reward (eq. 18) of each of `runs` on one set of axes, each
/// in its colour and named by `labels`.
pub fn draw_reward_runs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[RunData],
    labels: &[String],
    layout: Layout,
) -> Drawn {
    let lo = runs.iter().flat_map(|r| r.trajectory.reward.iter().copied()).fold(f64::INFINITY, f64::min);
    let hi = runs.iter().flat_map(|r| r.trajectory.reward.iter().copied()).fold(f64::NEG_INFINITY, f64::max);
    let title = format!(
        "Router reward \u{3d2}(q\u{1d63}, u\u{1d63}), eq. (18) \u{2014} {} runs of \"{}\"",
        runs.len(),
        runs[0].scene.scenario
    );
    let (plot, legend_area) = split(root, layout, legend_rows("reward", runs))?;
    let y = padded(lo.min(0.0), hi);
    let mut chart = time_axes(&plot, span_of(runs), (&title, "reward \u{3d2}"), y.clone())?;
    let mut legend = Vec::new();
    for (n, (run, label)) in runs.iter().zip(labels).enumerate() {
        let tr = &run.trajectory;
        let line = style::run_color(n).stroke_width(2);
        chart.draw_series(LineSeries::new(envelope(&tr.t, |k| tr.reward[k]), line)).or_text()?;
        legend.push((Swatch::Line(style::run_color(n), 2), format!("{label}: mean {:.3}", run.summary.reward_mean)));
    }
    target_markers(&mut chart, &shared_target_times(runs), y, &mut legend)?;
    style::legend_in(&legend_area, "Legend", &legend, layout)
}

/// Draws, for each of `runs`, the distance from its router to the farthest
/// sensor (the one that decides coverage, Def. 3.1) on one set of axes,
/// with each run's coverage radius dashed.
pub fn draw_distances_runs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[RunData],
    labels: &[String],
    layout: Layout,
) -> Drawn {
    let farthest =
        |tr: &Trajectory, k: usize| (0..tr.sensors.len()).map(|i| tr.router_distance(i, k)).fold(0.0, f64::max);
    let hi = runs
        .iter()
        .flat_map(|r| (0..r.trajectory.len()).map(move |k| farthest(&r.trajectory, k)))
        .chain(runs.iter().map(|r| r.scene.coverage_radius))
        .fold(0.0, f64::max);
    let title = format!(
        "Distance from each router to its farthest sensor \u{2014} {} runs of \"{}\"",
        runs.len(),
        runs[0].scene.scenario
    );
    let (plot, legend_area) = split(root, layout, legend_rows("distances", runs))?;
    let y = 0.0..1.08 * hi;
    let (t0, t1) = span_of(runs);
    let mut chart = time_axes(&plot, (t0, t1), (&title, "farthest sensor max\u{1d62} \u{3c1}\u{1d63} (m)"), y.clone())?;
    let mut legend = Vec::new();
    for (n, (run, label)) in runs.iter().zip(labels).enumerate() {
        let tr = &run.trajectory;
        let color = style::run_color(n);
        chart.draw_series(LineSeries::new(envelope(&tr.t, |k| farthest(tr, k)), color.stroke_width(2))).or_text()?;
        legend.push((Swatch::Line(color, 2), format!("{label}: connected {:.4}", run.summary.connected_fraction)));
    }
    let mut radii: Vec<f64> = runs.iter().map(|r| r.scene.coverage_radius).collect();
    radii.sort_by(f64::total_cmp);
    radii.dedup();
    for &radius in &radii {
        chart.draw_series(dashes((t0, t1), radius)).or_text()?;
        legend.push((Swatch::Line(style::INK, 2), format!("coverage radius \u{3b4}\u{1d63} = {radius} m (dashed)")));
    }
    target_markers(&mut chart, &shared_target_times(runs), y, &mut legend)?;
    style::legend_in(&legend_area, "Legend", &legend, layout)
}

/// A dashed horizontal line at `y` over `t0..t1`.
fn dashes((t0, t1): (f64, f64), y: f64) -> impl Iterator<Item = PathElement<(f64, f64)>> {
    (0..80).map(move |n| {
        let (a, b) = (t0 + (t1 - t0) * n as f64 / 80.0, t0 + (t1 - t0) * (n as f64 + 0.55) / 80.0);
        PathElement::new(vec![(a, y), (b, y)], style::INK.stroke_width(2))
    })
}

/// Splits a figure into its plot and its legend: a column on the right
/// ([`Layout::Page`]) or a band of `rows` entries under the plot
/// ([`Layout::Column`]).
fn split<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    layout: Layout,
    rows: usize,
) -> Result<(Area<DB>, Area<DB>), String> {
    root.fill(&WHITE).or_text()?;
    let (w, h) = root.dim_in_pixel();
    Ok(match layout {
        Layout::Page => {
            let (plot, legend) = root.split_horizontally(w - LEGEND_W);
            (plot, legend.margin(60, 0, 0, 0))
        }
        Layout::Column => root.split_vertically(h.saturating_sub(style::legend_height(rows, layout))),
    })
}

/// The plot's size (px) in [`Layout::Column`], above its legend.
const COLUMN_PLOT: (u32, u32) = (640, 460);

/// The pixel size of a time-series figure whose legend has `rows` entries,
/// laid out for `layout`.
pub fn size_in(rows: usize, layout: Layout) -> (u32, u32) {
    match layout {
        Layout::Page => SIZE,
        Layout::Column => (COLUMN_PLOT.0, COLUMN_PLOT.1 + style::legend_height(rows, layout)),
    }
}

/// Whether any target was advanced past in `times`.
fn any_target(times: &[Option<f64>]) -> bool {
    times.iter().any(Option::is_some)
}

/// The legend entries of figure `name` ("reward" or "distances") of one
/// run, or of several (an overlay).
pub fn legend_rows(name: &str, runs: &[RunData]) -> usize {
    let targets = usize::from(match runs {
        [run] => any_target(&run.summary.target_times),
        _ => any_target(&shared_target_times(runs)),
    });
    match (name, runs) {
        ("reward", [_]) => 3 + targets,
        (_, [run]) => {
            let radii = run.scene.network.as_ref().map_or(1, |n| {
                let mut r: Vec<f64> = n.routers.iter().map(|r| r.coverage_radius).collect();
                r.sort_by(f64::total_cmp);
                r.dedup();
                r.len() + 1
            });
            style::sensor_entries(run.trajectory.sensors.len(), DISTANCE_SENSORS, "").len() + 1 + radii + targets
        }
        ("reward", _) => runs.len() + targets,
        _ => {
            let mut radii: Vec<f64> = runs.iter().map(|r| r.scene.coverage_radius).collect();
            radii.sort_by(f64::total_cmp);
            radii.dedup();
            runs.len() + radii.len() + targets
        }
    }
}

/// Sensors named one by one in the distances legend.
const DISTANCE_SENSORS: usize = 12;

/// A value range with 5 % room above and below.
fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1.0) };
    lo - pad..hi + pad
}

/// Draws `reward`: `Upsilon(q_r, u_r)` (eq. 18) against time.
pub fn draw_reward<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &RunData, layout: Layout) -> Drawn {
    let tr = &run.trajectory;
    let lo = tr.reward.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = tr.reward.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let title =
        format!("Router reward \u{3d2}(q\u{1d63}, u\u{1d63}), eq. (18) \u{2014} run \"{}\"", run.scene.scenario);
    let (plot, legend_area) = split(root, layout, legend_rows("reward", std::slice::from_ref(run)))?;
    let mut legend = Vec::new();
    let mut chart = time_chart(&plot, run, (&title, "reward \u{3d2}"), padded(lo.min(0.0), hi), &mut legend)?;
    chart.draw_series(LineSeries::new(envelope(&tr.t, |k| tr.reward[k]), style::ROUTER.stroke_width(2))).or_text()?;
    legend.insert(0, (Swatch::Line(style::ROUTER, 2), "\u{3d2}, eq. (18)".into()));
    legend.push((
        Swatch::Line(WHITE, 1),
        format!("mean {:.3}, min {:.3}", run.summary.reward_mean, run.summary.reward_min),
    ));
    style::legend_in(&legend_area, "Legend", &legend, layout)
}

/// Draws `distances`: the distance in the plane from the router to each
/// sensor (`rho_r`, Def. 3.1) against time, with the coverage radius. In a
/// run with a network: each sensor's distance to its nearest router, every
/// router's radius, and a second panel with the graph's algebraic
/// connectivity `lambda2` (docs/network.md).
pub fn draw_distances<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &RunData, layout: Layout) -> Drawn {
    let tr = &run.trajectory;
    let net = run.scene.network.as_ref();
    let mut radii: Vec<f64> = match net {
        Some(n) => n.routers.iter().map(|r| r.coverage_radius).collect(),
        None => vec![run.scene.coverage_radius],
    };
    radii.sort_by(f64::total_cmp);
    radii.dedup();
    let routers = net.map_or(1, |n| n.routers.len());
    let distance =
        |i: usize, k: usize| (0..routers).map(|r| tr.router_distance_of(r, i, k)).fold(f64::INFINITY, f64::min);
    let hi = (0..tr.sensors.len())
        .flat_map(|i| (0..tr.len()).map(move |k| (i, k)))
        .map(|(i, k)| distance(i, k))
        .fold(radii[radii.len() - 1], f64::max);
    let (title, ylabel) = match net {
        None => (
            format!("Distance from the router to each sensor \u{2014} run \"{}\"", run.scene.scenario),
            "router-sensor distance \u{3c1}\u{1d63} (m)",
        ),
        Some(_) => (
            format!("Distance to the nearest router, and \u{3bb}\u{2082} \u{2014} run \"{}\"", run.scene.scenario),
            "nearest router \u{3c1}\u{1d63} (m)",
        ),
    };
    let (plot, legend_area) = split(root, layout, legend_rows("distances", std::slice::from_ref(run)))?;
    let (plot, lambda_area) = match net {
        Some(_) => {
            let h = plot.dim_in_pixel().1;
            let (a, b) = plot.split_vertically(h * 62 / 100);
            (a, Some(b))
        }
        None => (plot, None),
    };
    let mut legend = style::sensor_entries(tr.sensors.len(), DISTANCE_SENSORS, "");
    let mut chart = time_chart(&plot, run, (&title, ylabel), 0.0..1.08 * hi, &mut legend)?;
    for i in 0..tr.sensors.len() {
        let line = sensor(i).stroke_width(2);
        chart.draw_series(LineSeries::new(envelope(&tr.t, |k| distance(i, k)), line)).or_text()?;
    }
    for radius in &radii {
        chart.draw_series(dashes((tr.t[0], tr.t[tr.len() - 1]), *radius)).or_text()?;
        legend.push((Swatch::Line(style::INK, 2), format!("coverage radius \u{3b4}\u{1d63} = {radius} m")));
    }
    if let Some(area) = lambda_area {
        let top = tr.lambda2.iter().copied().fold(0.0, f64::max).max(1e-3);
        let mut unused = Vec::new();
        let axes = ("", "\u{3bb}\u{2082}");
        let mut chart = time_chart(&area, run, axes, 0.0..1.1 * top, &mut unused)?;
        chart
            .draw_series(LineSeries::new(envelope(&tr.t, |k| tr.lambda2[k]), style::ROUTER.stroke_width(2)))
            .or_text()?;
        legend.push((Swatch::Line(style::ROUTER, 2), "algebraic connectivity \u{3bb}\u{2082}".into()));
    }
    style::legend_in(&legend_area, "Legend", &legend, layout)
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyrelay::rundir::SensorTrack;

    #[test]
    fn envelope_keeps_every_row_of_a_short_series() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        assert_eq!(envelope(&t, |k| 2.0 * k as f64).len(), 10);
    }

    #[test]
    fn envelope_keeps_a_one_row_spike() {
        let n = 100_000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let pts = envelope(&t, |k| if k == 54_321 { 7.0 } else { 1.0 });
        assert!(pts.len() <= 2 * BUCKETS + 1);
        assert!(pts.contains(&(t[54_321], 7.0)));
        assert!(pts.windows(2).all(|w| w[0].0 < w[1].0), "in time order");
    }

    #[test]
    fn uncovered_spans_last_until_the_next_row() {
        let covered = vec![true, false, false, true, false];
        let tr = Trajectory {
            t: vec![0.0, 0.5, 1.0, 1.5, 2.0],
            sensors: vec![SensorTrack { covered, ..SensorTrack::default() }],
            ..Trajectory::default()
        };
        assert_eq!(uncovered_spans(&tr), [(0.5, 1.5), (2.0, 2.5)]);
    }
}
