//! The guide of a run: which point stands in for the current target in eq.
//! (8), updated every [`RoadmapParams::update_period`] (docs/guidance.md,
//! "The carrot"), with the pull of a sensor held at a passage's entrance
//! grown each step ("Held sensors").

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

/// The length (m) over which the path's direction gives a carrot its
/// direction when the aim is nearer than this to where it is seen from
/// (docs/guidance.md, "The carrot").
pub const TANGENT: f64 = 0.25;

/// How far a stalled team's carrot is pushed out (as a multiple of the
/// lookahead) before the guide replans.
pub const MAX_BOOST: f64 = 4.0;

/// The cost multiplier of the cells a replan penalises.
pub const REPLAN_PENALTY: f64 = 25.0;

/// A sensor pursuing a carrot that stays within this distance (m) of
/// where it was for [`HOLD_TIME`], within `d_obj` of an obstacle and with
/// no teammate within `d_col` ahead of it, is held (by eq. (12)'s barrier
/// at a passage's entrance: it circles there, the unicycle law turning it
/// to and fro): its pull grows.
pub const HOLD_RADIUS: f64 = 0.1;

/// How long (s) a sensor must stay within [`HOLD_RADIUS`] before its pull
/// grows (a sensor starting from rest soon leaves it). Each step its pull
/// halves back toward the carrot's own once for leaving, and once for being
/// faster than [`FREE_SPEED`].
pub const HOLD_TIME: f64 = 1.0;

/// A sensor faster than this (m/s) is not held: its pull halves each step
/// (a pushed sensor that breaks through must not be flung on).
pub const FREE_SPEED: f64 = 0.2;

/// The time (s) in which a held sensor's pull doubles.
pub const PUSH_DOUBLING: f64 = 0.1;

/// Where a sensor's eq. (8) points this update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pursuit {
    /// The target itself (in view).
    Target,
    /// The team's carrot.
    Team,
    /// The sensor's own carrot on its own path: the team's is out of its
    /// view (it is on the far side of an obstacle).
    Own,
}

/// A carrot: the farthest path point in view, and the point on the way to
/// it at least `d_sens + lookahead` from where it is seen.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Carrot {
    aim: DVec2,
    point: DVec2,
}

/// The guide's state through a run.
#[derive(Debug, Clone)]
pub struct Guide {
    /// The team it guides (0 without groups).
    team: usize,
    params: RoadmapParams,
    /// Body radius plus margin (m).
    clearance: f64,
    /// Body radius (m).
    body: f64,
    /// Clearance the planner prefers, `d_obj` (m).
    prefer: f64,
    /// `d_sens` (m).
    sensing: f64,
    map: ClearanceMap,
    /// Steps between updates.
    period: usize,
    target: Option<TargetId>,
    field: Option<NavField>,
    /// Per-cell cost multipliers from replans of the current target.
    penalties: Vec<f64>,
    /// What stands in for the target, per sensor, until the next update.
    base: Vec<[DVec2; 2]>,
    /// The same with each held sensor's pull multiplied: this step's.
    points: Vec<[DVec2; 2]>,
    /// Per sensor, the multiplier of its carrot's pull (1 unless held).
    push: Vec<f64>,
    /// Per sensor, where it was when it last moved [`HOLD_RADIUS`] on, and
    /// the steps since.
    anchors: Vec<(DVec2, usize)>,
    /// Steps held before the push grows.
    hold_steps: usize,
    /// The push's growth per step while held.
    growth: f64,
    /// The farthest (m) a pushed point may be from its sensor: the pull at
    /// the largest gain then stays below eq. (12)'s repulsion at the
    /// clearance with the smallest.
    max_pull: f64,
    /// `d_col` (m).
    collision: f64,
    /// How each sensor pursues it.
    pursuits: Vec<Pursuit>,
    last_update: Option<usize>,
    /// Progress toward the target: the lowest cost to go seen (m) and when.
    best: f64,
    since: f64,
    /// The lookahead's multiplier, doubled at each stall up to
    /// [`MAX_BOOST`] before a replan.
    boost: f64,
    log: GuidanceLog,
    /// Whether the field changed since the last path was logged.
    fresh: bool,
}

