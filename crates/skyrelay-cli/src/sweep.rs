//! `skyrelay sweep` and `sweep-merge`: studies over scenarios, routers,
//! grid values and seeds (docs/studies.md), run by [`skyrelay::study`].

use crate::learning::{progress, threads};
use crate::{Failure, bad};
use skyrelay::study::journal::Shard;
use skyrelay::study::metric::{METRICS, Metric};
use skyrelay::study::plan::Plan;
use skyrelay::study::run::{self, SweepOptions, SweepOutcome};
use skyrelay::study::tables::{self, Group};
use skyrelay::study::{PlanInfo, StudyError};
use skyrelay_plot::Format;
use skyrelay_plot::study::{Band, Panel, SweepFigure, XAxis};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The metrics drawn in `sweep.png`.
const DRAWN: [&str; 4] = ["connected_fraction", "longest_outage", "reward_mean", "router_effort"];

/// Options of `skyrelay sweep`.
pub struct SweepArgs {
    pub sweep: PathBuf,
    pub out: PathBuf,
    pub jobs: Option<usize>,
    pub shard: Shard,
    pub overrides: Vec<skyrelay::Override>,
    pub resume: bool,
    pub force: bool,
    pub quiet: bool,
}

pub(crate) fn study_failure(e: StudyError) -> Failure {
    match e {
        StudyError::File(e) => Failure::BadInput(e.into()),
        e @ (StudyError::Io { .. } | StudyError::Refused(_)) => Failure::BadInput(e.into()),
        e @ StudyError::Interrupted { .. } => Failure::Interrupted(e.into()),
        e => Failure::Runtime(e.into()),
    }
}

/// `skyrelay sweep`.
pub fn sweep(a: SweepArgs) -> Result<(), Failure> {
    let plan = Plan::load_with(&a.sweep, &a.overrides).map_err(study_failure)?;
    let shard_cells = (0..plan.cells()).filter(|i| a.shard.has(*i)).count();
    let jobs = threads(a.jobs, shard_cells, a.quiet);
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    let bar = progress(shard_cells as u64, a.quiet);
    bar.set_prefix("sweeping");
    let options = SweepOptions { jobs, shard: a.shard, resume: a.resume, overwrite: a.force, cancel: Some(cancel) };
    let outcome = run::run_sweep(&plan, &a.out, &options, &|done, _| bar.set_position(done as u64));
    bar.finish_and_clear();
    let outcome = outcome.map_err(study_failure)?;
    report(&outcome, &a.out, a.quiet, Some(a.shard))
}

/// `skyrelay sweep-merge`.
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool, quiet: bool) -> Result<(), Failure> {
    if dirs.iter().any(|d| d == out) {
        return Err(bad("--out must be a new directory, not one of the shards"));
    }
    let outcome = run::merge(dirs, out, force).map_err(study_failure)?;
    report(&outcome, out, quiet, None)
}

/// Draws the figures of a complete sweep and prints what was written.
fn report(outcome: &SweepOutcome, out: &Path, quiet: bool, shard: Option<Shard>) -> Result<(), Failure> {
    let info = &outcome.info;
    let failed = outcome.results.values().filter(|r| r.is_err()).count();
    if outcome.complete {
        let figure = figure(info, &outcome.groups);
        for format in [Format::Png, Format::Svg] {
            let path = out.join(format!("sweep.{}", format.extension()));
            skyrelay_plot::study::write_sweep(&path, format, &figure).map_err(crate::learning::runtime)?;
        }
    }
    if quiet {
        return Ok(());
    }
    let shard_text =
        shard.filter(|s| s.count > 1).map_or(String::new(), |s| format!(" (shard {}/{})", s.index, s.count));
    say!(
        "{}: {} cells{shard_text}, {} run now, {} from the journal, {failed} failed",
        info.name,
        outcome.results.len(),
        outcome.ran,
        outcome.results.len() - outcome.ran
    );
    if outcome.complete {
        say_raw!("{}", overview(info, &outcome.groups));
        say!("wrote {}/{{cells.csv, summary.csv, paired.csv, sweep.png, sweep.svg, journal.jsonl}}", out.display());
    } else {
        say!(
            "wrote {}/{{cells.csv, journal.jsonl}}; join the shards with `skyrelay sweep-merge DIR... --out DIR`",
            out.display()
        );
    }
    Ok(())
}

/// Connected fraction and reward per router and grid point, with intervals.
fn overview(info: &PlanInfo, groups: &[Group]) -> String {
    let idx = |name: &str| METRICS.iter().position(|m| m.name == name).expect("a metric");
    let (c, rw) = (idx("connected_fraction"), idx("reward_mean"));
    let mut out = String::new();
    for g in groups {
        let (e, r) = (&g.estimates[c], &g.estimates[rw]);
        let point = tables::point_label(info, g.point);
        out += &format!(
            "  {:<24} {:<32} n {:>4}  connected_fraction {:.4} [{:.4}, {:.4}]  reward_mean {:.2} [{:.2}, {:.2}]\n",
            info.routers[g.router], point, e.n, e.mean, e.ci_low, e.ci_high, r.mean, r.ci_low, r.ci_high
        );
    }
    out
}

/// Each drawn metric against the first swept key, one band per router
/// (and value of the other keys); without a grid, one point per router.
fn figure(info: &PlanInfo, groups: &[Group]) -> SweepFigure {
    let metrics: Vec<(usize, Metric)> =
        DRAWN.iter().filter_map(|n| METRICS.iter().position(|m| m.name == *n).map(|k| (k, METRICS[k]))).collect();
    let title = format!("{}: mean and {:.0} % bootstrap interval", info.name, info.confidence * 100.0);
    let Some((key, labels)) = info.axes.first() else {
        let x = XAxis::Labels(info.routers.clone());
        let panels = metrics
            .iter()
            .map(|(k, m)| Panel {
                metric: m.name.to_string(),
                bands: (0..info.routers.len())
                    .map(|r| {
                        let e = &groups[r].estimates[*k];
                        let mut points = vec![(f64::NAN, f64::NAN, f64::NAN); info.routers.len()];
                        points[r] = (e.mean, e.ci_low, e.ci_high);
                        Band { label: info.routers[r].clone(), points }
                    })
                    .collect(),
            })
            .collect();
        return SweepFigure { title, x_label: "router".into(), x, panels };
    };
    let numbers: Option<Vec<f64>> = labels.iter().map(|l| l.parse::<f64>().ok()).collect();
    let x = numbers.map_or_else(|| XAxis::Labels(labels.clone()), XAxis::Numbers);
    // Bands: router x the other axes' values (grid points with value 0 on
    // the first axis stand for them).
    let first = labels.len();
    let others = info.points() / first;
    let routers = info.routers.len();
    let at = |p: usize, r: usize| &groups[p * routers + r];
    let panels = metrics
        .iter()
        .map(|(k, m)| {
            let mut bands = Vec::new();
            for r in 0..routers {
                for o in 0..others {
                    let rest = tables::point_label(info, o);
                    let rest: Vec<&str> = rest.split(';').skip(1).collect();
                    let label = if rest.is_empty() || others == 1 {
                        info.routers[r].clone()
                    } else {
                        format!("{}, {}", info.routers[r], rest.join(", "))
                    };
                    let points = (0..first)
                        .map(|v| {
                            let e = &at(v * others + o, r).estimates[*k];
                            (e.mean, e.ci_low, e.ci_high)
                        })
                        .collect();
                    bands.push(Band { label, points });
                }
            }
            Panel { metric: m.name.to_string(), bands }
        })
        .collect();
    SweepFigure { title, x_label: key.clone(), x, panels }
}
