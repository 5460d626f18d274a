//! A sweep file (docs/studies.md §The sweep file) read into a [`Plan`]:
//! the scenario instances, routers and grid points whose product is the
//! sweep's cells, every cell's scenario validated before anything runs.

use super::{Instance, PlanInfo, StudyError};
use crate::generate::{self, Counts};
use crate::router::registry::RouterSpec;
use crate::scenario::file::Seed;
use crate::scenario::{Override, Scenario, ScenarioError};
use crate::study::stats::Bootstrap;
use serde::Deserialize;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

type S<T> = Spanned<T>;

/// The most cells one sweep may have.
pub const MAX_CELLS: usize = 10_000_000;

/// `[sweep]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepTable {
    name: Option<S<String>>,
    scenarios: Option<S<Vec<S<String>>>>,
    generate: Option<S<GenerateTable>>,
    routers: S<Vec<S<String>>>,
    seeds: Option<S<Vec<S<Seed>>>>,
    bootstrap: Option<S<i64>>,
    confidence: Option<S<f64>>,
    bootstrap_seed: Option<S<Seed>>,
    /// `[set]` and `[grid]` may also be written inside `[sweep]` (or, in a
    /// file without `[sweep]`, at the top); they are read from the
    /// document.
    #[allow(dead_code)]
    set: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    grid: Option<serde::de::IgnoredAny>,
}

/// `[sweep.generate]`: `skyrelay generate`'s options.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GenerateTable {
    count: S<i64>,
    seed: Option<S<Seed>>,
    sensors: Option<S<toml::Value>>,
    obstacles: Option<S<toml::Value>>,
    targets: Option<S<toml::Value>>,
    coverage_radius: Option<S<toml::Value>>,
    duration: Option<S<toml::Value>>,
    workspace: Option<S<toml::Value>>,
    sensing_distance: Option<S<toml::Value>>,
    v_max: Option<S<toml::Value>>,
    layout: Option<S<String>>,
}

/// The whole file; `[set]` and `[grid]` are read from the document with
/// their spans (their keys are the scenario's, not a fixed schema).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    sweep: S<SweepTable>,
    #[allow(dead_code)]
    set: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    grid: Option<serde::de::IgnoredAny>,
}

/// One swept key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The dotted key (`router.coverage_radius`).
    pub key: String,
    /// Each value as TOML text, and as a label (a string's contents).
    pub values: Vec<(String, String)>,
    /// Where each value is in the sweep file.
    spans: Vec<Range<usize>>,
}

/// A router of the sweep.
#[derive(Debug, Clone)]
pub struct RouterEntry {
    /// Its name as written (`lspi:policies/a.json`).
    pub label: String,
    /// What flies.
    pub spec: RouterSpec,
}

/// A read and checked sweep.
#[derive(Debug, Clone)]
pub struct Plan {
    /// What the files record of it.
    pub info: PlanInfo,
    /// The routers, in file order (the first is the paired baseline).
    pub routers: Vec<RouterEntry>,
    /// The scenario of grid point `p` and instance `j`, at `p * J + j`.
    pub scenarios: Vec<Scenario>,
}

impl Plan {
    /// Cells: `points x instances x routers`.
    pub fn cells(&self) -> usize {
        self.info.cells()
    }

    /// The scenario and router of cell `i`.
    pub fn cell(&self, i: usize) -> (&Scenario, &RouterEntry) {
        let r = self.routers.len();
        (&self.scenarios[i / r], &self.routers[i % r])
    }

    /// Reads the sweep file at `path`; scenario files and policies it
    /// names are relative to its directory.
    pub fn load(path: &Path) -> Result<Plan, StudyError> {
        Plan::load_with(path, &[])
    }

    /// Reads the sweep file at `path` with `extra` overrides (`sweep
    /// --set`) applied to every cell after its `[set]` and before its grid
    /// values.
    pub fn load_with(path: &Path, extra: &[Override]) -> Result<Plan, StudyError> {
        let bytes = crate::fsio::read_input(path, crate::scenario::MAX_FILE_BYTES)
            .map_err(|source| StudyError::Io { path: path.to_path_buf(), source })?;
        let text = String::from_utf8_lossy(&bytes).into_owned();
        Plan::from_toml_with(&text, path, extra)
    }

    /// Reads sweep text; `path` names it in messages, gives the default
    /// name, and its directory is where relative paths start.
    pub fn from_toml(text: &str, path: &Path) -> Result<Plan, StudyError> {
        Plan::from_toml_with(text, path, &[])
    }

