//! Roadmap guidance (docs/guidance.md): a global guide for the sensors'
//! potential field, off by default (`[sensors] guidance = "none"` is the
//! paper).
//!
//! The paper's field (eqs. 7-12) stalls for good in local minima: in front
//! of a gap narrower than its repulsion, inside a pocket facing the target.
//! The paper assumes the obstacles are known (Sec. 5), which is what a
//! global planner needs. With `guidance = "roadmap"`:
//! 1. [`map`]: the obstacles' distance field on a grid over the workspace;
//! 2. [`field`]: per target, Dijkstra's shortest paths from every cell that
//!    keeps the clearance (body radius plus margin) to the cells that
//!    measure it;
//! 3. [`guide`]: every `update_period`, the point that replaces the target
//!    in eq. (8): the target itself when the path's end is in view of the
//!    team, else a carrot along the farthest path point in view; a stalled
//!    team replans around where it stalled.
//!
//! Algorithm 1, eqs. (9)-(14) and the router are untouched. [`reach`]
//! decides which targets the sensors can reach at all (`skyrelay check`).

pub mod field;
pub mod guide;
pub mod map;
pub mod reach;

pub use crate::sensor::{GuidanceMode, RoadmapParams};
pub use guide::{Guide, Pursuit};
pub use map::ClearanceMap;
pub use reach::{TargetReach, load_checked, reachability};

use crate::environment::TargetId;
use glam::DVec2;

/// One carrot update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuideUpdate {
    /// Time (s).
    pub t: f64,
    /// The target pursued.
    pub target: TargetId,
    /// The carrot, `None` when the target itself was in view (or no path
    /// was known).
    pub carrot: Option<DVec2>,
    /// Whether the team had stalled and the guide planned again.
    pub replanned: bool,
    /// How many sensors did not see the team's carrot (or the target) and
    /// followed their own paths.
    pub own: usize,
}

/// A path planned from the team to a target, corners cut where the
/// clearance allows (for figures: the carrot follows the grid path).
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPath {
    /// When it was planned (s).
    pub t: f64,
    /// The target it leads to.
    pub target: TargetId,
    /// Its points from the team's reference to a point measuring the
    /// target (m).
    pub points: Vec<DVec2>,
}

/// What a guide decided through a run, for `guidance.csv`, `paths.csv` and
/// figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GuidanceLog {
    /// Every update, in time order.
    pub updates: Vec<GuideUpdate>,
    /// Every path planned (at each new target and each replan).
    pub paths: Vec<PlannedPath>,
}

/// The run directory's record of the guide's carrots.
pub const GUIDANCE_FILE: &str = "guidance.csv";
/// The run directory's record of the guide's planned paths.
pub const PATHS_FILE: &str = "paths.csv";

impl GuidanceLog {
    /// `guidance.csv`: one row per update, `t,target,carrot_x,carrot_y,
    /// replanned,own` (target 1-based; the carrot empty while the target
    /// itself is in view; `own` the sensors following their own paths).
    pub fn updates_csv(&self) -> String {
        let mut out = String::from("t,target,carrot_x,carrot_y,replanned,own\n");
        for u in &self.updates {
            let (x, y) =
                u.carrot.map_or((String::new(), String::new()), |c| (format!("{:?}", c.x), format!("{:?}", c.y)));
            out.push_str(&format!("{:?},{},{x},{y},{},{}\n", u.t, u.target.0 + 1, u.replanned, u.own));
        }
        out
    }

    /// `paths.csv`: one row per point, `path,t,target,x,y` (path and target
    /// 1-based).
    pub fn paths_csv(&self) -> String {
        let mut out = String::from("path,t,target,x,y\n");
        for (n, p) in self.paths.iter().enumerate() {
            for q in &p.points {
                out.push_str(&format!("{},{:?},{},{:?},{:?}\n", n + 1, p.t, p.target.0 + 1, q.x, q.y));
            }
        }
        out
    }

