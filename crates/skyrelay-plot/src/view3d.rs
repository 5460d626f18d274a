//! `view3d.png`: the 3-D perspective view of the paper's Figure 4 (a, c),
//! one panel per instant: obstacle and target prisms with their heights,
//! the sensors on the ground with their fields of view, the router at its
//! altitude with its coverage disk projected on the ground and its link to
//! the base station in magenta.
//!
//! A small pinhole camera of our own projects the scene; prisms are drawn
//! back to front with back faces culled (painter's algorithm), which is
//! exact for the convex, disjoint prisms a scenario holds.

use crate::place::{PxBox, number_sensors};
use crate::style::{self, HEADER_H, LEGEND_W, Layout, Swatch, sensor, text};
use crate::top::{disc, fov_sector, router_marker, state_line, track_rows};
use crate::{Drawn, OrText};
use glam::{DVec2, DVec3};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use skyrelay::rundir::RunData;
use skyrelay::scene::{Scene, ScenePrism};

/// One panel (px), by layout.
fn panel_px(layout: Layout) -> (u32, u32) {
    match layout {
        Layout::Page => (760, 660),
        Layout::Column => (580, 500),
    }
}
/// Title band of a panel (px).
const PANEL_TITLE_H: u32 = 42;
/// Direction from the scene to the camera: from the south-east and above,
/// close to MATLAB's default 3-D view that the paper's figure uses.
const VIEW_DIRECTION: DVec3 = DVec3::new(0.62, -0.95, 1.05);
/// Where light comes from, for face shading.
const LIGHT: DVec3 = DVec3::new(0.3, -0.6, 0.75);

/// The pixel size of `view3d` with `instants` panels in [`Layout::Page`].
pub fn size(instants: usize) -> (u32, u32) {
    size_in(instants, 0, Layout::Page)
}

/// The pixel size of `view3d` with `instants` panels and `legend_entries`
/// legend entries, laid out for `layout`.
pub fn size_in(instants: usize, legend_entries: usize, layout: Layout) -> (u32, u32) {
    let panel = panel_px(layout);
    let cols = instants.clamp(1, layout.panels_per_row());
    let rows = instants.div_ceil(cols).max(1);
    let panels = (cols as u32 * panel.0, HEADER_H + rows as u32 * (panel.1 + PANEL_TITLE_H));
    match layout {
        Layout::Page => (panels.0 + LEGEND_W, panels.1),
        Layout::Column => (panels.0, panels.1 + style::legend_height(legend_entries, layout)),
    }
}

/// The number of legend entries of `run`'s 3-D view.
pub fn legend_len(run: &RunData) -> usize {
    legend_entries(run).len()
}

/// A pinhole camera looking at the workspace, scaled to fit a panel.
struct Camera {
    eye: DVec3,
    right: DVec3,
    up: DVec3,
    forward: DVec3,
    /// Pixels per unit of image plane, and the pixel of the image centre.
    scale: f64,
    offset: DVec2,
}

