//! Reading a run directory back (docs/model.md §8, plus `scene.json`), for
//! plots and viewers: [`RunData::read`].
//!
//! Every file is checked as it is read; a missing, incomplete or corrupt
//! directory gives a [`RunDirError`] naming the file, and for a bad value
//! its line and column.

use crate::metrics::Summary;
use crate::output::{EVENTS_FILE, INCOMPLETE_FILE, SCENE_FILE, SUMMARY_FILE, TRAJECTORY_FILE};
use crate::scene::Scene;
use std::fs::{self, File};
use std::io::{self, BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// At most this many bytes of `scene.json`, `summary.json` or one line.
const MAX_SMALL_FILE: u64 = 64 << 20;
/// The largest `INCOMPLETE` note read (bytes).
const MAX_MARKER: u64 = 64 << 10;
/// The longest text quoted from a file in a message (characters).
pub const MAX_MESSAGE_CHARS: usize = 200;

/// Why a run directory could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunDirError {
    /// The path is not a directory.
    #[error("{}: not a run directory ({error})", .path.display())]
    NotADirectory {
        /// The path given.
        path: PathBuf,
        /// What the system said.
        error: String,
    },
    /// The run never finished (an `INCOMPLETE` marker is present).
    #[error("{}: the run is incomplete: {reason}", .path.display())]
    Incomplete {
        /// The marker.
        path: PathBuf,
        /// The marker's first line.
        reason: String,
    },
    /// A file could not be read.
    #[error("{}: {error}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        error: io::Error,
    },
    /// A file holds something other than expected.
    #[error("{}:{line}:{column}: {message}", .path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (characters).
        column: usize,
        /// What was found and what was expected.
        message: String,
    },
}

/// A sensor's recorded track.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SensorTrack {
    /// Position x (m), one per row.
    pub x: Vec<f64>,
    /// Position y (m).
    pub y: Vec<f64>,
    /// Heading (rad).
    pub theta: Vec<f64>,
    /// Covered by the router (Def. 3.1).
    pub covered: Vec<bool>,
    /// A path to the base station (docs/network.md): `s{i}_connected` in a
    /// run with a network, else equal to `covered`.
    pub connected: Vec<bool>,
}

/// The columns of `trajectory.csv` that plots and viewers use, one entry per
/// row.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Time (s), strictly increasing.
    pub t: Vec<f64>,
    /// One track per sensor.
    pub sensors: Vec<SensorTrack>,
    /// Router position (m): `r_x`, `r_y`, `r_z` (`r1_x`, ... with a
    /// network).
    pub router: [Vec<f64>; 3],
    /// The positions of routers 2, 3, ... (m), in a run with several.
    pub other_routers: Vec<[Vec<f64>; 3]>,
    /// Connected components per row (1 without a network).
    pub components: Vec<u32>,
    /// Algebraic connectivity per row; empty without a network.
    pub lambda2: Vec<f64>,
    /// Per team, its current target per row (`g{k}_target`, 1-based, 0
    /// once done); empty without groups.
    pub team_targets: Vec<Vec<u32>>,
    /// Network connected (Def. 3.3).
    pub connected: Vec<bool>,
    /// Router reward `Upsilon` (eq. 18).
    pub reward: Vec<f64>,
    /// Current target, 1-based; 0 once the mission is complete.
    pub target: Vec<u32>,
}

impl Trajectory {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The distance in the xy plane from the router to sensor `i` (0-based)
    /// at row `k` (m): `rho_r` of Def. 3.1.
    pub fn router_distance(&self, i: usize, k: usize) -> f64 {
        let s = &self.sensors[i];
        (s.x[k] - self.router[0][k]).hypot(s.y[k] - self.router[1][k])
    }

    /// Every router's position track (m), router 1 first.
    pub fn routers(&self) -> impl Iterator<Item = &[Vec<f64>; 3]> {
        std::iter::once(&self.router).chain(&self.other_routers)
    }

    /// Router `r`'s (0-based) xy distance to sensor `i` at row `k` (m).
    pub fn router_distance_of(&self, r: usize, i: usize, k: usize) -> f64 {
        let q = if r == 0 { &self.router } else { &self.other_routers[r - 1] };
        let s = &self.sensors[i];
        (s.x[k] - q[0][k]).hypot(s.y[k] - q[1][k])
    }

