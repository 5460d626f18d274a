//! Raw file -> validated [`Scenario`] (docs/model.md §9: validation and
//! defaults). Each check names the value it rejects by its span.

use super::file::{self, S, ScenarioFile, ShapeKind, ShapeTable};
use super::overrides::{self, Override};
use super::*;
use crate::environment::{Prism, Target};
use crate::geometry::Shape;
use crate::geometry::{ConvexPolygon, OrientedBox, wrap_angle};
use crate::integrate::{MIN_ATOL, MIN_RTOL, Method};
use crate::lspi::features::RbfGrid;
use crate::lspi::learner::{Epsilon, LspiConfig, Solver};
use crate::lspi::pilot::PolicySource;
use crate::lspi::policy::{MAX_LEVELS, Policy, check_mdp};
use crate::lspi::shield::Shield;
use crate::lspi::{RouterMdp, STATE_DIM, steps_per_decision};
use crate::router::Gain;
use crate::sensor::{ActuatorLimits, AdvanceRule, FieldOfView};
use crate::sensor::{GuidanceMode, RoadmapParams};
use crate::swarm::ObstacleGrid;
use serde::Deserialize;
use std::collections::HashMap;
use std::ops::Range;
use std::sync::Arc;
use toml::de::{DeTable, DeValue};

/// Slack (m) for explicit target points lying inside their target (docs/model.md §9).
const POINT_SLACK: f64 = 1e-9;

/// Parses and validates scenario text.
pub(super) fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
    parse_with(text, path, &[])
}

/// Parses scenario text, applies `overrides` ([`super::overrides`]) to the
/// document and validates the result.
pub(super) fn parse_with(text: &str, path: &Path, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
    let (combined, spans) = overrides::appended(text, overrides);
    let labels: Vec<(Range<usize>, String)> =
        spans.iter().cloned().zip(overrides.iter().map(Override::to_string)).collect();
    let cx = Ctx { text: &combined, path, file_len: text.len(), overrides: &labels };
    let mut document = DeTable::parse(&combined[..text.len()]).map_err(|e| cx.toml_error(&e))?;
    overrides::apply(document.get_mut(), &combined, overrides, &spans)
        .map_err(|(i, overrides::Misplaced(message))| cx.err(spans[i].clone(), message))?;
    reject_non_finite(&cx, document.get_ref())?;
    // Where a `sensor` key is, for a list of sensors written empty
    // (`sensor = []`), which serde cannot locate.
    let sensor_key = document.get_ref().iter().find(|(k, _)| k.get_ref().as_ref() == "sensor").map(|(k, _)| k.span());
    let raw = ScenarioFile::deserialize(toml::de::Deserializer::from(document)).map_err(|e| cx.toml_error(&e))?;
    cx.scenario(raw, sensor_key)
}

/// The span of the `index`-th `[[target]]` table of scenario `text`, the
/// file's start when it has none (e.g. a target added by an override).
pub(super) fn target_span(text: &str, index: usize) -> Range<usize> {
    let document = DeTable::parse(text).ok();
    let found = document.as_ref().and_then(|doc| {
        let (_, value) = doc.get_ref().iter().find(|(k, _)| k.get_ref().as_ref() == "target")?;
        match value.get_ref() {
            DeValue::Array(a) => a.get(index).map(|t| t.span()),
            _ => None,
        }
    });
    found.unwrap_or(0..0)
}

/// Where messages point: the file's name and text (followed, after
/// `file_len` bytes, by the overrides' values).
struct Ctx<'a> {
    text: &'a str,
    path: &'a Path,
    file_len: usize,
    /// Each override's span in `text` and its `KEY=VALUE`.
    overrides: &'a [(Range<usize>, String)],
}

type Result<T, E = ScenarioError> = std::result::Result<T, E>;

/// docs/model.md §9: non-finite numbers are rejected anywhere, including tables
/// the simulator does not read.
fn reject_non_finite(cx: &Ctx<'_>, table: &DeTable<'_>) -> Result<()> {
    fn walk(cx: &Ctx<'_>, value: &S<DeValue<'_>>) -> Result<()> {
        match value.get_ref() {
            DeValue::Float(f) => {
                let finite = f.as_str().replace('_', "").parse::<f64>().is_ok_and(f64::is_finite);
                if !finite {
                    return Err(
                        cx.err(value.span(), format!("non-finite number `{}`, expected a finite number", f.as_str()))
                    );
                }
                Ok(())
            }
            DeValue::Array(items) => items.iter().try_for_each(|item| walk(cx, item)),
            DeValue::Table(t) => t.values().try_for_each(|item| walk(cx, item)),
            _ => Ok(()),
        }
    }
    table.values().try_for_each(|v| walk(cx, v))
}

