//! Running a sweep's cells on threads, each finished cell recorded in the
//! journal before it counts; resuming; merging shards.

use super::journal::{self, Header, JOURNAL_FILE, Journal, Shard};
use super::plan::Plan;
use super::{CellResult, PlanInfo, StudyError, tables};
use crate::fsio::{DirLock, write_atomic};
use crate::output::{OutputError, prepare_run_dir};
use crate::sim::{SimError, Simulation};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The table files of a finished sweep.
pub const CELLS_FILE: &str = "cells.csv";
/// Per router, grid point and metric.
pub const SUMMARY_FILE: &str = "summary.csv";
/// Against the first router.
pub const PAIRED_FILE: &str = "paired.csv";

/// How [`run_sweep`] runs.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Worker threads (>= 1).
    pub jobs: usize,
    /// The share of the cells to run.
    pub shard: Shard,
    /// Continue the journal in the directory (a new sweep if there is none).
    pub resume: bool,
    /// Start over in a non-empty directory.
    pub overwrite: bool,
    /// Raised, no new cell starts and running ones stop; finished cells
    /// stay recorded.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// What a sweep, or a merge, ended with.
#[derive(Debug, Clone)]
pub struct SweepOutcome {
    /// The plan's record.
    pub info: PlanInfo,
    /// Every finished cell of the shard.
    pub results: BTreeMap<usize, CellResult>,
    /// Cells run by this call (the rest came from the journal).
    pub ran: usize,
    /// Whether the results cover the whole sweep (so `summary.csv` and
    /// `paired.csv` were written).
    pub complete: bool,
    /// With `complete`, each router x grid point's estimates
    /// ([`tables::groups`], what `summary.csv` holds); empty otherwise.
    pub groups: Vec<tables::Group>,
}

fn refused(e: OutputError) -> StudyError {
    match e {
        OutputError::Io { path, error } => StudyError::Write { path, error },
        other => StudyError::Refused(other.to_string()),
    }
}

/// Runs cell `i` of `plan`: `None` when cancelled (not recorded).
pub fn run_cell(plan: &Plan, i: usize, cancel: Option<&Arc<AtomicBool>>) -> Option<CellResult> {
    let (scenario, router) = plan.cell(i);
    let mut sim = Simulation::builder(scenario).router_spec(&router.spec).build();
    if let Some(c) = cancel {
        sim.set_cancel(c.clone());
    }
    match sim.summarize() {
        Ok((mut summary, _)) => {
            // Deterministic results only.
            summary.wall_time = 0.0;
            summary.steps_per_second = 0.0;
            Some(Ok(summary))
        }
        Err(SimError::Cancelled { .. }) => None,
        Err(e) => Some(Err(e.to_string())),
    }
}

/// Takes `dir` for a sweep: checks it may be written, locks it.
fn take_dir(dir: &Path, resume: bool, overwrite: bool) -> Result<DirLock, StudyError> {
    if resume {
        std::fs::create_dir_all(dir).map_err(|error| StudyError::Write { path: dir.to_path_buf(), error })?;
    } else {
        prepare_run_dir(dir, overwrite).map_err(refused)?;
    }
    let lock = DirLock::try_acquire(dir)?.ok_or_else(|| {
        StudyError::Refused(format!("{}: another sweep is writing into this directory", dir.display()))
    })?;
    // Temporary files of a sweep killed while writing them.
    for name in [JOURNAL_FILE, CELLS_FILE, SUMMARY_FILE, PAIRED_FILE, "sweep.png", "sweep.svg"] {
        crate::fsio::remove_stale_partials(dir, name)?;
    }
    Ok(lock)
}