    /// The row at or just before time `t` (s); the first row before it.
    pub fn row_at(&self, t: f64) -> usize {
        self.t.partition_point(|&x| x <= t).saturating_sub(1)
    }
}

/// One line of `events.jsonl`.
#[derive(Debug, Clone, PartialEq)]
pub struct EventLine {
    /// Time (s).
    pub t: f64,
    /// `kind`, e.g. `target_measured`.
    pub kind: String,
    /// The whole object, for its other fields.
    pub fields: serde_json::Map<String, serde_json::Value>,
}

/// A whole run directory, read and checked.
#[derive(Debug, Clone)]
pub struct RunData {
    /// The directory.
    pub dir: PathBuf,
    /// `scene.json`.
    pub scene: Scene,
    /// `trajectory.csv`.
    pub trajectory: Trajectory,
    /// `events.jsonl`.
    pub events: Vec<EventLine>,
    /// `summary.json`.
    pub summary: Summary,
    /// `guidance.csv` and `paths.csv`, for a run with roadmap guidance.
    pub guidance: Option<crate::guidance::GuidanceLog>,
}

impl RunData {
    /// The current target (1-based, 0 once done) at row `k` of the team
    /// that pursues target `j` (0-based): the `target` column without
    /// groups.
    pub fn current_target_for(&self, j: usize, k: usize) -> u32 {
        let team = self.scene.network.as_ref().map(|n| n.target_teams[j]);
        match team.and_then(|g| self.trajectory.team_targets.get(g)) {
            Some(track) => track[k],
            None => self.trajectory.target[k],
        }
    }

    /// In a run with a network, the network at row `k`, recomputed from the
    /// positions ([`crate::network::Network::evaluate`]), and the links that
    /// line of sight blocked (they would hold without it).
    pub fn links_at(&self, k: usize) -> Option<(crate::network::NetworkState, Vec<crate::network::Link>)> {
        use crate::agent::{MobileRouter, MobileSensor};
        use crate::environment::Prism;
        use crate::network::{CommsParams, Network, NetworkState, Positions};
        let (scene, trajectory) = (&self.scene, &self.trajectory);
        let net = scene.network.as_ref()?;
        let routers: Vec<MobileRouter> = trajectory
            .routers()
            .map(|q| MobileRouter {
                position: glam::DVec3::new(q[0][k], q[1][k], q[2][k]),
                velocity: glam::DVec3::ZERO,
            })
            .collect();
        let sensors: Vec<MobileSensor> = trajectory
            .sensors
            .iter()
            .map(|s| MobileSensor { position: glam::DVec2::new(s.x[k], s.y[k]), heading: s.theta[k], speed: 0.0 })
            .collect();
        let obstacles: Vec<Prism> = scene
            .obstacles
            .iter()
            .filter_map(|o| Some(Prism { footprint: o.footprint.shape()?, height: o.height }))
            .collect();
        let radii: Vec<f64> = net.routers.iter().map(|r| r.coverage_radius).collect();
        let at = Positions {
            base: glam::DVec3::from_array(scene.base_station),
            routers: &routers,
            coverage_radii: &radii,
            sensors: &sensors,
            obstacles: &obstacles,
        };
        let params = net.comms_params();
        let mut state = NetworkState::default();
        Network::new(params).evaluate(&at, &mut state);
        let mut blocked = Vec::new();
        if params.line_of_sight {
            let mut open = NetworkState::default();
            Network::new(CommsParams { line_of_sight: false, ..params }).evaluate(&at, &mut open);
            blocked =
                open.links.into_iter().filter(|l| !state.links.iter().any(|m| m.a == l.a && m.b == l.b)).collect();
        }
        Some((state, blocked))
    }

