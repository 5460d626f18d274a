//! The guide of a run: which point stands in for the current target in eq.
//! (8), updated every [`RoadmapParams::update_period`] (docs/guidance.md,
//! "The carrot").

use super::field::NavField;
use super::map::{Cell, ClearanceMap};
use super::{GuidanceLog, GuideUpdate, PlannedPath, RoadmapParams};
use crate::agent::MobileSensor;
use crate::environment::{Target, TargetId};
use crate::scenario::Scenario;
use glam::DVec2;

/// How far (m) from the team's centroid the reference cell is looked for
/// when the centroid itself has no path (it lies in an obstacle's
/// inflation, between sensors on both sides).
const REFERENCE_SEARCH: f64 = 2.0;

/// The cost multiplier of the cells a replan penalises.
pub const REPLAN_PENALTY: f64 = 25.0;

/// The guide's state through a run.
#[derive(Debug, Clone)]
pub struct Guide {
    params: RoadmapParams,
    /// Body radius plus margin (m).
    clearance: f64,
    /// Clearance the planner prefers, `d_obj` (m).
    prefer: f64,
    /// `d_sens` (m).
    sensing: f64,
    map: ClearanceMap,
    /// Steps between updates.
    period: usize,
    target: Option<TargetId>,
    field: Option<NavField>,
    /// The clearance the current field keeps (m): `prefer` first, the
    /// least (`clearance`) when the team has no path at `prefer`.
    planned_clearance: f64,
    /// Per-cell cost multipliers from replans of the current target.
    penalties: Vec<f64>,
    /// What stands in for the target until the next update.
    current: Option<[DVec2; 2]>,
    last_update: Option<usize>,
    /// Progress toward the target: the lowest cost to go seen (m) and when.
    best: f64,
    since: f64,
    log: GuidanceLog,
    /// Whether the field changed since the last path was logged.
    fresh: bool,
}

impl Guide {
    /// The guide of `scenario` (its map is built here: cells near
    /// obstacles x obstacles proximity evaluations).
    pub fn new(scenario: &Scenario) -> Guide {
        let s = &scenario.sensors;
        let params = s.roadmap;
        let clearance = s.guidance_clearance();
        let prefer = s.obstacle_distance.max(clearance);
        let map = ClearanceMap::build(&scenario.workspace, &scenario.obstacles, params.resolution, prefer);
        let period = ((params.update_period / scenario.dt).round() as usize).max(1);
        Guide {
            params,
            clearance,
            prefer,
            sensing: s.sensing_distance,
            penalties: Vec::new(),
            map,
            period,
            target: None,
            field: None,
            planned_clearance: prefer,
            current: None,
            last_update: None,
            best: f64::INFINITY,
            since: 0.0,
            log: GuidanceLog::default(),
            fresh: false,
        }
    }

    /// The clearance map.
    pub fn map(&self) -> &ClearanceMap {
        &self.map
    }

    /// Everything the guide decided so far.
    pub fn log(&self) -> &GuidanceLog {
        &self.log
    }

    /// Plans to target `j` keeping `clearance` (m).
    fn plan(&mut self, targets: &[Target], j: TargetId, clearance: f64) {
        let [o1, o2] = targets[j.0].points;
        let d = self.sensing;
        self.planned_clearance = clearance;
        self.fresh = true;
        self.field = Some(NavField::build(&self.map, clearance, self.prefer, &self.penalties, |p| {
            p.distance(o1).max(p.distance(o2)) < d
        }));
    }

    /// The reference cell of a team at `centroid`: the reached cell nearest
    /// it, planning again at the least clearance when the field at `prefer`
    /// has none near.
    fn reference(&mut self, targets: &[Target], j: TargetId, centroid: DVec2) -> Option<Cell> {
        let rings = (REFERENCE_SEARCH / self.map.step().min_element()).ceil() as usize;
        let found = self.field.as_ref().and_then(|f| f.nearest_reached(&self.map, centroid, rings));
        if found.is_some() || self.planned_clearance <= self.clearance {
            return found;
        }
        self.plan(targets, j, self.clearance);
        self.field.as_ref().and_then(|f| f.nearest_reached(&self.map, centroid, rings))
    }

