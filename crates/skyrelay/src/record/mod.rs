//! Recording a run (docs/model.md §8). Recorders are sinks: the simulator
//! tells each the run's [`RunLayout`] before the first row, then pushes each
//! [`Event`] as it happens and one [`Frame`] per recorded step; a recorder
//! may stop the run ([`Flow::Stop`]) and reports which sink failed
//! ([`RecordError`]). Nothing in the step loop knows about files.
//!
//! Recorders: [`MemoryRecorder`], [`CsvRecorder`] (`trajectory.csv`, whose
//! columns [`TrajectoryLayout`] defines once; [`CsvThread`] writes the same
//! bytes from a thread of its own), [`EventLog`]
//! (`events.jsonl`), [`EveryKth`] (thinning) and
//! [`crate::metrics::SummaryRecorder`] (`summary.json`); a tuple of
//! recorders is a recorder that feeds each in turn.

use crate::agent::SensorId;
use crate::environment::{ObstacleId, TargetId};
use crate::geometry::Wall;
use glam::DVec3;
use serde::ser::{Serialize, SerializeMap, Serializer};
use std::io::{self, Write};

mod csv;
pub use csv::{CsvRecorder, CsvThread};

/// The files of a run directory (docs/model.md §8): the trajectory.
pub const TRAJECTORY_FILE: &str = "trajectory.csv";
/// Events, one JSON object per line.
pub const EVENTS_FILE: &str = "events.jsonl";
/// The static world of the run, for plots and viewers ([`crate::scene`]).
pub const SCENE_FILE: &str = "scene.json";
/// Run metrics; written last.
pub const SUMMARY_FILE: &str = "summary.json";
/// Present while a run is written, and after one that did not finish.
pub const INCOMPLETE_FILE: &str = "INCOMPLETE";

/// What a run will record, told to every recorder before the first row.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLayout {
    /// Scenario name.
    pub scenario: String,
    /// Integration method's name.
    pub integrator: String,
    /// Control step (s).
    pub dt: f64,
    /// `N`: the last step index if the run is not stopped early (rows
    /// `0..=N`).
    pub steps: usize,
    /// Number of targets.
    pub targets: usize,
    /// The trajectory's columns.
    pub trajectory: TrajectoryLayout,
    /// The router controllers' names, in router order.
    pub controllers: Vec<String>,
    /// Each controller's [`crate::router::RouterController::policy_checksum`].
    pub policies: Vec<Option<String>>,
}

/// The columns of `trajectory.csv` (docs/model.md §8), defined once for the
/// writer, the run-directory reader and size estimates: `t`, then ten
/// columns per sensor `s{i}_x, s{i}_y, s{i}_theta, s{i}_v, s{i}_a,
/// s{i}_omega, s{i}_eta_t, s{i}_eta_c, s{i}_eta_o, s{i}_covered`, then nine
/// per router (`r_x ... r_uz`), then `connected, reward, target`.
///
/// A run with a network (docs/network.md, "Outputs") adds `s{i}_connected`
/// after each sensor's `covered`, names every router `r{k}_` (`r1_x`, ...),
/// and ends `connected, components, lambda2, reward, target`, then
/// `g{k}_target` per team when the scenario has groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrajectoryLayout {
    /// Number of sensors `L`.
    pub sensors: usize,
    /// Number of routers.
    pub routers: usize,
    /// Whether the network's columns are written.
    pub network: bool,
    /// Number of `g{k}_target` columns (the teams of a scenario with
    /// groups; 0 without).
    pub teams: usize,
}

