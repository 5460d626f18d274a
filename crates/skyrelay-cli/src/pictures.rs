//! `skyrelay plot` and `skyrelay view` (and `run --plot`): the figures and
//! the HTML replay of a run directory.

use crate::{Failure, plot_failure, video};
use skyrelay::rundir::RunData;
use skyrelay_plot::{Format, Layout, MAX_INSTANTS, OVERLAYS, PLOTS, animate};
use std::path::{Path, PathBuf};

/// Instants (s) given to `--at`.
#[derive(Debug, Clone, PartialEq)]
pub struct Instants(pub Vec<f64>);

/// `T1,T2,...` (s): finite, at most [`MAX_INSTANTS`].
pub fn parse_instants(text: &str) -> Result<Instants, String> {
    let at = text
        .split(',')
        .map(|s| match s.trim().parse::<f64>() {
            Ok(t) if t.is_finite() => Ok(t),
            _ => Err(format!("`{}` is not a time in seconds", s.trim())),
        })
        .collect::<Result<Vec<_>, _>>()?;
    if at.len() > MAX_INSTANTS {
        return Err(format!("{} instants, expected at most {MAX_INSTANTS}", at.len()));
    }
    Ok(Instants(at))
}

fn read(dir: &Path) -> Result<RunData, Failure> {
    RunData::read(dir).map_err(|e| Failure::BadInput(e.into()))
}

/// Refuses to replace files that exist unless `force`.
fn check_free(paths: &[PathBuf], force: bool) -> Result<(), Failure> {
    let taken: Vec<String> = paths
        .iter()
        .filter(|p| p.exists())
        .map(|p| p.file_name().unwrap_or_default().to_string_lossy().into_owned())
        .collect();
    if taken.is_empty() || force {
        return Ok(());
    }
    Err(Failure::BadInput(anyhow::anyhow!(
        "{} already exist{} in the figures' directory; pass --force to replace {}",
        taken.join(", "),
        if taken.len() == 1 { "s" } else { "" },
        if taken.len() == 1 { "it" } else { "them" }
    )))
}

/// How `plot` draws and writes.
#[derive(Debug, Clone, Copy)]
pub struct Figures {
    /// Image format.
    pub format: Format,
    /// Figure layout.
    pub layout: Layout,
    /// Replace figures that exist.
    pub force: bool,
    /// Print nothing on success.
    pub quiet: bool,
}

/// `skyrelay plot`: one run's four figures into its directory (or `out`),
/// or the overlay figures of several runs into `out`.
pub fn plot(dirs: &[PathBuf], out: Option<&Path>, at: Option<Instants>, figures: Figures) -> Result<(), Failure> {
    let Figures { format, layout, force, quiet } = figures;
    let at = at.map(|Instants(at)| at).filter(|at| !at.is_empty());
    let written = match dirs {
        [dir] => {
            let run = read(dir)?;
            let at = at.unwrap_or_else(|| skyrelay_plot::default_instants(&run));
            skyrelay_plot::check_instants(&run, &at).map_err(plot_failure)?;
            let out = prepare_out(out.unwrap_or(dir))?;
            check_free(&skyrelay_plot::figure_paths(&out, &PLOTS, format), force)?;
            let written = skyrelay_plot::plot_run_to(&run, &at, format, &out, layout).map_err(plot_failure)?;
            (written, at)
        }
        _ => {
            let Some(out) = out else {
                return Err(Failure::BadInput(anyhow::anyhow!(
                    "{} runs are drawn on one figure set: pass --out DIR for it",
                    dirs.len()
                )));
            };
            let runs = dirs.iter().map(|d| read(d)).collect::<Result<Vec<_>, _>>()?;
            skyrelay_plot::check_same_scene(&runs).map_err(plot_failure)?;
            let t = match at.as_deref() {
                None => skyrelay_plot::default_overlay_instant(&runs),
                Some(&[t]) => t,
                Some(many) => {
                    return Err(Failure::BadInput(anyhow::anyhow!(
                        "--at: {} instants given; several runs are drawn at one instant",
                        many.len()
                    )));
                }
            };
            let out = prepare_out(out)?;
            check_free(&skyrelay_plot::figure_paths(&out, &OVERLAYS, format), force)?;
            let written = skyrelay_plot::plot_runs(&runs, &out, t, format, layout).map_err(plot_failure)?;
            (written, vec![t])
        }
    };
    if !quiet {
        let (written, at) = written;
        let names: Vec<String> =
            written.iter().map(|p| p.file_name().unwrap_or_default().to_string_lossy().into_owned()).collect();
        let at: Vec<String> = at.iter().map(|t| format!("{t} s")).collect();
        let dir: PathBuf = written[0].parent().unwrap_or(Path::new(".")).components().collect();
        say!("plots at {}: {}/{{{}}}", at.join(", "), dir.display(), names.join(", "));
    }
    Ok(())
}

