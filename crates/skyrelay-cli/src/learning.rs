//! `skyrelay generate` and `compare`: random scenarios, and routers side
//! by side (training and flying learners: [`crate::training`]).

use crate::{Failure, bad, load};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use skyrelay::fsio::write_atomic;
use skyrelay::generate::{self, Counts};
use skyrelay::lspi::pilot::LspiSettings;
use skyrelay::metrics::Summary;
use skyrelay::output::{OutputError, prepare_run_dir};
use skyrelay::router::registry::RouterSpec;
use skyrelay::sim::Simulation;
use skyrelay::study::metric::{METRICS, Metric};
use skyrelay::study::stats::Bootstrap;
use skyrelay::study::tables::{self, Group, Paired};
use skyrelay::study::{CellResult, Instance, PlanInfo};
use skyrelay::{Override, Scenario};
use skyrelay_plot::study::Distribution;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};

pub(crate) fn runtime(e: impl Into<anyhow::Error>) -> Failure {
    Failure::Runtime(e.into())
}

fn output_failure(e: OutputError) -> Failure {
    match e {
        OutputError::NotEmpty(_) | OutputError::NotADirectory(_) => Failure::BadInput(e.into()),
        other => runtime(other),
    }
}

/// `A..B` or `N` as an inclusive range.
pub fn parse_range(text: &str) -> Result<RangeInclusive<usize>, String> {
    skyrelay::study::plan::parse_range(text)
}

/// `A..B` or `X` as an inclusive range of numbers.
pub fn parse_float_range(text: &str) -> Result<RangeInclusive<f64>, String> {
    skyrelay::study::plan::parse_float_range(text)
}

/// The threads for `runs` independent runs: `--jobs` (default: one per
/// core), but never more than the cores or the runs, since the runs are
/// CPU-bound and more threads only add overhead (10,000 threads made 200
/// runs 500 times slower). Says so on stderr when it caps `--jobs`.
pub(crate) fn threads(jobs: Option<usize>, runs: usize, quiet: bool) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let wanted = jobs.unwrap_or(cores).max(1);
    let used = wanted.min(cores).min(runs.max(1));
    if jobs.is_some_and(|j| j > used) && !quiet {
        eprintln!("--jobs {wanted} capped at {used} ({cores} cores, {runs} runs)");
    }
    used
}

pub(crate) use skyrelay::study::tables::csv_field;

/// Writes `text` to `dir/name` through a temporary file.
fn write_file(dir: &Path, name: &str, text: &str) -> Result<(), Failure> {
    write_atomic(&dir.join(name), text.as_bytes()).map_err(runtime)
}

/// `skyrelay generate`.
pub fn generate(count: usize, seed: u64, counts: Counts, out: &Path, force: bool, quiet: bool) -> Result<(), Failure> {
    prepare_run_dir(out, force).map_err(output_failure)?;
    let prefix = format!("gen-s{seed}");
    // Each file is written as soon as it is drawn.
    for scenario in generate::each(count, seed, &counts, &prefix).map_err(|e| Failure::BadInput(e.into()))? {
        let scenario = scenario.map_err(|e| Failure::BadInput(e.into()))?;
        write_file(out, &format!("{}.toml", scenario.name), &generate::file_text(&scenario))?;
    }
    if !quiet {
        say!("wrote {count} scenarios to {} ({prefix}-*.toml, seed {seed})", out.display());
    }
    Ok(())
}

/// The scenario files named on the command line; a directory stands for
/// the `*.toml` files in it, in name order.
fn scenario_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, Failure> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut inside: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| bad(format!("{}: {e}", p.display())))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "toml"))
                .collect();
            inside.sort();
            if inside.is_empty() {
                return Err(bad(format!("{}: no .toml scenario files in this directory", p.display())));
            }
            files.extend(inside);
        } else {
            files.push(p.clone());
        }
    }
    Ok(files)
}

/// The scenario files named on the command line (see [`scenario_files`]),
/// each loaded and validated.
pub(crate) fn load_scenarios(
    paths: &[PathBuf],
    overrides: &[Override],
) -> Result<(Vec<PathBuf>, Vec<Scenario>), Failure> {
    let files = scenario_files(paths)?;
    let scenarios = files.iter().map(|f| load(f, overrides)).collect::<Result<Vec<Scenario>, _>>()?;
    Ok((files, scenarios))
}

