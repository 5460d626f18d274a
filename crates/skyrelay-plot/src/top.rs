//! `top.png`: the 2-D top view of the paper's Figure 4 (b, d), one panel
//! per instant: workspace bounds, obstacles and targets (coloured by
//! measured / current / pending at that instant), the base station, each
//! sensor's trajectory so far and its pose with its field of view, the
//! router's trajectory, its coverage disk of radius `delta_r` and its link
//! to the base. Axes in metres, equal aspect.
//!
//! A run with a network (docs/network.md) draws every router with its disk
//! and number, every link that holds at the instant (coloured by quality
//! under path loss), the links line of sight blocks (dashed), and a ring in
//! its group's colour round each sensor when there are groups.

use crate::place;
use crate::style::{self, HEADER_H, LEGEND_W, Layout, Swatch, sensor, text};
use crate::{Drawn, OrText};
use glam::DVec2;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use skyrelay::network::Node;
use skyrelay::rundir::RunData;
use skyrelay::scene::{Footprint, Scene};

/// A panel's title band, axis label areas and margin (px).
const PANEL_TITLE_H: u32 = 46;
const X_LABELS_H: u32 = 62;
const Y_LABELS_W: u32 = 86;
const MARGIN: u32 = 15;
/// The longer side of a panel's plotting area (px), by layout.
fn plot_side(layout: Layout) -> f64 {
    match layout {
        Layout::Page => 560.0,
        Layout::Column => 440.0,
    }
}
/// At most this many points of a trajectory are drawn (decimated by stride;
/// the data is not).
pub(crate) const MAX_TRACK_POINTS: usize = 4000;
/// Legend rows shown for individual sensors.
const LEGEND_SENSORS: usize = 8;

/// The x-y range drawn: the workspace plus 3 % on each side, so its bounds
/// show as their own frame.
fn ranges(scene: &Scene) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (lo, hi) = (scene.workspace_min, scene.workspace_max);
    let pad = 0.03 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    (lo[0] - pad..hi[0] + pad, lo[1] - pad..hi[1] + pad)
}

/// The plotting area of one panel (px), with the workspace's aspect ratio.
fn plot_area(scene: &Scene, layout: Layout) -> (u32, u32) {
    let (x, y) = ranges(scene);
    let (dx, dy) = (x.end - x.start, y.end - y.start);
    let side = plot_side(layout);
    let (w, h) = if dx >= dy { (side, side * dy / dx) } else { (side * dx / dy, side) };
    (w.round().max(60.0) as u32, h.round().max(60.0) as u32)
}

fn panel_size(scene: &Scene, layout: Layout) -> (u32, u32) {
    let (w, h) = plot_area(scene, layout);
    (w + Y_LABELS_W + 2 * MARGIN, h + X_LABELS_H + 2 * MARGIN + PANEL_TITLE_H)
}

/// Rows and columns of `panels` panels.
fn grid(panels: usize, layout: Layout) -> (usize, usize) {
    let cols = panels.clamp(1, layout.panels_per_row());
    (panels.div_ceil(cols).max(1), cols)
}

