//! # skyrelay-plot
//!
//! Pictures of a skyrelay run directory ([`skyrelay::rundir::RunData`]):
//! the figures of the paper, drawn from the recorded run, and an
//! interactive replay.
//!
//! - [`top`]: `top.png`, the 2-D top view of Figure 4 (b, d), one panel per
//!   instant.
//! - [`view3d`]: `view3d.png`, the 3-D perspective view of Figure 4 (a, c).
//! - [`series`]: `reward.png` (Figure 5 a) and `distances.png` (Figure 5 b).
//! - [`curve`]: `learning-curve.png`, a learner's reward and connectivity
//!   per episode beside a baseline router's.
//! - [`replay`]: `replay.html`, one self-contained page with a 3-D scene,
//!   timeline and playback (three.js, vendored and inlined).
//!
//! Text is drawn with an embedded font (DejaVu Sans), so plots render on a
//! machine without system fonts. Each file is written under a temporary
//! name and renamed into place when complete.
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

pub mod curve;
pub mod replay;
pub mod series;
pub mod study;
mod style;
pub mod top;
pub mod view3d;

use plotters::coord::Shift;
use plotters::prelude::*;
use skyrelay::rundir::RunData;
use std::path::{Path, PathBuf};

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
    fn written(path: &Path, e: skyrelay::fsio::FileError) -> PlotError {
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
    check_instants(run, at)?;
    let mut written = Vec::new();
    for name in PLOTS {
        let path = run.dir.join(format!("{name}.{}", format.extension()));
        render(&path, format, name, run, at)?;
        written.push(path);
    }
    Ok(written)
}

/// The pixel size of plot `name`.
fn size_of(name: &str, run: &RunData, at: &[f64]) -> (u32, u32) {
    match name {
        "top" => top::size(run, at.len()),
        "view3d" => view3d::size(at.len()),
        _ => series::SIZE,
    }
}

/// Draws plot `name` on any backend.
fn draw<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, name: &str, run: &RunData, at: &[f64]) -> Drawn {
    match name {
        "top" => top::draw(area, run, at),
        "view3d" => view3d::draw(area, run, at),
        "reward" => series::draw_reward(area, run),
        _ => series::draw_distances(area, run),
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
    paint: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Drawn,
) -> Result<(), PlotError> {
    style::register_font();
    // A new temporary file of our own (never a planted link), which the
    // encoder then fills.
    let written = |e| PlotError::written(path, e);
    let (dir, file_name) = skyrelay::fsio::dir_and_name(path).map_err(written)?;
    let (file, partial) = skyrelay::fsio::create_partial(dir, file_name, Some("png")).map_err(written)?;
    drop(file);
    let drawn = {
        let root = BitMapBackend::new(&partial, size).into_drawing_area();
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

/// Draws plot `name` and writes it to `path` atomically: to a temporary
/// file in the same directory, renamed into place once complete. (A PNG is
/// encoded by plotters straight to a file, so it is drawn to the temporary
/// path itself, which keeps its extension for the encoder.)
fn render(path: &Path, format: Format, name: &str, run: &RunData, at: &[f64]) -> Result<(), PlotError> {
    write_with(path, format, size_of(name, run, at), &RunPlot { name, run, at })
}

/// Plot `name` of a run.
struct RunPlot<'a> {
    name: &'a str,
    run: &'a RunData,
    at: &'a [f64],
}

impl Painter for RunPlot<'_> {
    fn paint<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Drawn {
        draw(area, self.name, self.run, self.at)
    }
}