impl TrajectoryLayout {
    /// A sensor's columns, after its `s{i}_` prefix.
    pub const SENSOR_COLUMNS: [&'static str; 10] =
        ["x", "y", "theta", "v", "a", "omega", "eta_t", "eta_c", "eta_o", "covered"];
    /// The sensor column a network adds.
    pub const SENSOR_NETWORK_COLUMN: &'static str = "connected";
    /// A router's columns, after its `r_` (or `r{k}_`) prefix.
    pub const ROUTER_COLUMNS: [&'static str; 9] = ["x", "y", "z", "vx", "vy", "vz", "ux", "uy", "uz"];
    /// The columns after the routers'.
    pub const TAIL_COLUMNS: [&'static str; 3] = ["connected", "reward", "target"];
    /// The columns after the routers' in a run with a network (then the
    /// teams' `g{k}_target`).
    pub const NETWORK_TAIL_COLUMNS: [&'static str; 5] = ["connected", "components", "lambda2", "reward", "target"];

    /// The paper model's layout of `sensors` sensors and one router.
    pub fn paper(sensors: usize) -> Self {
        TrajectoryLayout { sensors, routers: 1, network: false, teams: 0 }
    }

    fn sensor_width(&self) -> usize {
        Self::SENSOR_COLUMNS.len() + usize::from(self.network)
    }

    fn tail(&self) -> &'static [&'static str] {
        if self.network { &Self::NETWORK_TAIL_COLUMNS } else { &Self::TAIL_COLUMNS }
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        1 + self.sensor_width() * self.sensors
            + Self::ROUTER_COLUMNS.len() * self.routers
            + self.tail().len()
            + self.teams
    }

    /// The column names, in order.
    pub fn columns(&self) -> Vec<String> {
        let mut cols = Vec::with_capacity(self.width());
        cols.push("t".to_string());
        for i in 1..=self.sensors {
            cols.extend(Self::SENSOR_COLUMNS.iter().map(|c| format!("s{i}_{c}")));
            if self.network {
                cols.push(format!("s{i}_{}", Self::SENSOR_NETWORK_COLUMN));
            }
        }
        for k in 1..=self.routers {
            let prefix = if k == 1 && !self.network { "r".to_string() } else { format!("r{k}") };
            cols.extend(Self::ROUTER_COLUMNS.iter().map(|c| format!("{prefix}_{c}")));
        }
        cols.extend(self.tail().iter().map(|c| c.to_string()));
        cols.extend((1..=self.teams).map(|g| format!("g{g}_target")));
        cols
    }

    /// The index of sensor `i`'s (0-based) column `name` (one of
    /// [`Self::SENSOR_COLUMNS`], or `connected` with a network).
    pub fn sensor_column(&self, i: usize, name: &str) -> usize {
        let c = Self::SENSOR_COLUMNS
            .iter()
            .position(|n| *n == name)
            .or_else(|| (self.network && name == Self::SENSOR_NETWORK_COLUMN).then_some(Self::SENSOR_COLUMNS.len()))
            .expect("a sensor column");
        1 + self.sensor_width() * i + c
    }

    /// The index of router `k`'s (0-based) column `name` (one of
    /// [`Self::ROUTER_COLUMNS`]).
    pub fn router_column(&self, k: usize, name: &str) -> usize {
        let c = Self::ROUTER_COLUMNS.iter().position(|n| *n == name).expect("a router column");
        1 + self.sensor_width() * self.sensors + Self::ROUTER_COLUMNS.len() * k + c
    }

    /// The index of the column `name` after the routers' (one of
    /// [`Self::TAIL_COLUMNS`], or of [`Self::NETWORK_TAIL_COLUMNS`] with a
    /// network).
    pub fn tail_column(&self, name: &str) -> usize {
        let c = self.tail().iter().position(|n| *n == name).expect("a tail column");
        1 + self.sensor_width() * self.sensors + Self::ROUTER_COLUMNS.len() * self.routers + c
    }

    /// The index of team `g`'s (0-based) `g{g+1}_target` column.
    pub fn team_target_column(&self, g: usize) -> usize {
        assert!(g < self.teams, "a team's column");
        self.width() - self.teams + g
    }

    /// The header line (without its newline).
    pub fn header(&self) -> String {
        self.columns().join(",")
    }

    /// The largest number of bytes one row can take: 24 per value (the
    /// longest shortest-round-trip double, 23 characters, and its comma or
    /// the newline).
    pub fn max_row_bytes(&self) -> usize {
        24 * self.width()
    }
}

/// A recorder that failed, and why.
#[derive(Debug, thiserror::Error)]
#[error("{sink}: {error}")]
pub struct RecordError {
    /// Which sink: a file name such as `trajectory.csv`, or a recorder's
    /// own name.
    pub sink: String,
    /// The underlying failure.
    pub error: io::Error,
}

impl RecordError {
    /// `error` in the sink `sink`.
    pub fn new(sink: &str, error: io::Error) -> Self {
        RecordError { sink: sink.to_string(), error }
    }
}

/// Whether the run goes on after a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[must_use]
pub enum Flow {
    /// Record the next step.
    Continue,
    /// End the run after this row.
    Stop,
}

impl Flow {
    /// `Stop` if either says so.
    pub fn and(self, other: Flow) -> Flow {
        if self == Flow::Stop || other == Flow::Stop { Flow::Stop } else { Flow::Continue }
    }
}

/// One sensor's columns of a trajectory row.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorFrame {
    /// Position x (m).
    pub x: f64,
    /// Position y (m).
    pub y: f64,
    /// Heading (rad).
    pub theta: f64,
    /// Speed (m/s).
    pub v: f64,
    /// Applied acceleration (m/s^2).
    pub a: f64,
    /// Applied angular velocity (rad/s).
    pub omega: f64,
    /// `eta_t` of Algorithm 1.
    pub eta_t: f64,
    /// `eta_c` of Algorithm 1.
    pub eta_c: f64,
    /// `eta_o` of Algorithm 1.
    pub eta_o: f64,
    /// Linked to a router (Def. 3.2: inside a coverage disk, under the
    /// default model).
    pub covered: bool,
    /// A path to the base station (docs/network.md); equal to `covered`
    /// under the paper's model, where every router reaches the base.
    pub connected: bool,
}

/// The router's columns of a trajectory row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouterFrame {
    /// Position (m).
    pub position: DVec3,
    /// Velocity (m/s).
    pub velocity: DVec3,
    /// Applied acceleration `u_r` (m/s^2).
    pub input: DVec3,
}

/// One recorded step: the state at `t_k` and the controls applied from it.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Step index `k`.
    pub step: usize,
    /// `t_k = k dt` (s).
    pub t: f64,
    /// Per sensor, in order.
    pub sensors: &'a [SensorFrame],
    /// Per router, in order.
    pub routers: &'a [RouterFrame],
    /// Def. 3.3: every sensor covered.
    pub connected: bool,
    /// `Upsilon_k`, eq. (18).
    pub reward: f64,
    /// The current target, `None` once the mission is complete.
    pub target: Option<TargetId>,
    /// Smallest `rho_o - body_radius` over sensors, obstacles and walls (m);
    /// `None` when there is nothing to clear.
    pub min_clearance: Option<f64>,
    /// Smallest distance between two sensors (m); `None` with one sensor.
    pub min_separation: Option<f64>,
    /// Whether this is the run's last row (`k = N`, or the first complete
    /// row with `stop_when_done`).
    pub last: bool,
    /// The network's columns, in a run with a network.
    pub network: Option<NetworkFrame<'a>>,
}

