//! The run directory (docs/model.md §8): `trajectory.csv`, `events.jsonl`,
//! `scene.json` (ours: the static world, see [`crate::scene`]) and
//! `summary.json`, each written to a hidden temporary file and renamed into
//! place only when complete.
//!
//! While a run is being written its directory holds a plain file
//! `INCOMPLETE` saying so; it is removed only after `summary.json` is in
//! place. So a directory is either complete (a `summary.json` and no
//! `INCOMPLETE`), or marked incomplete, also when the process was killed.
//! The directory is locked while the run writes it: a second run into it
//! is refused ([`OutputError::Busy`]); temporary files are created
//! exclusively under names unique to the process and never follow a link
//! (see [`crate::fsio`]).
//!
//! A run that fails or is interrupted removes its partial files and says
//! why in `INCOMPLETE`; when it was replacing a complete earlier run
//! (`--force`) and had not yet renamed anything into place, it removes the
//! marker instead, leaving the earlier run exactly as it was.

use crate::fsio::{AtomicFile, DirLock, FileError, remove_stale_partials, write_atomic};
use crate::guidance::{GUIDANCE_FILE, PATHS_FILE};
use crate::metrics::{Summary, SummaryRecorder};
use crate::record::{CsvThread, EventLog, EveryKth, RecordError};
use crate::scenario::Scenario;
use crate::scene::Scene;
use crate::sim::{SimError, Simulation, StepStatus, finite_summary};
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

pub use crate::record::{EVENTS_FILE, INCOMPLETE_FILE, SCENE_FILE, SUMMARY_FILE, TRAJECTORY_FILE};

/// Why a run directory could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The directory holds files and overwriting was not asked for.
    #[error("{}: output directory exists and is not empty; pass --force to overwrite its results, or choose another --out", .0.display())]
    NotEmpty(PathBuf),
    /// The path exists and is not a directory.
    #[error("{}: exists and is not a directory", .0.display())]
    NotADirectory(PathBuf),
    /// Another run is writing the directory (it holds its lock).
    #[error("{}: another skyrelay run is writing this directory; wait for it, or choose another --out", .0.display())]
    Busy(PathBuf),
    /// The simulation stopped (see [`SimError`]); nothing was written.
    #[error("{0}")]
    Simulation(SimError),
    /// The run was cancelled (e.g. Ctrl-C) before its end.
    #[error("interrupted at t = {t} s")]
    Interrupted {
        /// Time of the last recorded row (s).
        t: f64,
    },
    /// A file operation failed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's reason (in the message, not chained, so
        /// that it is printed once).
        error: io::Error,
    },
}

fn io_at(path: &Path) -> impl FnOnce(io::Error) -> OutputError + '_ {
    move |error| OutputError::Io { path: path.to_path_buf(), error }
}

impl From<FileError> for OutputError {
    fn from(e: FileError) -> Self {
        OutputError::Io { path: e.path, error: e.error }
    }
}

/// Checks that `dir` may receive a run: absent, empty, or `overwrite`; then
/// creates it. Returns whether it holds a complete earlier run (a
/// `summary.json` without `INCOMPLETE`), which is left in place.
pub fn prepare_run_dir(dir: &Path, overwrite: bool) -> Result<bool, OutputError> {
    match fs::metadata(dir) {
        Ok(meta) if !meta.is_dir() => return Err(OutputError::NotADirectory(dir.to_path_buf())),
        Ok(_) => {
            let mut entries = fs::read_dir(dir).map_err(io_at(dir))?;
            if entries.next().is_some() {
                if !overwrite {
                    return Err(OutputError::NotEmpty(dir.to_path_buf()));
                }
                return Ok(dir.join(SUMMARY_FILE).is_file() && !dir.join(INCOMPLETE_FILE).exists());
            }
        }
        // A dangling symlink: there is something, and it is no directory.
        Err(e) if e.kind() == io::ErrorKind::NotFound && fs::symlink_metadata(dir).is_ok() => {
            return Err(OutputError::NotADirectory(dir.to_path_buf()));
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(e) => return Err(io_at(dir)(e)),
    }
    fs::create_dir_all(dir).map_err(io_at(dir))?;
    Ok(false)
}

/// How [`write_run_with`] writes a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Replace the results in a non-empty directory.
    pub overwrite: bool,
    /// Keep every K-th row of `trajectory.csv` (and the last); 0 or 1 keeps
    /// all. Events and the summary always see every row.
    pub record_every: usize,
    /// When it becomes true the run stops soon (see
    /// [`Simulation::set_cancel`]) with [`OutputError::Interrupted`].
    pub cancel: Option<Arc<AtomicBool>>,
    /// Names of files an earlier run left that describe it (its figures):
    /// removed once this run's files are in place and before `INCOMPLETE`
    /// goes, so that no crash leaves new results beside old figures.
    pub stale: Vec<String>,
}

