//! Colours, fonts and the shared legend of every figure.

use crate::{Drawn, OrText};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font as plotters_register_font};
use skyrelay::rundir::RunData;
use std::sync::Once;

/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVuSans-LICENSE.txt`),
/// so text renders without system fonts.
pub(crate) static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The font family every figure uses.
pub const FAMILY: &str = "sans-serif";

/// Registers the embedded font under [`FAMILY`] (once per process).
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters_register_font(FAMILY, FontStyle::Normal, FONT)
            .unwrap_or_else(|_| unreachable!("the embedded font is a valid TrueType file"));
    });
}

// Text sizes (px) of every figure. The line box of a size-`s` text is `s`
// px high (an em of `s / 1.164` px in DejaVu Sans). Printed, `TICK` is
// 6.1 pt in a 1300 px time series a page wide (170 mm), and 6.1-7.1 pt in
// the `Layout::Column` figures (556-640 px) a column wide (85 mm).

/// A figure's title.
pub const TITLE: u32 = 26;
/// A panel's title (the state line of the top and 3-D views).
pub const PANEL_TITLE: u32 = 21;
/// An axis's description ("time t (s)").
pub const AXIS: u32 = 21;
/// Tick labels.
pub const TICK: u32 = 19;
/// Legend entries.
pub const LEGEND: u32 = 19;
/// Labels inside a plot: T1, base, sensor numbers, target times.
pub const NOTE: u32 = 17;
/// A legend's row height (px).
const LEGEND_ROW: i32 = 30;

/// Labelled ticks per axis (plotters' default, written out so the labels'
/// decimals can be computed from the same ticks).
pub const TICKS: usize = 10;

/// The decimals that print every labelled tick of `range` exactly: 0 when
/// all are whole ("10", not "10.0"), else as many as the finest needs, the
/// same for every tick of the axis ("0.5, 1.0, 1.5").
pub fn tick_decimals(range: std::ops::Range<f64>) -> usize {
    let ticks = RangedCoordf64::from(range).key_points(TICKS);
    (0..=6)
        .find(|&d| {
            let s = 10f64.powi(d as i32);
            ticks.iter().all(|v| ((v * s).round() - v * s).abs() <= 1e-6 * (v * s).abs().max(1.0))
        })
        .unwrap_or(6)
}

/// A tick label with `decimals` decimals, never "-0".
pub fn tick_label(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

/// The axes, grid and axis labels of the line plots (the time series and
/// the learning curve), ticks labelled by [`tick_label`].
pub fn line_plot_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x_desc: &str,
    y_desc: &str,
) -> Drawn {
    let (dx, dy) = (tick_decimals(chart.x_range()), tick_decimals(chart.y_range()));
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels(TICKS)
        .y_labels(TICKS)
        .x_label_formatter(&|v| tick_label(*v, dx))
        .y_label_formatter(&|v| tick_label(*v, dy))
        .label_style(text(TICK, INK))
        .axis_desc_style(text(AXIS, INK))
        .max_light_lines(2)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(220, 220, 220))
        .draw()
        .or_text()
}

/// Text of `size` pixels in `color`.
pub fn text(size: u32, color: RGBColor) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&color)
}

/// Sensor colours, by sensor index: the paper's Figure 5 uses blue,
/// magenta and green for sensors 1-3; magenta is kept for the router-base
/// link here, so sensor 2 is purple. Then a qualitative palette, repeated.
const SENSORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(148, 62, 189),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(23, 170, 190),
    RGBColor(140, 86, 75),
    RGBColor(188, 189, 34),
    RGBColor(227, 119, 194),
    RGBColor(90, 90, 200),
    RGBColor(127, 127, 127),
];

/// The colour of sensor `i` (0-based).
pub fn sensor(i: usize) -> RGBColor {
    SENSORS[i % SENSORS.len()]
}

/// The runs of an overlay figure, by run: black, then colours apart from
/// each other (a run's series carries its router's name in the legend).
const RUNS: [RGBColor; 6] = [
    RGBColor(20, 20, 20),
    RGBColor(230, 120, 0),
    RGBColor(0, 114, 178),
    RGBColor(204, 50, 120),
    RGBColor(0, 158, 115),
    RGBColor(120, 90, 200),
];

/// The colour of run `n` (0-based) in an overlay.
pub fn run_color(n: usize) -> RGBColor {
    RUNS[n % RUNS.len()]
}

/// The router, its trajectory and its coverage disk.
pub const ROUTER: RGBColor = RGBColor(20, 20, 20);
/// The router-to-base link (magenta, as the issue asks for the 3-D view).
pub const LINK: RGBColor = RGBColor(230, 0, 200);
/// A sensor outside the coverage disk.
pub const UNCOVERED: RGBColor = RGBColor(220, 20, 20);
/// Obstacles.
pub const OBSTACLE: RGBColor = RGBColor(125, 125, 125);
/// A target the team has advanced past.
pub const TARGET_MEASURED: RGBColor = RGBColor(110, 190, 110);
/// The current target.
pub const TARGET_CURRENT: RGBColor = RGBColor(250, 180, 0);
/// A target still to come.
pub const TARGET_PENDING: RGBColor = RGBColor(165, 185, 215);
/// The base station.
pub const BASE: RGBColor = RGBColor(0, 0, 0);
/// White, for filled shapes drawn over others.
pub const WHITE_FILL: RGBColor = RGBColor(255, 255, 255);
/// Text and axes.
pub const INK: RGBColor = RGBColor(30, 30, 30);
/// The roadmap guide's planned path and carrot.
pub const GUIDE: RGBColor = RGBColor(0, 90, 90);
/// Shading of time spans with a sensor uncovered.
pub const OUTAGE: RGBColor = RGBColor(255, 200, 200);

/// Where target `j` (1-based) stands when the current target is `current`
/// (1-based, 0 once complete).
pub fn target_color(j: usize, current: u32) -> RGBColor {
    let current = current as usize;
    if current == 0 || j < current {
        TARGET_MEASURED
    } else if j == current {
        TARGET_CURRENT
    } else {
        TARGET_PENDING
    }
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
pub enum Swatch {
    /// A line of the colour and width.
    Line(RGBColor, u32),
    /// A filled box.
    Fill(RGBColor),
    /// A ring.
    Ring(RGBColor),
    /// A filled square.
    Square(RGBColor),
}

/// How a figure is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layout {
    /// For a page or a screen: panels side by side (up to three a row), the
    /// legend in a column on the right.
    #[default]
    Page,
    /// For one journal column (85 mm): narrower panels one above another,
    /// the legend under them in two columns. Printed 85 mm wide, its ticks
    /// are about 7 pt.
    Column,
}

impl Layout {
    /// Legend columns.
    fn legend_columns(self) -> usize {
        match self {
            Layout::Page => 1,
            Layout::Column => 2,
        }
    }

    /// Panels per row, at most.
    pub fn panels_per_row(self) -> usize {
        match self {
            Layout::Page => 3,
            Layout::Column => 1,
        }
    }
}

/// The height (px) of a legend of `entries` rows' worth of entries laid out
/// for `layout`.
pub fn legend_height(entries: usize, layout: Layout) -> u32 {
    56 + 14 + LEGEND_ROW as u32 * entries.div_ceil(layout.legend_columns()) as u32
}

/// Draws a legend for `layout`: its title, then one swatch and label a
/// row from the top of `area`, in one column ([`Layout::Page`]) or two
/// filled row by row ([`Layout::Column`]).
pub fn legend_in<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    entries: &[(Swatch, String)],
    layout: Layout,
) -> Drawn {
    let columns = layout.legend_columns();
    let width = area.dim_in_pixel().0 / columns as u32;
    area.draw(&Text::new(title.to_string(), (10, 10), text(PANEL_TITLE, INK))).or_text()?;
    for (k, (swatch, label)) in entries.iter().enumerate() {
        let (row, column) = (k / columns, k % columns);
        let cell = area.clone().shrink((column as u32 * width, 0), (width, area.dim_in_pixel().1));
        legend_entry(&cell, 56 + LEGEND_ROW * row as i32, *swatch, label)?;
    }
    Ok(())
}

/// Draws a legend: one swatch and label a row, from the top of `area`.
pub fn legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, title: &str, entries: &[(Swatch, String)]) -> Drawn {
    legend_in(area, title, entries, Layout::Page)
}

/// One legend entry, its swatch and label centred on row `y` (px).
fn legend_entry<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, y: i32, swatch: Swatch, label: &str) -> Drawn {
    match swatch {
        Swatch::Line(c, w) => {
            area.draw(&PathElement::new(vec![(12, y), (42, y)], c.stroke_width(w))).or_text()?;
        }
        Swatch::Fill(c) => {
            area.draw(&Rectangle::new([(12, y - 8), (42, y + 8)], c.filled())).or_text()?;
            area.draw(&Rectangle::new([(12, y - 8), (42, y + 8)], INK.stroke_width(1))).or_text()?;
        }
        Swatch::Ring(c) => area.draw(&Circle::new((27, y), 8, c.stroke_width(3))).or_text()?,
        Swatch::Square(c) => area.draw(&Rectangle::new([(21, y - 6), (33, y + 6)], c.filled())).or_text()?,
    }
    area.draw(&Text::new(label.to_string(), (52, y - 10), fitted(area, label, LEGEND, area.dim_in_pixel().0 - 56)?))
        .or_text()?;
    Ok(())
}

/// Text of `size` px, or smaller (down to 11 px) as far as `label` needs
/// to fit in `width` px.
pub fn fitted<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    label: &str,
    size: u32,
    width: u32,
) -> Result<TextStyle<'static>, String> {
    let mut size = size;
    while size > 11 && area.estimate_text_size(label, &text(size, INK)).or_text()?.0 > width {
        size -= 1;
    }
    Ok(text(size, INK))
}

/// Legend entries for each sensor, at most `max` named and the rest
/// summarised.
pub fn sensor_entries(sensors: usize, max: usize, what: &str) -> Vec<(Swatch, String)> {
    let mut entries: Vec<_> = (0..sensors.min(max))
        .map(|i| (Swatch::Line(sensor(i), 3), format!("sensor {} {what}", i + 1).trim_end().to_string()))
        .collect();
    if sensors > max {
        entries.push((Swatch::Line(sensor(max), 3), format!("sensors {}-{sensors} (palette repeats)", max + 1)));
    }
    entries
}

/// A drawing area in pixels.
pub type Area<DB> = DrawingArea<DB, Shift>;

/// Width of the legend column of the panel figures (px).
pub const LEGEND_W: u32 = 360;
/// Height of a panel figure's title band (px).
pub const HEADER_H: u32 = 54;

/// The title of a figure of one run: "`what` of run "NAME" (ROUTER router,
/// N sensors)".
pub fn run_title(what: &str, run: &RunData) -> String {
    let scene = &run.scene;
    format!("{what} of run \"{}\" ({} router, {} sensors)", scene.scenario, scene.router_controller, scene.sensors)
}

/// The layout of `top` and `view3d`: a white figure with `title` over its
/// panels, and a legend of `legend_entries` entries: a column on the right
/// ([`Layout::Page`]) or a band under the panels ([`Layout::Column`]).
/// Returns the panels' area and the legend's.
pub fn panel_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    legend_entries: usize,
    layout: Layout,
) -> Result<(Area<DB>, Area<DB>), String> {
    root.fill(&WHITE).or_text()?;
    let (w, h) = root.dim_in_pixel();
    let (body, legend) = match layout {
        Layout::Page => {
            let (body, legend) = root.split_horizontally(w - LEGEND_W);
            (body, legend.margin(HEADER_H, 0, 0, 0))
        }
        Layout::Column => root.split_vertically(h.saturating_sub(legend_height(legend_entries, layout))),
    };
    let (header, panels) = body.split_vertically(HEADER_H);
    header
        .draw(&Text::new(title.to_string(), (20, 14), fitted(&header, title, TITLE, w.saturating_sub(30))?))
        .or_text()?;
    Ok((panels, legend))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_carry_only_the_decimals_they_need() {
        // 0..60 s: ticks every 10 s, whole.
        assert_eq!(tick_decimals(0.0..60.0), 0);
        assert_eq!(tick_label(60.0, 0), "60");
        // -2.06..2.06 m: ticks every 0.5 m, one decimal on all.
        assert_eq!(tick_decimals(-2.06..2.06), 1);
        assert_eq!(tick_label(1.0, 1), "1.0");
        // 0.98..1.0: ticks every 0.002 or so.
        assert!(tick_decimals(0.98..1.0) >= 3);
        assert_eq!(tick_label(-0.0001, 2), "0.00");
        assert_eq!(tick_label(-0.5, 1), "-0.5");
    }
}