/// The network's part of a row (docs/network.md, "Outputs").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetworkFrame<'a> {
    /// Connected components of the graph of base, routers and sensors.
    pub components: usize,
    /// Its algebraic connectivity (0 when disconnected).
    pub lambda2: f64,
    /// Per team, its current target (`None` once done); empty without
    /// groups.
    pub team_targets: &'a [Option<TargetId>],
    /// Per team, whether every one of its sensors has a path to the base.
    pub team_connected: &'a [bool],
    /// Per router, whether it has a path to the base.
    pub router_connected: &'a [bool],
}

/// What a collision is with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// An obstacle.
    Obstacle(ObstacleId),
    /// A wall.
    Wall(Wall),
    /// Another sensor (the one with the larger index).
    Sensor(SensorId),
}

/// Something that happened at a step (docs/model.md §8 and §9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventKind {
    /// `sensor` measured the current `target` (`rho_t < d_sens`).
    TargetMeasured { sensor: SensorId, target: TargetId },
    /// The team moved past `target` to `next` (`None` after the last).
    TargetAdvanced { target: TargetId, next: Option<TargetId> },
    /// Every target has been measured.
    MissionComplete,
    /// `sensor` left the router's coverage.
    CoverageLost { sensor: SensorId },
    /// `sensor` came back into coverage.
    CoverageRegained { sensor: SensorId },
    /// `sensor` entered collision with something.
    Collision { sensor: SensorId, with: Contact },
    /// A node lost its path to the base station (docs/network.md).
    LinkLost { node: NetworkNode },
    /// A node has a path to the base station again.
    LinkRegained { node: NetworkNode },
    /// Team `group` (0-based, in the order of `summary.json`'s `groups`)
    /// measured all its targets.
    GroupComplete { group: usize },
}