impl Camera {
    /// A camera that shows the whole workspace box in `w` x `h` pixels.
    fn fit(scene: &Scene, w: u32, h: u32) -> Camera {
        let (lo, hi) = (DVec3::from(scene.workspace_min), DVec3::from(scene.workspace_max));
        let center = DVec3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), 0.3 * (hi.z - lo.z) + lo.z);
        let distance = 2.2 * (hi - lo).length();
        let eye = center + distance * VIEW_DIRECTION.normalize();
        let forward = (center - eye).normalize();
        let right = forward.cross(DVec3::Z).normalize();
        let up = right.cross(forward);
        let mut camera = Camera { eye, right, up, forward, scale: 1.0, offset: DVec2::ZERO };
        let corners: Vec<DVec2> = (0..8)
            .map(|k| DVec3::new([lo.x, hi.x][k & 1], [lo.y, hi.y][(k >> 1) & 1], [lo.z, hi.z][k >> 2]))
            .map(|p| camera.plane(p))
            .collect();
        let min = corners.iter().fold(DVec2::MAX, |a, &b| a.min(b));
        let max = corners.iter().fold(DVec2::MIN, |a, &b| a.max(b));
        // Leave room for the tick labels (px).
        let margin = 80.0;
        let scale =
            ((f64::from(w) - 2.0 * margin) / (max.x - min.x)).min((f64::from(h) - 2.0 * margin) / (max.y - min.y));
        camera.scale = scale;
        let mid = 0.5 * (min + max);
        camera.offset = DVec2::new(0.5 * f64::from(w) - scale * mid.x, 0.5 * f64::from(h) + scale * mid.y);
        camera
    }

    /// The point on the image plane at unit distance.
    fn plane(&self, p: DVec3) -> DVec2 {
        let d = p - self.eye;
        let z = d.dot(self.forward).max(1e-9);
        DVec2::new(d.dot(self.right) / z, d.dot(self.up) / z)
    }

    /// The pixel of a point.
    fn px(&self, p: DVec3) -> (i32, i32) {
        let q = self.plane(p);
        ((self.offset.x + self.scale * q.x).round() as i32, (self.offset.y - self.scale * q.y).round() as i32)
    }

    /// Distance along the view axis (m), for back-to-front ordering.
    fn depth(&self, p: DVec3) -> f64 {
        (p - self.eye).dot(self.forward)
    }
}

/// The legend's entries.
fn legend_entries(run: &RunData) -> Vec<(Swatch, String)> {
    let mut e = vec![
        (Swatch::Fill(style::OBSTACLE), "obstacle (prism, its height)".to_string()),
        (Swatch::Fill(style::TARGET_MEASURED), "target measured".into()),
        (Swatch::Fill(style::TARGET_CURRENT), "target current".into()),
        (Swatch::Fill(style::TARGET_PENDING), "target pending".into()),
        (Swatch::Square(style::BASE), "base station".into()),
    ];
    e.extend(style::sensor_entries(run.scene.sensors, 8, "on the ground, FOV"));
    e.extend([
        (Swatch::Ring(style::UNCOVERED), "sensor not covered".to_string()),
        (Swatch::Line(style::ROUTER, 1), "router trajectory (at altitude)".into()),
        (
            Swatch::Ring(style::ROUTER),
            format!("router; coverage disk (\u{3b4}\u{1d63} = {} m) below", run.scene.coverage_radius),
        ),
        (Swatch::Line(style::LINK, 3), "router-base link".into()),
    ]);
    e
}

/// Draws `view3d` with one panel per instant of `at` (s), laid out for
/// `layout`.
pub fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &RunData, at: &[f64], layout: Layout) -> Drawn {
    let entries = legend_entries(run);
    let (panels, legend) = style::panel_figure(root, &style::run_title("3-D view", run), entries.len(), layout)?;
    let cols = at.len().clamp(1, layout.panels_per_row());
    let panel_size = panel_px(layout);
    let ph = panel_size.1 + PANEL_TITLE_H;
    for (n, &t) in at.iter().enumerate() {
        let (r, c) = ((n / cols) as u32, (n % cols) as u32);
        let area = panels.clone().shrink((c * panel_size.0, r * ph), (panel_size.0, ph));
        let (title, scene_area) = area.split_vertically(PANEL_TITLE_H);
        let k = run.trajectory.row_at(t);
        title.draw(&Text::new(state_line(run, k), (20, 8), text(style::PANEL_TITLE, style::INK))).or_text()?;
        panel(&scene_area, run, k)?;
    }
    style::legend_in(&legend, "Legend", &entries, layout)
}

/// A "nice" grid step (1, 2 or 5 times a power of ten) for a span (m).
fn grid_step(span: f64) -> f64 {
    let raw = span / 6.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * p).find(|&s| s >= raw).unwrap_or(10.0 * p)
}

