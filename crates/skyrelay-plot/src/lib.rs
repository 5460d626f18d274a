//! # skyrelay-plot
//!
//! Pictures of a skyrelay run directory ([`skyrelay::rundir::RunData`]):
//! the figures of the paper, drawn from the recorded run, and an
//! interactive replay.
//!
//! - [`top`]: `top.png`, the 2-D top view of Figure 4 (b, d), one panel per
//!   instant (or per run, for several runs of one scene).
//! - [`view3d`]: `view3d.png`, the 3-D perspective view of Figure 4 (a, c).
//! - [`series`]: `reward.png` (Figure 5 a) and `distances.png` (Figure 5 b).
//! - [`curve`]: `learning-curve.png`, a learner's reward and connectivity
//!   per episode beside a baseline router's.
//! - [`study`]: `sweep.png` and `compare.png`, a study's means with their
//!   intervals and each router's per-scenario distribution.
//! - [`animate`]: `animation.gif` (or frames for an MP4 encoder), the top
//!   view over time.
//! - [`replay`]: `replay.html`, one self-contained page with a 3-D scene,
//!   timeline and playback (three.js, vendored and inlined).
//!
//! Text is drawn with an embedded font (DejaVu Sans), so plots render on a
//! machine without system fonts; raster text is set by [`typeset`] from the
//! font's advance widths, side bearings and kerning. Each file is written
//! under a temporary name and renamed into place when complete.
//!
//! ```no_run
//! use skyrelay::rundir::RunData;
//! use skyrelay_plot::{Format, plot_run};
//!
//! let run = RunData::read("runs/paper".as_ref())?;
//! let written = plot_run(&run, &[18.5, 40.0], Format::Png)?;
//! println!("{written:?}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod animate;
pub mod curve;
mod place;
pub mod replay;
pub mod series;
pub mod study;
mod style;
pub mod top;
pub mod typeset;
pub mod view3d;

use plotters::coord::Shift;
use plotters::prelude::*;
use skyrelay::rundir::RunData;
use std::path::{Path, PathBuf};
pub use style::Layout;
use typeset::Typeset;

/// Image file format of [`plot_run`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Raster, RGB.
    Png,
    /// Vector; text stays text (rendered with the viewer's sans-serif font).
    Svg,
}

impl Format {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// An instant asked for lies outside the recorded run.
    #[error("--at {t} s is outside the run, which was recorded from {first} s to {last} s")]
    TimeOutside {
        /// The instant (s).
        t: f64,
        /// First recorded time (s).
        first: f64,
        /// Last recorded time (s).
        last: f64,
    },
    /// No instant, or more than [`MAX_INSTANTS`].
    #[error("{0} instants given, expected 1 to {MAX_INSTANTS}")]
    InstantCount(usize),
    /// Drawing failed (the backend's message).
    #[error("{}: drawing failed: {message}", .path.display())]
    Draw {
        /// The file being drawn.
        path: PathBuf,
        /// What the backend said.
        message: String,
    },
    /// An animation's timing or size cannot be made.
    #[error("{0}")]
    Animation(String),
    /// More runs than an overlay draws, or none.
    #[error("{0} runs given, expected 1 to {MAX_INSTANTS}")]
    RunCount(usize),
    /// Runs of different scenes cannot share a figure.
    #[error("{} is not a run of the same scene as {} (its {what} differ); an overlay draws runs of one scenario", .other.display(), .first.display())]
    DifferentScenes {
        /// The first run's directory.
        first: PathBuf,
        /// The run that differs.
        other: PathBuf,
        /// What differs ("obstacles", "targets", ...).
        what: &'static str,
    },
    /// Writing a file failed.
    #[error("{}: {error}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
}

impl PlotError {
    /// A failed atomic write of `path`, from the library's writer.
    pub(crate) fn written(path: &Path, e: skyrelay::fsio::FileError) -> PlotError {
        PlotError::Io { path: path.to_path_buf(), error: e.error }
    }
}

/// The file names [`plot_run`] writes, without extension.
pub const PLOTS: [&str; 4] = ["top", "view3d", "reward", "distances"];

/// At most this many panels (instants) in `top` and `view3d`.
pub const MAX_INSTANTS: usize = 6;

/// The instants drawn when none are given: the time the team advanced past
/// its first target (the paper's Figure 4 a, b: "arrives to the first
/// target"), or the middle of the run if it never did, and the last
/// recorded time.
pub fn default_instants(run: &RunData) -> Vec<f64> {
    let t = &run.trajectory.t;
    let (first, last) = (t[0], t[t.len() - 1]);
    let advanced = run.summary.target_times.first().copied().flatten().filter(|&a| a < last);
    let mut at = vec![advanced.unwrap_or(0.5 * (first + last)), last];
    at.dedup();
    at
}

