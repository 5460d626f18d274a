//! The journal of a sweep, `journal.jsonl` (docs/studies.md §Resuming):
//! a header line naming the plan and shard, then one line per finished
//! cell, each appended and flushed to disk (`fdatasync`) before the next
//! is counted. A sweep killed at any moment leaves whole lines and at
//! most one torn last line, which is dropped when the journal is read
//! again: every cell it names is finished, and nothing half-written is
//! counted.
//!
//! A journal is never opened for writing in place: resuming writes the
//! header and the kept lines to a new temporary file and renames it over
//! the old one ([`crate::fsio::commit_partial`], which never follows a
//! symlink), then appends to that new file.

use super::{CellResult, PlanInfo, StudyError};
use crate::fsio;
use crate::metrics::Summary;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The journal's file name in a sweep directory.
pub const JOURNAL_FILE: &str = "journal.jsonl";

const FORMAT: &str = "skyrelay-sweep-journal";
const VERSION: u32 = 1;

/// Which share of the cells a run takes: cell `i` belongs to shard
/// `index` (1-based) of `count` when `i mod count = index - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based.
    pub index: usize,
    /// Shards in all (>= 1).
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Whether cell `i` is this shard's.
    pub fn has(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// `I/N` with `1 <= I <= N`.
    fn from_str(text: &str) -> Result<Shard, String> {
        let bad = || format!("`{text}` is not a shard, expected I/N with 1 <= I <= N, e.g. 2/4");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) =
            (i.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// The first line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    format: String,
    version: u32,
    /// [`PlanInfo::hash`].
    pub plan_hash: String,
    /// The shard this journal is of.
    pub shard: Shard,
    /// The plan.
    pub plan: PlanInfo,
}

impl Header {
    /// The header of `plan`'s journal for `shard`.
    pub fn new(plan: &PlanInfo, shard: Shard) -> Header {
        Header { format: FORMAT.into(), version: VERSION, plan_hash: plan.hash(), shard, plan: plan.clone() }
    }
}

/// One finished cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Line {
    cell: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    summary: Option<Summary>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    error: Option<String>,
}

fn line_text(cell: usize, result: &CellResult) -> String {
    let line = match result {
        Ok(s) => Line { cell, summary: Some(s.clone()), error: None },
        Err(e) => Line { cell, summary: None, error: Some(e.clone()) },
    };
    serde_json::to_string(&line).expect("a journal line serialises") + "\n"
}

/// A journal's header and finished cells.
pub type Contents = (Header, BTreeMap<usize, CellResult>);

/// Reads the journal at `path`, if there is one: its header and finished
/// cells (a torn last line dropped). A damaged line before the last, a
/// missing header or a cell outside the plan is an error: the journal is
/// not this program's, or was edited.
pub fn read(path: &Path) -> Result<Option<Contents>, StudyError> {
    let bytes = match fsio::read_input(path, u64::MAX >> 1) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(error) => return Err(StudyError::Write { path: path.to_path_buf(), error }),
    };
    let damaged = |n: usize, why: String| StudyError::Refused(format!("{}: line {n}: {why}", path.display()));
    let text = String::from_utf8_lossy(&bytes);
    // Only lines ended by a newline were written whole.
    let whole = match text.rfind('\n') {
        Some(end) => &text[..end],
        None => return Ok(None),
    };
    let mut lines = whole.split('\n');
    let header: Header = serde_json::from_str(lines.next().unwrap_or(""))
        .map_err(|e| damaged(1, format!("not a sweep journal header ({e})")))?;
    if header.format != FORMAT || header.version != VERSION {
        return Err(damaged(
            1,
            format!("format {} version {}, expected {FORMAT} version {VERSION}", header.format, header.version),
        ));
    }
    let cells = header.plan.cells();
    let mut done = BTreeMap::new();
    for (k, text) in lines.enumerate() {
        let line: Line = serde_json::from_str(text).map_err(|e| damaged(k + 2, format!("damaged ({e})")))?;
        let result = match (line.summary, line.error) {
            (Some(s), None) => Ok(s),
            (None, Some(e)) => Err(e),
            _ => return Err(damaged(k + 2, "expected a summary or an error".into())),
        };
        if line.cell >= cells || !header.shard.has(line.cell) {
            return Err(damaged(k + 2, format!("cell {} is not one of this shard's {cells} cells", line.cell)));
        }
        done.insert(line.cell, result);
    }
    Ok(Some((header, done)))
}

/// An open journal, appended to cell by cell.
#[derive(Debug)]
pub struct Journal {
    file: File,
    path: PathBuf,
}

impl Journal {
    /// Starts the journal of `dir` afresh with `header` and the cells in
    /// `done` (in cell order), replacing any earlier one atomically.
    pub fn create(dir: &Path, header: &Header, done: &BTreeMap<usize, CellResult>) -> Result<Journal, StudyError> {
        let path = dir.join(JOURNAL_FILE);
        let (mut file, partial) = fsio::create_partial(dir, JOURNAL_FILE, None)?;
        let mut text = serde_json::to_string(header).expect("a header serialises") + "\n";
        for (cell, result) in done {
            text += &line_text(*cell, result);
        }
        let written = file.write_all(text.as_bytes()).and_then(|()| file.sync_all());
        if let Err(error) = written {
            let _ = std::fs::remove_file(&partial);
            return Err(StudyError::Write { path: partial, error });
        }
        fsio::commit_partial(&partial, &path)?;
        sync_dir(dir);
        Ok(Journal { file, path })
    }

    /// Records cell `cell`, durably, before returning.
    pub fn record(&mut self, cell: usize, result: &CellResult) -> Result<(), StudyError> {
        let text = line_text(cell, result);
        self.file
            .write_all(text.as_bytes())
            .and_then(|()| self.file.sync_data())
            .map_err(|error| StudyError::Write { path: self.path.clone(), error })
    }
}

/// Flushes a directory's entries (the rename of a new journal) to disk;
/// best effort, where the platform allows opening a directory.
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}