/// A sensor or a router, in link events.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NetworkNode {
    /// A mobile sensor.
    Sensor(SensorId),
    /// A mobile router.
    Router(crate::agent::RouterId),
}

/// An event at time `t` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Time (s) of the step at which it happened.
    pub t: f64,
    /// What happened.
    pub kind: EventKind,
}

impl EventKind {
    /// The `kind` string of `events.jsonl`.
    pub fn name(&self) -> &'static str {
        match self {
            EventKind::TargetMeasured { .. } => "target_measured",
            EventKind::TargetAdvanced { .. } => "target_advanced",
            EventKind::MissionComplete => "mission_complete",
            EventKind::CoverageLost { .. } => "coverage_lost",
            EventKind::CoverageRegained { .. } => "coverage_regained",
            EventKind::Collision { .. } => "collision",
            EventKind::LinkLost { .. } => "link_lost",
            EventKind::LinkRegained { .. } => "link_regained",
            EventKind::GroupComplete { .. } => "group_complete",
        }
    }
}

impl Serialize for Event {
    /// `{"t": .., "kind": .., ..fields}` with 1-based indices (docs/model.md §9).
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut m = serializer.serialize_map(None)?;
        m.serialize_entry("t", &self.t)?;
        m.serialize_entry("kind", self.kind.name())?;
        match self.kind {
            EventKind::TargetMeasured { sensor, target } => {
                m.serialize_entry("sensor", &sensor.number())?;
                m.serialize_entry("target", &target.number())?;
            }
            EventKind::TargetAdvanced { target, next } => {
                m.serialize_entry("target", &target.number())?;
                m.serialize_entry("next", &next.map_or(0, TargetId::number))?;
            }
            EventKind::MissionComplete => {}
            EventKind::CoverageLost { sensor } | EventKind::CoverageRegained { sensor } => {
                m.serialize_entry("sensor", &sensor.number())?;
            }
            EventKind::Collision { sensor, with } => {
                m.serialize_entry("sensor", &sensor.number())?;
                match with {
                    Contact::Obstacle(o) => m.serialize_entry("obstacle", &o.number())?,
                    Contact::Wall(w) => m.serialize_entry("wall", w.name())?,
                    Contact::Sensor(s) => m.serialize_entry("other_sensor", &s.number())?,
                }
            }
            EventKind::LinkLost { node } | EventKind::LinkRegained { node } => match node {
                NetworkNode::Sensor(s) => m.serialize_entry("sensor", &s.number())?,
                NetworkNode::Router(r) => m.serialize_entry("router", &r.number())?,
            },
            EventKind::GroupComplete { group } => m.serialize_entry("group", &(group + 1))?,
        }
        m.end()
    }
}

