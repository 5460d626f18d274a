//! The run directory (SPEC section 8): `trajectory.csv`, `events.jsonl`,
//! `scene.json` (ours: the static world, see [`crate::scene`]) and
//! `summary.json`, each written to a hidden `.NAME.partial` file and renamed
//! into place only when complete.
//!
//! While a run is being written its directory holds a plain file
//! `INCOMPLETE` saying so; it is removed only after `summary.json` is in
//! place. So a directory is either complete (a `summary.json` and no
//! `INCOMPLETE`), or marked incomplete, also when the process was killed.
//! A run that fails or is interrupted removes its partial files and says
//! why in `INCOMPLETE`; when it was replacing a complete earlier run
//! (`--force`) and had not yet renamed anything into place, it removes the
//! marker instead, leaving the earlier run exactly as it was.

use crate::metrics::{Summary, SummaryRecorder};
use crate::record::{CsvRecorder, EventLog, EveryKth};
use crate::scenario::Scenario;
use crate::scene::Scene;
use crate::sim::{SimError, Simulation, StepStatus, finite_summary};
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The files of a run directory.
pub const TRAJECTORY_FILE: &str = "trajectory.csv";
/// Events, one JSON object per line.
pub const EVENTS_FILE: &str = "events.jsonl";
/// The static world of the run, for plots and viewers ([`crate::scene`]).
pub const SCENE_FILE: &str = "scene.json";
/// Run metrics; written last.
pub const SUMMARY_FILE: &str = "summary.json";
/// Present while a run is written, and after one that did not finish.
pub const INCOMPLETE_FILE: &str = "INCOMPLETE";

/// Why a run directory could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The directory holds files and overwriting was not asked for.
    #[error("{}: output directory exists and is not empty; pass --force to overwrite its results, or choose another --out", .0.display())]
    NotEmpty(PathBuf),
    /// The path exists and is not a directory.
    #[error("{}: exists and is not a directory", .0.display())]
    NotADirectory(PathBuf),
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

/// A file written under a temporary name and renamed into place by
/// [`AtomicFile::commit`]; dropped uncommitted, it removes itself.
#[derive(Debug)]
pub struct AtomicFile {
    partial: PathBuf,
    target: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Starts writing `dir/name` as `dir/.name.partial`.
    pub fn create(dir: &Path, name: &str) -> Result<Self, OutputError> {
        let partial = dir.join(format!(".{name}.partial"));
        let file = File::create(&partial).map_err(io_at(&partial))?;
        Ok(Self { writer: Some(BufWriter::with_capacity(1 << 20, file)), target: dir.join(name), partial })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("an AtomicFile has its writer until committed")
    }

    /// Flushes and renames the file into place.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let writer = self.writer.take().expect("committed once");
        let file =
            writer.into_inner().map_err(|e| OutputError::Io { path: self.partial.clone(), error: e.into_error() })?;
        drop(file);
        fs::rename(&self.partial, &self.target).map_err(io_at(&self.target))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.take().is_some() {
            let _ = fs::remove_file(&self.partial);
        }
    }
}

/// Opens an input file for reading, with its length (bytes). Anything but
/// a regular file (a FIFO, `/dev/zero`, a directory) is refused rather than
/// opened, so a hostile path cannot block.
pub fn open_input(path: &Path) -> io::Result<(File, u64)> {
    // stat before open: opening a FIFO would block until a writer comes.
    let meta = fs::metadata(path)?;
    if !meta.is_file() {
        let kind = if meta.is_dir() { "a directory" } else { "not a regular file" };
        return Err(io::Error::new(io::ErrorKind::InvalidInput, kind));
    }
    Ok((File::open(path)?, meta.len()))
}

/// Reads a whole input file (a scenario, a policy) of at most `limit`
/// bytes. Anything but a regular file (a FIFO, `/dev/zero`, a directory) is
/// refused rather than read, so a hostile path cannot block or exhaust
/// memory.
pub fn read_input(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    use std::io::Read;
    let (file, len) = open_input(path)?;
    let mut bytes = Vec::with_capacity(len.min(limit) as usize);
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(io::Error::new(io::ErrorKind::InvalidData, format!("larger than {} MiB", limit >> 20)));
    }
    Ok(bytes)
}

