//! MP4 videos of a run, encoded by an installed `ffmpeg` (H.264, yuv420p,
//! the frame padded to even sides) from the frames of
//! [`skyrelay_plot::animate::frames`], piped as raw RGB. The file is written
//! under a temporary name and renamed into place once ffmpeg succeeds.

use crate::{Failure, plot_failure};
use skyrelay::rundir::RunData;
use skyrelay_plot::PlotError;
use skyrelay_plot::animate;
use std::io::{Read, Write};
use std::path::Path;
use std::process::{Command, Stdio};

/// The encoder this needs.
const FFMPEG: &str = "ffmpeg";

/// Writes the animation of `run` to `path` as MP4; returns the frames and
/// bytes written.
pub fn write_mp4(run: &RunData, path: &Path, fps: f64, speed: f64) -> Result<(usize, u64), Failure> {
    let times = animate::frame_times(run, fps, speed).map_err(plot_failure)?;
    let (w, h) = animate::frame_size(run);
    let written = |e: skyrelay::fsio::FileError| Failure::Runtime(anyhow::anyhow!("{}: {}", path.display(), e.error));
    let (dir, name) = skyrelay::fsio::dir_and_name(path).map_err(written)?;
    let (file, partial) = skyrelay::fsio::create_partial(dir, name, Some("mp4")).map_err(written)?;
    drop(file);
    let spawned = Command::new(FFMPEG)
        .args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y"])
        .args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-s", &format!("{w}x{h}"), "-framerate", &fps.to_string()])
        .args(["-i", "pipe:0", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2:color=white"])
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4"])
        .arg(&partial)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn();
    let mut child = match spawned {
        Ok(child) => child,
        Err(e) => {
            let _ = std::fs::remove_file(&partial);
            let why = if e.kind() == std::io::ErrorKind::NotFound {
                format!(
                    "ffmpeg is not installed, and it encodes .mp4 files: install it (e.g. `apt install ffmpeg`), \
                     or write a GIF, which needs nothing: --out {}",
                    path.with_extension("gif").display()
                )
            } else {
                format!("cannot start ffmpeg: {e}")
            };
            return Err(Failure::Runtime(anyhow::anyhow!(why)));
        }
    };
    // ffmpeg's messages, read beside the frames so that neither pipe fills.
    let mut stderr = child.stderr.take().unwrap_or_else(|| unreachable!("stderr is piped"));
    let messages = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    let mut stdin = child.stdin.take().unwrap_or_else(|| unreachable!("stdin is piped"));
    let fed = animate::frames(run, &times, |_, rgb| {
        stdin.write_all(rgb).map_err(|error| PlotError::Io { path: "ffmpeg's input".into(), error })
    });
    drop(stdin);
    let status = child.wait();
    let messages = messages.join().unwrap_or_default();
    let failed = |why: String| {
        let _ = std::fs::remove_file(&partial);
        Failure::Runtime(anyhow::anyhow!("{}: ffmpeg failed: {why}", path.display()))
    };
    match status {
        Ok(s) if s.success() => {}
        Ok(s) => return Err(failed(format!("{s}: {}", messages.trim()))),
        Err(e) => return Err(failed(e.to_string())),
    }
    if let Err(e) = fed {
        let _ = std::fs::remove_file(&partial);
        return Err(plot_failure(e));
    }
    skyrelay::fsio::commit_partial(&partial, path).map_err(written)?;
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    Ok((times.len(), bytes))
}
