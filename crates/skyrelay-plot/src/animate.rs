//! Animations of a run: the top view over time, one frame per instant
//! (the figure of [`crate::top`] with one panel, its state line giving the
//! time, the current target, connectivity and the uncovered sensors).
//!
//! - [`write_gif`] writes an animated GIF with no system dependency.
//! - [`frames`] hands the RGB frames in order to any encoder (the CLI pipes
//!   them to `ffmpeg` for MP4).
//!
//! Frames are drawn in parallel (rayon) in batches; the output does not
//! depend on the number of threads. A GIF frame holds only the pixels that
//! changed since the previous frame (the rest transparent, cropped to the
//! changed box), in one global palette: the figures' own colours exactly,
//! and a NeuQuant palette of a few sample frames for their blends.

use crate::style;
use crate::typeset::Typeset;
use crate::{OrText, PlotError};
use plotters::prelude::*;
use rayon::prelude::*;
use skyrelay::rundir::RunData;
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

/// The most frames one animation may have.
pub const MAX_FRAMES: usize = 20_000;
/// The most frames per second of a GIF (its delays are in hundredths of a
/// second, and viewers slow anything under 2 of them).
pub const MAX_GIF_FPS: f64 = 50.0;
/// How long a GIF holds its last frame before it loops (s).
pub const GIF_END_HOLD: f64 = 2.0;
/// Frames drawn at once (memory: this many RGB frames).
const BATCH: usize = 32;
/// Palette entry for "unchanged since the previous frame".
const TRANSPARENT: u8 = 255;

/// Why an animation could not be made (besides drawing and writing).
fn bad_timing(message: String) -> PlotError {
    PlotError::Animation(message)
}

/// The instants (s) of the frames at `fps` frames per second of video,
/// `speed` seconds of run per second of video: from the first recorded
/// time every `speed / fps` s, and the last recorded time.
pub fn frame_times(run: &RunData, fps: f64, speed: f64) -> Result<Vec<f64>, PlotError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(bad_timing(format!("--fps {fps}: expected a positive number of frames per second")));
    }
    if !(speed.is_finite() && speed > 0.0) {
        return Err(bad_timing(format!("--speed {speed}: expected a positive factor (1 = real time)")));
    }
    let t = &run.trajectory.t;
    let (first, last) = (t[0], t[t.len() - 1]);
    let step = speed / fps;
    let count = ((last - first) / step).floor() as usize + 1;
    if count > MAX_FRAMES {
        return Err(bad_timing(format!(
            "{count} frames at --fps {fps} and --speed {speed}, expected at most {MAX_FRAMES}: lower --fps or raise --speed"
        )));
    }
    let mut times: Vec<f64> = (0..count).map(|k| first + k as f64 * step).collect();
    if times.last().is_some_and(|&l| l < last) {
        times.push(last);
    }
    Ok(times)
}

/// The pixel size of a frame (the top view with one panel).
pub fn frame_size(run: &RunData) -> (u32, u32) {
    crate::top::size(run, 1)
}

/// Draws the frame at `t` (s) into `rgb` (`frame_size` pixels, RGB).
fn draw_frame(run: &RunData, t: f64, rgb: &mut [u8]) -> Result<(), PlotError> {
    let size = frame_size(run);
    style::register_font();
    let root = Typeset::new(BitMapBackend::with_buffer(rgb, size)).into_drawing_area();
    crate::top::draw(&root, run, &[t], crate::Layout::Page)
        .and_then(|()| root.present().or_text())
        .map_err(|message| PlotError::Draw { path: run.dir.join("(animation frame)"), message })
}

/// Draws the frames at `times` in order, in parallel batches, and hands
/// each to `sink` (RGB, [`frame_size`] pixels) with its index.
pub fn frames(
    run: &RunData,
    times: &[f64],
    mut sink: impl FnMut(usize, &[u8]) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    let (w, h) = frame_size(run);
    let len = (w * h * 3) as usize;
    for (b, batch) in times.chunks(BATCH).enumerate() {
        let drawn: Vec<Vec<u8>> = batch
            .par_iter()
            .map(|&t| {
                let mut rgb = vec![0u8; len];
                draw_frame(run, t, &mut rgb).map(|()| rgb)
            })
            .collect::<Result<_, _>>()?;
        for (k, rgb) in drawn.iter().enumerate() {
            sink(b * BATCH + k, rgb)?;
        }
    }
    Ok(())
}