/// The legend's entries.
fn legend_entries(run: &RunData) -> Vec<(Swatch, String)> {
    let scene = &run.scene;
    let mut e = vec![
        (Swatch::Line(style::INK, 3), "workspace bounds".to_string()),
        (Swatch::Fill(style::OBSTACLE), "obstacle".into()),
        (Swatch::Fill(style::TARGET_MEASURED), "target measured".into()),
        (Swatch::Fill(style::TARGET_CURRENT), "target current".into()),
        (Swatch::Fill(style::TARGET_PENDING), "target pending".into()),
        (Swatch::Square(style::BASE), "base station".into()),
    ];
    e.extend(style::sensor_entries(scene.sensors, LEGEND_SENSORS, "trajectory, pose, FOV"));
    e.extend([
        (Swatch::Ring(style::UNCOVERED), "sensor not covered".to_string()),
        (Swatch::Line(style::ROUTER, 1), "router trajectory".into()),
    ]);
    match &scene.network {
        None => e.extend([
            (
                Swatch::Ring(style::ROUTER),
                format!("router, coverage disk (\u{3b4}\u{1d63} = {} m)", scene.coverage_radius),
            ),
            (Swatch::Line(style::LINK, 2), "router-base link".into()),
        ]),
        Some(net) => {
            let mut radii: Vec<f64> = net.routers.iter().map(|r| r.coverage_radius).collect();
            radii.dedup();
            let radii: Vec<String> = radii.iter().map(|r| format!("{r}")).collect();
            e.push((
                Swatch::Ring(style::ROUTER),
                format!("routers R1-R{}, disks (\u{3b4}\u{1d63} = {} m)", net.routers.len(), radii.join(", ")),
            ));
            if net.path_loss.is_some() {
                e.push((Swatch::Line(link_color(1.0), 2), "link, quality 1".into()));
                e.push((Swatch::Line(link_color(0.1), 2), "link, quality 0.1".into()));
            } else {
                e.push((Swatch::Line(style::LINK, 2), "link (router-base, -router, -sensor)".into()));
            }
            if net.line_of_sight {
                e.push((Swatch::Line(style::UNCOVERED, 1), "link blocked (line of sight, dashed)".into()));
            }
            if net.teams.len() > 1 {
                e.extend(
                    net.teams
                        .iter()
                        .enumerate()
                        .map(|(g, name)| (Swatch::Ring(group_color(g)), format!("group {name}"))),
                );
            }
        }
    }
    if run.guidance.is_some() {
        e.extend([
            (Swatch::Line(style::GUIDE, 2), "planned path (guidance)".to_string()),
            (Swatch::Square(style::GUIDE), "carrot (guidance)".into()),
        ]);
    }
    e
}

/// The pixel size of `top` with `instants` panels (or runs side by side)
/// in [`Layout::Page`].
pub fn size(run: &RunData, instants: usize) -> (u32, u32) {
    size_in(run, instants, Layout::Page)
}

/// The pixel size of `top` with `instants` panels laid out for `layout`.
pub fn size_in(run: &RunData, instants: usize, layout: Layout) -> (u32, u32) {
    let (pw, ph) = panel_size(&run.scene, layout);
    let (rows, cols) = grid(instants, layout);
    let legend_h = style::legend_height(legend_entries(run).len(), layout);
    let panels = (cols as u32 * pw, HEADER_H + rows as u32 * ph);
    match layout {
        Layout::Page => (panels.0 + LEGEND_W, panels.1.max(legend_h + HEADER_H)),
        Layout::Column => (panels.0, panels.1 + legend_h),
    }
}

/// The rows drawn of a track that ends at row `last`: every `stride`-th and
/// the last, at most about [`MAX_TRACK_POINTS`].
pub(crate) fn track_rows(last: usize) -> impl Iterator<Item = usize> {
    crate::every_kth_and_last(last, (last + 1).div_ceil(MAX_TRACK_POINTS))
}

/// A one-line state of the run at row `k`: target, connectivity, who is
/// uncovered.
pub(crate) fn state_line(run: &RunData, k: usize) -> String {
    let tr = &run.trajectory;
    let targets = run.scene.targets.len();
    let target = match tr.target[k] {
        0 => "all targets measured".to_string(),
        j => format!("target {j} of {targets}"),
    };
    let uncovered: Vec<String> =
        tr.sensors.iter().enumerate().filter(|(_, s)| !s.covered[k]).map(|(i, _)| (i + 1).to_string()).collect();
    let link = match (tr.connected[k], uncovered.len()) {
        (true, _) => "connected".to_string(),
        (false, 0) => "not connected".to_string(),
        (false, 1) => format!("sensor {} not covered", uncovered[0]),
        (false, _) => format!("sensors {} not covered", uncovered.join(", ")),
    };
    format!("t = {:.2} s  ·  {target}  ·  {link}", tr.t[k])
}