/// Runs `scenario` and writes its run directory `dir` (see
/// [`prepare_run_dir`] for `overwrite`). Returns the summary.
pub fn write_run(scenario: &Scenario, dir: &Path, overwrite: bool) -> Result<Summary, OutputError> {
    write_run_with(scenario, dir, &RunOptions { overwrite, ..RunOptions::default() })
}

/// [`write_run`] with [`RunOptions`]; see the module documentation for what
/// the directory holds if the run fails or is interrupted.
pub fn write_run_with(scenario: &Scenario, dir: &Path, options: &RunOptions) -> Result<Summary, OutputError> {
    write_simulation(Simulation::new(scenario), dir, options)
}

/// Runs `sim` (at `t = 0`, possibly with controllers or a communication
/// model of your own, see [`Simulation::builder`]) to its end and writes
/// its run directory `dir`, as [`write_run_with`] does. `scene.json` names
/// the router by its controller's [`crate::router::RouterController::name`].
pub fn write_simulation(sim: Simulation, dir: &Path, options: &RunOptions) -> Result<Summary, OutputError> {
    let earlier_complete = prepare_run_dir(dir, options.overwrite)?;
    // Held until this function returns: no other run writes here meanwhile,
    // so the temporary files that killed runs left can be cleared.
    let _lock = DirLock::try_acquire(dir)?.ok_or_else(|| OutputError::Busy(dir.to_path_buf()))?;
    for name in [TRAJECTORY_FILE, EVENTS_FILE, SCENE_FILE, SUMMARY_FILE, INCOMPLETE_FILE, GUIDANCE_FILE, PATHS_FILE] {
        remove_stale_partials(dir, name)?;
    }
    let marker = dir.join(INCOMPLETE_FILE);
    write_atomic(
        &marker,
        format!(
            "This run directory is incomplete: skyrelay run (process {}) is writing it, or was killed.\n",
            std::process::id()
        )
        .as_bytes(),
    )?;
    let mut renamed = false;
    let result = write_files(sim, dir, options, &mut renamed);
    match &result {
        Ok(_) => {
            for name in &options.stale {
                remove_if_present(&dir.join(name))?;
            }
            fs::remove_file(&marker).map_err(io_at(&marker))?
        }
        Err(_) if earlier_complete && !renamed => fs::remove_file(&marker).map_err(io_at(&marker))?,
        Err(e) => {
            // Best effort: the marker already says the run is incomplete.
            let _ =
                write_atomic(&marker, format!("This run directory is incomplete: the run stopped: {e}\n").as_bytes());
        }
    }
    result
}

/// Removes `path`; nothing to remove is no error.
fn remove_if_present(path: &Path) -> Result<(), OutputError> {
    match fs::remove_file(path) {
        Err(e) if e.kind() != io::ErrorKind::NotFound => Err(io_at(path)(e)),
        _ => Ok(()),
    }
}

/// `value` as pretty JSON and a newline in `dir/name`, not yet committed.
fn json_file(dir: &Path, name: &str, value: &impl serde::Serialize) -> Result<AtomicFile, OutputError> {
    let mut file = AtomicFile::create(dir, name)?;
    let path = file.target().to_path_buf();
    serde_json::to_writer_pretty(file.writer(), value).map_err(|e| io_at(&path)(e.into()))?;
    file.writer().write_all(b"\n").map_err(io_at(&path))?;
    Ok(file)
}