impl Ctx<'_> {
    fn err(&self, span: Range<usize>, message: impl Into<String>) -> ScenarioError {
        if span.start > self.file_len
            && let Some((_, setting)) = self.overrides.iter().rev().find(|(s, _)| s.start <= span.start)
        {
            let (path, setting) = (self.path.to_path_buf(), setting.clone());
            return ScenarioError::Override { path, setting, message: message.into() };
        }
        ScenarioError::at(self.path, self.text, span, message)
    }

    fn toml_error(&self, e: &toml::de::Error) -> ScenarioError {
        let mut message = e.message().trim().replace('\n', " ");
        for (rust, plain) in [("expected f64", "expected a number"), ("expected i64", "expected an integer")] {
            message = message.replace(rust, plain);
        }
        if let Some(key) = message.strip_prefix("missing field ") {
            message = format!("missing required key {key}");
        }
        self.err(e.span().unwrap_or(0..0), message)
    }

    /// A number that must be > 0.
    fn positive(&self, v: &S<f64>, what: &str) -> Result<f64> {
        let x = *v.get_ref();
        if x > 0.0 { Ok(x) } else { Err(self.err(v.span(), format!("{what} must be > 0, got {x}"))) }
    }

    /// An optional number that must be > 0 when given.
    /// `v` (or `default`) when it is at least `min`: a tolerance below
    /// what double precision can resolve (docs/model.md §11).
    fn at_least(&self, v: &Option<S<f64>>, what: &str, min: f64, default: f64) -> Result<f64> {
        match v {
            None => Ok(default),
            Some(x) if *x.get_ref() >= min => Ok(*x.get_ref()),
            Some(x) => Err(self.err(
                x.span(),
                format!("{what} = {:e} is below {min:e}, the smallest double precision can meet", x.get_ref()),
            )),
        }
    }

    /// An optional number that must be >= 0 when given.
    fn non_negative_or(&self, v: &Option<S<f64>>, what: &str, default: f64) -> Result<f64> {
        match v {
            None => Ok(default),
            Some(x) if *x.get_ref() >= 0.0 => Ok(*x.get_ref()),
            Some(x) => Err(self.err(x.span(), format!("{what} must be >= 0, got {}", x.get_ref()))),
        }
    }

    fn positive_or(&self, v: &Option<S<f64>>, what: &str, default: f64) -> Result<f64> {
        v.as_ref().map_or(Ok(default), |v| self.positive(v, what))
    }

    fn scenario(&self, raw: ScenarioFile, sensor_key: Option<Range<usize>>) -> Result<Scenario> {
        let sc = raw.scenario.get_ref();
        let name = match &sc.name {
            Some(n) if n.get_ref().trim().is_empty() => {
                return Err(self.err(n.span(), "name must not be empty"));
            }
            Some(n) if n.get_ref().len() > MAX_NAME_BYTES => {
                return Err(self.err(
                    n.span(),
                    format!("name is {} bytes long, expected at most {MAX_NAME_BYTES}", n.get_ref().len()),
                ));
            }
            Some(n) if n.get_ref().contains(char::is_control) => {
                return Err(self.err(n.span(), "name holds a control character, expected printable text"));
            }
            Some(n) => n.get_ref().clone(),
            None => self.path.file_stem().map_or_else(|| "scenario".into(), |s| s.to_string_lossy().into_owned()),
        };
        let duration = self.positive(&sc.duration, "duration (s)")?;
        let dt = self.positive(&sc.dt, "dt (s)")?;
        if let Err(e) = check_time_grid(duration, dt) {
            // Too many steps with a duration no control step could cover is
            // the duration's fault, not dt's.
            let duration_at_fault = matches!(e, TimeGridError::TooManySteps { .. }) && duration > MAX_STEPS * PAPER_DT;
            let span = if duration_at_fault { sc.duration.span() } else { sc.dt.span() };
            return Err(self.err(span, e.to_string()));
        }
        let seed = match &sc.seed {
            None => 1,
            Some(s) if !(0..=i128::from(i64::MAX)).contains(&s.get_ref().0) => {
                return Err(
                    self.err(s.span(), format!("seed must be an integer in [0, 2^63 - 1], got {}", s.get_ref().0))
                );
            }
            Some(s) => s.get_ref().0 as u64,
        };

        self.counts(&raw)?;
        let workspace = self.workspace(raw.workspace.get_ref())?;
        let bs = &raw.base_station.get_ref().position;
        let base_station = DVec3::from_array(*bs.get_ref());
        self.bounded(bs.span(), "the base station", bs.get_ref())?;
        if !workspace.contains(base_station) {
            return Err(
                self.err(bs.span(), "base station is outside the workspace, expected a point inside [min, max]")
            );
        }

        let obstacles = raw.obstacle.iter().map(|o| self.prism(o, "obstacle")).collect::<Result<Vec<_>>>()?;
        let targets = raw.target.iter().map(|t| self.target(t, &workspace, &obstacles)).collect::<Result<Vec<_>>>()?;

        let router_tables: Vec<(&file::RouterTable, Range<usize>)> = match raw.router.get_ref() {
            file::RouterTables::One(t) => vec![(t.as_ref(), raw.router.span())],
            file::RouterTables::Many(ts) => ts.iter().map(|t| (t.get_ref(), t.span())).collect(),
        };
        if router_tables.is_empty() || router_tables.len() > MAX_ROUTERS {
            let n = router_tables.len();
            return Err(self.err(raw.router.span(), format!("{n} [[router]] tables, expected 1 to {MAX_ROUTERS}")));
        }
        let coverage_radius = self.positive(&router_tables[0].0.coverage_radius, "coverage_radius (m)")?;
        let sensors = self.sensor_params(raw.sensors.get_ref(), coverage_radius)?;
        if raw.sensor.is_empty() {
            return Err(self.err(
                sensor_key.unwrap_or_else(|| raw.sensors.span()),
                "no [[sensor]] table: a scenario needs at least one mobile sensor",
            ));
        }
        let mut sensor_starts: Vec<SensorStart> = Vec::with_capacity(raw.sensor.len());
        // Earlier sensors by grid cell of side at least 2 body radii: the
        // ones closer than that lie in the 3 x 3 cells around, so the check
        // is linear in the team, not quadratic.
        let extent = (workspace.max - workspace.min).truncate().max_element();
        let cell = (2.0 * sensors.body_radius).max(extent / f64::from(1u32 << 20));
        let key = |p: DVec2| (((p.x - workspace.min.x) / cell) as i64, ((p.y - workspace.min.y) / cell) as i64);
        let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        // The obstacles near each start from a grid of their widened
        // bounding boxes, not a scan of all of them.
        let no_walls = Workspace { walls: false, ..workspace };
        let near_obstacles =
            ObstacleGrid::build(&crate::environment::repellers(&obstacles, &no_walls), sensors.body_radius);
        for (i, s) in raw.sensor.iter().enumerate() {
            let start = self.sensor_start(s, i, &sensors, &workspace, &obstacles, &near_obstacles)?;
            let too_close = |j: &usize| sensor_starts[*j].position.distance(start.position) < 2.0 * sensors.body_radius;
            let (cx, cy) = key(start.position);
            let near = (-1..=1).flat_map(|dx| (-1..=1).map(move |dy| (cx + dx, cy + dy)));
            // The first earlier sensor in file order, as a plain scan would.
            let first = near.filter_map(|c| grid.get(&c)).flat_map(|cell| cell.iter().copied().filter(too_close)).min();
            grid.entry((cx, cy)).or_default().push(i);
            if let Some(j) = first {
                return Err(self.err(
                    s.get_ref().pose.span(),
                    format!(
                        "sensor {} starts within 2 body radii ({} m) of sensor {}, expected them apart",
                        i + 1,
                        2.0 * sensors.body_radius,
                        j + 1
                    ),
                ));
            }
            sensor_starts.push(start);
        }

        let mut routers = Vec::with_capacity(router_tables.len());
        for (table, _) in &router_tables {
            let coverage_radius = self.positive(&table.coverage_radius, "coverage_radius (m)")?;
            routers.push(self.router(table, &workspace, coverage_radius, dt)?);
        }
        self.groups(&raw, &sensor_starts, &targets, &router_tables)?;
        let comms = raw.comms.as_ref().map(|c| self.comms(c)).transpose()?;
        let reward = self.reward(raw.reward.as_ref().map(|r| r.get_ref()))?;
        let integrator = self.integrator(raw.integrator.as_ref().map(|r| r.get_ref()))?;

        Ok(Scenario {
            name,
            duration,
            dt,
            seed,
            stop_when_done: sc.stop_when_done.unwrap_or(false),
            allow_unreachable: sc.allow_unreachable.unwrap_or(false),
            workspace,
            base_station,
            obstacles,
            targets,
            sensors,
            sensor_starts,
            routers,
            comms,
            reward,
            integrator,
        })
    }

    /// The names given by `group` keys are non-empty; every group a target
    /// or a router names has sensors; when some sensors have no group, their
    /// team needs no check, but a target without a group then belongs to
    /// it (so it must exist).
    fn groups(
        &self,
        raw: &ScenarioFile,
        starts: &[SensorStart],
        targets: &[Target],
        routers: &[(&file::RouterTable, Range<usize>)],
    ) -> Result<()> {
        let name = |g: &Option<S<String>>| -> Result<()> {
            match g {
                Some(g) if g.get_ref().trim().is_empty() || g.get_ref().len() > MAX_NAME_BYTES => {
                    Err(self.err(g.span(), "group must be a non-empty name of at most 256 bytes"))
                }
                Some(g) if g.get_ref().contains(char::is_control) => {
                    Err(self.err(g.span(), "group holds a control character, expected printable text"))
                }
                _ => Ok(()),
            }
        };
        for t in &raw.sensor {
            name(&t.get_ref().group)?;
        }
        let names: std::collections::HashSet<&str> = starts.iter().filter_map(|s| s.group.as_deref()).collect();
        let has = |g: &str| names.contains(g);
        let grouped = starts.iter().any(|s| s.group.is_some());
        let ungrouped = starts.iter().any(|s| s.group.is_none());
        for (j, (t, target)) in raw.target.iter().zip(targets).enumerate() {
            let key = &t.get_ref().group;
            name(key)?;
            match (key, &target.group) {
                (Some(k), Some(g)) if !has(g) => {
                    return Err(self.err(
                        k.span(),
                        format!("target {} is for group `{g}`, which no [[sensor]] belongs to", j + 1),
                    ));
                }
                (None, _) if grouped && !ungrouped => {
                    return Err(self.err(
                        t.span(),
                        format!(
                            "target {} has no group, and every sensor has one: expected `group = \"NAME\"` naming the team that pursues it",
                            j + 1
                        ),
                    ));
                }
                _ => {}
            }
        }
        for (k, (r, _)) in routers.iter().enumerate() {
            name(&r.group)?;
            if let Some(g) = &r.group
                && !has(g.get_ref())
            {
                return Err(self.err(
                    g.span(),
                    format!("router {} serves group `{}`, which no [[sensor]] belongs to", k + 1, g.get_ref()),
                ));
            }
        }
        Ok(())
    }

    /// `[comms]` (docs/network.md): its keys, their ranges and defaults.
    fn comms(&self, c: &S<file::CommsTable>) -> Result<crate::network::CommsParams> {
        use crate::network::{BaseLink, CommsParams, LinkModel, PathLoss};
        let t = c.get_ref();
        let model_name = t.model.as_ref().map_or(file::CommsModelName::Disk, |m| *m.get_ref());
        let model = match (model_name, &t.path_loss) {
            (file::CommsModelName::Disk, Some(p)) => {
                return Err(self.err(p.span(), "[comms.path_loss] is only read with model = \"path_loss\""));
            }
            (file::CommsModelName::Disk, None) => LinkModel::Disk,
            (file::CommsModelName::PathLoss, p) => {
                let d = PathLoss::DEFAULT;
                let empty = file::PathLossTable {
                    tx_power_dbm: None,
                    ref_loss_db: None,
                    exponent: None,
                    obstacle_loss_db: None,
                    sensitivity_dbm: None,
                    fade_margin_db: None,
                };
                let p = p.as_ref().map_or(&empty, |p| p.get_ref());
                let any = |v: &Option<S<f64>>, default: f64| v.as_ref().map_or(default, |v| *v.get_ref());
                LinkModel::PathLoss(PathLoss {
                    tx_power_dbm: any(&p.tx_power_dbm, d.tx_power_dbm),
                    ref_loss_db: any(&p.ref_loss_db, d.ref_loss_db),
                    exponent: self.positive_or(&p.exponent, "path_loss exponent", d.exponent)?,
                    obstacle_loss_db: self.non_negative_or(
                        &p.obstacle_loss_db,
                        "obstacle_loss_db (dB)",
                        d.obstacle_loss_db,
                    )?,
                    sensitivity_dbm: any(&p.sensitivity_dbm, d.sensitivity_dbm),
                    fade_margin_db: self.positive_or(&p.fade_margin_db, "fade_margin_db (dB)", d.fade_margin_db)?,
                })
            }
        };
        let router_range = self.positive_or(&t.router_range, "router_range (m)", f64::INFINITY)?;
        let base_link = match (t.base_link.as_ref().map(|b| *b.get_ref()), &t.base_range) {
            (None | Some(file::BaseLinkName::Always), Some(r)) => {
                return Err(self.err(r.span(), "base_range is only read with base_link = \"range\""));
            }
            (None | Some(file::BaseLinkName::Always), None) => BaseLink::Always,
            (Some(file::BaseLinkName::Range), None) => {
                let span = t.base_link.as_ref().map_or(c.span(), |b| b.span());
                return Err(self.err(span, "base_link = \"range\" needs base_range (m), the router-base link's reach"));
            }
            (Some(file::BaseLinkName::Range), Some(r)) => BaseLink::Range(self.positive(r, "base_range (m)")?),
        };
        Ok(CommsParams {
            model,
            line_of_sight: t.line_of_sight.as_ref().is_some_and(|l| *l.get_ref()),
            sensor_height: self.non_negative_or(&t.sensor_height, "sensor_height (m)", CommsParams::SENSOR_HEIGHT)?,
            router_range,
            base_link,
        })
    }

    /// The counts of sensors, obstacles, targets and vertices are within
    /// the limits of docs/model.md §11, before anything is built from them.
    fn counts(&self, raw: &ScenarioFile) -> Result<()> {
        let tables = [
            ("[[sensor]] tables", raw.sensor.len(), MAX_SENSORS, raw.sensor.get(MAX_SENSORS).map(|t| t.span())),
            (
                "[[obstacle]] tables",
                raw.obstacle.len(),
                MAX_OBSTACLES,
                raw.obstacle.get(MAX_OBSTACLES).map(|t| t.span()),
            ),
            ("[[target]] tables", raw.target.len(), MAX_TARGETS, raw.target.get(MAX_TARGETS).map(|t| t.span())),
        ];
        for (what, n, max, span) in tables {
            if n > max {
                return Err(self.err(span.unwrap_or_default(), format!("{n} {what}, expected at most {max}")));
            }
        }
        let (sensors, obstacles) = (raw.sensor.len(), raw.obstacle.len());
        if sensors.saturating_mul(obstacles) > MAX_SENSOR_OBSTACLE_PAIRS {
            return Err(self.err(
                raw.sensors.span(),
                format!(
                    "{sensors} sensors and {obstacles} obstacles make {} sensor-obstacle pairs, expected at most {MAX_SENSOR_OBSTACLE_PAIRS:e}",
                    sensors * obstacles
                ),
            ));
        }
        let mut total = 0usize;
        for t in raw.obstacle.iter().chain(&raw.target) {
            if let Some(v) = &t.get_ref().vertices {
                let n = v.get_ref().len();
                total += n;
                if n > MAX_VERTICES {
                    return Err(
                        self.err(v.span(), format!("a polygon of {n} vertices, expected at most {MAX_VERTICES}"))
                    );
                }
                if total > MAX_TOTAL_VERTICES {
                    return Err(self.err(
                        v.span(),
                        format!("more than {MAX_TOTAL_VERTICES} polygon vertices in all, expected at most that many"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// A position or length is within [`MAX_COORDINATE`] (m).
    fn bounded(&self, span: Range<usize>, what: &str, values: &[f64]) -> Result<()> {
        match values.iter().find(|v| v.abs() > MAX_COORDINATE) {
            Some(v) => Err(self.err(
                span,
                format!("{what} has {v:e} m, expected magnitudes of at most {MAX_COORDINATE:e} m (1,000 km)"),
            )),
            None => Ok(()),
        }
    }

    fn workspace(&self, w: &file::WorkspaceTable) -> Result<Workspace> {
        let (min, max) = (DVec3::from_array(*w.min.get_ref()), DVec3::from_array(*w.max.get_ref()));
        self.bounded(w.min.span(), "workspace min", &min.to_array())?;
        self.bounded(w.max.span(), "workspace max", &max.to_array())?;
        for axis in 0..3 {
            if max[axis] - min[axis] < MIN_EXTENT && min[axis] < max[axis] {
                return Err(self.err(
                    w.max.span(),
                    format!(
                        "the workspace is {:e} m on axis {}, expected at least {MIN_EXTENT} m",
                        max[axis] - min[axis],
                        ["x", "y", "z"][axis]
                    ),
                ));
            }
        }
        for axis in 0..3 {
            if min[axis] >= max[axis] {
                return Err(self.err(
                    w.max.span(),
                    format!(
                        "workspace max must exceed min on every axis; axis {} has min {} >= max {}",
                        ["x", "y", "z"][axis],
                        min[axis],
                        max[axis]
                    ),
                ));
            }
        }
        Ok(Workspace { min, max, walls: w.walls.unwrap_or(true) })
    }

    /// A footprint and height from an `[[obstacle]]` or `[[target]]` table.
    fn prism(&self, table: &S<ShapeTable>, what: &str) -> Result<Prism> {
        let t = table.get_ref();
        let kind = *t.shape.get_ref();
        let kind_name = match kind {
            ShapeKind::Box => "box",
            ShapeKind::Circle => "circle",
            ShapeKind::Polygon => "polygon",
        };
        let not_for = |span: Range<usize>, key: &str| {
            self.err(span, format!("`{key}` does not apply to shape = \"{kind_name}\" ({what})"))
        };
        let missing = |key: &str| self.err(table.span(), format!("{what} of shape = \"{kind_name}\" needs `{key}`"));
        if let (Some(yaw), false) = (&t.yaw, kind == ShapeKind::Box) {
            return Err(self.err(yaw.span(), format!("`yaw` is only allowed on shape = \"box\", not on a {kind_name}")));
        }
        if kind != ShapeKind::Box
            && let Some(size) = &t.size
        {
            return Err(not_for(size.span(), "size"));
        }
        if kind != ShapeKind::Circle
            && let Some(r) = &t.radius
        {
            return Err(not_for(r.span(), "radius"));
        }
        if kind != ShapeKind::Polygon
            && let Some(v) = &t.vertices
        {
            return Err(not_for(v.span(), "vertices"));
        }
        if kind == ShapeKind::Polygon
            && let Some(c) = &t.center
        {
            return Err(not_for(c.span(), "center"));
        }
        for (span, key, values) in [
            (t.center.as_ref().map(|c| c.span()), "center", t.center.as_ref().map(|c| c.get_ref().to_vec())),
            (t.size.as_ref().map(|c| c.span()), "size", t.size.as_ref().map(|c| c.get_ref().to_vec())),
            (t.radius.as_ref().map(|c| c.span()), "radius", t.radius.as_ref().map(|c| vec![*c.get_ref()])),
            (t.height.as_ref().map(|c| c.span()), "height", t.height.as_ref().map(|c| vec![*c.get_ref()])),
            (
                t.vertices.as_ref().map(|c| c.span()),
                "vertices",
                t.vertices.as_ref().map(|c| c.get_ref().iter().flatten().copied().collect()),
            ),
        ] {
            if let (Some(span), Some(values)) = (span, values) {
                self.bounded(span, &format!("the {what}'s {key}"), &values)?;
            }
        }
        let footprint = match kind {
            ShapeKind::Box => {
                let center = t.center.as_ref().ok_or_else(|| missing("center"))?;
                let size = t.size.as_ref().ok_or_else(|| missing("size"))?;
                let [sx, sy] = *size.get_ref();
                if sx <= 0.0 || sy <= 0.0 {
                    return Err(self.err(size.span(), format!("box size must be > 0 on both axes, got [{sx}, {sy}]")));
                }
                let yaw = t.yaw.as_ref().map_or(0.0, |y| *y.get_ref());
                Shape::Box(OrientedBox::new(DVec2::from_array(*center.get_ref()), DVec2::new(sx, sy), yaw))
            }
            ShapeKind::Circle => {
                let center = t.center.as_ref().ok_or_else(|| missing("center"))?;
                let radius = t.radius.as_ref().ok_or_else(|| missing("radius"))?;
                let radius = self.positive(radius, "radius (m)")?;
                Shape::Circle { center: DVec2::from_array(*center.get_ref()), radius }
            }
            ShapeKind::Polygon => {
                let vertices = t.vertices.as_ref().ok_or_else(|| missing("vertices"))?;
                let points = vertices.get_ref().iter().map(|v| DVec2::from_array(*v)).collect();
                let polygon = ConvexPolygon::new(points)
                    .map_err(|e| self.err(vertices.span(), format!("{e}; expected a strictly convex polygon")))?;
                Shape::Polygon(polygon)
            }
        };
        let height = t.height.as_ref().ok_or_else(|| missing("height"))?;
        let height = self.positive(height, "height (m)")?;
        if what == "obstacle"
            && let Some(p) = &t.points
        {
            return Err(self.err(p.span(), "`points` is only allowed on a [[target]]"));
        }
        if what == "obstacle"
            && let Some(g) = &t.group
        {
            return Err(self.err(g.span(), "`group` is only allowed on a [[target]], [[sensor]] or [[router]]"));
        }
        Ok(Prism { footprint, height })
    }

    fn target(&self, table: &S<ShapeTable>, workspace: &Workspace, obstacles: &[Prism]) -> Result<Target> {
        let prism = self.prism(table, "target")?;
        let t = table.get_ref();
        let points = match &t.points {
            Some(p) => {
                let [a, b] = p.get_ref().map(DVec2::from_array);
                for q in [a, b] {
                    if !prism.footprint.contains(q, POINT_SLACK) {
                        return Err(self.err(
                            p.span(),
                            format!(
                                "target point ({}, {}) lies outside its target, expected points inside the footprint",
                                q.x, q.y
                            ),
                        ));
                    }
                }
                [a, b]
            }
            None => Target::default_points(&prism.footprint),
        };
        let span = t.points.as_ref().map_or(table.span(), |p| p.span());
        for q in points {
            if !workspace.contains_xy(q) {
                return Err(self.err(span.clone(), format!("target point ({}, {}) is outside the workspace", q.x, q.y)));
            }
        }
        if let Some(k) = obstacles.iter().position(|o| o.footprint.overlaps(&prism.footprint)) {
            return Err(self.err(
                table.span(),
                format!("target overlaps (or touches) obstacle {}, expected targets clear of every obstacle", k + 1),
            ));
        }
        let group = t.group.as_ref().map(|g| g.get_ref().clone());
        Ok(Target { prism, points, group })
    }

    fn sensor_params(&self, s: &file::SensorsTable, coverage_radius: f64) -> Result<SensorParams> {
        let sensing_distance = self.positive(&s.d_sens, "d_sens (m)")?;
        let collision_distance = self.positive(&s.d_col, "d_col (m)")?;
        let cohesion_radius =
            s.cohesion_radius.as_ref().map(|c| self.positive(c, "cohesion_radius (m)")).transpose()?;
        match (&s.cohesion_radius, cohesion_radius) {
            (Some(c), Some(radius)) if collision_distance >= radius => {
                return Err(self.err(
                    c.span(),
                    format!("cohesion_radius = {radius} m must be above d_col = {collision_distance} m, or the cases of eq. (10) overlap"),
                ));
            }
            (None, _) if collision_distance >= coverage_radius / 2.0 => {
                return Err(self.err(
                    s.d_col.span(),
                    format!("d_col = {collision_distance} m must be below coverage_radius / 2 = {} m (or a larger [sensors] cohesion_radius), or the cases of eq. (10) overlap", coverage_radius / 2.0),
                ));
            }
            _ => {}
        }
        let obstacle_distance = self.positive(&s.d_obj, "d_obj (m)")?;
        let beta = *s.beta.get_ref();
        if !(beta[0] > beta[1] && beta[1] > beta[2] && beta[2] > 0.0) {
            return Err(self.err(
                s.beta.span(),
                format!("beta must be strictly decreasing and positive (beta_1 > beta_2 > beta_3 > 0), got {beta:?}"),
            ));
        }
        let k0 = self.positive(&s.k0, "k0")?;
        let k1 = self.positive(&s.k1, "k1")?;
        let body_radius = self.positive(&s.body_radius, "body_radius (m)")?;
        let default_fov = FieldOfView::DEFAULT;
        let fov = match &s.fov {
            None => default_fov,
            Some(f) => {
                let f = f.get_ref();
                let range = self.positive_or(&f.range, "fov range (m)", default_fov.range)?;
                let half_angle = match &f.half_angle {
                    None => default_fov.half_angle,
                    Some(h) => {
                        let a = *h.get_ref();
                        if !(a > 0.0 && a <= std::f64::consts::PI) {
                            return Err(self.err(h.span(), format!("fov half_angle must be in (0, pi] rad, got {a}")));
                        }
                        a
                    }
                };
                FieldOfView { range, half_angle }
            }
        };
        let advance = s.advance.as_ref().map_or(AdvanceRule::All, |a| *a.get_ref());
        let limit = |v: &Option<S<f64>>, what| v.as_ref().map(|v| self.positive(v, what)).transpose();
        let limits = ActuatorLimits {
            v_max: limit(&s.v_max, "v_max (m/s)")?,
            a_max: limit(&s.a_max, "a_max (m/s^2)")?,
            omega_max: limit(&s.omega_max, "omega_max (rad/s)")?,
        };
        let guidance = s.guidance.as_ref().map_or(GuidanceMode::None, |g| *g.get_ref());
        let roadmap = self.roadmap(s.roadmap.as_ref())?;
        Ok(SensorParams {
            guidance,
            roadmap,
            sensing_distance,
            collision_distance,
            obstacle_distance,
            beta,
            k0,
            k1,
            body_radius,
            fov,
            advance,
            limits,
            cohesion_radius,
        })
    }

    /// `[sensors.roadmap]`, every key positive (docs/guidance.md).
    fn roadmap(&self, table: Option<&S<file::RoadmapTable>>) -> Result<RoadmapParams> {
        let d = RoadmapParams::DEFAULT;
        let Some(t) = table.map(|t| t.get_ref()) else { return Ok(d) };
        let margin = match &t.margin {
            None => d.margin,
            Some(m) if *m.get_ref() >= 0.0 => *m.get_ref(),
            Some(m) => return Err(self.err(m.span(), format!("roadmap margin (m) must be >= 0, got {}", m.get_ref()))),
        };
        Ok(RoadmapParams {
            margin,
            resolution: self.positive_or(&t.resolution, "roadmap resolution (m)", d.resolution)?,
            update_period: self.positive_or(&t.update_period, "roadmap update_period (s)", d.update_period)?,
            lookahead: self.positive_or(&t.lookahead, "roadmap lookahead (m)", d.lookahead)?,
            stall_time: self.positive_or(&t.stall_time, "roadmap stall_time (s)", d.stall_time)?,
            stall_progress: self.positive_or(&t.stall_progress, "roadmap stall_progress (m)", d.stall_progress)?,
        })
    }

    fn sensor_start(
        &self,
        table: &S<file::SensorTable>,
        index: usize,
        params: &SensorParams,
        workspace: &Workspace,
        obstacles: &[Prism],
        near_obstacles: &ObstacleGrid,
    ) -> Result<SensorStart> {
        let s = table.get_ref();
        let [x, y, heading] = *s.pose.get_ref();
        let position = DVec2::new(x, y);
        let n = index + 1;
        if !workspace.contains_xy(position) {
            return Err(self.err(s.pose.span(), format!("sensor {n} starts at ({x}, {y}), outside the workspace")));
        }
        // The first obstacle in file order that is too close, as a plain
        // scan would find it.
        let distance = |k: usize| obstacles[k].footprint.proximity(position).distance;
        if let Some(k) =
            near_obstacles.candidates(position).iter().map(|&k| k as usize).find(|&k| distance(k) < params.body_radius)
        {
            return Err(self.err(
                s.pose.span(),
                format!(
                    "sensor {n} starts {:.4} m from obstacle {}, inside it or closer than its body radius, expected at least {} m",
                    distance(k),
                    k + 1,
                    params.body_radius
                ),
            ));
        }
        if workspace.walls {
            let walls = workspace.wall_shapes();
            if let Some((wall, _)) = walls.iter().find(|(_, w)| w.proximity(position).distance < params.body_radius) {
                return Err(self.err(
                    s.pose.span(),
                    format!(
                        "sensor {n} starts closer than its body radius to the {} wall, expected at least {} m",
                        wall.name(),
                        params.body_radius
                    ),
                ));
            }
        }
        let speed = s.speed.as_ref().map_or(0.0, |v| *v.get_ref());
        if let (Some(v_max), Some(sp)) = (params.limits.v_max, &s.speed)
            && speed.abs() > v_max
        {
            return Err(
                self.err(sp.span(), format!("sensor {n} starts at speed {speed} m/s, above v_max = {v_max} m/s"))
            );
        }
        let group = s.group.as_ref().map(|g| g.get_ref().clone());
        Ok(SensorStart { position, heading: wrap_angle(heading), speed, group })
    }

    fn router(
        &self,
        r: &file::RouterTable,
        workspace: &Workspace,
        coverage_radius: f64,
        dt: f64,
    ) -> Result<RouterParams> {
        let position = DVec3::from_array(*r.position.get_ref());
        if !workspace.contains(position) {
            return Err(
                self.err(r.position.span(), "router starts outside the workspace, expected a point inside [min, max]")
            );
        }
        let velocity = r.velocity.as_ref().map_or(DVec3::ZERO, |v| DVec3::from_array(*v.get_ref()));
        if velocity.z != 0.0 {
            let span = r.velocity.as_ref().map(|v| v.span()).unwrap_or_default();
            return Err(self.err(
                span,
                format!("router vertical speed must be 0 (it flies at its initial altitude), got {}", velocity.z),
            ));
        }
        let (name, name_span) = r.controller.as_ref().map_or(("potential", 0..0), |c| (c.get_ref().as_str(), c.span()));
        // Every gain table in the file is checked (keys and values), whether
        // or not its router flies; the flown router's values are kept.
        let mut flown = None;
        for table_name in RouterSpec::NAMES {
            if let (Some(keys), Some(table)) = (RouterSpec::gain_keys(table_name), r.gain_table(table_name)) {
                let values = self.gains(table_name, keys, table)?;
                if table_name == name {
                    flown = Some(values);
                }
            }
        }
        let controller = match name {
            "lspi" => RouterSpec::Lspi(Box::new(self.lspi(r.lspi.as_ref(), dt, false)?)),
            _ => match RouterSpec::gain_keys(name) {
                Some(keys) => {
                    let values = flown.unwrap_or_else(|| keys.iter().map(|g| g.default).collect());
                    RouterSpec::with_gains(name, &values).expect("a registered router takes its own gains")
                }
                None => {
                    let names: Vec<String> = RouterSpec::NAMES.iter().map(|n| format!("`{n}`")).collect();
                    return Err(self
                        .err(name_span, format!("unknown controller `{name}`, expected one of {}", names.join(", "))));
                }
            },
        };
        let group = r.group.as_ref().map(|g| g.get_ref().clone());
        Ok(RouterParams { position, velocity, coverage_radius, controller, group })
    }

    /// The gain table `name = { ... }` of a built-in router: every key one
    /// of `keys`, every value > 0; missing keys take their defaults. The
    /// values come back in the order of `keys`.
    fn gains(&self, name: &str, keys: &[Gain], table: &S<file::GainTable>) -> Result<Vec<f64>> {
        if let Some((key, value)) = table.get_ref().iter().find(|(k, _)| keys.iter().all(|g| g.key != k.as_str())) {
            let expected: Vec<String> = keys.iter().map(|g| format!("`{}`", g.key)).collect();
            return Err(self.err(
                value.span(),
                format!("unknown key `{key}` in `{name}`, expected one of {}", expected.join(", ")),
            ));
        }
        keys.iter()
            .map(|g| self.positive_or(&table.get_ref().get(g.key).cloned(), &format!("{name} {}", g.key), g.default))
            .collect()
    }

    /// `[router.lspi]` (docs/lspi.md): the starting policy, the MDP (taken
    /// from the policy, where every key given must agree with it, or from
    /// the keys and their defaults for an untrained learner) and the
    /// learner. `training`: for `skyrelay train --config`, where `policy`
    /// defaults to `"none"` and learning is always on.
    fn lspi(&self, table: Option<&S<file::LspiTable>>, dt: f64, training: bool) -> Result<LspiSettings> {
        let empty = file::LspiTable::default();
        let table_span = table.map(|t| t.span()).unwrap_or_default();
        let t = table.map_or(&empty, |t| t.get_ref());

        let source = match t.policy.as_ref().map(|p| p.get_ref().as_str()) {
            None if training => PolicySource::Untrained,
            None | Some("builtin") => PolicySource::Builtin,
            Some("none") => PolicySource::Untrained,
            Some(path) => {
                let dir = self.path.parent().unwrap_or(Path::new(""));
                PolicySource::File(dir.join(path))
            }
        };
        let policy_span = t.policy.as_ref().map_or(table_span.clone(), |p| p.span());
        let policy = match &source {
            PolicySource::Builtin => Some(Policy::builtin().clone()),
            PolicySource::Untrained => None,
            PolicySource::File(path) => Some(
                Policy::load(path).map_err(|e| self.err(policy_span.clone(), format!("cannot use the policy: {e}")))?,
            ),
        };
        let learn = training || t.learn.as_ref().is_some_and(|l| *l.get_ref());
        if policy.is_none() && !learn {
            let span = t.learn.as_ref().map_or(policy_span.clone(), |l| l.span());
            return Err(self.err(
                span,
                "policy = \"none\" with learn = false would fly an untrained router, expected learn = true (or a trained policy)",
            ));
        }

        let mdp = match &policy {
            Some(p) => {
                self.lspi_keys_agree(t, &p.mdp)?;
                p.mdp.clone()
            }
            None => self.lspi_mdp(t)?,
        };
        // A decision period written in this file must fit the time grid; one
        // that comes from a policy is rounded to whole steps when flown
        // (LspiPilot::begin_episode), so a trained policy flies at any dt.
        if let Some(d) = &t.decision_period
            && steps_per_decision(mdp.decision_period, dt).is_none()
        {
            return Err(self.err(
                d.span(),
                format!(
                    "decision_period = {} s is not a whole number of steps of dt = {dt} s, expected a multiple of dt",
                    mdp.decision_period
                ),
            ));
        }

        // Learning on from a policy continues its training's K_theta,
        // beta_Gamma and exploration schedule unless told otherwise.
        let trained = policy.as_ref().and_then(|p| p.training.as_ref());
        let k_theta = match &t.k_theta {
            None => trained.map_or(LspiConfig::K_THETA, |t| t.k_theta.max(1)),
            Some(k) if *k.get_ref() >= 1 => *k.get_ref() as u64,
            Some(k) => return Err(self.err(k.span(), format!("k_theta must be an integer >= 1, got {}", k.get_ref()))),
        };
        let beta_gamma =
            self.positive_or(&t.beta_gamma, "beta_gamma", trained.map_or(LspiConfig::BETA_GAMMA, |t| t.beta_gamma))?;
        let epsilon = match (&t.epsilon, &policy) {
            (None, Some(p)) => Epsilon::continuing(p),
            _ => self.epsilon(t.epsilon.as_ref())?,
        };
        let solver = t.solver.as_ref().map_or(Solver::ShermanMorrison, |s| *s.get_ref());
        let forgetting = match &t.forgetting {
            None => 1.0,
            Some(f) if *f.get_ref() > 0.0 && *f.get_ref() <= 1.0 => *f.get_ref(),
            Some(f) => return Err(self.err(f.span(), format!("forgetting must be in (0, 1], got {}", f.get_ref()))),
        };
        let margin = match &t.shield_margin {
            None => LspiSettings::default_shield(policy.as_ref()).margin,
            Some(m) if (0.0..1.0).contains(m.get_ref()) => *m.get_ref(),
            Some(m) => {
                return Err(self.err(m.span(), format!("shield_margin must be in [0, 1), got {}", m.get_ref())));
            }
        };
        // On by default whenever the router flies (frozen or learning);
        // training, in simulation, explores freely unless told otherwise.
        let shield = t.shield.as_ref().map_or(!training, |s| *s.get_ref()).then_some(Shield { margin });
        let learner = LspiConfig { gamma: mdp.gamma, k_theta, beta_gamma, epsilon, solver, forgetting };
        // Learning on from a policy continues its statistics.
        let statistics = match &policy {
            Some(p) if learn => Some(Arc::new(
                p.learner_state()
                    .map_err(|e| self.err(policy_span.clone(), format!("cannot learn on from the policy: {e}")))?,
            )),
            _ => None,
        };
        let theta = policy.map(|p| p.theta.into());
        Ok(LspiSettings { mdp, theta, source, learn, learner, statistics, shield })
    }

    /// With a policy, every MDP key given must equal the policy's value.
    fn lspi_keys_agree(&self, t: &file::LspiTable, mdp: &RouterMdp) -> Result<()> {
        let axes = mdp.grid.axes();
        let centres: Vec<Vec<f64>> = axes.iter().map(|a| a.centres.clone()).collect();
        let widths: Vec<f64> = axes.iter().map(|a| a.width).collect();
        self.agrees("decision_period", &t.decision_period, &mdp.decision_period)?;
        self.agrees("accel", &t.accel, &mdp.accel)?;
        self.agrees("levels", &t.levels, &(mdp.levels as i64))?;
        self.agrees("velocity", &t.velocity, &mdp.velocity)?;
        self.agrees("gamma", &t.gamma, &mdp.gamma)?;
        self.agrees("mirror", &t.mirror, &mdp.mirror)?;
        self.agrees("reference", &t.reference, &mdp.reference)?;
        self.agrees("centres", &t.centres, &centres)?;
        self.agrees("widths", &t.widths, &widths)
    }

    /// `key`, when given, equals the policy's value.
    fn agrees<T: PartialEq + std::fmt::Debug>(&self, key: &str, given: &Option<S<T>>, policy: &T) -> Result<()> {
        match given {
            Some(g) if g.get_ref() != policy => {
                let show = |v: &T| format!("{v:?}").to_lowercase();
                Err(self.err(
                    g.span(),
                    format!(
                        "{key} = {} does not match the policy's {key} = {}; remove {key} to fly the policy as trained, or set policy = \"none\" to learn a new one",
                        show(g.get_ref()),
                        show(policy)
                    ),
                ))
            }
            _ => Ok(()),
        }
    }

    /// The MDP of an untrained learner: each key or its default.
    fn lspi_mdp(&self, t: &file::LspiTable) -> Result<RouterMdp> {
        let d = RouterMdp::defaults();
        let decision_period = self.positive_or(&t.decision_period, "decision_period (s)", d.decision_period)?;
        let accel = self.positive_or(&t.accel, "accel (m/s^2)", d.accel)?;
        let levels = match &t.levels {
            None => d.levels,
            Some(l) if (2..=MAX_LEVELS as i64).contains(l.get_ref()) => *l.get_ref() as usize,
            Some(l) => {
                return Err(self
                    .err(l.span(), format!("levels must be an integer from 2 to {MAX_LEVELS}, got {}", l.get_ref())));
            }
        };
        let velocity = t.velocity.as_ref().map_or(d.velocity, |v| *v.get_ref());
        let gamma = match &t.gamma {
            None => d.gamma,
            Some(g) if (0.0..1.0).contains(g.get_ref()) => *g.get_ref(),
            Some(g) => return Err(self.err(g.span(), format!("gamma must be in [0, 1), got {}", g.get_ref()))),
        };
        let mut axes = d.grid.axes().to_vec();
        if let Some(c) = &t.centres {
            if c.get_ref().len() != STATE_DIM {
                return Err(self.err(
                    c.span(),
                    format!("centres has {} lists, expected {STATE_DIM} (e_x, e_y, w_x, w_y)", c.get_ref().len()),
                ));
            }
            for (axis, centres) in axes.iter_mut().zip(c.get_ref()) {
                axis.centres.clone_from(centres);
            }
        }
        if let Some(w) = &t.widths {
            if w.get_ref().len() != STATE_DIM {
                return Err(self.err(
                    w.span(),
                    format!("widths has {} values, expected {STATE_DIM} (e_x, e_y, w_x, w_y)", w.get_ref().len()),
                ));
            }
            for (axis, width) in axes.iter_mut().zip(w.get_ref()) {
                axis.width = *width;
            }
        }
        let grid_span =
            t.centres.as_ref().map(|c| c.span()).or(t.widths.as_ref().map(|w| w.span())).unwrap_or_default();
        let grid = RbfGrid::new(axes).map_err(|e| self.err(grid_span.clone(), e.to_string()))?;
        let mirror = t.mirror.as_ref().map_or(d.mirror, |m| *m.get_ref());
        let reference = t.reference.as_ref().map_or(d.reference, |r| *r.get_ref());
        let mdp = RouterMdp { decision_period, accel, levels, velocity, grid, gamma, mirror, reference };
        check_mdp(&mdp).map_err(|e| self.err(grid_span, e.to_string()))?;
        Ok(mdp)
    }

    fn epsilon(&self, e: Option<&S<file::EpsilonTable>>) -> Result<Epsilon> {
        let d = Epsilon::DEFAULT;
        let Some(e) = e else {
            return Ok(d);
        };
        let span = e.span();
        let e = e.get_ref();
        let unit = |v: &Option<S<f64>>, name: &str, default: f64| -> Result<f64> {
            match v {
                None => Ok(default),
                Some(x) if (0.0..=1.0).contains(x.get_ref()) => Ok(*x.get_ref()),
                Some(x) => Err(self.err(x.span(), format!("epsilon {name} must be in [0, 1], got {}", x.get_ref()))),
            }
        };
        let start = unit(&e.start, "start", d.start)?;
        let min = unit(&e.min, "min", d.min.min(start))?;
        let decay = unit(&e.decay, "decay", d.decay)?;
        if decay == 0.0 {
            let span = e.decay.as_ref().map_or(span.clone(), |x| x.span());
            return Err(self.err(span, "epsilon decay must be in (0, 1], got 0"));
        }
        if min > start {
            let span = e.min.as_ref().map_or(span, |x| x.span());
            return Err(self.err(span, format!("epsilon min = {min} is above start = {start}, expected min <= start")));
        }
        Ok(Epsilon { start, min, decay })
    }

    fn reward(&self, r: Option<&file::RewardTable>) -> Result<RewardParams> {
        let d = RewardParams::PAPER;
        let Some(r) = r else {
            return Ok(d);
        };
        let weights = match &r.weights {
            None => d.weights,
            Some(w) => {
                let values = *w.get_ref();
                if values.iter().any(|x| *x < 0.0) {
                    return Err(self.err(w.span(), format!("reward weights must be >= 0, got {values:?}")));
                }
                values
            }
        };
        Ok(RewardParams {
            zeta: self.positive_or(&r.zeta, "reward zeta", d.zeta)?,
            tau: self.positive_or(&r.tau, "reward tau (m)", d.tau)?,
            weights,
        })
    }

    fn integrator(&self, i: Option<&file::IntegratorTable>) -> Result<IntegratorParams> {
        let d = IntegratorParams::DEFAULT;
        let Some(i) = i else {
            return Ok(d);
        };
        let method = i.method.as_ref().map_or(Method::Exact, |m| *m.get_ref());
        Ok(IntegratorParams {
            method,
            rtol: self.at_least(&i.rtol, "integrator rtol", MIN_RTOL, d.rtol)?,
            atol: self.at_least(&i.atol, "integrator atol", MIN_ATOL, d.atol)?,
        })
    }
}

/// Parses a `skyrelay train --config` file: one `[lspi]` table.
pub(super) fn parse_lspi_config(text: &str, path: &Path, dt: f64) -> Result<LspiSettings, ScenarioError> {
    let cx = Ctx { text, path, file_len: text.len(), overrides: &[] };
    let document = DeTable::parse(text).map_err(|e| cx.toml_error(&e))?;
    reject_non_finite(&cx, document.get_ref())?;
    let raw =
        file::LspiConfigFile::deserialize(toml::de::Deserializer::from(document)).map_err(|e| cx.toml_error(&e))?;
    cx.lspi(Some(&raw.lspi), dt, true)
}