/// Draws `top` with one panel per instant of `at` (s), laid out for
/// `layout`.
pub fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &RunData, at: &[f64], layout: Layout) -> Drawn {
    let panels: Vec<(&RunData, usize, String)> = at
        .iter()
        .map(|&t| {
            let k = run.trajectory.row_at(t);
            (run, k, state_line(run, k))
        })
        .collect();
    draw_panels(root, &style::run_title("Top view", run), &panels, layout)
}

/// Draws the top view of several runs of one scene side by side, each at
/// time `t` (s), its panel titled by `labels`.
pub fn draw_runs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[RunData],
    labels: &[String],
    t: f64,
    layout: Layout,
) -> Drawn {
    let title = format!("Top view of {} runs of \"{}\" at t = {t} s", runs.len(), runs[0].scene.scenario);
    let panels: Vec<(&RunData, usize, String)> = runs
        .iter()
        .zip(labels)
        .map(|(run, label)| {
            let k = run.trajectory.row_at(t);
            (run, k, format!("{label}  \u{b7}  {}", state_line(run, k)))
        })
        .collect();
    draw_panels(root, &title, &panels, layout)
}

/// The figure: `title`, a panel per `(run, row, panel title)` of one
/// scene, and the first run's legend.
fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[(&RunData, usize, String)],
    layout: Layout,
) -> Drawn {
    let first = panels[0].0;
    let entries = legend_entries(first);
    let (area, legend) = style::panel_figure(root, title, entries.len(), layout)?;
    let (pw, ph) = panel_size(&first.scene, layout);
    let (_, cols) = grid(panels.len(), layout);
    for (n, (run, k, panel_title)) in panels.iter().enumerate() {
        let (r, c) = ((n / cols) as u32, (n % cols) as u32);
        panel(&area.clone().shrink((c * pw, r * ph), (pw, ph)), run, *k, panel_title, layout)?;
    }
    style::legend_in(&legend, "Legend", &entries, layout)
}

/// A closed polygon's points, for plotters.
fn points(outline: &[DVec2]) -> Vec<(f64, f64)> {
    outline.iter().map(|p| (p.x, p.y)).collect()
}

/// A disc of `radius` about `c` as a 96-gon (the coverage disk).
pub(crate) fn disc(c: DVec2, radius: f64) -> Vec<DVec2> {
    Footprint::Circle { center: c.into(), radius }.outline(96)
}

/// The field-of-view sector of a sensor at `p` heading `theta`.
pub(crate) fn fov_sector(p: DVec2, theta: f64, range: f64, half: f64) -> Vec<DVec2> {
    let n = 24;
    let mut pts = vec![p];
    pts.extend((0..=n).map(|k| {
        let a = theta - half + 2.0 * half * k as f64 / n as f64;
        p + range * DVec2::new(a.cos(), a.sin())
    }));
    pts
}

