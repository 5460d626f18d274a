//! Studies: many runs, their statistics, and the files a paper needs
//! (docs/studies.md).
//!
//! A sweep ([`plan::Plan`], read from a sweep file) is the product of
//! scenario instances (files or generated scenarios, once per seed),
//! routers and grid points (values of dotted scenario keys, applied as
//! [`crate::Override`]s). Each element of the product is a *cell*, one
//! run, numbered `i = (p J + j) R + r` for grid point `p`, instance `j` of
//! `J` and router `r` of `R`. [`run::run_sweep`] runs the cells, records
//! each finished one durably in a journal ([`journal`]) so that a killed
//! sweep resumes where it stopped, and runs a deterministic share of them
//! for a shard; [`tables`] turns the results into `cells.csv`,
//! `summary.csv` (means, standard deviations and bootstrap confidence
//! intervals, [`stats`]) and `paired.csv` (each router against the first
//! on the same runs).

pub mod journal;
pub mod metric;
pub mod plan;
pub mod run;
pub mod stats;
pub mod tables;

use crate::metrics::Summary;
use crate::scenario::{Scenario, ScenarioError};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What a study's files say about it: enough to write its tables from its
/// results alone (stored in the journal, so shards merge without the
/// sweep file or the scenarios).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanInfo {
    /// The sweep's name.
    pub name: String,
    /// The routers' names, in order; the first is the paired baseline.
    pub routers: Vec<String>,
    /// Each swept key and its values' labels, in order.
    pub axes: Vec<(String, Vec<String>)>,
    /// The scenario instances, in order.
    pub instances: Vec<Instance>,
    /// The overrides applied to every cell (`[set]`).
    pub set: Vec<String>,
    /// FNV-1a of each cell scenario (grid point `p`, instance `j`) at
    /// `p J + j`.
    pub scenario_hashes: Vec<String>,
    /// Bootstrap resamples.
    pub bootstrap: usize,
    /// Confidence level of the intervals.
    pub confidence: f64,
    /// Seed of the bootstrap.
    pub bootstrap_seed: u64,
}

impl PlanInfo {
    /// Grid points (1 without a grid).
    pub fn points(&self) -> usize {
        self.axes.iter().map(|a| a.1.len()).product()
    }

    /// Cells: points x instances x routers.
    pub fn cells(&self) -> usize {
        self.points() * self.instances.len() * self.routers.len()
    }

    /// `(p, j, r)` of cell `i`.
    pub fn coordinates(&self, i: usize) -> (usize, usize, usize) {
        let (j_n, r_n) = (self.instances.len(), self.routers.len());
        (i / (j_n * r_n), (i / r_n) % j_n, i % r_n)
    }

    /// Cell `(p, j, r)`'s number.
    pub fn cell(&self, p: usize, j: usize, r: usize) -> usize {
        (p * self.instances.len() + j) * self.routers.len() + r
    }

    /// The value index on each axis of grid point `p`.
    pub fn point_values(&self, p: usize) -> Vec<usize> {
        let sizes: Vec<usize> = self.axes.iter().map(|a| a.1.len()).collect();
        mixed_radix(&sizes, p)
    }

    /// FNV-1a of the compact JSON of this plan: a journal written for
    /// another plan is refused.
    pub fn hash(&self) -> String {
        crate::lspi::policy::checksum_of(serde_json::to_string(self).expect("a plan serialises").as_bytes())
    }
}

/// `p` in the mixed radix of `sizes` (the first digit most significant).
pub(crate) fn mixed_radix(sizes: &[usize], mut p: usize) -> Vec<usize> {
    let mut digits = vec![0; sizes.len()];
    for (d, size) in digits.iter_mut().zip(sizes).rev() {
        *d = p % size;
        p /= size;
    }
    digits
}

/// One scenario instance of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Instance {
    /// Its file as written (`scenarios/eval/a.toml`), or
    /// `generate:NAME` for a generated one.
    pub scenario: String,
    /// The scenario's name.
    pub name: String,
    /// Its seed as run.
    pub seed: u64,
    /// Team size.
    pub sensors: usize,
    /// Obstacles.
    pub obstacles: usize,
    /// Routers.
    pub routers: usize,
}

impl Instance {
    /// The instance `label` of `scenario`.
    pub fn of(label: &str, scenario: &Scenario) -> Instance {
        Instance {
            scenario: label.to_string(),
            name: scenario.name.clone(),
            seed: scenario.seed,
            sensors: scenario.sensor_starts.len(),
            obstacles: scenario.obstacles.len(),
            routers: 1,
        }
    }
}

/// The outcome of one cell: its summary (wall time zeroed, so that
/// results are deterministic), or why its run failed.
pub type CellResult = Result<Summary, String>;

/// Why a study could not be read, run or merged.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A sweep file could not be read.
    #[error("{}: cannot read the sweep file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A sweep file, or a scenario it names, is invalid (`FILE:LINE:COL`).
    #[error(transparent)]
    File(ScenarioError),
    /// The output directory cannot take the sweep (not empty, another
    /// sweep's journal, shards that do not fit together).
    #[error("{0}")]
    Refused(String),
    /// Writing or reading results failed.
    #[error("{}: {error}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        error: std::io::Error,
    },
    /// Stopped by the cancel flag; the finished cells are in the journal.
    #[error("interrupted after {done} of {total} cells; run again with --resume to finish")]
    Interrupted {
        /// Cells recorded.
        done: usize,
        /// Cells of this shard.
        total: usize,
    },
}

impl From<crate::fsio::FileError> for StudyError {
    fn from(e: crate::fsio::FileError) -> Self {
        StudyError::Write { path: e.path, error: e.error }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_numbered_point_instance_router() {
        let info = PlanInfo {
            name: "t".into(),
            routers: vec!["a".into(), "b".into()],
            axes: vec![
                ("x".into(), vec!["1".into(), "2".into(), "3".into()]),
                ("y".into(), vec!["u".into(), "v".into()]),
            ],
            instances: vec![
                Instance::of("s", &crate::generate::scenarios(1, 1, &Default::default(), "g").unwrap()[0]);
                4
            ],
            set: vec![],
            scenario_hashes: vec![],
            bootstrap: 10,
            confidence: 0.95,
            bootstrap_seed: 0,
        };
        assert_eq!((info.points(), info.cells()), (6, 48));
        for i in 0..info.cells() {
            let (p, j, r) = info.coordinates(i);
            assert_eq!(info.cell(p, j, r), i);
        }
        assert_eq!(info.point_values(0), vec![0, 0]);
        assert_eq!(info.point_values(1), vec![0, 1]);
        assert_eq!(info.point_values(5), vec![2, 1]);
    }
}