/// Writes `bytes` to the file `path` through a temporary file in the same
/// directory, renamed into place once complete.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let name = path.file_name().and_then(|n| n.to_str()).ok_or_else(|| OutputError::Io {
        path: path.to_path_buf(),
        error: io::Error::new(io::ErrorKind::InvalidInput, "not a file name"),
    })?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut file = AtomicFile::create(dir, name)?;
    file.writer().write_all(bytes).map_err(io_at(path))?;
    file.commit()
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
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(e) => return Err(io_at(dir)(e)),
    }
    fs::create_dir_all(dir).map_err(io_at(dir))?;
    Ok(false)
}

/// How [`write_run_with`] writes a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions<'a> {
    /// Replace the results in a non-empty directory.
    pub overwrite: bool,
    /// Keep every K-th row of `trajectory.csv` (and the last); 0 or 1 keeps
    /// all. Events and the summary always see every row.
    pub record_every: usize,
    /// Checked every step: when it becomes true the run stops with
    /// [`OutputError::Interrupted`].
    pub cancel: Option<&'a AtomicBool>,
}

/// Runs `scenario` and writes its run directory `dir` (see
/// [`prepare_run_dir`] for `overwrite`). Returns the summary.
pub fn write_run(scenario: &Scenario, dir: &Path, overwrite: bool) -> Result<Summary, OutputError> {
    write_run_with(scenario, dir, &RunOptions { overwrite, ..RunOptions::default() })
}

/// [`write_run`] with [`RunOptions`]; see the module documentation for what
/// the directory holds if the run fails or is interrupted.
pub fn write_run_with(scenario: &Scenario, dir: &Path, options: &RunOptions<'_>) -> Result<Summary, OutputError> {
    let earlier_complete = prepare_run_dir(dir, options.overwrite)?;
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
    let result = write_files(scenario, dir, options, &mut renamed);
    match &result {
        Ok(_) => fs::remove_file(&marker).map_err(io_at(&marker))?,
        Err(_) if earlier_complete && !renamed => fs::remove_file(&marker).map_err(io_at(&marker))?,
        Err(e) => {
            // Best effort: the marker already says the run is incomplete.
            let _ =
                write_atomic(&marker, format!("This run directory is incomplete: the run stopped: {e}\n").as_bytes());
        }
    }
    result
}

fn write_files(
    scenario: &Scenario,
    dir: &Path,
    options: &RunOptions<'_>,
    renamed: &mut bool,
) -> Result<Summary, OutputError> {
    let mut trajectory = AtomicFile::create(dir, TRAJECTORY_FILE)?;
    let mut events = AtomicFile::create(dir, EVENTS_FILE)?;
    let mut recorders = (
        EveryKth::new(CsvRecorder::new(trajectory.writer()), options.record_every.max(1)),
        EventLog::new(events.writer()),
        SummaryRecorder::for_scenario(scenario),
    );
    let started = Instant::now();
    let mut sim = Simulation::new(scenario);
    let simulation = |e| match e {
        SimError::Record(error) => OutputError::Io { path: dir.to_path_buf(), error },
        other => OutputError::Simulation(other),
    };
    while sim.step(&mut recorders).map_err(simulation)? == StepStatus::Running {
        if options.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(OutputError::Interrupted { t: sim.step_index() as f64 * scenario.dt });
        }
    }
    let wall_time = started.elapsed().as_secs_f64();
    let (csv, log, summary) = recorders;
    csv.inner.finish().map_err(io_at(dir))?;
    log.finish().map_err(io_at(dir))?;
    let summary = finite_summary(summary.finish(wall_time)).map_err(OutputError::Simulation)?;
    let mut scene = AtomicFile::create(dir, SCENE_FILE)?;
    serde_json::to_writer_pretty(scene.writer(), &Scene::of(scenario)).map_err(|e| io_at(dir)(e.into()))?;
    scene.writer().write_all(b"\n").map_err(io_at(dir))?;
    let mut file = AtomicFile::create(dir, SUMMARY_FILE)?;
    serde_json::to_writer_pretty(file.writer(), &summary).map_err(|e| io_at(dir)(e.into()))?;
    file.writer().write_all(b"\n").map_err(io_at(dir))?;
    // Everything is written: now replace the files, the summary last.
    *renamed = true;
    trajectory.commit()?;
    events.commit()?;
    scene.commit()?;
    file.commit()?;
    Ok(summary)
}