pub(crate) fn progress(total: u64, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

/// A router to compare, as named on the command line.
#[derive(Debug, Clone)]
pub struct RouterChoice {
    /// The name as given (`potential`, `lspi:POLICY`, ...).
    pub label: String,
    spec: RouterSpec,
}

impl RouterChoice {
    /// The potential router with its default gains (the scenario's own
    /// when it flies it).
    pub fn potential() -> Self {
        let spec = RouterSpec::with_default_gains("potential").expect("a built-in router");
        RouterChoice { label: "potential".into(), spec }
    }

    /// An LSPI router as set up by `settings`.
    pub fn lspi(label: &str, settings: LspiSettings) -> Self {
        RouterChoice { label: label.into(), spec: RouterSpec::Lspi(Box::new(settings)) }
    }

    /// Makes `scenario` fly this router ([`RouterSpec::with_gains_of`]
    /// the scenario's own).
    pub fn fly_in(&self, scenario: &mut Scenario) {
        // Every router flies it.
        for r in &mut scenario.routers {
            r.controller = self.spec.with_gains_of(&r.controller);
        }
    }

    /// Runs `scenario` with this router ([`RouterSpec::with_gains_of`] the
    /// scenario's own); the error names the file and router.
    pub fn summarize(&self, scenario: &Scenario, file: &Path) -> Result<Summary, String> {
        Simulation::builder(scenario)
            .router_spec(&self.spec)
            .build()
            .summarize()
            .map(|(summary, _)| summary)
            .map_err(|e| format!("{} with {}: {e}", file.display(), self.label))
    }
}

/// Parses a router name ([`RouterSpec::from_name`]).
pub fn parse_router(text: &str) -> Result<RouterChoice, String> {
    Ok(RouterChoice { label: text.to_string(), spec: RouterSpec::from_name(text)? })
}

/// One router over all scenarios.
struct Aggregate {
    label: String,
    scenarios: usize,
    connected_mean: f64,
    connected_min: f64,
    outage_max: f64,
    reward_mean: f64,
    effort_mean: f64,
    with_outage: usize,
    complete: usize,
    collisions: usize,
    /// Mean coverage bound (the physical limit of any single router) and
    /// mean gap of this router's connected fraction to it.
    bound_mean: f64,
    gap_mean: f64,
}

fn aggregate(label: &str, runs: &[&Summary]) -> Aggregate {
    let n = runs.len() as f64;
    let mean = |f: fn(&Summary) -> f64| runs.iter().map(|s| f(s)).sum::<f64>() / n;
    Aggregate {
        label: label.to_string(),
        scenarios: runs.len(),
        connected_mean: mean(|s| s.connected_fraction),
        connected_min: runs.iter().map(|s| s.connected_fraction).fold(f64::INFINITY, f64::min),
        outage_max: runs.iter().map(|s| s.longest_outage).fold(0.0, f64::max),
        reward_mean: mean(|s| s.reward_mean),
        effort_mean: mean(|s| s.router_effort),
        with_outage: runs.iter().filter(|s| s.connected_fraction < 1.0).count(),
        complete: runs.iter().filter(|s| s.mission_complete).count(),
        collisions: runs.iter().map(|s| s.collisions).sum(),
        bound_mean: mean(|s| s.coverage_bound.unwrap_or(f64::NAN)),
        gap_mean: mean(|s| s.coverage_bound.unwrap_or(f64::NAN) - s.connected_fraction),
    }
}

/// The metrics whose spread and interval `compare` reports, and whose
/// paired difference against the first router it gives.
const INTERVAL_METRICS: [&str; 3] = ["connected_fraction", "longest_outage", "reward_mean"];

/// The first 14 columns of `compare.csv` and `compare.md`, as before the
/// statistics.
const AGGREGATE_COLUMNS: [&str; 14] = [
    "router",
    "scenarios",
    "connected_fraction_mean",
    "connected_fraction_min",
    "longest_outage_max",
    "reward_mean",
    "router_effort_mean",
    "scenarios_with_outage",
    "missions_complete",
    "collisions",
    "coverage_bound_mean",
    "gap_to_bound_mean",
    "wins_reward",
    "failed_runs",
];

/// The estimate columns of metric `m`: its mean (unless the aggregate
/// columns already hold it: `connected_fraction_mean`, and `reward_mean`
/// for the metric `reward_mean`), std and interval.
fn estimate_columns(m: &str) -> Vec<&'static str> {
    let has_mean = AGGREGATE_COLUMNS.iter().any(|c| *c == m || *c == format!("{m}_mean"));
    let all = ["mean", "std", "ci_low", "ci_high"];
    all.into_iter().filter(|s| !(has_mean && *s == "mean")).collect()
}