    /// Reads the run directory `dir`.
    pub fn read(dir: &Path) -> Result<RunData, RunDirError> {
        match fs::metadata(dir) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => return Err(RunDirError::NotADirectory { path: dir.into(), error: "not a directory".into() }),
            Err(e) => return Err(RunDirError::NotADirectory { path: dir.into(), error: e.to_string() }),
        }
        let marker = dir.join(INCOMPLETE_FILE);
        // Whatever it is (a dangling link, a FIFO, /dev/zero), a marker
        // means incomplete; its note is read only from a small regular file.
        if fs::symlink_metadata(&marker).is_ok() {
            let reason = match crate::fsio::read_input(&marker, MAX_MARKER) {
                Ok(bytes) => {
                    let text = String::from_utf8_lossy(&bytes);
                    let first = text.lines().next().unwrap_or("marked INCOMPLETE");
                    first.chars().take(MAX_MESSAGE_CHARS).collect()
                }
                Err(e) => format!("marked INCOMPLETE (its note cannot be read: {e})"),
            };
            return Err(RunDirError::Incomplete { path: marker, reason });
        }
        let scene_path = dir.join(SCENE_FILE);
        let scene: Scene = read_json(&scene_path)?;
        if let Err(problem) = scene.check() {
            return Err(RunDirError::Invalid { path: scene_path, line: 1, column: 1, message: problem.to_string() });
        }
        let summary_path = dir.join(SUMMARY_FILE);
        let summary: Summary = read_json(&summary_path)?;
        let trajectory = read_trajectory(&dir.join(TRAJECTORY_FILE), &scene)?;
        let events = read_events(&dir.join(EVENTS_FILE))?;
        let guidance = read_guidance(dir)?;
        let run = RunData { dir: dir.to_path_buf(), scene, trajectory, events, summary, guidance };
        if let Some(message) = run.disagreement() {
            return Err(RunDirError::Invalid { path: summary_path, line: 1, column: 1, message });
        }
        Ok(run)
    }

    /// What the files of a run directory say that the others contradict, if
    /// anything: a trajectory cut short or thinned beyond its summary, a
    /// summary of another scenario, step or team, events after the end.
    fn disagreement(&self) -> Option<String> {
        let (s, scene, tr) = (&self.summary, &self.scene, &self.trajectory);
        let last = *tr.t.last().expect("read_trajectory refuses an empty trajectory");
        if s.scenario != scene.scenario || s.dt != scene.dt {
            return Some(format!(
                "the summary is of scenario {:?} at dt = {} s, scene.json of {:?} at dt = {} s",
                s.scenario, s.dt, scene.scenario, scene.dt
            ));
        }
        if s.coverage_fraction.len() != scene.sensors || s.target_times.len() != scene.targets.len() {
            return Some(format!(
                "the summary has {} sensors and {} targets, scene.json {} and {}",
                s.coverage_fraction.len(),
                s.target_times.len(),
                scene.sensors,
                scene.targets.len()
            ));
        }
        // The last row is always recorded, at t = steps dt exactly (the
        // decimal clock's time, `crate::clock`).
        if last != s.sim_time || s.sim_time != crate::clock::Clock::new(s.dt).time(s.steps) {
            return Some(format!(
                "the summary says {} steps ({} s) but the trajectory ends at t = {last} s: it is cut short or from another run",
                s.steps, s.sim_time
            ));
        }
        if tr.len() > s.steps + 1 {
            return Some(format!(
                "{} trajectory rows for {} steps, expected at most {}",
                tr.len(),
                s.steps,
                s.steps + 1
            ));
        }
        if let Some(e) = self.events.iter().find(|e| e.t > s.sim_time) {
            return Some(format!("an event at t = {} s, after the run's end at {} s", e.t, s.sim_time));
        }
        let fractions = [s.connected_fraction].into_iter().chain(s.coverage_fraction.iter().copied());
        if fractions.clone().any(|f| !(0.0..=1.0).contains(&f)) {
            return Some("a fraction of the summary lies outside [0, 1]".into());
        }
        None
    }
}

fn open(path: &Path) -> Result<File, RunDirError> {
    crate::fsio::open_input(path)
        .map(|(file, _)| file)
        .map_err(|error| RunDirError::Io { path: path.to_path_buf(), error })
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, RunDirError> {
    let bytes = crate::fsio::read_input(path, MAX_SMALL_FILE)
        .map_err(|error| RunDirError::Io { path: path.to_path_buf(), error })?;
    serde_json::from_slice(&bytes).map_err(|e| RunDirError::Invalid {
        path: path.to_path_buf(),
        line: e.line().max(1),
        column: e.column().max(1),
        message: format!(
            "{}; expected the {} that skyrelay run writes",
            json_message(&e),
            path.file_name().unwrap_or_default().to_string_lossy()
        ),
    })
}

/// serde_json's message without its " at line L column C" (the error
/// carries the position already).
fn json_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    text.split(" at line ").next().unwrap_or_default().to_string()
}

