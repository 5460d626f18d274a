//! Which targets the sensors can reach at the guidance clearance
//! (docs/guidance.md, "Reachability"), decided on the clearance map in both
//! directions: a path through surely-free cells proves a target reachable;
//! no path even through the cells that may be free proves it unreachable;
//! in between (a passage within about a cell of the clearance) the answer
//! is undecided at this resolution.

use super::map::{Cell, ClearanceMap};
use crate::agent::SensorId;
use crate::environment::TargetId;
use crate::scenario::{Override, Scenario, ScenarioError};
use crate::sensor::AdvanceRule;
use glam::DVec2;

/// One target that not every sensor of its team (docs/network.md,
/// "Groups": a group's sensors pursue only the group's targets) is known to
/// reach.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetReach {
    /// The target.
    pub target: TargetId,
    /// Sensors proven unable to reach it.
    pub unreachable: Vec<SensorId>,
    /// Sensors neither proven able nor unable at the map's resolution.
    pub undecided: Vec<SensorId>,
}

impl TargetReach {
    /// Whether the mission cannot complete: a sensor of the target's team
    /// is proven unable to reach it under `advance = "all"`, every sensor
    /// of the team under `"any"`.
    pub fn blocks_mission(&self, scenario: &Scenario) -> bool {
        match scenario.sensors.advance {
            AdvanceRule::All => !self.unreachable.is_empty(),
            AdvanceRule::Any => {
                let teams = scenario.teams();
                let team = teams.targets[self.target.0];
                self.unreachable.len() == teams.sensors.iter().filter(|&&g| g == team).count()
            }
        }
    }

    /// What `skyrelay check` says of this target.
    pub fn message(&self, scenario: &Scenario) -> String {
        let names = |ids: &[SensorId]| ids.iter().map(|s| (s.0 + 1).to_string()).collect::<Vec<_>>().join(", ");
        let s = &scenario.sensors;
        let clearance = format!(
            "a clearance of {} m (body_radius {} m + [sensors.roadmap] margin {} m)",
            s.guidance_clearance(),
            s.body_radius,
            s.roadmap.margin
        );
        let n = self.target.0 + 1;
        if self.unreachable.is_empty() {
            return format!(
                "target {n}: cannot tell at the map's resolution whether sensor(s) {} can reach it with {clearance}: a passage is within about a cell ({} m) of that clearance",
                names(&self.undecided),
                s.roadmap.resolution
            );
        }
        let mut out = format!(
            "target {n} cannot be reached by sensor(s) {} with {clearance}: no path keeps that clearance from their starts to within d_sens of the target",
            names(&self.unreachable)
        );
        if self.blocks_mission(scenario) {
            out.push_str(", so the mission can never complete; expected a reachable target (or [scenario] allow_unreachable = true)");
        }
        out
    }
}

/// Labels of the 8-connected components of the cells `free` admits
/// (`u32::MAX` for the others).
fn components(map: &ClearanceMap, free: impl Fn(Cell) -> bool) -> Vec<u32> {
    const NONE: u32 = u32::MAX;
    let mut label = vec![NONE; map.len()];
    let mut stack = Vec::new();
    let mut next = 0;
    for seed in 0..map.len() {
        if label[seed] != NONE || !free(seed) {
            continue;
        }
        label[seed] = next;
        stack.push(seed);
        while let Some(c) = stack.pop() {
            map.for_each_neighbour(c, |m, _| {
                if label[m] == NONE && free(m) {
                    label[m] = next;
                    stack.push(m);
                }
            });
        }
        next += 1;
    }
    label
}

/// The cells within `radius` (m) of `p`.
fn cells_near(map: &ClearanceMap, p: DVec2, radius: f64) -> Vec<Cell> {
    let step = map.step();
    let (nx, ny) = map.dims();
    let Some(c) = map.cell(p) else { return Vec::new() };
    let (cx, cy) = ((c % nx) as isize, (c / nx) as isize);
    let (rx, ry) = ((radius / step.x).ceil() as isize + 1, (radius / step.y).ceil() as isize + 1);
    let mut out = Vec::new();
    for y in (cy - ry).max(0)..=(cy + ry).min(ny as isize - 1) {
        for x in (cx - rx).max(0)..=(cx + rx).min(nx as isize - 1) {
            let m = y as usize * nx + x as usize;
            if map.centre(m).distance(p) <= radius {
                out.push(m);
            }
        }
    }
    out
}