/// Receives a run as it happens.
pub trait Recorder {
    /// Called once, before the first event or row. The default does
    /// nothing.
    fn begin(&mut self, layout: &RunLayout) -> Result<(), RecordError> {
        let _ = layout;
        Ok(())
    }
    /// One event; a step's events arrive before its frame.
    fn event(&mut self, event: &Event) -> Result<(), RecordError>;
    /// One recorded row; [`Flow::Stop`] ends the run after it.
    fn frame(&mut self, frame: &Frame<'_>) -> Result<Flow, RecordError>;
}

impl<R: Recorder + ?Sized> Recorder for &mut R {
    fn begin(&mut self, layout: &RunLayout) -> Result<(), RecordError> {
        (**self).begin(layout)
    }
    fn event(&mut self, event: &Event) -> Result<(), RecordError> {
        (**self).event(event)
    }
    fn frame(&mut self, frame: &Frame<'_>) -> Result<Flow, RecordError> {
        (**self).frame(frame)
    }
}

/// Records nothing: for measuring the simulation alone, or running it for
/// its side effects (a learner's training).
#[derive(Debug, Clone, Copy, Default)]
pub struct Discard;

impl Recorder for Discard {
    fn event(&mut self, _: &Event) -> Result<(), RecordError> {
        Ok(())
    }
    fn frame(&mut self, _: &Frame<'_>) -> Result<Flow, RecordError> {
        Ok(Flow::Continue)
    }
}

/// Forwards every `every`-th row (`k = 0, K, 2K, ...`) and the last row to
/// `inner`, and every event: `--record-every K`, for long runs whose
/// trajectory would otherwise be too large.
#[derive(Debug)]
pub struct EveryKth<R> {
    /// The recorder that receives the kept rows.
    pub inner: R,
    every: usize,
}

impl<R> EveryKth<R> {
    /// Keeps rows `k` with `k % every == 0` (`every >= 1`) and the last.
    pub fn new(inner: R, every: usize) -> Self {
        assert!(every >= 1, "record every K >= 1 rows");
        Self { inner, every }
    }
}

impl<R: Recorder> Recorder for EveryKth<R> {
    fn begin(&mut self, layout: &RunLayout) -> Result<(), RecordError> {
        self.inner.begin(layout)
    }
    fn event(&mut self, event: &Event) -> Result<(), RecordError> {
        self.inner.event(event)
    }
    fn frame(&mut self, frame: &Frame<'_>) -> Result<Flow, RecordError> {
        if frame.step.is_multiple_of(self.every) || frame.last { self.inner.frame(frame) } else { Ok(Flow::Continue) }
    }
}

macro_rules! tuple_recorder {
    ($($name:ident . $idx:tt),+) => {
        impl<$($name: Recorder),+> Recorder for ($($name,)+) {
            fn begin(&mut self, layout: &RunLayout) -> Result<(), RecordError> {
                $(self.$idx.begin(layout)?;)+
                Ok(())
            }
            fn event(&mut self, event: &Event) -> Result<(), RecordError> {
                $(self.$idx.event(event)?;)+
                Ok(())
            }
            fn frame(&mut self, frame: &Frame<'_>) -> Result<Flow, RecordError> {
                let mut flow = Flow::Continue;
                $(flow = flow.and(self.$idx.frame(frame)?);)+
                Ok(flow)
            }
        }
    };
}
tuple_recorder!(A.0, B.1);
tuple_recorder!(A.0, B.1, C.2);
tuple_recorder!(A.0, B.1, C.2, D.3);

/// The scalar columns of one row, as [`MemoryRecorder`] keeps them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowRecord {
    /// `t_k` (s).
    pub t: f64,
    /// Def. 3.3.
    pub connected: bool,
    /// `Upsilon_k`.
    pub reward: f64,
    /// Current target.
    pub target: Option<TargetId>,
}

/// Keeps the whole run in memory (tests, benchmarks, library users).
#[derive(Debug, Clone, Default)]
pub struct MemoryRecorder {
    /// Scalar part of each row.
    pub rows: Vec<RowRecord>,
    /// Sensor frames of every row, row-major: row `k`, sensor `i` is at
    /// `k * sensors_per_row + i`.
    pub sensors: Vec<SensorFrame>,
    /// Sensors per row.
    pub sensors_per_row: usize,
    /// Router frames of every row, row-major like `sensors`.
    pub routers: Vec<RouterFrame>,
    /// Routers per row.
    pub routers_per_row: usize,
    /// In a run with a network, each row's connected components and
    /// algebraic connectivity; empty otherwise.
    pub network: Vec<(usize, f64)>,
    /// Every event in order.
    pub events: Vec<Event>,
}

impl MemoryRecorder {
    /// An empty recorder with room for `rows` rows of `sensors` sensors and
    /// one router.
    pub fn with_capacity(rows: usize, sensors: usize) -> Self {
        Self {
            rows: Vec::with_capacity(rows),
            sensors: Vec::with_capacity(rows * sensors),
            sensors_per_row: sensors,
            routers: Vec::with_capacity(rows),
            routers_per_row: 1,
            network: Vec::new(),
            events: Vec::new(),
        }
    }

    /// Forgets the recorded run but keeps the allocations, so a batch of runs
    /// can reuse one recorder.
    pub fn clear(&mut self) {
        self.rows.clear();
        self.sensors.clear();
        self.routers.clear();
        self.network.clear();
        self.events.clear();
    }

    /// Sensor frames of row `k`.
    pub fn sensors_at(&self, k: usize) -> &[SensorFrame] {
        &self.sensors[k * self.sensors_per_row..(k + 1) * self.sensors_per_row]
    }