/// Reads one line into `buf` (without its newline); `false` at the end.
fn next_line(reader: &mut impl BufRead, buf: &mut String, path: &Path, line: usize) -> Result<bool, RunDirError> {
    buf.clear();
    let n = reader.by_ref().take(MAX_SMALL_FILE).read_line(buf).map_err(|error| RunDirError::Io {
        path: path.to_path_buf(),
        error: io::Error::new(error.kind(), format!("line {line}: {error}")),
    })?;
    if buf.ends_with('\n') {
        buf.pop();
        if buf.ends_with('\r') {
            buf.pop();
        }
    }
    Ok(n > 0)
}

/// Reads `trajectory.csv`: the header must be docs/model.md §8's for the
/// scene's sensor count, every row complete, numbers finite, flags 0 or 1,
/// time strictly increasing and the target index within the scene's.
fn read_trajectory(path: &Path, scene: &Scene) -> Result<Trajectory, RunDirError> {
    let mut reader = BufReader::with_capacity(1 << 20, open(path)?);
    let invalid =
        |line, column, message: String| RunDirError::Invalid { path: path.to_path_buf(), line, column, message };
    let sensors = scene.sensors;
    let mut buf = String::new();
    if !next_line(&mut reader, &mut buf, path, 1)? {
        return Err(invalid(1, 1, "the file is empty, expected the header row".into()));
    }
    let layout = scene.layout();
    let header = layout.header();
    if buf != header {
        let column = buf.chars().zip(header.chars()).take_while(|(a, b)| a == b).count() + 1;
        return Err(invalid(
            1,
            column,
            format!("unexpected header, expected docs/model.md §8's for {sensors} sensors: {header}"),
        ));
    }
    let columns = layout.width();
    // Column indices, from the one definition of the layout: sensor `i`'s
    // are its first column plus these offsets.
    let offset = |name| layout.sensor_column(0, name) - layout.sensor_column(0, "x");
    let (y_offset, theta_offset, covered_offset) = (offset("y"), offset("theta"), offset("covered"));
    let router_columns: Vec<[usize; 3]> =
        (0..layout.routers).map(|r| ["x", "y", "z"].map(|c| layout.router_column(r, c))).collect();
    let connected_offset = layout.network.then(|| offset("connected"));
    let network_columns = layout.network.then(|| (layout.tail_column("components"), layout.tail_column("lambda2")));
    let team_columns: Vec<usize> = (0..layout.teams).map(|g| layout.team_target_column(g)).collect();
    let (connected, reward, target_column) =
        (layout.tail_column("connected"), layout.tail_column("reward"), layout.tail_column("target"));
    let mut tr = Trajectory {
        sensors: vec![SensorTrack::default(); sensors],
        other_routers: vec![Default::default(); layout.routers.saturating_sub(1)],
        team_targets: vec![Vec::new(); layout.teams],
        ..Trajectory::default()
    };
    let mut values = Vec::with_capacity(columns);
    let mut line = 1;
    while next_line(&mut reader, &mut buf, path, line + 1)? {
        line += 1;
        values.clear();
        let mut column = 1;
        for field in buf.split(',') {
            let value = field.parse::<f64>().ok().filter(|v| v.is_finite());
            let Some(value) = value else {
                let shown: String = field.chars().take(MAX_MESSAGE_CHARS).collect();
                let cut = if shown.len() < field.len() { "..." } else { "" };
                return Err(invalid(line, column, format!("expected a finite number, found {shown:?}{cut}")));
            };
            values.push((value, column));
            column += field.chars().count() + 1;
        }
        if values.len() != columns {
            return Err(invalid(line, column - 1, format!("{} fields, expected {columns}", values.len())));
        }
        let flag = |c: usize| match values[c] {
            (0.0, _) => Ok(false),
            (1.0, _) => Ok(true),
            (v, col) => Err(invalid(line, col, format!("expected a flag 0 or 1, found {v}"))),
        };
        let (t, _) = values[0];
        if tr.t.last().is_some_and(|&prev| t <= prev) {
            return Err(invalid(line, 1, format!("time {t} s does not come after the previous row's")));
        }
        tr.t.push(t);
        for (i, s) in tr.sensors.iter_mut().enumerate() {
            let base = layout.sensor_column(i, "x");
            s.x.push(values[base].0);
            s.y.push(values[base + y_offset].0);
            s.theta.push(values[base + theta_offset].0);
            let covered = flag(base + covered_offset)?;
            s.covered.push(covered);
            s.connected.push(match connected_offset {
                Some(o) => flag(base + o)?,
                None => covered,
            });
        }
        for (r, columns) in router_columns.iter().enumerate() {
            let track = if r == 0 { &mut tr.router } else { &mut tr.other_routers[r - 1] };
            for (axis, &c) in track.iter_mut().zip(columns) {
                axis.push(values[c].0);
            }
        }
        match network_columns {
            Some((components, lambda2)) => {
                let (n, col) = values[components];
                if n.fract() != 0.0 || n < 1.0 {
                    return Err(invalid(line, col, format!("components {n}, expected a whole number >= 1")));
                }
                tr.components.push(n as u32);
                tr.lambda2.push(values[lambda2].0);
            }
            None => tr.components.push(1),
        }
        tr.connected.push(flag(connected)?);
        tr.reward.push(values[reward].0);
        let (target, col) = values[target_column];
        if target.fract() != 0.0 || target < 0.0 || target > scene.targets.len() as f64 {
            return Err(invalid(line, col, format!("target {target}, expected 0 to {}", scene.targets.len())));
        }
        tr.target.push(target as u32);
        for (track, &c) in tr.team_targets.iter_mut().zip(&team_columns) {
            let (target, col) = values[c];
            if target.fract() != 0.0 || target < 0.0 || target > scene.targets.len() as f64 {
                return Err(invalid(line, col, format!("target {target}, expected 0 to {}", scene.targets.len())));
            }
            track.push(target as u32);
        }
    }
    if tr.is_empty() {
        return Err(invalid(line + 1, 1, "no rows after the header, expected at least one".into()));
    }
    Ok(tr)
}