/// What [`write_gif`] wrote.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimationStats {
    /// Frames.
    pub frames: usize,
    /// Frame size (px).
    pub size: (u32, u32),
    /// Bytes written.
    pub bytes: u64,
    /// The video's length (s), without the hold at the end.
    pub duration: f64,
}

/// The colours every figure draws with, kept exact in the palette.
fn figure_colours() -> Vec<[u8; 3]> {
    let mut c: Vec<RGBColor> = (0..10).map(style::sensor).collect();
    c.extend([
        WHITE,
        style::INK,
        style::ROUTER,
        style::LINK,
        style::UNCOVERED,
        style::OBSTACLE,
        style::TARGET_MEASURED,
        style::TARGET_CURRENT,
        style::TARGET_PENDING,
        style::BASE,
        style::GUIDE,
        RGBColor(235, 235, 235),
        RGBColor(215, 215, 215),
    ]);
    let mut out: Vec<[u8; 3]> = c.iter().map(|c| [c.0, c.1, c.2]).collect();
    out.dedup();
    out
}

/// One global palette of 255 colours (index 255 is transparent): the
/// figures' colours, then NeuQuant's of the `samples` (RGB frames).
fn palette(samples: &[Vec<u8>]) -> Vec<[u8; 3]> {
    let mut colours = figure_colours();
    let mut rgba = Vec::new();
    for frame in samples {
        for p in frame.chunks(3) {
            rgba.extend_from_slice(&[p[0], p[1], p[2], 255]);
        }
    }
    let quant = color_quant::NeuQuant::new(10, 255 - colours.len(), &rgba);
    for p in quant.color_map_rgb().chunks(3) {
        let p = [p[0], p[1], p[2]];
        if !colours.contains(&p) {
            colours.push(p);
        }
    }
    colours.truncate(255);
    colours
}

/// Nearest palette entries, remembered per colour.
struct Mapper {
    palette: Vec<[u8; 3]>,
    seen: HashMap<[u8; 3], u8>,
}

impl Mapper {
    fn index(&mut self, p: [u8; 3]) -> u8 {
        let palette = &self.palette;
        *self.seen.entry(p).or_insert_with(|| {
            let d = |q: &[u8; 3]| (0..3).map(|c| (i32::from(p[c]) - i32::from(q[c])).pow(2)).sum::<i32>();
            (0..palette.len()).min_by_key(|&i| d(&palette[i])).unwrap_or(0) as u8
        })
    }
}

/// The GIF frame of `rgb` given the previous frame's pixels: the box of
/// pixels that changed, unchanged ones transparent (the first frame
/// whole).
fn delta_frame(rgb: &[u8], previous: Option<&[u8]>, (w, h): (u32, u32), map: &mut Mapper) -> gif::Frame<'static> {
    let (w, h) = (w as usize, h as usize);
    let changed = |k: usize| previous.is_none_or(|p| p[3 * k..3 * k + 3] != rgb[3 * k..3 * k + 3]);
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for y in 0..h {
        for x in 0..w {
            if changed(y * w + x) {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
            }
        }
    }
    if x0 >= x1 {
        // Nothing changed: one transparent pixel.
        (x0, y0, x1, y1) = (0, 0, 1, 1);
    }
    let mut indices = Vec::with_capacity((x1 - x0) * (y1 - y0));
    for y in y0..y1 {
        for x in x0..x1 {
            let k = y * w + x;
            indices.push(if changed(k) {
                map.index([rgb[3 * k], rgb[3 * k + 1], rgb[3 * k + 2]])
            } else {
                TRANSPARENT
            });
        }
    }
    let mut frame = gif::Frame::from_indexed_pixels((x1 - x0) as u16, (y1 - y0) as u16, indices, Some(TRANSPARENT));
    frame.left = x0 as u16;
    frame.top = y0 as u16;
    frame.dispose = gif::DisposalMethod::Keep;
    frame
}

