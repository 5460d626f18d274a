//! A study's tables (docs/studies.md §Files): `cells.csv`, one row per
//! cell; `summary.csv`, one row per router, grid point and metric with
//! `n`, mean, standard deviation and bootstrap interval; `paired.csv`,
//! each router against the first on the same runs.
//!
//! Every table is a function of the plan and the results alone, in cell
//! order, so a sweep, a resumed sweep and merged shards write the same
//! bytes.

use super::metric::{Better, METRICS, Metric};
use super::stats::{Bootstrap, Estimate, bootstrap_interval, estimate, group_seed, mean};
use super::{CellResult, PlanInfo};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The key whose values are integrators, when swept.
pub const INTEGRATOR_KEY: &str = "integrator.method";

/// A CSV field, quoted (RFC 4180) when it holds a comma, quote or newline.
pub fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) { format!("\"{}\"", text.replace('"', "\"\"")) } else { text.to_string() }
}

/// A number as CSV: the shortest text that reads back as it, empty when
/// absent or not finite.
pub fn number(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite()).map_or(String::new(), |v| v.to_string())
}

fn bootstrap_of(info: &PlanInfo) -> Bootstrap {
    Bootstrap { resamples: info.bootstrap, confidence: info.confidence }
}

/// The label of grid point `p`: `key=label` joined by `;` (empty without
/// a grid), for seeds and messages.
pub fn point_label(info: &PlanInfo, p: usize) -> String {
    info.point_values(p)
        .iter()
        .zip(&info.axes)
        .map(|(v, (k, labels))| format!("{k}={}", labels[*v]))
        .collect::<Vec<_>>()
        .join(";")
}

fn axis_header(info: &PlanInfo) -> String {
    info.axes.iter().map(|(k, _)| format!("{},", csv_field(k))).collect()
}

fn axis_cells(info: &PlanInfo, p: usize) -> String {
    info.point_values(p).iter().zip(&info.axes).map(|(v, (_, labels))| format!("{},", csv_field(&labels[*v]))).collect()
}

/// `cells.csv`: the cells present in `results`, in cell order.
pub fn cells_csv(info: &PlanInfo, results: &BTreeMap<usize, CellResult>) -> String {
    let mut out = format!("cell,scenario,name,seed,router,{}sensors,obstacles,routers,targets,", axis_header(info));
    for m in METRICS {
        out += m.name;
        out.push(',');
    }
    out += "targets_reached,steps,sim_time,policy_checksum,integrator,coverage_radius,skyrelay_version,scenario_hash,error\n";
    for (&i, result) in results {
        let (p, j, r) = info.coordinates(i);
        let inst = &info.instances[j];
        let _ = write!(
            out,
            "{i},{},{},{},{},{}{},{},{},",
            csv_field(&inst.scenario),
            csv_field(&inst.name),
            inst.seed,
            csv_field(&info.routers[r]),
            axis_cells(info, p),
            inst.sensors,
            inst.obstacles,
            inst.routers,
        );
        match result {
            Ok(s) => {
                let _ = write!(out, "{},", s.target_times.len());
                for m in METRICS {
                    let _ = write!(out, "{},", number(m.of(s)));
                }
                let reached = s.target_times.iter().filter(|t| t.is_some()).count();
                let p = s.provenance.as_ref();
                let _ = writeln!(
                    out,
                    "{reached},{},{},{},{},{},{},{},",
                    s.steps,
                    s.sim_time,
                    p.and_then(|p| p.policy_checksum.clone()).unwrap_or_default(),
                    csv_field(&s.integrator),
                    number(p.map(|p| p.coverage_radius)),
                    p.map_or(String::new(), |p| p.skyrelay_version.clone()),
                    p.map_or(String::new(), |p| p.scenario_hash.clone()),
                );
            }
            Err(e) => {
                out += &",".repeat(METRICS.len() + 1 + 8);
                out += &csv_field(e);
                out.push('\n');
            }
        }
    }
    out
}