/// Checks instants: 1 to [`MAX_INSTANTS`] of them, within the recorded
/// time span.
pub fn check_instants(run: &RunData, at: &[f64]) -> Result<(), PlotError> {
    if at.is_empty() || at.len() > MAX_INSTANTS {
        return Err(PlotError::InstantCount(at.len()));
    }
    let t = &run.trajectory.t;
    let (first, last) = (t[0], t[t.len() - 1]);
    match at.iter().find(|&&x| !(first..=last).contains(&x)) {
        Some(&x) => Err(PlotError::TimeOutside { t: x, first, last }),
        None => Ok(()),
    }
}

/// Draws the four figures of `run` into its directory (`top`, `view3d`,
/// `reward`, `distances`, with the extension of `format`), with `top` and
/// `view3d` at the instants `at` (s; 1 to [`MAX_INSTANTS`] of them, inside
/// the run). Returns the paths written.
pub fn plot_run(run: &RunData, at: &[f64], format: Format) -> Result<Vec<PathBuf>, PlotError> {
    plot_run_to(run, at, format, &run.dir, Layout::Page)
}

/// [`plot_run`] into the directory `out` instead of the run's, laid out
/// for `layout`.
pub fn plot_run_to(
    run: &RunData,
    at: &[f64],
    format: Format,
    out: &Path,
    layout: Layout,
) -> Result<Vec<PathBuf>, PlotError> {
    check_instants(run, at)?;
    let written = figure_paths(out, &PLOTS, format);
    for (name, path) in PLOTS.into_iter().zip(&written) {
        let plot = RunPlot { name, run, at, layout };
        write_with(path, format, size_of(name, std::slice::from_ref(run), at.len(), layout), &plot)?;
    }
    Ok(written)
}

/// The files figures `names` (such as [`PLOTS`] or [`OVERLAYS`]) are
/// written to in `out`, with the extension of `format`.
pub fn figure_paths(out: &Path, names: &[&str], format: Format) -> Vec<PathBuf> {
    names.iter().map(|name| out.join(format!("{name}.{}", format.extension()))).collect()
}

/// The file names [`plot_runs`] writes, without extension.
pub const OVERLAYS: [&str; 3] = ["top", "reward", "distances"];

/// Checks that `runs` (1 to [`MAX_INSTANTS`]) are runs of one scene: the
/// same workspace, base station, obstacles, targets and team size.
pub fn check_same_scene(runs: &[RunData]) -> Result<(), PlotError> {
    if runs.is_empty() || runs.len() > MAX_INSTANTS {
        return Err(PlotError::RunCount(runs.len()));
    }
    let a = &runs[0].scene;
    for run in &runs[1..] {
        let b = &run.scene;
        let what = if a.workspace_min != b.workspace_min || a.workspace_max != b.workspace_max {
            "workspaces"
        } else if a.base_station != b.base_station {
            "base stations"
        } else if a.obstacles != b.obstacles {
            "obstacles"
        } else if a.targets != b.targets {
            "targets"
        } else if a.sensors != b.sensors {
            "team sizes"
        } else {
            continue;
        };
        return Err(PlotError::DifferentScenes { first: runs[0].dir.clone(), other: run.dir.clone(), what });
    }
    Ok(())
}

/// How each of `runs` is named in an overlay's legend and panels: its
/// router, and its directory's name where two runs share a router.
pub fn run_labels(runs: &[RunData]) -> Vec<String> {
    let router = |r: &RunData| r.scene.router_controller.clone();
    runs.iter()
        .map(|r| {
            let shared = runs.iter().filter(|o| router(o) == router(r)).count() > 1;
            let dir = r.dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            if shared { format!("{} ({dir})", router(r)) } else { router(r) }
        })
        .collect()
}

/// The instant an overlay's top view shows by default: the end of the
/// shortest run.
pub fn default_overlay_instant(runs: &[RunData]) -> f64 {
    runs.iter().map(|r| r.trajectory.t[r.trajectory.len() - 1]).fold(f64::INFINITY, f64::min)
}

/// Draws the overlay figures of `runs` (runs of one scene, see
/// [`check_same_scene`]) into `out` ([`OVERLAYS`], with the extension of
/// `format`): `top`, the runs side by side at `t` (s, inside every run);
/// `reward` and `distances`, every run's series on one set of axes.
/// Returns the paths written.
pub fn plot_runs(
    runs: &[RunData],
    out: &Path,
    t: f64,
    format: Format,
    layout: Layout,
) -> Result<Vec<PathBuf>, PlotError> {
    check_same_scene(runs)?;
    for run in runs {
        check_instants(run, &[t])?;
    }
    let labels = run_labels(runs);
    let written = figure_paths(out, &OVERLAYS, format);
    for (name, path) in OVERLAYS.into_iter().zip(&written) {
        let size = size_of(name, runs, runs.len(), layout);
        write_with(path, format, size, &OverlayPlot { name, runs, labels: &labels, t, layout })?;
    }
    Ok(written)
}