    /// [`Plan::from_toml`] with `extra` overrides ([`Plan::load_with`]).
    pub fn from_toml_with(text: &str, path: &Path, extra: &[Override]) -> Result<Plan, StudyError> {
        let cx = Cx { text, path };
        let document = DeTable::parse(text).map_err(|e| cx.toml(&e))?;
        // `[sweep]` holds the keys; a file without it has them at the top.
        let nested = document.get_ref().contains_key("sweep");
        let sweep: S<SweepTable> = if nested {
            toml::from_str::<SweepFile>(text).map_err(|e| cx.toml(&e))?.sweep
        } else {
            let table: SweepTable = toml::from_str(text).map_err(|e| cx.toml(&e))?;
            Spanned::new(0..0, table)
        };
        let base = path.parent().map_or_else(PathBuf::new, Path::to_path_buf);
        let sw = sweep.get_ref();
        // `[set]` / `[grid]` at the top, or inside `[sweep]`, not both.
        let table_of = |name: &str| -> Result<Option<&S<DeValue<'_>>>, StudyError> {
            let top = document.get_ref().get(name);
            let inner = document.get_ref().get("sweep").and_then(|v| v.get_ref().as_table()).and_then(|t| t.get(name));
            match (top, inner) {
                (Some(_), Some(v)) => {
                    Err(cx.err(v.span(), format!("[{name}] is given twice, at the top and in [sweep]")))
                }
                (a, b) => Ok(a.or(b)),
            }
        };

        let name = match &sw.name {
            Some(n) if n.get_ref().trim().is_empty() || n.get_ref().contains(char::is_control) => {
                return Err(cx.err(n.span(), "name must be printable text, not empty"));
            }
            Some(n) => n.get_ref().clone(),
            None => path.file_stem().map_or_else(|| "sweep".into(), |s| s.to_string_lossy().into_owned()),
        };
        let routers = cx.routers(&sw.routers, &base)?;
        let seeds = match &sw.seeds {
            None => None,
            Some(list) if list.get_ref().is_empty() => {
                return Err(cx.err(list.span(), "seeds is empty, expected at least one seed or no seeds key"));
            }
            Some(list) => Some(list.get_ref().iter().map(|s| cx.seed(s)).collect::<Result<Vec<u64>, _>>()?),
        };
        let bootstrap = Bootstrap {
            resamples: match &sw.bootstrap {
                None => Bootstrap::DEFAULT.resamples,
                Some(b) if (1..=1_000_000).contains(b.get_ref()) => *b.get_ref() as usize,
                Some(b) => return Err(cx.err(b.span(), "bootstrap must be a whole number of resamples in 1..=1000000")),
            },
            confidence: match &sw.confidence {
                None => Bootstrap::DEFAULT.confidence,
                Some(c) if *c.get_ref() > 0.0 && *c.get_ref() < 1.0 => *c.get_ref(),
                Some(c) => return Err(cx.err(c.span(), "confidence must be in (0, 1), e.g. 0.95")),
            },
        };
        let bootstrap_seed = sw.bootstrap_seed.as_ref().map_or(Ok(0), |s| cx.seed(s))?;

        let set = match table_of("set")? {
            Some(v) => cx.flatten_set(v)?,
            None => Vec::new(),
        };
        let axes = match table_of("grid")? {
            Some(v) => cx.flatten_grid(v)?,
            None => Vec::new(),
        };

        // The instances: files (each seed), then generated scenarios.
        let mut instances: Vec<(Instance, Scenario, Range<usize>)> = Vec::new();
        let seed_list: Vec<Option<u64>> = seeds.clone().map_or(vec![None], |s| s.into_iter().map(Some).collect());
        let files = match &sw.scenarios {
            Some(list) => cx.scenario_files(list, &base)?,
            None => Vec::new(),
        };
        for seed in &seed_list {
            for (label, file, span) in &files {
                let mut overrides = Vec::new();
                if let Some(s) = seed {
                    overrides.push(Override::new("scenario.seed", &s.to_string()).expect("a valid override"));
                }
                let scenario = Scenario::load_with(file, &overrides).map_err(StudyError::File)?;
                instances.push((Instance::of(label, &scenario), scenario, span.clone()));
            }
            if let Some(g) = &sw.generate {
                let (count, counts, own_seed) = cx.generate(g)?;
                let seed = seed.unwrap_or(own_seed);
                let prefix = format!("gen-s{seed}");
                let drawn =
                    generate::scenarios(count, seed, &counts, &prefix).map_err(|e| cx.err(g.span(), e.to_string()))?;
                for mut scenario in drawn {
                    scenario.seed = seed;
                    let label = format!("generate:{}", scenario.name);
                    instances.push((Instance::of(&label, &scenario), scenario, g.span()));
                }
            }
        }
        if instances.is_empty() {
            return Err(cx.err(sweep.span(), "no scenarios: expected `scenarios = [...]` or a [sweep.generate] table"));
        }
        let points: usize = axes.iter().map(|a| a.values.len()).product();
        let cells = points.checked_mul(instances.len()).and_then(|c| c.checked_mul(routers.len()));
        if cells.is_none_or(|c| c > MAX_CELLS) {
            return Err(cx.err(
                sweep.span(),
                format!(
                    "{points} grid points x {} scenarios x {} routers is more than the {MAX_CELLS} cells one sweep may have",
                    instances.len(),
                    routers.len()
                ),
            ));
        }