/// The columns of `compare.csv` and `compare.md`: [`AGGREGATE_COLUMNS`],
/// then per metric of [`INTERVAL_METRICS`] its [`estimate_columns`], then
/// its paired difference against the first router.
fn columns() -> Vec<String> {
    let mut c: Vec<String> = AGGREGATE_COLUMNS.map(String::from).to_vec();
    for m in INTERVAL_METRICS {
        c.extend(estimate_columns(m).into_iter().map(|s| format!("{m}_{s}")));
    }
    for m in INTERVAL_METRICS {
        c.extend(["diff", "diff_ci_low", "diff_ci_high", "diff_wins"].map(|s| format!("{m}_{s}")));
    }
    c
}

/// The statistics columns of router `r`: estimates, then paired
/// differences (empty for the baseline itself).
fn statistics(r: usize, groups: &[Group], paired: &[Paired]) -> Vec<String> {
    let f = |x: f64| if x.is_finite() { format!("{x:.4}") } else { String::new() };
    let mut out = Vec::new();
    for name in INTERVAL_METRICS {
        let k = METRICS.iter().position(|m| m.name == name).expect("a metric");
        let e = &groups[r].estimates[k];
        for column in estimate_columns(name) {
            out.push(match column {
                "mean" => f(e.mean),
                "std" => f(e.std),
                "ci_low" => f(e.ci_low),
                _ => f(e.ci_high),
            });
        }
    }
    for name in INTERVAL_METRICS {
        match paired.iter().find(|d| d.router == r && d.metric.name == name) {
            Some(d) => out.extend([f(d.mean_difference), f(d.ci_low), f(d.ci_high), d.wins.to_string()]),
            None => out.extend([String::new(), String::new(), String::new(), String::new()]),
        }
    }
    out
}

fn cells(a: &Aggregate, wins: usize, failed: usize) -> Vec<String> {
    vec![
        a.label.clone(),
        a.scenarios.to_string(),
        format!("{:.4}", a.connected_mean),
        format!("{:.4}", a.connected_min),
        format!("{:.2}", a.outage_max),
        format!("{:.4}", a.reward_mean),
        format!("{:.4}", a.effort_mean),
        a.with_outage.to_string(),
        a.complete.to_string(),
        a.collisions.to_string(),
        format!("{:.4}", a.bound_mean),
        format!("{:.4}", a.gap_mean),
        wins.to_string(),
        failed.to_string(),
    ]
}

/// Options of `skyrelay compare`.
pub struct CompareOptions {
    pub scenarios: Vec<PathBuf>,
    pub overrides: Vec<Override>,
    pub routers: Vec<RouterChoice>,
    pub jobs: Option<usize>,
    pub out: Option<PathBuf>,
    pub force: bool,
    pub quiet: bool,
}