/// The multiples of `step` within `[lo, hi]`.
fn ticks(lo: f64, hi: f64, step: f64) -> impl Iterator<Item = f64> {
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(move |k| k as f64 * step)
}

/// A tick label: the value with as many decimals as the step needs.
fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 { 0 } else { (-step.log10().floor()) as usize };
    style::tick_label(v, decimals)
}

fn panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, run: &RunData, k: usize) -> Drawn {
    let scene = &run.scene;
    let tr = &run.trajectory;
    let (w, h) = area.dim_in_pixel();
    let cam = Camera::fit(scene, w, h);
    let (lo, hi) = (DVec3::from(scene.workspace_min), DVec3::from(scene.workspace_max));
    let ground = lo.z;
    let at = |x: f64, y: f64, z: f64| cam.px(DVec3::new(x, y, z));

    // The floor, its grid and the axes with tick labels on the edges nearest
    // the camera.
    let floor = [at(lo.x, lo.y, ground), at(hi.x, lo.y, ground), at(hi.x, hi.y, ground), at(lo.x, hi.y, ground)];
    area.draw(&Polygon::new(floor.to_vec(), RGBColor(246, 246, 242).filled())).or_text()?;
    let step = grid_step((hi.x - lo.x).max(hi.y - lo.y));
    let grid = RGBColor(222, 222, 222).stroke_width(1);
    for x in ticks(lo.x, hi.x, step) {
        area.draw(&PathElement::new(vec![at(x, lo.y, ground), at(x, hi.y, ground)], grid)).or_text()?;
    }
    for y in ticks(lo.y, hi.y, step) {
        area.draw(&PathElement::new(vec![at(lo.x, y, ground), at(hi.x, y, ground)], grid)).or_text()?;
    }
    let near_y = if cam.eye.y < 0.5 * (lo.y + hi.y) { lo.y } else { hi.y };
    let near_x = if cam.eye.x > 0.5 * (lo.x + hi.x) { hi.x } else { lo.x };
    let far_x = lo.x + hi.x - near_x;
    let label = text(style::NOTE, style::INK);
    let outward_y = near_y + (near_y - 0.5 * (lo.y + hi.y)) * 0.12;
    let outward_x = near_x + (near_x - 0.5 * (lo.x + hi.x)) * 0.12;
    for x in ticks(lo.x, hi.x, step) {
        let p = at(x, outward_y, ground);
        area.draw(&Text::new(tick_label(x, step), p, label.pos(Pos::new(HPos::Center, VPos::Center)))).or_text()?;
    }
    for y in ticks(lo.y, hi.y, step) {
        let p = at(outward_x, y, ground);
        area.draw(&Text::new(tick_label(y, step), p, label.pos(Pos::new(HPos::Center, VPos::Center)))).or_text()?;
    }
    let desc = text(style::AXIS, style::INK).pos(Pos::new(HPos::Center, VPos::Center));
    let mid = 0.5 * (lo + hi);
    area.draw(&Text::new("x (m)", at(mid.x, near_y + (near_y - mid.y) * 0.3, ground), desc.clone())).or_text()?;
    area.draw(&Text::new("y (m)", at(near_x + (near_x - mid.x) * 0.3, mid.y, ground), desc.clone())).or_text()?;
    // The workspace box as a light wireframe, and the z axis on its left
    // front edge.
    let wire = RGBColor(200, 200, 200).stroke_width(1);
    for (x, y) in [(lo.x, lo.y), (hi.x, lo.y), (hi.x, hi.y), (lo.x, hi.y)] {
        area.draw(&PathElement::new(vec![at(x, y, ground), at(x, y, hi.z)], wire)).or_text()?;
    }
    let top =
        [at(lo.x, lo.y, hi.z), at(hi.x, lo.y, hi.z), at(hi.x, hi.y, hi.z), at(lo.x, hi.y, hi.z), at(lo.x, lo.y, hi.z)];
    area.draw(&PathElement::new(top.to_vec(), wire)).or_text()?;
    // About four z ticks from the floor to the top, every one labelled.
    let zstep = grid_step(1.5 * (hi.z - lo.z));
    area.draw(&PathElement::new(vec![at(far_x, near_y, ground), at(far_x, near_y, hi.z)], style::INK.stroke_width(1)))
        .or_text()?;
    for z in ticks(lo.z, hi.z, zstep) {
        let (px, py) = at(far_x, near_y, z);
        area.draw(&PathElement::new(vec![(px - 5, py), (px, py)], style::INK.stroke_width(1))).or_text()?;
        // The floor's label sits above its tick, clear of the x label below.
        let v = if z <= ground { VPos::Bottom } else { VPos::Center };
        let pos = label.pos(Pos::new(HPos::Right, v));
        area.draw(&Text::new(tick_label(z, zstep), (px - 8, py), pos)).or_text()?;
    }
    let (zx, zy) = at(far_x, near_y, hi.z);
    area.draw(&Text::new("z (m)", (zx, zy - 16), desc.clone())).or_text()?;

    // On the ground: the coverage disk under the router, the sensors'
    // trajectories and fields of view.
    let router = DVec3::new(tr.router[0][k], tr.router[1][k], tr.router[2][k]);
    // Clipped to the floor, as in the top view.
    let on_floor = |shape: Vec<DVec2>| -> Vec<(i32, i32)> {
        crate::place::clip_to_rect(&shape, lo.truncate(), hi.truncate()).iter().map(|p| at(p.x, p.y, ground)).collect()
    };
    let routers: Vec<DVec3> = tr.routers().map(|q| DVec3::new(q[0][k], q[1][k], q[2][k])).collect();
    let radii: Vec<f64> = match &scene.network {
        Some(net) => net.routers.iter().map(|r| r.coverage_radius).collect(),
        None => vec![scene.coverage_radius],
    };
    for (q, radius) in routers.iter().zip(&radii) {
        let disk = on_floor(disc(q.truncate(), *radius));
        area.draw(&Polygon::new(disk.clone(), style::ROUTER.mix(0.07).filled())).or_text()?;
        let mut ring = disk;
        if let Some(&first) = ring.first() {
            ring.push(first);
        }
        area.draw(&PathElement::new(ring, style::ROUTER.mix(0.5).stroke_width(1))).or_text()?;
    }
    for (i, s) in tr.sensors.iter().enumerate() {
        let path: Vec<_> = track_rows(k).map(|r| at(s.x[r], s.y[r], ground)).collect();
        area.draw(&PathElement::new(path, sensor(i).mix(0.8).stroke_width(2))).or_text()?;
        let sector =
            on_floor(fov_sector(DVec2::new(s.x[k], s.y[k]), s.theta[k], scene.fov_range, scene.fov_half_angle));
        area.draw(&Polygon::new(sector, sensor(i).mix(0.18).filled())).or_text()?;
    }

    // Prisms and sensors, back to front.
    enum Item<'a> {
        Prism(&'a ScenePrism, RGBColor),
        Sensor(usize),
        Base,
    }
    let mut items: Vec<(f64, Item)> = Vec::new();
    for o in &scene.obstacles {
        items.push((prism_depth(&cam, o, ground), Item::Prism(o, style::OBSTACLE)));
    }
    for (j, t) in scene.targets.iter().enumerate() {
        items.push((
            prism_depth(&cam, t, ground),
            Item::Prism(t, style::target_color(j + 1, run.current_target_for(j, k))),
        ));
    }
    for (i, s) in tr.sensors.iter().enumerate() {
        items.push((cam.depth(DVec3::new(s.x[k], s.y[k], ground)), Item::Sensor(i)));
    }
    let base = DVec3::from(scene.base_station);
    items.push((cam.depth(base), Item::Base));
    items.sort_by(|a, b| b.0.total_cmp(&a.0));
    let body_px = (scene.body_radius * cam.scale / cam.depth(mid)).max(4.0) as i32;
    for (_, item) in &items {
        match *item {
            Item::Prism(p, color) => draw_prism(area, &cam, p, color, ground)?,
            Item::Sensor(i) => {
                let s = &tr.sensors[i];
                let p = at(s.x[k], s.y[k], ground);
                let heading = DVec2::new(s.theta[k].cos(), s.theta[k].sin()) * (3.0 * scene.body_radius);
                let nose = at(s.x[k] + heading.x, s.y[k] + heading.y, ground);
                area.draw(&PathElement::new(vec![p, nose], style::INK.stroke_width(2))).or_text()?;
                area.draw(&Circle::new(p, body_px, sensor(i).filled())).or_text()?;
                area.draw(&Circle::new(p, body_px, style::INK.stroke_width(1))).or_text()?;
                if !s.covered[k] {
                    area.draw(&Circle::new(p, body_px + 6, style::UNCOVERED.stroke_width(3))).or_text()?;
                }
            }
            Item::Base => {
                let (foot, head) = (at(base.x, base.y, base.z), at(base.x, base.y, base.z + 0.15 * (hi.z - lo.z)));
                area.draw(&PathElement::new(vec![foot, head], style::BASE.stroke_width(3))).or_text()?;
                area.draw(&Rectangle::new([(head.0 - 6, head.1 - 6), (head.0 + 6, head.1 + 6)], style::BASE.filled()))
                    .or_text()?;
                area.draw(&Text::new("base", (head.0 + 10, head.1 - 10), text(style::NOTE, style::INK))).or_text()?;
            }
        }
    }

    // Sensors hidden behind a prism still show as an outline, seen through.
    for (i, s) in tr.sensors.iter().enumerate() {
        area.draw(&Circle::new(at(s.x[k], s.y[k], ground), body_px, sensor(i).mix(0.8).stroke_width(2))).or_text()?;
    }

    // Above everything: each router's trajectory, its drop line to the disk
    // centre, its links (to the base; in a network every link that holds
    // between routers and the base), and the router.
    for q in tr.routers() {
        let path: Vec<_> = track_rows(k).map(|r| at(q[0][r], q[1][r], q[2][r])).collect();
        area.draw(&PathElement::new(path, style::ROUTER.mix(0.7).stroke_width(1))).or_text()?;
    }
    for q in &routers {
        let (r_px, foot) = (cam.px(*q), at(q.x, q.y, ground));
        for n in 0..12 {
            let (a, b) = (f64::from(n) / 12.0, (f64::from(n) + 0.5) / 12.0);
            let lerp = |f: f64| {
                (r_px.0 + ((foot.0 - r_px.0) as f64 * f) as i32, r_px.1 + ((foot.1 - r_px.1) as f64 * f) as i32)
            };
            area.draw(&PathElement::new(vec![lerp(a), lerp(b)], RGBColor(110, 110, 110).stroke_width(1))).or_text()?;
        }
    }
    match run.links_at(k) {
        None => {
            area.draw(&PathElement::new(vec![cam.px(router), cam.px(base)], style::LINK.stroke_width(3))).or_text()?
        }
        Some((state, _)) => {
            use skyrelay::network::Node;
            let node = |n: Node| match n {
                Node::Base => cam.px(base),
                Node::Router(r) => cam.px(routers[r]),
                Node::Sensor(i) => at(tr.sensors[i].x[k], tr.sensors[i].y[k], ground),
            };
            for l in &state.links {
                let width = if matches!(l.b, Node::Sensor(_)) { 1 } else { 3 };
                area.draw(&PathElement::new(vec![node(l.a), node(l.b)], style::LINK.stroke_width(width))).or_text()?;
            }
        }
    }
    for q in &routers {
        router_marker(area, cam.px(*q), 0.75)?;
    }
    let r_px = cam.px(router);

    // The sensors' numbers, clear of each other, the sensors and the router.
    let px = |p: (i32, i32)| DVec2::new(f64::from(p.0), f64::from(p.1));
    let reach = f64::from(body_px) + 4.0;
    let bodies: Vec<(DVec2, f64)> = tr.sensors.iter().map(|s| (px(at(s.x[k], s.y[k], ground)), reach)).collect();
    let router_box = PxBox::centred(px(r_px), DVec2::splat(34.0));
    let frame = PxBox { min: DVec2::ZERO, max: DVec2::new(f64::from(w), f64::from(h)) };
    number_sensors(area, DVec2::ZERO, &bodies, &[router_box], frame)
}