impl Guide {
    /// The guide of `scenario`'s one team (its map is built here: cells
    /// near obstacles x obstacles proximity evaluations).
    pub fn new(scenario: &Scenario) -> Guide {
        let all: Vec<usize> = (0..scenario.sensor_starts.len()).collect();
        Guide::for_team(scenario, 0, &all)
    }

    /// The guide of team `team` (docs/network.md, "Groups"), whose sensors
    /// are `members` (their indices in the scenario): [`Guide::advance`]
    /// then takes those sensors, in that order, and the team's target.
    pub fn for_team(scenario: &Scenario, team: usize, members: &[usize]) -> Guide {
        let s = &scenario.sensors;
        let params = s.roadmap;
        let clearance = s.guidance_clearance();
        let prefer = s.obstacle_distance.max(clearance);
        let map = ClearanceMap::build(&scenario.workspace, &scenario.obstacles, params.resolution, prefer);
        let period = ((params.update_period / scenario.dt).round() as usize).max(1);
        let n = members.len();
        Guide {
            team,
            params,
            clearance,
            body: s.body_radius,
            prefer,
            sensing: s.sensing_distance,
            penalties: Vec::new(),
            map,
            period,
            target: None,
            field: None,
            base: Vec::with_capacity(n),
            points: Vec::with_capacity(n),
            push: vec![1.0; n],
            anchors: members.iter().map(|&i| (scenario.sensor_starts[i].position, 0)).collect(),
            hold_steps: (HOLD_TIME / scenario.dt).round() as usize,
            growth: (scenario.dt / PUSH_DOUBLING).exp2(),
            max_pull: max_pull(s.beta, clearance, s.obstacle_distance),
            collision: s.collision_distance,
            pursuits: Vec::with_capacity(n),
            last_update: None,
            best: f64::INFINITY,
            boost: 1.0,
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

    /// How each sensor pursued the target at the last update.
    pub fn pursuits(&self) -> &[Pursuit] {
        &self.pursuits
    }

    /// Per sensor, the multiplier of its carrot's pull this step (1 unless
    /// it is held; docs/guidance.md, "Held sensors").
    pub fn pushes(&self) -> &[f64] {
        &self.push
    }

    /// Plans to target `j`: the field keeping the clearance, with the
    /// replans' penalties.
    fn plan(&mut self, targets: &[Target], j: TargetId) {
        let [o1, o2] = targets[j.0].points;
        let d = self.sensing;
        self.fresh = true;
        self.field = Some(NavField::build(&self.map, self.clearance, self.prefer, &self.penalties, |p| {
            p.distance(o1).max(p.distance(o2)) < d
        }));
    }

    /// Progress measured afresh from time `t` (s), on a new field: no
    /// cost seen yet, the lookahead unboosted.
    fn restart(&mut self, t: f64) {
        self.best = f64::INFINITY;
        self.boost = 1.0;
        self.since = t;
    }

    /// The reached cell nearest `p`, within [`REFERENCE_SEARCH`].
    fn reference(&self, p: DVec2) -> Option<Cell> {
        let rings = (REFERENCE_SEARCH / self.map.step().min_element()).ceil() as usize;
        self.field.as_ref().and_then(|f| f.nearest_reached(&self.map, p, rings))
    }

    /// The points that replace `o1, o2` in eq. (8) for each sensor at step
    /// `k` (time `t`, s) while the team pursues `current` (`None` once the
    /// mission is complete), updated every `update_period`:
    /// - the target's own for a sensor that sees it once the end of the
    ///   team's path is in view of the team (and when no path is known:
    ///   the paper's field);
    /// - else the team's carrot, twice, for a sensor that sees its aim;
    /// - else the sensor's own carrot on its own path;
    ///
    /// and each step a held sensor's carrot moved out along its line
    /// ([`HOLD_RADIUS`]). Read them with [`Guide::points`].
    pub fn advance(
        &mut self,
        k: usize,
        t: f64,
        sensors: &[MobileSensor],
        targets: &[Target],
        current: Option<TargetId>,
    ) {
        let Some(j) = current else { return };
        if self.target != Some(j) {
            self.target = Some(j);
            self.penalties.clear();
            self.plan(targets, j);
            self.restart(t);
            self.last_update = None;
        }
        if self.last_update.is_none_or(|u| k >= u + self.period) {
            self.last_update = Some(k);
            self.update(t, sensors, targets, j);
        }
        self.push_held(sensors);
    }

    /// This step's points: each sensor's update point, its pull toward a
    /// carrot multiplied while it is held (docs/guidance.md, "Held
    /// sensors"). A point the target's own stays as it is.
    fn push_held(&mut self, sensors: &[MobileSensor]) {
        self.points.clear();
        for (i, s) in sensors.iter().enumerate() {
            let base = self.base[i];
            if self.pursuits[i] == Pursuit::Target {
                self.push[i] = 1.0;
                self.anchors[i] = (s.position, 0);
                self.points.push(base);
                continue;
            }
            let p = s.position;
            let to = base[0] - p;
            let anchor = &mut self.anchors[i];
            let left = p.distance(anchor.0) > HOLD_RADIUS;
            if left {
                *anchor = (p, 0);
            } else {
                anchor.1 += 1;
            }
            // Halved for each: having moved on, and moving fast.
            let halvings = i32::from(left) + i32::from(s.speed.abs() > FREE_SPEED);
            self.push[i] = (self.push[i] * 0.5f64.powi(halvings)).max(1.0);
            if anchor.1 > self.hold_steps && to != DVec2::ZERO && self.map.lower_bound(p) < self.prefer {
                // A teammate close ahead holds it, not an obstacle: pushing
                // would press the two together.
                let blocked = sensors.iter().any(|o| {
                    let d = o.position - p;
                    d != DVec2::ZERO && d.length() <= self.collision && d.dot(to) > 0.0
                });
                if !blocked {
                    let cap = (self.max_pull / to.length()).max(1.0);
                    self.push[i] = (self.push[i] * self.growth).min(cap);
                }
            }
            let push = self.push[i];
            self.points.push(if push == 1.0 { base } else { [p + to * push; 2] });
        }
    }

    /// Each sensor's stand-in for the target's `o1, o2` since the last
    /// [`Guide::advance`].
    pub fn points(&self) -> &[[DVec2; 2]] {
        &self.points
    }

    fn update(&mut self, t: f64, sensors: &[MobileSensor], targets: &[Target], j: TargetId) {
        let own = targets[j.0].points;
        self.base.clear();
        self.pursuits.clear();
        let centroid = sensors.iter().map(|s| s.position).sum::<DVec2>() / sensors.len() as f64;
        let Some(cell) = self.reference(centroid) else {
            // No path from here at this clearance: the paper's field.
            self.base.resize(sensors.len(), own);
            self.pursuits.resize(sensors.len(), Pursuit::Target);
            self.log.updates.push(GuideUpdate {
                t,
                team: self.team,
                target: j,
                carrot: None,
                replanned: false,
                own: 0,
            });
            return;
        };
        // Progress is a falling cost to go; a stalled team's carrot is
        // pushed out, then, stalled again at the most, it plans anew.
        let cost = self.field.as_ref().expect("planned above").cost(cell);
        let mut replanned = false;
        if cost < self.best - self.params.stall_progress {
            self.best = cost;
            self.since = t;
        } else if t - self.since >= self.params.stall_time && self.boost < MAX_BOOST {
            // First push harder along the same path (a passage's entrance
            // repels the team), then, if that fails too, go another way.
            self.boost *= 2.0;
            self.since = t;
        } else if t - self.since >= self.params.stall_time {
            self.penalise(centroid, sensors);
            self.plan(targets, j);
            self.restart(t);
            replanned = true;
        }
        // A replan's field may reach another cell nearest the centroid.
        let cell = if replanned { self.reference(centroid).unwrap_or(cell) } else { cell };
        let field = self.field.as_ref().expect("planned above");
        if std::mem::take(&mut self.fresh) {
            let points = self.smooth(field.path(cell).into_iter().map(|c| self.map.centre(c)).collect());
            self.log.paths.push(PlannedPath { t, team: self.team, target: j, points });
        }
        let start = if self.map.lower_bound(centroid) >= self.clearance { centroid } else { self.map.centre(cell) };
        let team = self.carrot(field, start, cell, self.clearance);
        let middle = 0.5 * (own[0] + own[1]);
        let mut detached = 0;
        for s in sensors {
            let p = s.position;
            let (pursuit, points) = match team {
                None if self.in_view(p, middle) => (Pursuit::Target, own),
                Some(c) if self.in_view(p, c.aim) => (Pursuit::Team, [c.point; 2]),
                _ => {
                    detached += 1;
                    let mine = self.reference(p).and_then(|c| self.carrot(field, p, c, self.body));
                    match mine {
                        None => (Pursuit::Target, own),
                        Some(c) => (Pursuit::Own, [c.point; 2]),
                    }
                }
            };
            self.pursuits.push(pursuit);
            self.base.push(points);
        }
        let carrot = team.map(|c| c.point);
        self.log.updates.push(GuideUpdate { t, team: self.team, target: j, carrot, replanned, own: detached });
    }

    /// The carrot seen from `start` on the path from `cell`: `None` when the
    /// path's end is in view, else the farthest path point in view and the
    /// point on the line to it at least `d_sens + lookahead` away (eq. 8
    /// pulls nothing within `d_sens` of its point), that line taking the
    /// path's own direction when the point in view is nearer than
    /// [`TANGENT`]. In view: the segment from `start` keeps `least` (m),
    /// and no less than the path itself keeps (up to `d_obj`).
    fn carrot(&self, field: &NavField, start: DVec2, cell: Cell, least: f64) -> Option<Carrot> {
        let cells = field.path(cell);
        // The clearance asked of the segment to each path point.
        let mut threshold = self.map.lower_bound(start).min(self.prefer);
        let thresholds: Vec<f64> = cells
            .iter()
            .map(|&c| {
                threshold = threshold.min(self.map.rho(c) - self.map.half_diagonal());
                threshold.max(least)
            })
            .collect();
        let visible = |i: usize| self.map.segment_clear(start, self.map.centre(cells[i]), thresholds[i]);
        // The last point in view, assuming the points in view form a prefix
        // of the path (the point returned is always one checked in view):
        // doubling, then bisection, so O(log n) segments rather than n.
        let last = cells.len() - 1;
        let seen = if last == 0 || !visible(1) {
            0
        } else {
            let (mut lo, mut hi) = (1, 2);
            while hi <= last && visible(hi) {
                lo = hi;
                hi *= 2;
            }
            let mut hi = hi.min(last + 1);
            // lo is in view; hi is not (or is one past the end).
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if visible(mid) { lo = mid } else { hi = mid }
            }
            lo
        };
        if seen + 1 >= cells.len() {
            return None;
        }
        let aim = self.map.centre(cells[seen.max(1)]);
        let reach = self.sensing + self.params.lookahead * self.boost;
        let mut to_aim = aim - start;
        let length = to_aim.length();
        if length < TANGENT {
            // So near, the line to the aim turns with every centimetre the
            // team moves (the aim is often the path's next cell): the path's
            // own direction over its next TANGENT instead.
            let first = self.map.centre(cells[0]);
            let ahead = cells.iter().map(|&c| self.map.centre(c)).find(|q| q.distance(first) >= TANGENT);
            to_aim = (ahead.unwrap_or(aim) - first).normalize_or_zero() * length;
        }
        let point = if length >= reach || length == 0.0 { aim } else { start + to_aim * (reach / length) };
        Some(Carrot { aim, point })
    }

    /// The path `points` with its corners cut wherever the straight line
    /// keeps the clearance (greedy string pulling), for figures.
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
    /// radius from every obstacle. A sensor already closer than that (a
    /// discrete step can end there) is taken to see `q`: no line from it
    /// would pass, and eq. (12) pushes it out first.
    fn in_view(&self, p: DVec2, q: DVec2) -> bool {
        self.map.lower_bound(p) < self.body || self.map.segment_clear(p, q, self.body)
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

/// The farthest (m) a held sensor's pushed point may be from it: eq. (8)'s
/// pull at the largest gain, `beta_1 D`, equals eq. (12)'s repulsion at the
/// clearance `c` with the smallest, `beta_3 (1/c - 1/d_obj) / c^2`. A
/// passage the planner takes keeps `c` on both sides, so the pull can
/// overcome its entrance, yet not press the sensor closer than `c` to a
/// single face. Zero when `c >= d_obj` (no barrier to overcome).
fn max_pull(beta: [f64; 3], clearance: f64, d_obj: f64) -> f64 {
    let c = clearance;
    (beta[2] / beta[0] * (1.0 / c - 1.0 / d_obj) / (c * c)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pushed_pull_stops_at_the_repulsion_at_the_clearance() {
        // The paper's gains, c = 0.11 m, d_obj = 0.3 m:
        // (1/0.11 - 1/0.3) / 0.11^2 = 5.757576 / 0.0121 = 475.8327;
        // times 0.105 / 0.295: 169.3641 m.
        let d = max_pull([0.295, 0.125, 0.105], 0.11, 0.3);
        assert!((d - 169.3641).abs() < 1e-3, "{d}");
        // At that distance beta_1 D equals beta_3's repulsion at c.
        let repulsion = 0.105 * (1.0 / 0.11 - 1.0 / 0.3) / (0.11 * 0.11);
        assert!((0.295 * d - repulsion).abs() < 1e-9);
        // No barrier within the clearance: nothing to push through.
        assert_eq!(max_pull([0.295, 0.125, 0.105], 0.3, 0.3), 0.0);
        assert_eq!(max_pull([0.295, 0.125, 0.105], 0.4, 0.3), 0.0);
    }

    #[test]
    fn a_team_near_a_wall_gets_a_carrot_that_does_not_turn_as_it_moves() {
        // The paper scenario, target 1, seen from within d_obj of the lower
        // wall: nothing beyond the path's first cells is in view at the
        // clearance the start keeps, so the aim is a cell or two away, and
        // the line to it would swing about as the team moves by a few
        // centimetres. The path's own direction does not.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper.toml");
        let scenario = Scenario::load(std::path::Path::new(path)).unwrap();
        let mut guide = Guide::new(&scenario);
        guide.plan(&scenario.targets, TargetId(0));
        let field = guide.field.as_ref().unwrap();
        let centre = DVec2::new(1.0, -1.8);
        let directions: Vec<DVec2> = (0..12)
            .map(|k| {
                let angle = k as f64 * std::f64::consts::TAU / 12.0;
                let start = centre + 0.02 * DVec2::from_angle(angle);
                let cell = guide.reference(start).unwrap();
                let carrot = guide.carrot(field, start, cell, guide.clearance).unwrap();
                assert!(carrot.aim.distance(start) < TANGENT, "the aim is near: {}", carrot.aim);
                (carrot.point - start).normalize()
            })
            .collect();
        let widest =
            directions.iter().flat_map(|a| directions.iter().map(|b| a.angle_to(*b).abs())).fold(0.0, f64::max);
        assert!(widest < 0.35, "carrot directions {widest} rad apart over 4 cm: {directions:?}");
    }
}