/// `skyrelay compare`.
pub fn compare(o: CompareOptions) -> Result<(), Failure> {
    let (files, scenarios) = load_scenarios(&o.scenarios, &o.overrides)?;
    if let Some(out) = &o.out {
        prepare_run_dir(out, o.force).map_err(output_failure)?;
    }
    let jobs: Vec<(usize, usize)> =
        (0..o.routers.len()).flat_map(|r| (0..scenarios.len()).map(move |s| (r, s))).collect();
    let bar = progress(jobs.len() as u64, o.quiet);
    bar.set_prefix("comparing");
    let threads = threads(o.jobs, jobs.len(), o.quiet);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(runtime)?;
    let results: Vec<Result<Summary, String>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(r, s)| {
                let out = o.routers[r].summarize(&scenarios[s], &files[s]);
                bar.inc(1);
                out
            })
            .collect()
    });
    bar.finish_and_clear();
    let (n, routers) = (scenarios.len(), o.routers.len());
    // A scenario whose run fails with any router (e.g. past double
    // precision) is reported and left out of every router's aggregate, so
    // that all routers are compared on the same scenarios.
    for e in results.iter().filter_map(|r| r.as_ref().err()) {
        eprintln!("skyrelay: warning: {e}; the scenario is left out of the comparison");
    }
    let kept: Vec<usize> = (0..n).filter(|&s| (0..routers).all(|r| results[r * n + s].is_ok())).collect();
    if kept.is_empty() {
        let first = results.iter().find_map(|r| r.as_ref().err()).cloned().unwrap_or_default();
        return Err(runtime(anyhow::anyhow!("no scenario ran with every router (first failure: {first})")));
    }
    let ok = |r: usize, s: usize| results[r * n + s].as_ref().expect("kept scenarios ran");
    let per_router: Vec<Vec<&Summary>> = (0..routers).map(|r| kept.iter().map(|&s| ok(r, s)).collect()).collect();
    let failed: Vec<usize> = (0..routers).map(|r| (0..n).filter(|&s| results[r * n + s].is_err()).count()).collect();
    let aggregates: Vec<Aggregate> =
        o.routers.iter().zip(&per_router).map(|(r, runs)| aggregate(&r.label, runs)).collect();
    // Scenario by scenario: which router has the highest mean reward.
    let mut wins = vec![0usize; routers];
    let reward = |r: usize, i: usize| per_router[r][i].reward_mean;
    let best = |i: usize| (0..routers).max_by(|&a, &b| reward(a, i).total_cmp(&reward(b, i)));
    for b in (0..kept.len()).filter_map(best) {
        wins[b] += 1;
    }
    // The kept runs as a one-point study: intervals and paired differences.
    let info = PlanInfo {
        name: "compare".into(),
        routers: o.routers.iter().map(|r| r.label.clone()).collect(),
        axes: Vec::new(),
        instances: kept.iter().map(|&s| Instance::of(&files[s].display().to_string(), &scenarios[s])).collect(),
        set: o.overrides.iter().map(Override::to_string).collect(),
        scenario_hashes: Vec::new(),
        bootstrap: Bootstrap::DEFAULT.resamples,
        confidence: Bootstrap::DEFAULT.confidence,
        bootstrap_seed: 0,
    };
    let study: BTreeMap<usize, CellResult> = kept
        .iter()
        .enumerate()
        .flat_map(|(j, &s)| (0..routers).map(move |r| (j, s, r)))
        .map(|(j, s, r)| (info.cell(0, j, r), Ok(ok(r, s).clone())))
        .collect();
    let groups = tables::groups(&info, &study);
    let paired = tables::paired(&info, &study);
    let rows: Vec<Vec<String>> = aggregates
        .iter()
        .enumerate()
        .map(|(r, a)| [cells(a, wins[r], failed[r]), statistics(r, &groups, &paired)].concat())
        .collect();

    let names = columns();
    let mut csv = names.join(",") + "\n";
    for r in &rows {
        csv += &(r.iter().map(|c| csv_field(c)).collect::<Vec<_>>().join(",") + "\n");
    }
    let mut md = format!("| {} |\n|{}\n", names.join(" | "), "---|".repeat(names.len()));
    for r in &rows {
        md += &format!("| {} |\n", r.join(" | "));
    }
    if !o.quiet {
        say!("{} scenarios x {} routers\n", kept.len(), routers);
        say_raw!("{}", table(&names, &rows));
    }
    if let Some(out) = &o.out {
        let mut runs = String::from(
            "router,scenario,name,connected_fraction,coverage_bound,gap_to_bound,longest_outage,reward_mean,reward_min,router_effort,mission_complete,completion_time,collisions,steps,seed,integrator,coverage_radius,policy_checksum,skyrelay_version,scenario_hash,error\n",
        );
        for (r, router) in o.routers.iter().enumerate() {
            for (s, result) in results[r * n..(r + 1) * n].iter().enumerate() {
                let summary = match result {
                    Ok(summary) => summary,
                    Err(e) => {
                        let (label, file) = (csv_field(&router.label), csv_field(&files[s].display().to_string()));
                        let _ = writeln!(runs, "{label},{file},,,,,,,,,,,,,,,,,,,{}", csv_field(e));
                        continue;
                    }
                };
                let bound = summary.coverage_bound.map_or(String::new(), |b| b.to_string());
                let gap =
                    summary.coverage_bound.map_or(String::new(), |b| (b - summary.connected_fraction).to_string());
                let p = summary.provenance.as_ref().expect("a scenario's run records its provenance");
                let _ = writeln!(
                    runs,
                    "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},",
                    csv_field(&router.label),
                    csv_field(&files[s].display().to_string()),
                    csv_field(&summary.scenario),
                    summary.connected_fraction,
                    bound,
                    gap,
                    summary.longest_outage,
                    summary.reward_mean,
                    summary.reward_min,
                    summary.router_effort,
                    summary.mission_complete,
                    summary.completion_time.map_or(String::new(), |t| t.to_string()),
                    summary.collisions,
                    summary.steps,
                    p.seed,
                    csv_field(&p.integrator),
                    p.coverage_radius,
                    p.policy_checksum.clone().unwrap_or_default(),
                    p.skyrelay_version,
                    p.scenario_hash,
                );
            }
        }
        write_file(out, "runs.csv", &runs)?;
        write_file(out, "compare.md", &md)?;
        write_file(out, "compare.csv", &csv)?;
        write_file(out, "paired.csv", &tables::paired_csv(&info, &study))?;
        let panels: Vec<(String, Vec<Distribution>)> = INTERVAL_METRICS
            .iter()
            .map(|name| {
                let m = Metric::named(name).expect("a metric");
                let routers = (0..routers)
                    .map(|r| Distribution {
                        label: info.routers[r].clone(),
                        values: tables::values(&info, &study, &m, 0, r).into_iter().flatten().collect(),
                    })
                    .collect();
                (name.to_string(), routers)
            })
            .collect();
        let title = format!("{} scenarios: each router's runs (box: quartiles and median)", kept.len());
        skyrelay_plot::study::write_distributions(
            &out.join("compare.png"),
            skyrelay_plot::Format::Png,
            &title,
            &panels,
        )
        .map_err(runtime)?;
        if !o.quiet {
            say!("\nwrote {}/compare.csv, compare.md, paired.csv, runs.csv, compare.png", out.display());
        }
    }
    Ok(())
}

