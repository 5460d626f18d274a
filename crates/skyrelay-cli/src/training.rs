//! `skyrelay train` and `skyrelay fly`: one online-LSPI learner carried
//! through many episodes (training, in a shuffled order) or a sequence of
//! missions (flying, in the order given), with its learning curve, a
//! summary beside the potential router's on the same scenarios, and the
//! policy with its learner statistics.

use crate::learning::{RouterChoice, csv_field, load_scenarios, progress, runtime};
use crate::{Failure, bad};
use rayon::prelude::*;
use skyrelay::Scenario;
use skyrelay::fsio::{check_output, dir_and_name, write_atomic};
use skyrelay::lspi::pilot::{LspiPilot, LspiSettings, PolicySource};
use skyrelay::lspi::policy::{Policy, checksum_of, statistics_path};
use skyrelay::metrics::Summary;
use skyrelay::train::{self, EpisodeReport, Order, Plan, Trained};
use skyrelay_plot::curve::{Baseline, CurvePoint, write_learning_curve};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The learning curve's columns, one row per episode.
const CURVE_HEADER: &str = "episode,scenario,reward_mean,connected_fraction,longest_outage,router_effort,transitions,explored,epsilon,improvements,shielded\n";

/// Episodes in each end of the summary.
const SUMMARY_EPISODES: usize = 20;

/// The figure beside a learning curve CSV: `NAME.curve.csv` (or
/// `NAME.csv`) gives `NAME.learning-curve.png`, so that the curves of two
/// policies in one directory keep their own figures.
pub fn figure_path(curve: &Path) -> PathBuf {
    let name = curve.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let stem = name.strip_suffix(".csv").unwrap_or(&name);
    let stem = stem.strip_suffix(".curve").unwrap_or(stem);
    curve.with_file_name(format!("{stem}.learning-curve.png"))
}

/// Refuses, before any work, outputs that exist (without `force`), are not
/// plain files, or whose directory does not exist.
fn check_outputs(paths: &[&Path], force: bool) -> Result<(), Failure> {
    for path in paths {
        if check_output(path).map_err(|e| bad(e.to_string()))? && !force {
            return Err(bad(format!(
                "{}: exists; pass --force to overwrite it, or choose another path",
                path.display()
            )));
        }
        let (parent, _) = dir_and_name(path).map_err(|e| bad(e.to_string()))?;
        if !parent.is_dir() {
            return Err(bad(format!("{}: no such directory to write {} into", parent.display(), path.display())));
        }
    }
    Ok(())
}

/// One episode as recorded.
struct Row {
    episode: u64,
    scenario: usize,
    summary: Summary,
}

/// The learning curve being recorded, as CSV text and rows.
struct Curve {
    csv: String,
    rows: Vec<Row>,
}

impl Curve {
    fn new() -> Self {
        Curve { csv: CURVE_HEADER.to_string(), rows: Vec::new() }
    }

    fn record(&mut self, r: &EpisodeReport, file: &Path) {
        let s = &r.summary;
        let _ = writeln!(
            self.csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.episode,
            csv_field(&file.display().to_string()),
            s.reward_mean,
            s.connected_fraction,
            s.longest_outage,
            s.router_effort,
            r.transitions,
            r.stats.explored,
            r.epsilon,
            r.improvements,
            r.stats.shielded
        );
        self.rows.push(Row { episode: r.episode, scenario: r.scenario, summary: r.summary.clone() });
    }
}

/// The curve CSV, then the policy (and statistics) naming its checksum: a
/// crash between the two leaves a policy that does not name the curve.
fn save(trained: &mut Trained, curve: &Curve, curve_path: &Path, out: Option<&Path>) -> Result<(), Failure> {
    if let Some(info) = trained.policy.training.as_mut() {
        info.curve = Some(checksum_of(curve.csv.as_bytes()));
    }
    write_atomic(curve_path, curve.csv.as_bytes()).map_err(runtime)?;
    if let Some(out) = out {
        trained.policy.save(out, true, Some(&trained.state)).map_err(runtime)?;
    }
    Ok(())
}

/// Means of connected fraction, reward and longest outage over `runs`.
fn means<'a>(runs: impl Iterator<Item = &'a Summary>) -> [f64; 3] {
    let (mut sum, mut n) = ([0.0; 3], 0.0);
    for s in runs {
        sum[0] += s.connected_fraction;
        sum[1] += s.reward_mean;
        sum[2] += s.longest_outage;
        n += 1.0;
    }
    sum.map(|x| x / n)
}