/// One panel: the scene and the run at row `k`, under `title`.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    run: &RunData,
    k: usize,
    title: &str,
    layout: Layout,
) -> Drawn {
    let scene = &run.scene;
    let tr = &run.trajectory;
    let (title_area, plot) = area.split_vertically(PANEL_TITLE_H);
    let room = title_area.dim_in_pixel().0.saturating_sub(Y_LABELS_W + 10);
    let title_style = style::fitted(&title_area, title, style::PANEL_TITLE, room)?;
    title_area.draw(&Text::new(title.to_string(), (Y_LABELS_W as i32, 12), title_style)).or_text()?;
    let (xr, yr) = ranges(scene);
    let scale = f64::from(plot_area(scene, layout).0) / (xr.end - xr.start); // px per m
    let (dx, dy) = (style::tick_decimals(xr.clone()), style::tick_decimals(yr.clone()));
    let mut chart = ChartBuilder::on(&plot)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS_H)
        .y_label_area_size(Y_LABELS_W)
        .build_cartesian_2d(xr, yr)
        .or_text()?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_labels(style::TICKS)
        .y_labels(style::TICKS)
        .x_label_formatter(&|v| style::tick_label(*v, dx))
        .y_label_formatter(&|v| style::tick_label(*v, dy))
        .label_style(text(style::TICK, style::INK))
        .axis_desc_style(text(style::AXIS, style::INK))
        .max_light_lines(1)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .or_text()?;
    let (lo, hi) = (scene.workspace_min, scene.workspace_max);
    chart.draw_series([Rectangle::new([(lo[0], lo[1]), (hi[0], hi[1])], style::INK.stroke_width(3))]).or_text()?;

    for o in &scene.obstacles {
        let pts = points(&o.footprint.outline(64));
        chart.draw_series([Polygon::new(pts.clone(), style::OBSTACLE.filled())]).or_text()?;
        chart.draw_series([PathElement::new(closed(pts), style::INK.stroke_width(1))]).or_text()?;
    }
    for (j, t) in scene.targets.iter().enumerate() {
        let outline = t.footprint.outline(64);
        let pts = points(&outline);
        let color = style::target_color(j + 1, run.current_target_for(j, k));
        chart.draw_series([Polygon::new(pts.clone(), color.filled())]).or_text()?;
        chart.draw_series([PathElement::new(closed(pts), style::INK.stroke_width(1))]).or_text()?;
        let c = outline.iter().copied().sum::<DVec2>() / outline.len() as f64;
        chart
            .draw_series([Text::new(format!("T{}", j + 1), (c.x, c.y), text(style::NOTE, style::INK).pos(centered()))])
            .or_text()?;
    }

    // The router's coverage disk and link at the instant, under the team;
    // the disk and the fields of view are clipped to the workspace.
    let (wlo, whi) = (DVec2::new(lo[0], lo[1]), DVec2::new(hi[0], hi[1]));
    let clipped = |shape: Vec<DVec2>| points(&place::clip_to_rect(&shape, wlo, whi));
    let router = DVec2::new(tr.router[0][k], tr.router[1][k]);
    let base = (scene.base_station[0], scene.base_station[1]);
    let routers: Vec<DVec2> = tr.routers().map(|q| DVec2::new(q[0][k], q[1][k])).collect();
    let radii: Vec<f64> = match &scene.network {
        Some(net) => net.routers.iter().map(|r| r.coverage_radius).collect(),
        None => vec![scene.coverage_radius],
    };
    for (q, radius) in routers.iter().zip(&radii) {
        let disk = clipped(disc(*q, *radius));
        chart.draw_series([Polygon::new(disk.clone(), style::ROUTER.mix(0.06).filled())]).or_text()?;
        chart.draw_series([PathElement::new(closed(disk), style::ROUTER.mix(0.6).stroke_width(1))]).or_text()?;
    }
    match run.links_at(k) {
        None => {
            chart
                .draw_series([PathElement::new(vec![(router.x, router.y), base], style::LINK.stroke_width(2))])
                .or_text()?;
        }
        Some((state, blocked)) => {
            let weighted = scene.network.as_ref().is_some_and(|n| n.path_loss.is_some());
            let at = |node: Node| match node {
                Node::Base => base,
                Node::Router(r) => (routers[r].x, routers[r].y),
                Node::Sensor(i) => (tr.sensors[i].x[k], tr.sensors[i].y[k]),
            };
            for l in &blocked {
                chart
                    .draw_series(DashedLineSeries::new(
                        [at(l.a), at(l.b)],
                        6,
                        5,
                        style::UNCOVERED.mix(0.8).stroke_width(1),
                    ))
                    .or_text()?;
            }
            for l in &state.links {
                let width = if matches!(l.b, Node::Sensor(_)) { 1 } else { 3 };
                let color = if weighted { link_color(l.weight) } else { style::LINK };
                chart.draw_series([PathElement::new(vec![at(l.a), at(l.b)], color.stroke_width(width))]).or_text()?;
            }
        }
    }

    // Each team's guide: its path planned last before the instant and its
    // carrot.
    if let Some(log) = &run.guidance {
        for (carrot, path) in log.at_each(tr.t[k]) {
            if let Some(path) = path {
                let pts: Vec<(f64, f64)> = path.points.iter().map(|p| (p.x, p.y)).collect();
                chart.draw_series(DashedLineSeries::new(pts, 8, 5, style::GUIDE.stroke_width(2))).or_text()?;
            }
            if let Some(c) = carrot {
                let mark = EmptyElement::at((c.x, c.y)) + Rectangle::new([(-5, -5), (5, 5)], style::GUIDE.filled());
                chart.draw_series([mark]).or_text()?;
            }
        }
    }

    // Trajectories up to the instant.
    for q in tr.routers() {
        chart
            .draw_series([PathElement::new(
                track_rows(k).map(|r| (q[0][r], q[1][r])).collect::<Vec<_>>(),
                style::ROUTER.mix(0.75).stroke_width(1),
            )])
            .or_text()?;
    }
    for (i, s) in tr.sensors.iter().enumerate() {
        let path: Vec<_> = track_rows(k).map(|r| (s.x[r], s.y[r])).collect();
        chart.draw_series([PathElement::new(path, sensor(i).stroke_width(2))]).or_text()?;
    }

    // Fields of view at the instant.
    let body_px = (scene.body_radius * scale).max(4.0);
    for (i, s) in tr.sensors.iter().enumerate() {
        let p = DVec2::new(s.x[k], s.y[k]);
        let sector = clipped(fov_sector(p, s.theta[k], scene.fov_range, scene.fov_half_angle));
        chart.draw_series([Polygon::new(sector.clone(), sensor(i).mix(0.15).filled())]).or_text()?;
        chart.draw_series([PathElement::new(closed(sector), sensor(i).mix(0.6).stroke_width(1))]).or_text()?;
    }

    // The base station, and the router (a cross with four rotors, as the
    // paper draws it) see-through and under the sensors, so a sensor below
    // it stays in sight.
    // Its label above it, or below where the workspace's top edge is close.
    let label_dy = if hi[1] - base.1 < 0.08 * (hi[1] - lo[1]) { 6 } else { -24 };
    chart
        .draw_series([EmptyElement::at(base)
            + Rectangle::new([(-7, -7), (7, 7)], style::BASE.filled())
            + Text::new("base", (10, label_dy), text(style::NOTE, style::INK))])
        .or_text()?;
    for (r, q) in routers.iter().enumerate() {
        router_marker(chart.plotting_area(), (q.x, q.y), 0.55)?;
        if routers.len() > 1 {
            let label = Text::new(format!("R{}", r + 1), (18, -30), text(style::NOTE, style::INK));
            chart.draw_series([EmptyElement::at((q.x, q.y)) + label]).or_text()?;
        }
    }
    let teams = scene.network.as_ref().filter(|n| n.teams.len() > 1).map(|n| &n.sensor_teams);

    // Poses: body, heading and the not-covered ring.
    for (i, s) in tr.sensors.iter().enumerate() {
        let p = DVec2::new(s.x[k], s.y[k]);
        let nose = p + (2.2 * body_px / scale) * DVec2::new(s.theta[k].cos(), s.theta[k].sin());
        chart
            .draw_series([PathElement::new(vec![(p.x, p.y), (nose.x, nose.y)], style::INK.stroke_width(2))])
            .or_text()?;
        chart.draw_series([Circle::new((p.x, p.y), body_px as i32, sensor(i).filled())]).or_text()?;
        chart.draw_series([Circle::new((p.x, p.y), body_px as i32, style::INK.stroke_width(1))]).or_text()?;
        if let Some(teams) = teams {
            let ring = group_color(teams[i]).stroke_width(3);
            chart.draw_series([Circle::new((p.x, p.y), body_px as i32 + 3, ring)]).or_text()?;
        }
        if !s.connected[k] && s.covered[k] {
            // Linked to a router that does not reach the base.
            chart
                .draw_series([Circle::new((p.x, p.y), body_px as i32 + 6, style::UNCOVERED.mix(0.5).stroke_width(2))])
                .or_text()?;
        }
        if !s.covered[k] {
            chart
                .draw_series([Circle::new((p.x, p.y), body_px as i32 + 6, style::UNCOVERED.stroke_width(3))])
                .or_text()?;
        }
    }
    sensor_labels(&chart, run, k, body_px, router)
}