    /// Reads the two files back (see [`GuidanceLog::updates_csv`] and
    /// [`GuidanceLog::paths_csv`]); the message names the line.
    pub fn parse(updates: &str, paths: &str) -> Result<GuidanceLog, String> {
        fn fields<'a>(text: &'a str, header: &str) -> Result<Vec<(usize, Vec<&'a str>)>, String> {
            let mut lines = text.lines().enumerate();
            match lines.next() {
                Some((_, h)) if h == header => {}
                _ => return Err(format!("line 1: expected the header {header:?}")),
            }
            let n = header.split(',').count();
            lines
                .map(|(i, l)| {
                    let f: Vec<&str> = l.split(',').collect();
                    if f.len() == n { Ok((i + 1, f)) } else { Err(format!("line {}: expected {n} fields", i + 1)) }
                })
                .collect()
        }
        let num = |line: usize, s: &str| s.parse::<f64>().map_err(|_| format!("line {line}: {s:?} is not a number"));
        let target = |line: usize, s: &str| match s.parse::<usize>() {
            Ok(j) if j >= 1 => Ok(TargetId(j - 1)),
            _ => Err(format!("line {line}: {s:?} is not a target number")),
        };
        let mut log = GuidanceLog::default();
        for (line, f) in fields(updates, "t,target,carrot_x,carrot_y,replanned,own")? {
            let carrot = match (f[2], f[3]) {
                ("", "") => None,
                (x, y) => Some(DVec2::new(num(line, x)?, num(line, y)?)),
            };
            let replanned = f[4].parse::<bool>().map_err(|_| format!("line {line}: expected true or false"))?;
            let own = f[5].parse::<usize>().map_err(|_| format!("line {line}: expected a count"))?;
            log.updates.push(GuideUpdate { t: num(line, f[0])?, target: target(line, f[1])?, carrot, replanned, own });
        }
        for (line, f) in fields(paths, "path,t,target,x,y")? {
            let n = f[0].parse::<usize>().map_err(|_| format!("line {line}: expected a path number"))?;
            if n == log.paths.len() + 1 {
                log.paths.push(PlannedPath { t: num(line, f[1])?, target: target(line, f[2])?, points: Vec::new() });
            } else if n != log.paths.len() {
                return Err(format!("line {line}: path {n} out of order"));
            }
            let p = log.paths.last_mut().expect("pushed above");
            p.points.push(DVec2::new(num(line, f[3])?, num(line, f[4])?));
        }
        Ok(log)
    }

    /// The carrot in force at time `t` (s), if any, and the path planned
    /// last before it.
    pub fn at(&self, t: f64) -> (Option<DVec2>, Option<&PlannedPath>) {
        let u = self.updates.partition_point(|u| u.t <= t);
        let p = self.paths.partition_point(|p| p.t <= t);
        let carrot = u.checked_sub(1).and_then(|i| self.updates[i].carrot);
        (carrot, p.checked_sub(1).map(|i| &self.paths[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_log_files_read_back_exactly() {
        let log = GuidanceLog {
            updates: vec![
                GuideUpdate {
                    t: 0.0,
                    target: TargetId(0),
                    carrot: Some(DVec2::new(0.1, -2.5)),
                    replanned: false,
                    own: 1,
                },
                GuideUpdate { t: 0.1, target: TargetId(1), carrot: None, replanned: true, own: 0 },
            ],
            paths: vec![
                PlannedPath { t: 0.0, target: TargetId(0), points: vec![DVec2::ZERO, DVec2::new(1.0 / 3.0, 2.0)] },
                PlannedPath { t: 0.1, target: TargetId(1), points: vec![DVec2::X] },
            ],
        };
        let back = GuidanceLog::parse(&log.updates_csv(), &log.paths_csv()).unwrap();
        assert_eq!(back, log);
        assert_eq!(log.at(0.05), (Some(DVec2::new(0.1, -2.5)), Some(&log.paths[0])));
        assert_eq!(log.at(0.2).0, None);
        assert!(GuidanceLog::parse("t,x\n", "").unwrap_err().contains("line 1"));
    }
}
