//! `skyrelay plot` and `skyrelay view` (and `run --plot`): the figures and
//! the HTML replay of a run directory.

use crate::Failure;
use skyrelay::rundir::RunData;
use skyrelay_plot::{Format, MAX_INSTANTS, PLOTS, PlotError};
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

fn plot_failure(e: PlotError) -> Failure {
    match e {
        PlotError::TimeOutside { .. } | PlotError::InstantCount(_) => Failure::BadInput(e.into()),
        // The output path is taken by something that is not a file.
        PlotError::Io { ref error, .. } if error.kind() == std::io::ErrorKind::AlreadyExists => {
            Failure::BadInput(e.into())
        }
        other => Failure::Runtime(other.into()),
    }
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
        "{} already exist{} in the run directory; pass --force to replace {}",
        taken.join(", "),
        if taken.len() == 1 { "s" } else { "" },
        if taken.len() == 1 { "it" } else { "them" }
    )))
}

/// `skyrelay plot`: the four figures into the run directory.
pub fn plot(dir: &Path, at: Option<Instants>, format: Format, force: bool, quiet: bool) -> Result<(), Failure> {
    let run = read(dir)?;
    let at = match at {
        Some(Instants(at)) if !at.is_empty() => at,
        _ => skyrelay_plot::default_instants(&run),
    };
    skyrelay_plot::check_instants(&run, &at).map_err(plot_failure)?;
    let paths: Vec<PathBuf> = PLOTS.iter().map(|n| dir.join(format!("{n}.{}", format.extension()))).collect();
    check_free(&paths, force)?;
    let written = skyrelay_plot::plot_run(&run, &at, format).map_err(plot_failure)?;
    if !quiet {
        let names: Vec<String> =
            written.iter().map(|p| p.file_name().unwrap_or_default().to_string_lossy().into_owned()).collect();
        let at: Vec<String> = at.iter().map(|t| format!("{t} s")).collect();
        let shown: PathBuf = dir.components().collect();
        println!("plots at {}: {}/{{{}}}", at.join(", "), shown.display(), names.join(", "));
    }
    Ok(())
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
        println!("wrote {} ({} rows{shown}); open it in a browser", path.display(), run.trajectory.len());
    }
    Ok(())
}

/// The figures and replay of an earlier run that `dir` holds (a forced
/// rerun removes them).
pub fn existing_figures(dir: &Path) -> Vec<String> {
    let names = PLOTS.iter().flat_map(|n| [format!("{n}.png"), format!("{n}.svg")]).chain(["replay.html".to_string()]);
    names.filter(|name| std::fs::symlink_metadata(dir.join(name)).is_ok()).collect()
}