/// One router at one grid point: each metric's estimate over the
/// instances whose runs succeeded.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Router index.
    pub router: usize,
    /// Grid point.
    pub point: usize,
    /// Per metric of [`METRICS`].
    pub estimates: Vec<Estimate>,
}

/// The values of `metric` for router `r` at point `p`, per instance
/// (`None` where the run failed or the metric does not exist).
pub fn values(
    info: &PlanInfo,
    results: &BTreeMap<usize, CellResult>,
    metric: &Metric,
    p: usize,
    r: usize,
) -> Vec<Option<f64>> {
    (0..info.instances.len())
        .map(|j| results.get(&info.cell(p, j, r)).and_then(|res| res.as_ref().ok()).and_then(|s| metric.of(s)))
        .collect()
}

/// Every router x grid point group, in that order (points outer).
pub fn groups(info: &PlanInfo, results: &BTreeMap<usize, CellResult>) -> Vec<Group> {
    let b = bootstrap_of(info);
    let mut out = Vec::new();
    for p in 0..info.points() {
        for r in 0..info.routers.len() {
            let estimates = METRICS
                .iter()
                .map(|m| {
                    let v: Vec<f64> = values(info, results, m, p, r).into_iter().flatten().collect();
                    let label = format!("{}|{}|{}", info.routers[r], point_label(info, p), m.name);
                    estimate(&v, b, group_seed(info.bootstrap_seed, &label))
                })
                .collect();
            out.push(Group { router: r, point: p, estimates });
        }
    }
    out
}

/// For a sweep over integrators: per router, grid point and metric, the
/// mean over instances of how far the metric moves between integrators
/// (max - min across the integrator values, at the same other values).
fn integrator_spread(
    info: &PlanInfo,
    results: &BTreeMap<usize, CellResult>,
) -> Option<BTreeMap<(usize, usize, usize), f64>> {
    let axis = info.axes.iter().position(|(k, _)| k == INTEGRATOR_KEY)?;
    let mut spread = BTreeMap::new();
    for p in 0..info.points() {
        let digits = info.point_values(p);
        // The grid points that differ from p only in the integrator.
        let sizes: Vec<usize> = info.axes.iter().map(|a| a.1.len()).collect();
        let siblings: Vec<usize> = (0..sizes[axis])
            .map(|v| {
                let mut d = digits.clone();
                d[axis] = v;
                d.iter().zip(&sizes).fold(0, |acc, (d, s)| acc * s + d)
            })
            .collect();
        for r in 0..info.routers.len() {
            for (k, m) in METRICS.iter().enumerate() {
                let per: Vec<Vec<Option<f64>>> = siblings.iter().map(|&q| values(info, results, m, q, r)).collect();
                let moves: Vec<f64> = (0..info.instances.len())
                    .filter_map(|j| {
                        let xs: Option<Vec<f64>> = per.iter().map(|v| v[j]).collect();
                        let xs = xs?;
                        let (lo, hi) =
                            xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
                        Some(hi - lo)
                    })
                    .collect();
                spread.insert((r, p, k), mean(&moves));
            }
        }
    }
    Some(spread)
}

/// `summary.csv` of `groups` (as [`groups`] gives them): router, grid
/// values, metric, n, mean, std, ci_low, ci_high (and `integrator_spread`
/// when integrators are swept).
pub fn summary_csv(info: &PlanInfo, results: &BTreeMap<usize, CellResult>, groups: &[Group]) -> String {
    let spread = integrator_spread(info, results);
    let mut out = format!("router,{}metric,n,mean,std,ci_low,ci_high", axis_header(info));
    if spread.is_some() {
        out += ",integrator_spread";
    }
    out.push('\n');
    for g in groups {
        for (k, (m, e)) in METRICS.iter().zip(&g.estimates).enumerate() {
            let _ = write!(
                out,
                "{},{}{},{},{},{},{},{}",
                csv_field(&info.routers[g.router]),
                axis_cells(info, g.point),
                m.name,
                e.n,
                number(Some(e.mean)),
                number(Some(e.std)),
                number(Some(e.ci_low)),
                number(Some(e.ci_high)),
            );
            if let Some(s) = &spread {
                let _ = write!(out, ",{}", number(s.get(&(g.router, g.point, k)).copied()));
            }
            out.push('\n');
        }
    }
    out
}