        // Every cell's scenario, checked now: a value no scenario can take
        // is an error in the sweep file, not a failed cell.
        let mut scenarios = Vec::with_capacity(points * instances.len());
        let mut hashes = Vec::with_capacity(points * instances.len());
        for p in 0..points {
            let chosen = point_values(&axes, p);
            // Every override of this grid point, with where it is written in
            // the sweep file (none for a command-line --set).
            let mut placed: Vec<(Override, Option<Range<usize>>)> =
                set.iter().map(|(o, at)| (o.clone(), Some(at.clone()))).collect();
            placed.extend(extra.iter().map(|o| (o.clone(), None)));
            placed.extend(
                axes.iter()
                    .zip(&chosen)
                    .map(|(a, &v)| (Override::new(&a.key, &a.values[v].0).expect("checked"), Some(a.spans[v].clone()))),
            );
            let overrides: Vec<Override> = placed.iter().map(|(o, _)| o.clone()).collect();
            for (instance, base_scenario, span) in &instances {
                let scenario = base_scenario.with_overrides(&overrides).map_err(|e| match e {
                    ScenarioError::Override { setting, message, .. } => {
                        let written = placed.iter().find(|(o, _)| o.to_string() == setting).map(|(_, at)| at.clone());
                        match written {
                            Some(None) => {
                                StudyError::Refused(format!("--set {setting} on {}: {message}", instance.scenario))
                            }
                            at => cx.err(
                                at.flatten().unwrap_or_else(|| span.clone()),
                                format!("{setting} on {}: {message}", instance.scenario),
                            ),
                        }
                    }
                    other => StudyError::File(other),
                })?;
                hashes.push(crate::lspi::policy::checksum_of(scenario.to_toml().as_bytes()));
                scenarios.push(scenario);
            }
        }
        let info = PlanInfo {
            name,
            routers: routers.iter().map(|r| r.label.clone()).collect(),
            axes: axes.iter().map(|a| (a.key.clone(), a.values.iter().map(|v| v.1.clone()).collect())).collect(),
            instances: instances.into_iter().map(|(i, _, _)| i).collect(),
            set: set.iter().map(|(o, _)| o.clone()).chain(extra.iter().cloned()).map(|o| o.to_string()).collect(),
            scenario_hashes: hashes,
            bootstrap: bootstrap.resamples,
            confidence: bootstrap.confidence,
            bootstrap_seed,
        };
        Ok(Plan { info, routers, scenarios })
    }
}

/// The value index on each axis of grid point `p` (the first axis
/// outermost).
fn point_values(axes: &[Axis], p: usize) -> Vec<usize> {
    let sizes: Vec<usize> = axes.iter().map(|a| a.values.len()).collect();
    super::mixed_radix(&sizes, p)
}

/// `path` relative to the sweep file's directory `base` when it is there,
/// else as written (relative to the working directory), for sweep files
/// kept apart from the scenarios they name.
fn relative(base: &Path, path: &Path) -> PathBuf {
    let beside = base.join(path);
    if beside.exists() || path.is_absolute() || !path.exists() { beside } else { path.to_path_buf() }
}

/// What [`Cx::leaves`] calls with each leaf and its dotted key.
type LeafFn<'f> = dyn FnMut(&str, &S<DeValue<'_>>) -> Result<(), StudyError> + 'f;

