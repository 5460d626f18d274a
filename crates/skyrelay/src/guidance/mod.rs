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
//!    team, else a carrot along the farthest path point in view (a sensor
//!    that cannot see it follows its own path); a stalled team's carrot is
//!    pushed out, and if it stalls again the guide replans around where it
//!    stalled.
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
    /// [`GuidanceLog::paths_csv`]); an error names the file
    /// ([`GUIDANCE_FILE`] or [`PATHS_FILE`]), the 1-based line and what is
    /// wrong.
    pub fn parse(updates: &str, paths: &str) -> Result<GuidanceLog, (&'static str, usize, String)> {
        type Rows<'a> = Vec<(usize, Vec<&'a str>)>;
        fn rows<'a>(
            file: &'static str,
            text: &'a str,
            header: &str,
        ) -> Result<Rows<'a>, (&'static str, usize, String)> {
            let mut lines = text.lines().enumerate();
            match lines.next() {
                Some((_, h)) if h == header => {}
                _ => return Err((file, 1, format!("expected the header {header:?}"))),
            }
            let n = header.split(',').count();
            lines
                .map(|(i, l)| {
                    let f: Vec<&str> = l.split(',').collect();
                    if f.len() == n { Ok((i + 1, f)) } else { Err((file, i + 1, format!("expected {n} fields"))) }
                })
                .collect()
        }
        fn num(file: &'static str, line: usize, s: &str) -> Result<f64, (&'static str, usize, String)> {
            match s.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err((file, line, format!("{s:?} is not a finite number"))),
            }
        }
        fn count(file: &'static str, line: usize, s: &str, what: &str) -> Result<usize, (&'static str, usize, String)> {
            s.parse::<usize>().map_err(|_| (file, line, format!("{s:?} is not {what}")))
        }
        let target = |file, line, s: &str| match count(file, line, s, "a target number")? {
            0 => Err((file, line, "target numbers start at 1".to_string())),
            j => Ok(TargetId(j - 1)),
        };
        let mut log = GuidanceLog::default();
        let u = GUIDANCE_FILE;
        for (line, f) in rows(u, updates, "t,target,carrot_x,carrot_y,replanned,own")? {
            let carrot = match (f[2], f[3]) {
                ("", "") => None,
                (x, y) => Some(DVec2::new(num(u, line, x)?, num(u, line, y)?)),
            };
            let replanned = f[4].parse::<bool>().map_err(|_| (u, line, "expected true or false".to_string()))?;
            let own = count(u, line, f[5], "a count")?;
            let (t, target) = (num(u, line, f[0])?, target(u, line, f[1])?);
            log.updates.push(GuideUpdate { t, target, carrot, replanned, own });
        }
        let p = PATHS_FILE;
        for (line, f) in rows(p, paths, "path,t,target,x,y")? {
            let n = count(p, line, f[0], "a path number")?;
            if n == log.paths.len() + 1 {
                let (t, target) = (num(p, line, f[1])?, target(p, line, f[2])?);
                log.paths.push(PlannedPath { t, target, points: Vec::new() });
            } else if n == 0 || n != log.paths.len() {
                return Err((
                    p,
                    line,
                    format!("path {n} out of order, expected {} or {}", log.paths.len(), log.paths.len() + 1),
                ));
            }
            let point = DVec2::new(num(p, line, f[3])?, num(p, line, f[4])?);
            log.paths.last_mut().expect("a path was pushed or continued").points.push(point);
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
        assert_eq!(GuidanceLog::parse("t,x\n", "").unwrap_err().1, 1);
        // A path numbered 0, or out of order, is an error, not a panic.
        let header = "t,target,carrot_x,carrot_y,replanned,own\n";
        for bad in ["path,t,target,x,y\n0,0.0,1,0.0,0.0\n", "path,t,target,x,y\n2,0.0,1,0.0,0.0\n"] {
            assert_eq!(GuidanceLog::parse(header, bad).unwrap_err().0, PATHS_FILE);
        }
        assert!(
            GuidanceLog::parse("t,target,carrot_x,carrot_y,replanned,own\nNaN,1,,,false,0\n", "path,t,target,x,y\n")
                .is_err()
        );
    }
}