/// A plain-text table with aligned columns, one router per row: the
/// files' column names, intervals joined as `[low, high]`.
fn table(names: &[String], rows: &[Vec<String>]) -> String {
    let shown = [
        "router",
        "scenarios",
        "connected_fraction_mean",
        "connected_fraction_ci",
        "longest_outage_max",
        "reward_mean",
        "reward_mean_ci",
        "router_effort_mean",
        "gap_to_bound_mean",
        "wins_reward",
        "failed_runs",
        "connected_fraction_diff",
        "reward_mean_diff",
    ];
    let at = |row: &[String], name: &str| -> String {
        let get = |n: &str| names.iter().position(|c| c == n).map_or(String::new(), |i| row[i].clone());
        let interval = |stem: &str| {
            let (lo, hi) = (get(&format!("{stem}_low")), get(&format!("{stem}_high")));
            if lo.is_empty() { String::new() } else { format!("[{lo}, {hi}]") }
        };
        match name {
            "connected_fraction_ci" | "reward_mean_ci" => interval(name),
            "connected_fraction_diff" | "reward_mean_diff" => {
                let d = get(name);
                if d.is_empty() { "-".into() } else { format!("{d} {}", interval(&format!("{name}_ci"))) }
            }
            "reward_mean" => get("reward_mean"),
            _ => get(name),
        }
    };
    let cells: Vec<Vec<String>> = rows.iter().map(|r| shown.iter().map(|n| at(r, n)).collect()).collect();
    let mut widths: Vec<usize> = shown.iter().map(|h| h.len()).collect();
    for r in &cells {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.len());
        }
    }
    let line = |cells: Vec<&str>| {
        cells.iter().zip(&widths).map(|(c, w)| format!("{c:>w$}")).collect::<Vec<_>>().join("  ") + "\n"
    };
    let mut out = line(shown.to_vec());
    for r in &cells {
        out += &line(r.iter().map(String::as_str).collect());
    }
    if rows.len() > 1 {
        out += &format!(
            "(_diff: paired difference against {} on the same scenarios, 95 % bootstrap interval)\n",
            rows[0][0]
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse() {
        assert_eq!(parse_range("2..5"), Ok(2..=5));
        assert_eq!(parse_range("2..=5"), Ok(2..=5));
        assert_eq!(parse_range("3"), Ok(3..=3));
        assert!(parse_range("5..2").is_err() && parse_range("x").is_err());
    }
}