/// The targets of `scenario` some sensor of their team may not reach with
/// the guidance clearance
/// ([`crate::sensor::SensorParams::guidance_clearance`]), in target order;
/// empty when every sensor is proven to reach every target of its team
/// (every target, without groups).
///
/// A sensor reaches a target when a path keeping the clearance joins a
/// point within twice the clearance of its start (where it may begin
/// closer to an obstacle) to a point that measures the target
/// (`max(|p - o1|, |p - o2|) < d_sens`, eq. 8). The map is the guide's
/// ([`crate::guidance::ClearanceMap`] at `[sensors.roadmap] resolution`).
pub fn reachability(scenario: &Scenario) -> Vec<TargetReach> {
    let s = &scenario.sensors;
    let clearance = s.guidance_clearance();
    let resolution = s.roadmap.resolution;
    let map = ClearanceMap::build(&scenario.workspace, &scenario.obstacles, resolution, clearance);
    let hd = map.half_diagonal();
    let sure = components(&map, |c| map.surely_free(c, clearance));
    let maybe = components(&map, |c| map.possibly_free(c, clearance));
    let entry = 2.0 * clearance;
    // The components each start and each target's goal cells touch, once
    // each (a few labels, compared per sensor and target).
    let labels = |cells: &mut dyn Iterator<Item = Cell>, label: &[u32]| -> Vec<u32> {
        let mut out: Vec<u32> = cells.map(|c| label[c]).filter(|&l| l != u32::MAX).collect();
        out.sort_unstable();
        out.dedup();
        out
    };
    let starts: Vec<(Vec<u32>, Vec<u32>)> = scenario
        .sensor_starts
        .iter()
        .map(|st| {
            let near = cells_near(&map, st.position, entry);
            (labels(&mut near.iter().copied(), &sure), labels(&mut near.iter().copied(), &maybe))
        })
        .collect();
    let meets = |a: &[u32], b: &[u32]| a.iter().any(|l| b.binary_search(l).is_ok());
    let teams = scenario.teams();
    let mut out = Vec::new();
    for (j, target) in scenario.targets.iter().enumerate() {
        let [o1, o2] = target.points;
        let reach = |p: DVec2| p.distance(o1).max(p.distance(o2));
        let near_goal = cells_near(&map, 0.5 * (o1 + o2), s.sensing_distance + hd);
        let d = s.sensing_distance;
        let sure_goal = labels(&mut near_goal.iter().copied().filter(|&c| reach(map.centre(c)) < d), &sure);
        let maybe_goal = labels(&mut near_goal.iter().copied().filter(|&c| reach(map.centre(c)) < d + hd), &maybe);
        let mut report = TargetReach { target: TargetId(j), unreachable: Vec::new(), undecided: Vec::new() };
        for (i, (sure_start, maybe_start)) in starts.iter().enumerate() {
            if teams.sensors[i] != teams.targets[j] || meets(sure_start, &sure_goal) {
                continue;
            }
            if meets(maybe_start, &maybe_goal) {
                report.undecided.push(SensorId(i));
            } else {
                report.unreachable.push(SensorId(i));
            }
        }
        if !report.unreachable.is_empty() || !report.undecided.is_empty() {
            out.push(report);
        }
    }
    out
}

/// Reads a scenario file as [`Scenario::load_with`] does, then checks it as
/// `skyrelay check` does ([`reachability`]): a target that some sensor is
/// proven unable to reach (every sensor must measure it under `advance =
/// "all"`, one under `"any"`) is an error at the target's table, unless
/// `[scenario] allow_unreachable = true`, when it is handed back like the
/// targets undecided at the map's resolution.
pub fn load_checked(
    path: &std::path::Path,
    overrides: &[Override],
) -> Result<(Scenario, Vec<TargetReach>), ScenarioError> {
    let (scenario, text) = Scenario::load_text(path, overrides)?;
    let reach = reachability(&scenario);
    if !scenario.allow_unreachable
        && let Some(r) = reach.iter().find(|r| r.blocks_mission(&scenario))
    {
        return Err(ScenarioError::at_target(path, &text, r.target.0, r.message(&scenario)));
    }
    Ok((scenario, reach))
}