/// Each distinct scenario of `indices` run with `router`, in parallel.
fn run_each(
    router: &RouterChoice,
    indices: impl Iterator<Item = usize>,
    scenarios: &[Scenario],
    files: &[PathBuf],
) -> Result<BTreeMap<usize, Summary>, Failure> {
    let distinct: Vec<usize> = indices.collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    let runs: Result<Vec<(usize, Summary)>, String> =
        distinct.par_iter().map(|&i| router.summarize(&scenarios[i], &files[i]).map(|s| (i, s))).collect();
    Ok(runs.map_err(|e| runtime(anyhow::anyhow!(e)))?.into_iter().collect())
}

/// What the report compares: the learner's first and last episodes, the
/// final policy flown frozen on the last episodes' scenarios, and the
/// potential router on the same scenarios. Returns the potential router's
/// means over every episode (the curve's baseline) and the report's text.
fn report(
    rows: &[Row],
    (policy, path): (&Policy, &Path),
    scenarios: &[Scenario],
    files: &[PathBuf],
) -> Result<(Baseline, String), Failure> {
    let potential = RouterChoice::potential();
    let base = run_each(&potential, rows.iter().map(|r| r.scenario), scenarios, files)?;
    let k = SUMMARY_EPISODES.min(rows.len());
    let (first, last) = (&rows[..k], &rows[rows.len() - k..]);
    // Flown as a scenario would fly it: frozen, with the shield.
    let frozen_settings =
        LspiSettings::from_policy(policy, PolicySource::File(path.to_path_buf()), false).map_err(runtime)?;
    let frozen = RouterChoice::lspi("final policy", frozen_settings);
    let frozen_runs = run_each(&frozen, last.iter().map(|r| r.scenario), scenarios, files)?;
    let span = |rows: &[Row]| format!("{}-{}", rows[0].episode, rows[rows.len() - 1].episode);
    let learner = |rows: &[Row]| means(rows.iter().map(|r| &r.summary));
    let on = |map: &BTreeMap<usize, Summary>, rows: &[Row]| means(rows.iter().map(|r| &map[&r.scenario]));
    let lines = [
        (format!("episodes {} (learning)", span(first)), learner(first), on(&base, first)),
        (format!("episodes {} (learning)", span(last)), learner(last), on(&base, last)),
        (format!("episodes {}, final policy flown", span(last)), on(&frozen_runs, last), on(&base, last)),
    ];
    let mut text = String::from(
        "                                            connected          mean reward      longest outage (s)\n\
         \x20                                        learner potential  learner potential  learner potential\n",
    );
    for (label, l, p) in &lines {
        let _ = writeln!(
            text,
            "{label:<40} {:>7.4} {:>9.4}  {:>7.2} {:>9.2}  {:>7.2} {:>9.2}",
            l[0], p[0], l[1], p[1], l[2], p[2]
        );
    }
    let (f, p) = (&lines[2].1, &lines[2].2);
    if f[0] < p[0] - 0.005 || f[1] < p[1] {
        let _ = writeln!(
            text,
            "warning: the final policy is worse than the potential router on the last {k} episodes' scenarios \
             (connected {:.4} vs {:.4}, reward {:.2} vs {:.2}); train longer, or fly the potential router",
            f[0], p[0], f[1], p[1]
        );
    }
    let all = means(rows.iter().map(|r| &base[&r.scenario]));
    Ok((Baseline { label: "potential router".into(), connected: all[0], reward: all[1] }, text))
}

/// The curve's figure, with the baseline's level.
fn draw_curve(path: &Path, title: &str, rows: &[Row], baseline: &Baseline) -> Result<(), Failure> {
    let points: Vec<CurvePoint> = rows
        .iter()
        .map(|r| CurvePoint {
            episode: r.episode,
            reward: r.summary.reward_mean,
            connected: r.summary.connected_fraction,
        })
        .collect();
    write_learning_curve(path, title, &points, Some(baseline)).map_err(runtime)
}

/// Options of `skyrelay train`.
pub struct TrainOptions {
    pub scenarios: Vec<PathBuf>,
    pub overrides: Vec<skyrelay::Override>,
    pub episodes: u64,
    pub out: PathBuf,
    pub seed: Option<u64>,
    pub config: Option<PathBuf>,
    pub policy: Option<PathBuf>,
    pub curve: Option<PathBuf>,
    pub force: bool,
    pub quiet: bool,
}