/// The depth of a prism's centre, for ordering.
fn prism_depth(cam: &Camera, p: &ScenePrism, ground: f64) -> f64 {
    let outline = p.footprint.outline(32);
    let c = outline.iter().copied().sum::<DVec2>() / outline.len() as f64;
    cam.depth(DVec3::new(c.x, c.y, ground + 0.5 * p.height))
}

/// A prism: its side faces that face the camera, then its top, each shaded
/// by its angle to the light.
fn draw_prism<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    cam: &Camera,
    p: &ScenePrism,
    color: RGBColor,
    ground: f64,
) -> Drawn {
    let outline = p.footprint.outline(40);
    let top = ground + p.height;
    let light = LIGHT.normalize();
    let shade = |normal: DVec3| {
        let f = 0.55 + 0.45 * normal.dot(light).max(0.0);
        RGBColor((f64::from(color.0) * f) as u8, (f64::from(color.1) * f) as u8, (f64::from(color.2) * f) as u8)
    };
    let edge = RGBColor(60, 60, 60).stroke_width(1);
    for (n, &a) in outline.iter().enumerate() {
        let b = outline[(n + 1) % outline.len()];
        let d = b - a;
        // Counter-clockwise outline: the outward normal is the edge turned
        // clockwise.
        let normal = DVec3::new(d.y, -d.x, 0.0).normalize_or_zero();
        let mid = DVec3::new(0.5 * (a.x + b.x), 0.5 * (a.y + b.y), ground);
        if normal.dot(cam.eye - mid) <= 0.0 {
            continue;
        }
        let face = vec![
            cam.px(DVec3::new(a.x, a.y, ground)),
            cam.px(DVec3::new(b.x, b.y, ground)),
            cam.px(DVec3::new(b.x, b.y, top)),
            cam.px(DVec3::new(a.x, a.y, top)),
        ];
        area.draw(&Polygon::new(face.clone(), shade(normal).filled())).or_text()?;
        if outline.len() <= 8 {
            let mut closed = face;
            closed.push(closed[0]);
            area.draw(&PathElement::new(closed, edge)).or_text()?;
        }
    }
    let lid: Vec<_> = outline.iter().map(|v| cam.px(DVec3::new(v.x, v.y, top))).collect();
    area.draw(&Polygon::new(lid.clone(), shade(DVec3::Z).filled())).or_text()?;
    let mut closed = lid;
    closed.push(closed[0]);
    area.draw(&PathElement::new(closed, edge)).or_text()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_steps_are_one_two_five() {
        assert_eq!(grid_step(4.0), 1.0);
        assert_eq!(grid_step(3.0), 0.5);
        assert_eq!(grid_step(50.0), 10.0);
        assert_eq!(ticks(-2.0, 2.0, 1.0).collect::<Vec<_>>(), [-2.0, -1.0, 0.0, 1.0, 2.0]);
        assert_eq!(tick_label(0.5, 0.5), "0.5");
        assert_eq!(tick_label(-0.0, 1.0), "0");
    }
}