/// Each sensor's number, placed by [`place::place_labels`] clear of the
/// other labels, the sensors, the router and the base; with a leader line
/// where a cluster pushes it out.
fn sensor_labels<DB: DrawingBackend>(
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    run: &RunData,
    k: usize,
    body_px: f64,
    router: DVec2,
) -> Drawn {
    let tr = &run.trajectory;
    let px = |x: f64, y: f64| {
        let (u, v) = chart.backend_coord(&(x, y));
        DVec2::new(f64::from(u), f64::from(v))
    };
    let area = chart.plotting_area();
    // A sensor's body, and the ring round it when it is not covered.
    let bodies: Vec<(DVec2, f64)> = tr
        .sensors
        .iter()
        .map(|s| (px(s.x[k], s.y[k]), if s.covered[k] { body_px + 2.0 } else { body_px + 9.0 }))
        .collect();
    let mut keep_clear = Vec::new();
    for t in &run.scene.targets {
        let outline = t.footprint.outline(16);
        let c = outline.iter().copied().sum::<DVec2>() / outline.len() as f64;
        keep_clear.push(place::PxBox::centred(px(c.x, c.y), DVec2::new(26.0, 18.0)));
    }
    keep_clear.push(place::PxBox::centred(px(router.x, router.y), DVec2::splat(34.0)));
    let base = px(run.scene.base_station[0], run.scene.base_station[1]);
    keep_clear.push(place::PxBox { min: base - DVec2::new(8.0, 26.0), max: base + DVec2::new(52.0, 26.0) });
    let (xs, ys) = area.get_pixel_range();
    let frame = place::PxBox {
        min: DVec2::new(f64::from(xs.start), f64::from(ys.start)),
        max: DVec2::new(f64::from(xs.end), f64::from(ys.end)),
    };
    // Drawn in pixels from the plotting area's corner.
    place::number_sensors(&area.strip_coord_spec(), frame.min, &bodies, &keep_clear, frame)
}