/// Where messages point.
struct Cx<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Cx<'_> {
    fn err(&self, span: Range<usize>, message: impl Into<String>) -> StudyError {
        StudyError::File(ScenarioError::at(self.path, self.text, span, message))
    }

    fn toml(&self, e: &toml::de::Error) -> StudyError {
        let message = e.message().trim().replace('\n', " ").replace("missing field", "missing required key");
        self.err(e.span().unwrap_or(0..0), message)
    }

    fn seed(&self, s: &S<Seed>) -> Result<u64, StudyError> {
        u64::try_from(s.get_ref().0).ok().filter(|v| *v <= i64::MAX as u64).ok_or_else(|| {
            self.err(s.span(), format!("seed must be an integer in [0, 2^63 - 1], got {}", s.get_ref().0))
        })
    }

    fn routers(&self, list: &S<Vec<S<String>>>, base: &Path) -> Result<Vec<RouterEntry>, StudyError> {
        if list.get_ref().is_empty() {
            return Err(self.err(list.span(), "routers is empty, expected at least one router name"));
        }
        let mut seen = std::collections::HashSet::new();
        list.get_ref()
            .iter()
            .map(|r| {
                let label = r.get_ref().clone();
                if !seen.insert(label.clone()) {
                    return Err(self.err(r.span(), format!("router `{label}` is listed twice")));
                }
                // A policy path is relative to the sweep file.
                let resolved = match label.split_once(':') {
                    Some((n, f)) => format!("{n}:{}", relative(base, Path::new(f)).display()),
                    None => label.clone(),
                };
                let spec = RouterSpec::from_name(&resolved).map_err(|m| self.err(r.span(), m))?;
                Ok(RouterEntry { label, spec })
            })
            .collect()
    }

    /// The scenario files: a directory stands for its `*.toml` files in
    /// name order. Labels are the paths as written, joined.
    fn scenario_files(
        &self,
        list: &S<Vec<S<String>>>,
        base: &Path,
    ) -> Result<Vec<(String, PathBuf, Range<usize>)>, StudyError> {
        let mut files = Vec::new();
        for entry in list.get_ref() {
            let written = Path::new(entry.get_ref());
            let path = relative(base, written);
            if path.is_dir() {
                let mut inside: Vec<PathBuf> = std::fs::read_dir(&path)
                    .map_err(|e| self.err(entry.span(), format!("cannot read the directory {}: {e}", path.display())))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|f| f.extension().is_some_and(|x| x == "toml"))
                    .collect();
                inside.sort();
                if inside.is_empty() {
                    return Err(self.err(entry.span(), format!("{}: no .toml scenario files in it", path.display())));
                }
                for f in inside {
                    let label = written.join(f.file_name().expect("a file")).display().to_string();
                    files.push((label, f, entry.span()));
                }
            } else if path.is_file() {
                files.push((written.display().to_string(), path, entry.span()));
            } else {
                return Err(self.err(entry.span(), format!("{} is not a scenario file or directory", path.display())));
            }
        }
        Ok(files)
    }

    fn generate(&self, g: &S<GenerateTable>) -> Result<(usize, Counts, u64), StudyError> {
        let t = g.get_ref();
        let count = match *t.count.get_ref() {
            c if c >= 1 && c as u64 <= generate::MAX_COUNT as u64 => c as usize,
            c => return Err(self.err(t.count.span(), format!("count must be in 1..={}, got {c}", generate::MAX_COUNT))),
        };
        let seed = t.seed.as_ref().map_or(Ok(0), |s| self.seed(s))?;
        let defaults = Counts::default();
        // A range is written "A..B" or as one number.
        let text = |v: &toml::Value| match v {
            toml::Value::String(s) => s.clone(),
            toml::Value::Integer(i) => i.to_string(),
            toml::Value::Float(f) => f.to_string(),
            _ => String::new(),
        };
        let range = |v: &Option<S<toml::Value>>, default: std::ops::RangeInclusive<usize>| match v {
            None => Ok(default),
            Some(v) => parse_range(&text(v.get_ref()))
                .map_err(|m| self.err(v.span(), format!("{m}; expected \"A..B\" or a whole number"))),
        };
        let knob = |v: &Option<S<toml::Value>>| match v {
            None => Ok(None),
            Some(v) => parse_float_range(&text(v.get_ref()))
                .map(Some)
                .map_err(|m| self.err(v.span(), format!("{m}; expected \"A..B\" or a number"))),
        };
        let counts = Counts {
            sensors: range(&t.sensors, defaults.sensors)?,
            obstacles: range(&t.obstacles, defaults.obstacles)?,
            targets: range(&t.targets, defaults.targets)?,
            knobs: generate::Knobs {
                coverage_radius: knob(&t.coverage_radius)?,
                duration: knob(&t.duration)?,
                workspace: knob(&t.workspace)?,
                sensing_distance: knob(&t.sensing_distance)?,
                v_max: knob(&t.v_max)?,
            },
            layout: match &t.layout {
                None => generate::Layout::default(),
                Some(l) => l.get_ref().parse().map_err(|m: String| self.err(l.span(), m))?,
            },
            // Study sweeps over generated networks are not read yet.
            network: None,
        };
        Ok((count, counts, seed))
    }

    /// `[set]`: one override per leaf (nested tables flatten to dotted keys).
    fn flatten_set(&self, value: &S<DeValue<'_>>) -> Result<Vec<(Override, Range<usize>)>, StudyError> {
        let mut out = Vec::new();
        self.leaves(value, "", &mut |key, leaf| {
            let o = Override::new(key, &self.text[leaf.span()]).map_err(|e| self.err(leaf.span(), e.message))?;
            out.push((o, leaf.span()));
            Ok(())
        })?;
        Ok(out)
    }

    /// `[grid]`: one axis per leaf, which must be a non-empty list.
    fn flatten_grid(&self, value: &S<DeValue<'_>>) -> Result<Vec<Axis>, StudyError> {
        let mut axes = Vec::new();
        self.leaves(value, "", &mut |key, leaf| {
            let DeValue::Array(items) = leaf.get_ref() else {
                return Err(self.err(leaf.span(), format!("grid key {key} must be a list of values, e.g. [0.8, 1.0]")));
            };
            if items.is_empty() {
                return Err(self.err(leaf.span(), format!("grid key {key} has no values")));
            }
            let mut values = Vec::new();
            let mut spans = Vec::new();
            for item in items.iter() {
                let text = self.text[item.span()].to_string();
                Override::new(key, &text).map_err(|e| self.err(item.span(), e.message))?;
                let label = match item.get_ref() {
                    DeValue::String(s) => s.to_string(),
                    _ => text.clone(),
                };
                if values.iter().any(|(_, l)| *l == label) {
                    return Err(self.err(item.span(), format!("grid key {key} lists {label} twice")));
                }
                values.push((text, label));
                spans.push(item.span());
            }
            axes.push(Axis { key: key.to_string(), values, spans });
            Ok(())
        })?;
        Ok(axes)
    }

    /// Calls `f` with every non-table value under `value` and its dotted
    /// key, in the file's order.
    fn leaves(&self, value: &S<DeValue<'_>>, prefix: &str, f: &mut LeafFn<'_>) -> Result<(), StudyError> {
        match value.get_ref() {
            DeValue::Table(t) => {
                let mut entries: Vec<_> = t.iter().collect();
                entries.sort_by_key(|(k, _)| k.span().start);
                for (k, v) in entries {
                    let key =
                        if prefix.is_empty() { k.get_ref().to_string() } else { format!("{prefix}.{}", k.get_ref()) };
                    self.leaves(v, &key, f)?;
                }
                Ok(())
            }
            _ if prefix.is_empty() => Err(self.err(value.span(), "expected a table of dotted keys")),
            _ => f(prefix, value),
        }
    }
}

/// `A..B`, `A..=B` or `X` as an inclusive range of finite numbers.
pub fn parse_float_range(text: &str) -> Result<std::ops::RangeInclusive<f64>, String> {
    parse_range_with(text, |s| {
        s.trim().parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("`{s}` is not a finite number"))
    })
}

/// `A..B`, `A..=B` or `N` as an inclusive range.
pub fn parse_range(text: &str) -> Result<std::ops::RangeInclusive<usize>, String> {
    parse_range_with(text, |s| s.trim().parse::<usize>().map_err(|_| format!("`{s}` is not a whole number")))
}

/// `A..B`, `A..=B` or `X`, each end read by `number`; `A <= B`.
fn parse_range_with<T: PartialOrd + Copy + std::fmt::Display>(
    text: &str,
    number: impl Fn(&str) -> Result<T, String>,
) -> Result<std::ops::RangeInclusive<T>, String> {
    match text.split_once("..") {
        Some((a, b)) => {
            let b = b.strip_prefix('=').unwrap_or(b);
            let (a, b) = (number(a)?, number(b)?);
            if a > b {
                return Err(format!("{a}..{b} is empty, expected A <= B"));
            }
            Ok(a..=b)
        }
        None => number(text).map(|x| x..=x),
    }
}