/// The figures' directory, created if missing (a path taken by something
/// that is not a directory is bad input).
fn prepare_out(out: &Path) -> Result<PathBuf, Failure> {
    match std::fs::metadata(out) {
        Ok(m) if m.is_dir() => Ok(out.to_path_buf()),
        Ok(_) => Err(Failure::BadInput(anyhow::anyhow!("{}: not a directory", out.display()))),
        Err(_) => std::fs::create_dir_all(out)
            .map(|()| out.to_path_buf())
            .map_err(|e| Failure::Runtime(anyhow::anyhow!("{}: cannot create the directory: {e}", out.display()))),
    }
}

/// `skyrelay view`: `replay.html` (or `out`).
pub fn view(dir: &Path, out: Option<PathBuf>, force: bool, quiet: bool) -> Result<(), Failure> {
    let run = read(dir)?;
    let path = out.unwrap_or_else(|| dir.join("replay.html"));
    check_free(std::slice::from_ref(&path), force)?;
    skyrelay_plot::replay::write(&run, &path).map_err(plot_failure)?;
    if !quiet {
        let stride = skyrelay_plot::replay::frame_stride(run.trajectory.len(), run.scene.sensors);
        let shown = if stride > 1 { format!(", every {stride}th row shown") } else { String::new() };
        say!("wrote {} ({} rows{shown}); open it in a browser", path.display(), run.trajectory.len());
    }
    Ok(())
}

/// `skyrelay animate`: the top view over time, as a GIF or (through
/// ffmpeg) an MP4.
pub fn animate(
    dir: &Path,
    out: Option<PathBuf>,
    (fps, speed): (f64, f64),
    force: bool,
    quiet: bool,
) -> Result<(), Failure> {
    let run = read(dir)?;
    let path = out.unwrap_or_else(|| dir.join(ANIMATIONS[0]));
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let mp4 = match extension.as_deref() {
        Some("gif") => false,
        Some("mp4") => true,
        _ => {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "{}: expected a .gif or .mp4 file name (the extension picks the format)",
                path.display()
            )));
        }
    };
    check_free(std::slice::from_ref(&path), force)?;
    let started = std::time::Instant::now();
    let (frames, bytes) = if mp4 {
        video::write_mp4(&run, &path, fps, speed)?
    } else {
        let stats = animate::write_gif(&run, &path, fps, speed).map_err(plot_failure)?;
        (stats.frames, stats.bytes)
    };
    if !quiet {
        let (w, h) = animate::frame_size(&run);
        say!(
            "wrote {} ({frames} frames of {w}x{h} px at {fps} fps, {speed}x real time, {:.1} MB, in {:.1} s)",
            path.display(),
            bytes as f64 / 1e6,
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// The file names of `animate`'s default output, and the figures a forced
/// rerun removes.
pub const ANIMATIONS: [&str; 2] = ["animation.gif", "animation.mp4"];

/// The figures and replay of an earlier run that `dir` holds (a forced
/// rerun removes them).
pub fn existing_figures(dir: &Path) -> Vec<String> {
    let names = PLOTS
        .iter()
        .flat_map(|n| [format!("{n}.png"), format!("{n}.svg")])
        .chain(["replay.html".to_string()])
        .chain(ANIMATIONS.map(String::from));
    names.filter(|name| std::fs::symlink_metadata(dir.join(name)).is_ok()).collect()
}