fn write_files(
    mut sim: Simulation,
    dir: &Path,
    options: &RunOptions,
    renamed: &mut bool,
) -> Result<Summary, OutputError> {
    let mut trajectory = AtomicFile::create(dir, TRAJECTORY_FILE)?;
    let mut events = AtomicFile::create(dir, EVENTS_FILE)?;
    let recorded = |e: RecordError| OutputError::Io { path: dir.join(&e.sink), error: e.error };
    let simulation = |e| match e {
        SimError::Record(e) => recorded(e),
        SimError::Cancelled { t } => OutputError::Interrupted { t },
        other => OutputError::Simulation(other),
    };
    if let Some(flag) = &options.cancel {
        sim.set_cancel(flag.clone());
    }
    let started = Instant::now();
    // trajectory.csv is formatted and written by a thread of its own while
    // the simulation runs (the same bytes as written in turn).
    let (summary, wall_time) = std::thread::scope(|scope| {
        let mut recorders = (
            EveryKth::new(CsvThread::spawn(scope, trajectory.writer()), options.record_every.max(1)),
            EventLog::new(events.writer()),
            SummaryRecorder::for_scenario(sim.scenario()),
        );
        let ran = loop {
            match sim.step(&mut recorders) {
                Ok(StepStatus::Running) => {}
                Ok(StepStatus::Finished) => break Ok(()),
                Err(e) => break Err(simulation(e)),
            }
        };
        let (csv, log, summary) = recorders;
        // The writer is joined either way; a writer that failed mid-run
        // failed the run with its own error, so the run's error comes first.
        let written = csv.inner.finish();
        ran?;
        written.map_err(recorded)?;
        let wall_time = started.elapsed().as_secs_f64();
        log.finish().map_err(recorded)?;
        Ok::<_, OutputError>((summary, wall_time))
    })?;
    let summary = finite_summary(summary.finish(wall_time)).map_err(OutputError::Simulation)?;
    let mut scene_of = Scene::of(sim.scenario());
    if let Some(name) = sim.layout().controllers.first() {
        scene_of.router_controller.clone_from(name);
    }
    let scene = json_file(dir, SCENE_FILE, &scene_of)?;
    let logs: Vec<&crate::guidance::GuidanceLog> = sim.guides().map(|g| g.log()).collect();
    let guidance = match &logs[..] {
        [] => Vec::new(),
        logs => {
            let merged;
            let log = match logs {
                [one] => *one,
                teams => {
                    merged = crate::guidance::GuidanceLog::merged(teams);
                    &merged
                }
            };
            let texts = [(GUIDANCE_FILE, log.updates_csv()), (PATHS_FILE, log.paths_csv())];
            let mut files = Vec::with_capacity(2);
            for (name, text) in texts {
                let mut file = AtomicFile::create(dir, name)?;
                let path = file.target().to_path_buf();
                file.writer().write_all(text.as_bytes()).map_err(io_at(&path))?;
                files.push(file);
            }
            files
        }
    };
    let file = json_file(dir, SUMMARY_FILE, &summary)?;
    // Everything is written: now replace the files, the summary last.
    *renamed = true;
    // An earlier run's trajectory (megabytes) is moved aside and removed
    // on a thread of its own while the other files go into place: freed
    // inside the rename, its blocks would hold up the run's end (see
    // `AtomicFile::commit_aside`).
    let replaced = trajectory.commit_aside()?;
    std::thread::scope(|scope| {
        if let Some(earlier) = replaced {
            // A thread that cannot be started drops the closure, and with
            // it the file, here.
            let _ = std::thread::Builder::new().spawn_scoped(scope, move || earlier.remove());
        }
        events.commit()?;
        scene.commit()?;
        if guidance.is_empty() {
            // An earlier guided run's files would describe another run.
            for name in [GUIDANCE_FILE, PATHS_FILE] {
                remove_if_present(&dir.join(name))?;
            }
        }
        for g in guidance {
            g.commit()?;
        }
        file.commit()?;
        Ok(summary)
    })
}