/// A link's colour by its quality in `(0, 1]`: from red (weak) to green.
pub(crate) fn link_color(quality: f64) -> RGBColor {
    let q = quality.clamp(0.0, 1.0);
    let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * q).round() as u8;
    RGBColor(mix(215, 20), mix(60, 150), mix(40, 60))
}

/// Group `g`'s colour.
pub(crate) fn group_color(g: usize) -> RGBColor {
    style::run_color(g + 2)
}

/// The router as the paper draws it: a cross with a rotor circle at the end
/// of each arm, centred on `at`, drawn in pixels about it, at `opacity`
/// (1 opaque; below 1 what lies under it shows through).
pub(crate) fn router_marker<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
    opacity: f64,
) -> Drawn
where
    CT::From: Clone,
{
    let arm = 11;
    let (ink, fill) = (style::ROUTER.mix(opacity), style::WHITE_FILL.mix(0.5 * opacity));
    for (dx, dy) in [(arm, arm), (-arm, arm), (arm, -arm), (-arm, -arm)] {
        let rotor = EmptyElement::at(at.clone())
            + PathElement::new(vec![(0, 0), (dx, dy)], ink.stroke_width(3))
            + Circle::new((dx, dy), 5, fill.filled())
            + Circle::new((dx, dy), 5, ink.stroke_width(2));
        area.draw(&rotor).or_text()?;
    }
    area.draw(&(EmptyElement::at(at) + Circle::new((0, 0), 4, ink.filled()))).or_text()
}