    /// Router frames of row `k`.
    pub fn routers_at(&self, k: usize) -> &[RouterFrame] {
        &self.routers[k * self.routers_per_row..(k + 1) * self.routers_per_row]
    }
}

impl Recorder for MemoryRecorder {
    fn event(&mut self, event: &Event) -> Result<(), RecordError> {
        self.events.push(*event);
        Ok(())
    }
    #[inline]
    fn frame(&mut self, f: &Frame<'_>) -> Result<Flow, RecordError> {
        self.sensors_per_row = f.sensors.len();
        self.routers_per_row = f.routers.len();
        self.rows.push(RowRecord { t: f.t, connected: f.connected, reward: f.reward, target: f.target });
        if let Some(n) = &f.network {
            self.network.push((n.components, n.lambda2));
        }
        self.sensors.extend_from_slice(f.sensors);
        // Usually one router: a push is cheaper than a memcpy call.
        for r in f.routers {
            self.routers.push(*r);
        }
        Ok(Flow::Continue)
    }
}

/// Writes `events.jsonl`: one JSON object per line.
#[derive(Debug)]
pub struct EventLog<W: Write> {
    out: W,
}

impl<W: Write> EventLog<W> {
    /// A log writing to `out`.
    pub fn new(out: W) -> Self {
        Self { out }
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> Result<W, RecordError> {
        self.out.flush().map_err(|e| RecordError::new(EVENTS_FILE, e))?;
        Ok(self.out)
    }
}

impl<W: Write> Recorder for EventLog<W> {
    fn event(&mut self, event: &Event) -> Result<(), RecordError> {
        let fail = |e: io::Error| RecordError::new(EVENTS_FILE, e);
        serde_json::to_writer(&mut self.out, event).map_err(|e| fail(e.into()))?;
        self.out.write_all(b"\n").map_err(fail)
    }
    fn frame(&mut self, _: &Frame<'_>) -> Result<Flow, RecordError> {
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_has_the_spec_columns() {
        let h = TrajectoryLayout::paper(2).header();
        let cols: Vec<&str> = h.split(',').collect();
        assert_eq!(cols.len(), 1 + 2 * 10 + 12);
        let layout = TrajectoryLayout::paper(2);
        assert_eq!(layout.width(), cols.len());
        assert_eq!(cols[layout.sensor_column(1, "theta")], "s2_theta");
        assert_eq!(cols[layout.router_column(0, "uy")], "r_uy");
        assert_eq!(cols[layout.tail_column("target")], "target");
        let two = TrajectoryLayout { sensors: 1, routers: 2, network: false, teams: 0 }.columns();
        assert_eq!(
            two[TrajectoryLayout { sensors: 1, routers: 2, network: false, teams: 0 }.router_column(1, "x")],
            "r2_x"
        );
        assert_eq!(&cols[..3], ["t", "s1_x", "s1_y"]);
        assert_eq!(cols[10], "s1_covered");
        assert_eq!(cols[11], "s2_x");
        assert_eq!(
            &cols[21..],
            ["r_x", "r_y", "r_z", "r_vx", "r_vy", "r_vz", "r_ux", "r_uy", "r_uz", "connected", "reward", "target"]
        );
    }

    #[test]
    fn events_serialise_with_one_based_indices() {
        let e = Event { t: 0.5, kind: EventKind::Collision { sensor: SensorId(0), with: Contact::Wall(Wall::YMax) } };
        assert_eq!(serde_json::to_string(&e).unwrap(), r#"{"t":0.5,"kind":"collision","sensor":1,"wall":"y_max"}"#);
        let e = Event { t: 2.0, kind: EventKind::TargetAdvanced { target: TargetId(1), next: None } };
        assert_eq!(serde_json::to_string(&e).unwrap(), r#"{"t":2.0,"kind":"target_advanced","target":2,"next":0}"#);
        let e =
            Event { t: 0.0, kind: EventKind::Collision { sensor: SensorId(1), with: Contact::Sensor(SensorId(2)) } };
        assert_eq!(serde_json::to_string(&e).unwrap(), r#"{"t":0.0,"kind":"collision","sensor":2,"other_sensor":3}"#);
    }
}