/// Overlay figure `name` of several runs.
struct OverlayPlot<'a> {
    name: &'a str,
    runs: &'a [RunData],
    labels: &'a [String],
    t: f64,
    layout: Layout,
}

impl Painter for OverlayPlot<'_> {
    fn paint<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Drawn {
        match self.name {
            "top" => top::draw_runs(area, self.runs, self.labels, self.t, self.layout),
            "reward" => series::draw_reward_runs(area, self.runs, self.labels, self.layout),
            _ => series::draw_distances_runs(area, self.runs, self.labels, self.layout),
        }
    }
}

/// The pixel size of figure `name` of `runs` (one run, or an overlay's)
/// with `panels` panels in the top and 3-D views, laid out for `layout`.
fn size_of(name: &str, runs: &[RunData], panels: usize, layout: Layout) -> (u32, u32) {
    match name {
        "top" => top::size_in(&runs[0], panels, layout),
        "view3d" => view3d::size_in(panels, view3d::legend_len(&runs[0]), layout),
        _ => series::size_in(series::legend_rows(name, runs), layout),
    }
}

/// Rows `0, k, 2k, ...` up to `last`, and `last` itself: what is drawn of a
/// long run (the data is not thinned).
pub(crate) fn every_kth_and_last(last: usize, k: usize) -> impl Iterator<Item = usize> {
    let k = k.max(1);
    (0..=last).step_by(k).chain((!last.is_multiple_of(k)).then_some(last))
}

/// The result of drawing: any backend error, as text.
pub(crate) type Drawn = Result<(), String>;

/// Lets `?` turn a plotters error into the text of a [`Drawn`].
pub(crate) trait OrText<T> {
    fn or_text(self) -> Result<T, String>;
}

impl<T, E: std::fmt::Display> OrText<T> for Result<T, E> {
    fn or_text(self) -> Result<T, String> {
        self.map_err(|e| e.to_string())
    }
}

/// Draws a PNG of `size` pixels with `paint` and writes it to `path`
/// atomically (see [`render`]).
pub(crate) fn write_png(
    path: &Path,
    size: (u32, u32),
    paint: impl FnOnce(&DrawingArea<Typeset<BitMapBackend<'_>>, Shift>) -> Drawn,
) -> Result<(), PlotError> {
    style::register_font();
    // A new temporary file of our own (never a planted link), which the
    // encoder then fills.
    let written = |e| PlotError::written(path, e);
    let (dir, file_name) = skyrelay::fsio::dir_and_name(path).map_err(written)?;
    let (file, partial) = skyrelay::fsio::create_partial(dir, file_name, Some("png")).map_err(written)?;
    drop(file);
    let drawn = {
        let root = Typeset::new(BitMapBackend::new(&partial, size)).into_drawing_area();
        paint(&root).and_then(|()| root.present().or_text())
    };
    match drawn {
        Ok(()) => skyrelay::fsio::commit_partial(&partial, path).map_err(written),
        Err(message) => {
            let _ = std::fs::remove_file(&partial);
            Err(PlotError::Draw { path: path.to_path_buf(), message })
        }
    }
}

/// A figure that can be drawn on any backend (a closure cannot be generic
/// over the backend).
pub(crate) trait Painter {
    fn paint<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Drawn;
}

/// Draws `painter` at `size` pixels and writes it to `path` in `format`,
/// atomically (see [`render`]).
pub(crate) fn write_with(
    path: &Path,
    format: Format,
    size: (u32, u32),
    painter: &impl Painter,
) -> Result<(), PlotError> {
    style::register_font();
    match format {
        Format::Png => write_png(path, size, |root| painter.paint(root)),
        Format::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                painter
                    .paint(&root)
                    .and_then(|()| root.present().or_text())
                    .map_err(|message| PlotError::Draw { path: path.to_path_buf(), message })?;
            }
            skyrelay::fsio::write_atomic(path, text.as_bytes()).map_err(|e| PlotError::written(path, e))
        }
    }
}

/// Plot `name` of a run.
struct RunPlot<'a> {
    name: &'a str,
    run: &'a RunData,
    at: &'a [f64],
    layout: Layout,
}

impl Painter for RunPlot<'_> {
    fn paint<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Drawn {
        let (run, at, layout) = (self.run, self.at, self.layout);
        match self.name {
            "top" => top::draw(area, run, at, layout),
            "view3d" => view3d::draw(area, run, at, layout),
            "reward" => series::draw_reward(area, run, layout),
            _ => series::draw_distances(area, run, layout),
        }
    }
}