/// `skyrelay train`.
pub fn train(o: TrainOptions) -> Result<(), Failure> {
    if o.episodes == 0 {
        return Err(bad("--episodes 0: nothing to train, expected at least 1"));
    }
    let (files, scenarios) = load_scenarios(&o.scenarios, &o.overrides)?;
    let curve_path = o.curve.clone().unwrap_or_else(|| o.out.with_extension("curve.csv"));
    let figure = figure_path(&curve_path);
    check_outputs(&[&o.out, &statistics_path(&o.out), &curve_path, &figure], o.force)?;
    let (settings, continued) = match (&o.config, &o.policy) {
        (Some(c), _) => {
            (Scenario::load_lspi_config(c, scenarios[0].dt).map_err(|e| Failure::BadInput(e.into()))?, None)
        }
        (None, Some(p)) => {
            let policy = Policy::load(p).map_err(|e| Failure::BadInput(e.into()))?;
            let mut s = LspiSettings::from_policy(&policy, PolicySource::File(p.clone()), true)
                .map_err(|e| bad(format!("{}: {e}", p.display())))?;
            s.shield = None;
            (s, policy.training.map(|t| t.seed))
        }
        (None, None) => (LspiSettings { shield: None, ..LspiSettings::untrained() }, None),
    };
    // Continuing a policy: its seed unless told otherwise, so that 50 + 50
    // episodes equal 100.
    let seed = o.seed.or(continued).unwrap_or(0);
    let bar = progress(o.episodes, o.quiet);
    bar.set_prefix("training");
    let mut curve = Curve::new();
    let started = Instant::now();
    let plan = Plan { episodes: o.episodes, seed, order: Order::Shuffled };
    let mut trained = train::train(&scenarios, &settings, plan, |r, _| {
        curve.record(r, &files[r.scenario]);
        let s = &r.summary;
        bar.set_message(format!(
            "reward {:.2} connected {:.3} eps {:.3}",
            s.reward_mean, s.connected_fraction, r.epsilon
        ));
        bar.inc(1);
        ControlFlow::Continue(())
    })
    .map_err(runtime)?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    save(&mut trained, &curve, &curve_path, Some(&o.out))?;
    let (baseline, summary) = report(&curve.rows, (&trained.policy, &o.out), &scenarios, &files)?;
    draw_curve(&figure, "LSPI training", &curve.rows, &baseline)?;
    if !o.quiet {
        let info = trained.policy.training.as_ref().expect("trained");
        say!(
            "trained {} episodes over {} scenarios in {wall:.1} s (episodes {} in all): {} transitions, {} policy improvements, {} features\n",
            curve.rows.len(),
            scenarios.len(),
            info.episodes,
            info.transitions,
            info.improvements,
            trained.policy.mdp.n_features()
        );
        say_raw!("{summary}");
        say!(
            "\npolicy: {} (statistics: {})\nlearning curve: {}, {}",
            o.out.display(),
            statistics_path(&o.out).display(),
            curve_path.display(),
            figure.display()
        );
    } else if summary.contains("warning:") {
        eprint!("{}", summary.lines().filter(|l| l.starts_with("warning:")).collect::<Vec<_>>().join("\n") + "\n");
    }
    Ok(())
}

/// Options of `skyrelay fly`.
pub struct FlyOptions {
    pub scenarios: Vec<PathBuf>,
    pub overrides: Vec<skyrelay::Override>,
    pub policy: String,
    pub learn: bool,
    pub out: Option<PathBuf>,
    pub missions: Option<u64>,
    pub seed: u64,
    pub no_shield: bool,
    pub forgetting: f64,
    pub curve: Option<PathBuf>,
    pub force: bool,
    pub quiet: bool,
}