    /// The points that replace `o1, o2` in eq. (8) at step `k` (time `t`,
    /// s) while the team pursues `current`: the target's own when it is in
    /// view of the team (or no path is known), else the carrot twice.
    pub fn target(
        &mut self,
        k: usize,
        t: f64,
        sensors: &[MobileSensor],
        targets: &[Target],
        current: Option<TargetId>,
    ) -> Option<[DVec2; 2]> {
        let j = current?;
        if self.target != Some(j) {
            self.target = Some(j);
            self.penalties.clear();
            self.plan(targets, j, self.clearance);
            self.best = f64::INFINITY;
            self.since = t;
            self.last_update = None;
        }
        if self.last_update.is_some_and(|u| k < u + self.period) {
            return self.current;
        }
        self.last_update = Some(k);
        let centroid = sensors.iter().map(|s| s.position).sum::<DVec2>() / sensors.len() as f64;
        let Some(cell) = self.reference(targets, j, centroid) else {
            // No path from here at this clearance: the paper's field.
            self.current = Some(targets[j.0].points);
            self.log.updates.push(GuideUpdate { t, target: j, carrot: None, replanned: false });
            return self.current;
        };
        // Stalled: penalise where the team is and plan again.
        let cost = self.field.as_ref().expect("planned above").cost(cell);
        let mut replanned = false;
        if cost < self.best - self.params.stall_progress {
            self.best = cost;
            self.since = t;
        } else if t - self.since >= self.params.stall_time {
            self.penalise(centroid, sensors);
            self.plan(targets, j, self.planned_clearance);
            self.best = f64::INFINITY;
            self.since = t;
            replanned = true;
        }
        let cell = self.reference(targets, j, centroid).unwrap_or(cell);
        let field = self.field.as_ref().expect("planned above");
        if std::mem::take(&mut self.fresh) {
            let points = self.smooth(field.path(cell).into_iter().map(|c| self.map.centre(c)).collect());
            self.log.paths.push(PlannedPath { t, target: j, points });
        }
        let carrot = self.carrot(field, centroid, cell, sensors);
        self.current = Some(carrot.map_or(targets[j.0].points, |c| [c, c]));
        self.log.updates.push(GuideUpdate { t, target: j, carrot, replanned });
        self.current
    }

    /// The carrot from the team at `p` (reference cell `cell`): `None` when
    /// the path's end is in view of the team, else the farthest path point
    /// in view (moved on along the path to at least `lookahead` from the
    /// team). In view: the segment from the team's reference keeps the
    /// clearance, no closer to obstacles than the path itself came (up to
    /// `d_obj`), and the segment from every sensor keeps its body radius.
    fn carrot(&self, field: &NavField, p: DVec2, cell: Cell, sensors: &[MobileSensor]) -> Option<DVec2> {
        let cells = field.path(cell);
        let start = if self.map.lower_bound(p) >= self.clearance { p } else { self.map.centre(cell) };
        let points: Vec<DVec2> = cells.iter().map(|&c| self.map.centre(c)).collect();
        let mut threshold = self.map.lower_bound(start).min(self.prefer);
        let mut seen = 0;
        for (i, (&c, &q)) in cells.iter().zip(&points).enumerate().skip(1) {
            threshold = threshold.min(self.map.rho(c) - self.map.half_diagonal());
            let from_team = self.map.segment_clear(start, q, threshold.max(self.clearance));
            if !from_team || !sensors.iter().all(|s| self.in_view(s.position, q)) {
                break;
            }
            seen = i;
        }
        if seen + 1 >= points.len() {
            return None;
        }
        // Beyond d_sens plus the lookahead from the team, along the line to
        // the point in view: eq. (8) pulls nothing within d_sens of its point.
        let aim = points[seen.max(1)];
        let reach = self.sensing + self.params.lookahead;
        let to_aim = aim - start;
        let length = to_aim.length();
        if length >= reach || length == 0.0 {
            return Some(aim);
        }
        Some(start + to_aim * (reach / length))
    }

    /// The path `points` with every corner it can cut at the clearance cut
    /// (greedy string pulling), for figures.
    fn smooth(&self, points: Vec<DVec2>) -> Vec<DVec2> {
        let mut out = vec![points[0]];
        let mut i = 0;
        while i + 1 < points.len() {
            let mut j = i + 1;
            while j + 1 < points.len() && self.map.segment_clear(points[i], points[j + 1], self.clearance) {
                j += 1;
            }
            out.push(points[j]);
            i = j;
        }
        out
    }

    /// Whether the straight line from a sensor at `p` to `q` keeps the body
    /// radius from every obstacle (not asked of a sensor already closer).
    fn in_view(&self, p: DVec2, q: DVec2) -> bool {
        let body = self.clearance - self.params.margin;
        self.map.lower_bound(p) < body || self.map.segment_clear(p, q, body)
    }

    /// Multiplies the cost of the cells around the stalled team by
    /// [`REPLAN_PENALTY`]: within the team's radius plus the clearance of
    /// its centroid.
    fn penalise(&mut self, centroid: DVec2, sensors: &[MobileSensor]) {
        if self.penalties.is_empty() {
            self.penalties = vec![1.0; self.map.len()];
        }
        let spread = sensors.iter().map(|s| s.position.distance(centroid)).fold(0.0, f64::max);
        let radius = spread + self.clearance;
        for c in 0..self.map.len() {
            if self.map.centre(c).distance(centroid) <= radius {
                self.penalties[c] *= REPLAN_PENALTY;
            }
        }
    }
}