/// Writes the animation of `run` at `fps` and `speed` (see
/// [`frame_times`]) to `path` as a looping GIF, atomically.
pub fn write_gif(run: &RunData, path: &Path, fps: f64, speed: f64) -> Result<AnimationStats, PlotError> {
    if fps > MAX_GIF_FPS {
        return Err(bad_timing(format!("--fps {fps}: a GIF shows at most {MAX_GIF_FPS} frames per second")));
    }
    let times = frame_times(run, fps, speed)?;
    let size = frame_size(run);
    let (w, h) = (u16::try_from(size.0), u16::try_from(size.1));
    let (Ok(w16), Ok(h16)) = (w, h) else {
        return Err(bad_timing(format!("a {}x{} px frame is larger than a GIF allows", size.0, size.1)));
    };
    // The palette, from five frames spread over the run.
    let picks: Vec<f64> = (0..5).map(|n| times[n * (times.len() - 1) / 4]).collect();
    let mut samples = Vec::new();
    frames(run, &picks, |_, rgb| {
        samples.push(rgb.to_vec());
        Ok(())
    })?;
    let palette = palette(&samples);
    drop(samples);
    let mut map = Mapper { palette, seen: HashMap::new() };
    let flat: Vec<u8> = map.palette.iter().flatten().copied().chain([255, 255, 255]).collect();

    let written = |e| PlotError::written(path, e);
    let (dir, name) = skyrelay::fsio::dir_and_name(path).map_err(written)?;
    let mut file = skyrelay::fsio::AtomicFile::create(dir, name).map_err(written)?;
    let io = |e: gif::EncodingError| PlotError::Io { path: path.to_path_buf(), error: std::io::Error::other(e) };
    let mut encoder = gif::Encoder::new(file.writer(), w16, h16, &flat).map_err(io)?;
    encoder.set_repeat(gif::Repeat::Infinite).map_err(io)?;
    let mut previous: Option<Vec<u8>> = None;
    let mut pending: Vec<gif::Frame<'static>> = Vec::with_capacity(BATCH);
    let last = times.len() - 1;
    // Delays in hundredths of a second, rounded so that the total stays on
    // the clock.
    let delay = |k: usize| {
        let at = |k: usize| (100.0 * k as f64 / fps).round() as u64;
        let d = at(k + 1) - at(k) + if k == last { (100.0 * GIF_END_HOLD) as u64 } else { 0 };
        d.clamp(2, u64::from(u16::MAX)) as u16
    };
    let flush = |pending: &mut Vec<gif::Frame<'static>>, encoder: &mut gif::Encoder<_>| {
        pending.par_iter_mut().for_each(|f| f.make_lzw_pre_encoded());
        for f in pending.drain(..) {
            encoder.write_lzw_pre_encoded_frame(&f).map_err(io)?;
        }
        Ok::<(), PlotError>(())
    };
    frames(run, &times, |k, rgb| {
        let mut frame = delta_frame(rgb, previous.as_deref(), size, &mut map);
        frame.delay = delay(k);
        pending.push(frame);
        match &mut previous {
            Some(p) => p.copy_from_slice(rgb),
            None => previous = Some(rgb.to_vec()),
        }
        if pending.len() == BATCH {
            flush(&mut pending, &mut encoder)?;
        }
        Ok(())
    })?;
    flush(&mut pending, &mut encoder)?;
    encoder.into_inner().map_err(io)?.flush().map_err(|e| PlotError::Io { path: path.to_path_buf(), error: e })?;
    file.commit().map_err(written)?;
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    Ok(AnimationStats { frames: times.len(), size, bytes, duration: times.len() as f64 / fps })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mapper_keeps_palette_colours_exact_and_maps_others_to_the_nearest() {
        let mut map = Mapper { palette: vec![[255, 255, 255], [0, 0, 0], [200, 0, 0]], seen: HashMap::new() };
        assert_eq!(map.index([200, 0, 0]), 2);
        assert_eq!(map.index([250, 250, 250]), 0);
        assert_eq!(map.index([120, 10, 0]), 2);
        assert_eq!(map.index([20, 20, 20]), 1);
    }

    #[test]
    fn a_delta_frame_holds_the_changed_box_only() {
        let (w, h) = (4u32, 3u32);
        let a = vec![255u8; 36];
        let mut b = a.clone();
        b[3 * 5..3 * 5 + 3].copy_from_slice(&[0, 0, 0]); // pixel (1, 1)
        b[3 * 6..3 * 6 + 3].copy_from_slice(&[0, 0, 0]); // pixel (2, 1)
        let mut map = Mapper { palette: vec![[255, 255, 255], [0, 0, 0]], seen: HashMap::new() };
        let first = delta_frame(&a, None, (w, h), &mut map);
        assert_eq!((first.left, first.top, first.width, first.height), (0, 0, 4, 3));
        let next = delta_frame(&b, Some(&a), (w, h), &mut map);
        assert_eq!((next.left, next.top, next.width, next.height), (1, 1, 2, 1));
        assert_eq!(&next.buffer[..], &[1, 1]);
        let same = delta_frame(&b, Some(&b), (w, h), &mut map);
        assert_eq!((same.width, same.height, &same.buffer[..]), (1, 1, &[TRANSPARENT][..]));
    }
}