/// Runs the cells of `plan` in `options.shard` not yet in `dir`'s journal
/// (with `resume`), records each as it finishes, and writes the tables:
/// `cells.csv` always, `summary.csv` and `paired.csv` when the results
/// cover the whole sweep. `progress(done, total)` is called after each
/// cell.
pub fn run_sweep(
    plan: &Plan,
    dir: &Path,
    options: &SweepOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SweepOutcome, StudyError> {
    let _lock = take_dir(dir, options.resume, options.overwrite)?;
    let header = Header::new(&plan.info, options.shard);
    let mut done = BTreeMap::new();
    if options.resume
        && let Some((old, cells)) = journal::read(&dir.join(JOURNAL_FILE))?
    {
        if old.plan_hash != header.plan_hash || old.shard != header.shard {
            return Err(StudyError::Refused(format!(
                "{}: the journal is of another sweep (plan {}, shard {}/{}), not this one (plan {}, shard {}/{}); use another --out, or --force without --resume to start over",
                dir.display(),
                old.plan_hash,
                old.shard.index,
                old.shard.count,
                header.plan_hash,
                options.shard.index,
                options.shard.count
            )));
        }
        done = cells;
    }
    let mut journal = Journal::create(dir, &header, &done)?;
    if !options.resume {
        // Starting over (--force): the tables of the earlier sweep would
        // describe another one beside this journal.
        for name in [CELLS_FILE, SUMMARY_FILE, PAIRED_FILE, "sweep.png", "sweep.svg"] {
            match std::fs::remove_file(dir.join(name)) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(StudyError::Write { path: dir.join(name), error: e });
                }
                _ => {}
            }
        }
    }
    let total = (0..plan.cells()).filter(|i| options.shard.has(*i)).count();
    let todo: Vec<usize> = (0..plan.cells()).filter(|i| options.shard.has(*i) && !done.contains_key(i)).collect();
    progress(done.len(), total);

    let stop = options.cancel.clone().unwrap_or_else(|| Arc::new(AtomicBool::new(false)));
    let next = AtomicUsize::new(0);
    let mut failure = None;
    let mut ran = 0;
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, CellResult)>(options.jobs.max(1) * 2);
        for _ in 0..options.jobs.max(1).min(todo.len().max(1)) {
            let (tx, todo, next, stop) = (tx.clone(), &todo, &next, &stop);
            scope.spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&i) = todo.get(k) else { break };
                    let Some(result) = run_cell(plan, i, Some(stop)) else { break };
                    if tx.send((i, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (i, result) in rx {
            if failure.is_some() {
                continue;
            }
            match journal.record(i, &result) {
                Ok(()) => {
                    done.insert(i, result);
                    ran += 1;
                    progress(done.len(), total);
                }
                Err(e) => {
                    failure = Some(e);
                    stop.store(true, Ordering::Relaxed);
                }
            }
        }
    });
    if let Some(e) = failure {
        return Err(e);
    }
    if done.len() < total {
        return Err(StudyError::Interrupted { done: done.len(), total });
    }
    finish(dir, &plan.info, options.shard, done, ran)
}

/// Writes the journal in cell order and the tables.
fn finish(
    dir: &Path,
    info: &PlanInfo,
    shard: Shard,
    results: BTreeMap<usize, CellResult>,
    ran: usize,
) -> Result<SweepOutcome, StudyError> {
    Journal::create(dir, &Header::new(info, shard), &results)?;
    let complete = results.len() == info.cells();
    write_atomic(&dir.join(CELLS_FILE), tables::cells_csv(info, &results).as_bytes())?;
    let mut groups = Vec::new();
    if complete {
        groups = tables::groups(info, &results);
        write_atomic(&dir.join(SUMMARY_FILE), tables::summary_csv(info, &results, &groups).as_bytes())?;
        write_atomic(&dir.join(PAIRED_FILE), tables::paired_csv(info, &results).as_bytes())?;
    }
    Ok(SweepOutcome { info: info.clone(), results, ran, complete, groups })
}

/// Joins the journals of shard directories `dirs` into `out`, writing the
/// files one unsharded sweep would. Every cell must be in exactly one
/// shard (or in several with equal results).
pub fn merge(dirs: &[PathBuf], out: &Path, overwrite: bool) -> Result<SweepOutcome, StudyError> {
    let mut plan: Option<(String, PlanInfo)> = None;
    let mut results = BTreeMap::new();
    for dir in dirs {
        let path = dir.join(JOURNAL_FILE);
        let (header, cells) = journal::read(&path)?
            .ok_or_else(|| StudyError::Refused(format!("{}: no sweep journal here", dir.display())))?;
        match &plan {
            None => plan = Some((header.plan_hash.clone(), header.plan.clone())),
            Some((hash, _)) if *hash != header.plan_hash => {
                return Err(StudyError::Refused(format!(
                    "{}: a shard of another sweep (plan {}, the first directory's is {hash})",
                    dir.display(),
                    header.plan_hash
                )));
            }
            Some(_) => {}
        }
        for (i, r) in cells {
            if let Some(earlier) = results.get(&i)
                && *earlier != r
            {
                return Err(StudyError::Refused(format!("cell {i} has different results in two shards")));
            }
            results.insert(i, r);
        }
    }
    let (_, info) = plan.ok_or_else(|| StudyError::Refused("no shard directories given".into()))?;
    let missing: Vec<usize> = (0..info.cells()).filter(|i| !results.contains_key(i)).collect();
    if !missing.is_empty() {
        let first: Vec<String> = missing.iter().take(5).map(usize::to_string).collect();
        return Err(StudyError::Refused(format!(
            "{} of {} cells are in none of the shards (first: {}); run or resume the missing shards first",
            missing.len(),
            info.cells(),
            first.join(", ")
        )));
    }
    let _lock = take_dir(out, false, overwrite)?;
    finish(out, &info, Shard::ALL, results, 0)
}