fn closed(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if let Some(&first) = pts.first() {
        pts.push(first);
    }
    pts
}

fn centered() -> plotters::style::text_anchor::Pos {
    plotters::style::text_anchor::Pos::new(HPos::Center, VPos::Center)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn track_rows_are_bounded_and_end_at_the_last() {
        assert_eq!(track_rows(3).collect::<Vec<_>>(), [0, 1, 2, 3]);
        let rows: Vec<_> = track_rows(100_000).collect();
        assert!(rows.len() <= MAX_TRACK_POINTS + 1);
        assert_eq!((rows[0], *rows.last().unwrap()), (0, 100_000));
    }

    #[test]
    fn a_sensor_under_the_router_stays_in_sight() {
        // A short paper run with the router moved onto sensor 1 at the end.
        let tmp = tempfile::tempdir().unwrap();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
        let mut scenario = skyrelay::Scenario::load(&path).unwrap();
        scenario.set_duration(2.0).unwrap();
        skyrelay::output::write_run(&scenario, tmp.path(), false).unwrap();
        let mut run = RunData::read(tmp.path()).unwrap();
        let k = run.trajectory.len() - 1;
        let (x, y) = (run.trajectory.sensors[0].x[k], run.trajectory.sensors[0].y[k]);
        run.trajectory.router[0][k] = x;
        run.trajectory.router[1][k] = y;
        let (w, h) = size(&run, 1);
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = crate::typeset::Typeset::new(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
            crate::style::register_font();
            draw(&root, &run, &[run.trajectory.t[k]], Layout::Page).unwrap();
            root.present().unwrap();
        }
        // The sensor's pixel: the panel's plotting area starts after the
        // header, the panel title, the margin and the y labels.
        let (xr, yr) = ranges(&run.scene);
        let (pw, ph) = plot_area(&run.scene, Layout::Page);
        let left = f64::from(MARGIN + Y_LABELS_W);
        let top = f64::from(HEADER_H + PANEL_TITLE_H + MARGIN);
        let px = left + (x - xr.start) / (xr.end - xr.start) * f64::from(pw);
        let py = top + (yr.end - y) / (yr.end - yr.start) * f64::from(ph);
        let colour = sensor(0);
        for (dx, dy) in [(0, 0), (2, 0), (-2, 0), (0, 2), (0, -2)] {
            let (u, v) = ((px.round() as i64 + dx) as u32, (py.round() as i64 + dy) as u32);
            let at = ((v * w + u) * 3) as usize;
            assert_eq!(&buf[at..at + 3], &[colour.0, colour.1, colour.2], "pixel ({u}, {v}) of the sensor's body");
        }
    }

    #[test]
    fn panels_keep_the_workspace_aspect() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
        let mut scene = Scene::of(&skyrelay::Scenario::load(&path).unwrap());
        for (lo, hi) in [([-2.0, -2.0], [2.0, 2.0]), ([0.0, 0.0], [10.0, 4.0]), ([0.0, -3.0], [2.0, 3.0])] {
            scene.workspace_min[..2].copy_from_slice(&lo);
            scene.workspace_max[..2].copy_from_slice(&hi);
            let (w, h) = plot_area(&scene, Layout::Page);
            let (x, y) = ranges(&scene);
            let (sx, sy) = (f64::from(w) / (x.end - x.start), f64::from(h) / (y.end - y.start));
            assert!((sx / sy - 1.0).abs() < 0.01, "{lo:?}..{hi:?}: {sx} vs {sy} px/m");
        }
    }
}