/// `skyrelay fly`.
pub fn fly(o: FlyOptions) -> Result<(), Failure> {
    let (files, scenarios) = load_scenarios(&o.scenarios, &o.overrides)?;
    let missions = o.missions.unwrap_or(scenarios.len() as u64);
    if missions == 0 {
        return Err(bad("--missions 0: nothing to fly, expected at least 1"));
    }
    if o.learn && o.out.is_none() {
        return Err(bad("--learn needs --out POLICY: where to write the policy after each mission"));
    }
    if !o.learn && o.out.is_some() {
        return Err(bad("--out POLICY is written only with --learn (a frozen policy does not change)"));
    }
    if !(o.forgetting > 0.0 && o.forgetting <= 1.0) {
        return Err(bad(format!("--forgetting {}: expected a factor in (0, 1]", o.forgetting)));
    }
    let curve_path = match (&o.curve, &o.out) {
        (Some(c), _) => c.clone(),
        (None, Some(out)) => out.with_extension("curve.csv"),
        (None, None) => return Err(bad("pass --curve FILE: where to write the missions' curve")),
    };
    let figure = figure_path(&curve_path);
    let mut outputs: Vec<PathBuf> = vec![curve_path.clone(), figure.clone()];
    if let Some(out) = &o.out {
        outputs.extend([out.clone(), statistics_path(out)]);
    }
    check_outputs(&outputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(), o.force)?;
    let mut settings = match o.policy.as_str() {
        "none" if o.learn => LspiSettings::untrained(),
        "none" => return Err(bad("--policy none flies an untrained router: add --learn, or name a policy")),
        "builtin" => LspiSettings::from_policy(Policy::builtin(), PolicySource::Builtin, o.learn).map_err(runtime)?,
        path => {
            let p = PathBuf::from(path);
            let policy = Policy::load(&p).map_err(|e| Failure::BadInput(e.into()))?;
            LspiSettings::from_policy(&policy, PolicySource::File(p.clone()), o.learn)
                .map_err(|e| bad(format!("{}: {e}", p.display())))?
        }
    };
    settings.learner.forgetting = o.forgetting;
    if o.no_shield {
        settings.shield = None;
    }
    let bar = progress(missions, o.quiet);
    bar.set_prefix("flying");
    let mut curve = Curve::new();
    let mut failure = None;
    if o.learn {
        let plan = Plan { episodes: missions, seed: o.seed, order: Order::InOrder };
        let mut trained = train::train(&scenarios, &settings, plan, |r, pilot: &LspiPilot| {
            curve.record(r, &files[r.scenario]);
            let mut t = train::finish(pilot, scenarios.len(), o.seed);
            if let Err(e) = save(&mut t, &curve, &curve_path, o.out.as_deref()) {
                failure = Some(e);
                return ControlFlow::Break(());
            }
            bar.set_message(format!(
                "reward {:.2} connected {:.3}",
                r.summary.reward_mean, r.summary.connected_fraction
            ));
            bar.inc(1);
            ControlFlow::Continue(())
        })
        .map_err(runtime)?;
        if let Some(e) = failure {
            return Err(e);
        }
        save(&mut trained, &curve, &curve_path, o.out.as_deref())?;
    } else {
        let router = RouterChoice::lspi("lspi", settings);
        for k in 0..missions {
            let index = (k % scenarios.len() as u64) as usize;
            let summary =
                router.summarize(&scenarios[index], &files[index]).map_err(|e| runtime(anyhow::anyhow!(e)))?;
            let r = EpisodeReport {
                episode: k + 1,
                scenario: index,
                summary,
                stats: Default::default(),
                transitions: 0,
                improvements: 0,
                epsilon: 0.0,
            };
            curve.record(&r, &files[index]);
            bar.inc(1);
        }
        write_atomic(&curve_path, curve.csv.as_bytes()).map_err(runtime)?;
    }
    bar.finish_and_clear();
    let potential = RouterChoice::potential();
    let base = run_each(&potential, curve.rows.iter().map(|r| r.scenario), &scenarios, &files)?;
    let all = means(curve.rows.iter().map(|r| &base[&r.scenario]));
    let baseline = Baseline { label: "potential router".into(), connected: all[0], reward: all[1] };
    let title = if o.learn { "LSPI learning across missions" } else { "LSPI across missions (frozen)" };
    draw_curve(&figure, title, &curve.rows, &baseline)?;
    if !o.quiet {
        let k = SUMMARY_EPISODES.min(curve.rows.len());
        let rows = &curve.rows;
        let ends = [("first", &rows[..k]), ("last", &rows[rows.len() - k..])];
        say!(
            "flew {} missions over {} scenarios{}",
            rows.len(),
            scenarios.len(),
            if o.learn { ", learning" } else { "" }
        );
        for (which, part) in ends {
            let l = means(part.iter().map(|r| &r.summary));
            let p = means(part.iter().map(|r| &base[&r.scenario]));
            say!(
                "  {which} {k}: connected {:.4} (potential {:.4}), reward {:.2} (potential {:.2}), longest outage {:.2} s ({:.2} s)",
                l[0],
                p[0],
                l[1],
                p[1],
                l[2],
                p[2]
            );
        }
        if let Some(out) = &o.out {
            say!("policy: {} (statistics: {})", out.display(), statistics_path(out).display());
        }
        say!("curve: {}, {}", curve_path.display(), figure.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_are_named_after_their_curve() {
        assert_eq!(figure_path(Path::new("runs/p.curve.csv")), Path::new("runs/p.learning-curve.png"));
        assert_eq!(figure_path(Path::new("c.csv")), Path::new("c.learning-curve.png"));
        assert_eq!(figure_path(Path::new("curve")), Path::new("curve.learning-curve.png"));
    }
}