/// Reads `events.jsonl`: one JSON object per line with a number `t` and a
/// string `kind`.
/// The guide's files when the run has them (both or neither).
fn read_guidance(dir: &Path) -> Result<Option<crate::guidance::GuidanceLog>, RunDirError> {
    use crate::guidance::{GUIDANCE_FILE, GuidanceLog, PATHS_FILE};
    let (updates, paths) = (dir.join(GUIDANCE_FILE), dir.join(PATHS_FILE));
    if fs::symlink_metadata(&updates).is_err() {
        return Ok(None);
    }
    let read = |path: &Path| -> Result<String, RunDirError> {
        let bytes = crate::fsio::read_input(path, MAX_SMALL_FILE).map_err(|e| RunDirError::Invalid {
            path: path.to_path_buf(),
            line: 1,
            column: 1,
            message: e.to_string(),
        })?;
        String::from_utf8(bytes).map_err(|_| RunDirError::Invalid {
            path: path.to_path_buf(),
            line: 1,
            column: 1,
            message: "not UTF-8 text".into(),
        })
    };
    let (u, p) = (read(&updates)?, read(&paths)?);
    GuidanceLog::parse(&u, &p).map(Some).map_err(|(file, line, message)| RunDirError::Invalid {
        path: dir.join(file),
        line,
        column: 1,
        message,
    })
}

fn read_events(path: &Path) -> Result<Vec<EventLine>, RunDirError> {
    let mut reader = BufReader::new(open(path)?);
    let mut buf = String::new();
    let mut events = Vec::new();
    let mut line = 0;
    while next_line(&mut reader, &mut buf, path, line + 1)? {
        line += 1;
        let invalid =
            |column, message: String| RunDirError::Invalid { path: path.to_path_buf(), line, column, message };
        let value: serde_json::Value = serde_json::from_str(&buf).map_err(|e| {
            invalid(e.column().max(1), format!("{}; expected one JSON object a line", json_message(&e)))
        })?;
        let serde_json::Value::Object(fields) = value else {
            return Err(invalid(1, "expected a JSON object".into()));
        };
        let t = fields.get("t").and_then(|t| t.as_f64());
        let kind = fields.get("kind").and_then(|k| k.as_str()).map(str::to_string);
        let (Some(t), Some(kind)) = (t, kind) else {
            return Err(invalid(1, "expected an object with a number \"t\" and a string \"kind\"".into()));
        };
        events.push(EventLine { t, kind, fields });
    }
    Ok(events)
}