/// One router against the baseline (the first) on one metric at one grid
/// point, over the instances where both have the metric.
#[derive(Debug, Clone, PartialEq)]
pub struct Paired {
    /// Router index (>= 1).
    pub router: usize,
    /// Grid point.
    pub point: usize,
    /// The metric.
    pub metric: Metric,
    /// Pairs.
    pub n: usize,
    /// Mean of router - baseline.
    pub mean_difference: f64,
    /// Paired-bootstrap interval of that mean.
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
    /// Pairs where the router is strictly better, equal, worse.
    pub wins: usize,
    /// Equal pairs.
    pub ties: usize,
    /// Worse pairs.
    pub losses: usize,
}

/// Every router but the first against the first, per grid point and
/// metric with a better direction.
pub fn paired(info: &PlanInfo, results: &BTreeMap<usize, CellResult>) -> Vec<Paired> {
    let b = bootstrap_of(info);
    let mut out = Vec::new();
    for p in 0..info.points() {
        for r in 1..info.routers.len() {
            for m in METRICS.iter().filter(|m| m.better != Better::Neither) {
                let base = values(info, results, m, p, 0);
                let this = values(info, results, m, p, r);
                let pairs: Vec<(f64, f64)> = this.iter().zip(&base).filter_map(|(a, b)| Some(((*a)?, (*b)?))).collect();
                let diffs: Vec<f64> = pairs.iter().map(|(a, b)| a - b).collect();
                let label =
                    format!("paired|{}|{}|{}|{}", info.routers[r], info.routers[0], point_label(info, p), m.name);
                let (ci_low, ci_high) = bootstrap_interval(&diffs, b, group_seed(info.bootstrap_seed, &label));
                let wins = pairs.iter().filter(|(a, b)| m.beats(*a, *b)).count();
                let losses = pairs.iter().filter(|(a, b)| m.beats(*b, *a)).count();
                out.push(Paired {
                    router: r,
                    point: p,
                    metric: *m,
                    n: pairs.len(),
                    mean_difference: mean(&diffs),
                    ci_low,
                    ci_high,
                    wins,
                    ties: pairs.len() - wins - losses,
                    losses,
                });
            }
        }
    }
    out
}

/// `paired.csv`.
pub fn paired_csv(info: &PlanInfo, results: &BTreeMap<usize, CellResult>) -> String {
    let mut out = format!(
        "router,baseline,{}metric,n,mean_difference,ci_low,ci_high,wins,ties,losses,win_share\n",
        axis_header(info)
    );
    for d in paired(info, results) {
        let share = if d.n > 0 { Some(d.wins as f64 / d.n as f64) } else { None };
        let _ = writeln!(
            out,
            "{},{},{}{},{},{},{},{},{},{},{},{}",
            csv_field(&info.routers[d.router]),
            csv_field(&info.routers[0]),
            axis_cells(info, d.point),
            d.metric.name,
            d.n,
            number(Some(d.mean_difference)),
            number(Some(d.ci_low)),
            number(Some(d.ci_high)),
            d.wins,
            d.ties,
            d.losses,
            number(share),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_are_quoted_when_needed() {
        assert_eq!(csv_field("plain"), "plain");
        assert_eq!(csv_field("lspi:a,b.json"), "\"lspi:a,b.json\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(number(Some(0.1 + 0.2)), "0.30000000000000004");
        assert_eq!((number(None), number(Some(f64::NAN))), (String::new(), String::new()));
    }
}
