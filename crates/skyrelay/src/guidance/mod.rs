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
    /// The team whose guide it is (0 without groups; docs/network.md,
    /// "Groups").
    pub team: usize,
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
    /// The team it was planned for (0 without groups).
    pub team: usize,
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
    /// Every update, in time order (team by team at the same time).
    pub updates: Vec<GuideUpdate>,
    /// Every path planned (at each new target and each replan).
    pub paths: Vec<PlannedPath>,
    /// Whether the run had several teams, each with its guide: the files
    /// then carry a `group` column (the team, 1-based).
    pub grouped: bool,
}

/// The run directory's record of the guide's carrots.
pub const GUIDANCE_FILE: &str = "guidance.csv";
/// The run directory's record of the guide's planned paths.
pub const PATHS_FILE: &str = "paths.csv";

/// `guidance.csv`'s header; a grouped run's adds `,group`.
const UPDATES_HEADER: &str = "t,target,carrot_x,carrot_y,replanned,own";
/// `paths.csv`'s header; a grouped run's adds `,group`.
const PATHS_HEADER: &str = "path,t,target,x,y";

impl GuidanceLog {
    /// The logs of several teams' guides as one: updates and paths in time
    /// order, team by team at equal times; grouped when there are several.
    pub fn merged(logs: &[&GuidanceLog]) -> GuidanceLog {
        let mut out = GuidanceLog { grouped: logs.len() > 1, ..GuidanceLog::default() };
        for log in logs {
            out.updates.extend_from_slice(&log.updates);
            out.paths.extend(log.paths.iter().cloned());
        }
        // Stable sorts: equal times keep team order.
        out.updates.sort_by(|a, b| a.t.total_cmp(&b.t));
        out.paths.sort_by(|a, b| a.t.total_cmp(&b.t));
        out
    }

    /// The `,group` column's value for `team`, or nothing without groups.
    fn group_field(&self, team: usize) -> String {
        if self.grouped { format!(",{}", team + 1) } else { String::new() }
    }

    /// The header of a file, with `,group` when grouped.
    fn header(&self, base: &str) -> String {
        if self.grouped { format!("{base},group\n") } else { format!("{base}\n") }
    }

    /// `guidance.csv`: one row per update, `t,target,carrot_x,carrot_y,
    /// replanned,own` (target 1-based; the carrot empty while the target
    /// itself is in view; `own` the sensors following their own paths),
    /// then `group` (1-based) when grouped.
    pub fn updates_csv(&self) -> String {
        let mut out = self.header(UPDATES_HEADER);
        for u in &self.updates {
            let (x, y) =
                u.carrot.map_or((String::new(), String::new()), |c| (format!("{:?}", c.x), format!("{:?}", c.y)));
            let g = self.group_field(u.team);
            out.push_str(&format!("{:?},{},{x},{y},{},{}{g}\n", u.t, u.target.0 + 1, u.replanned, u.own));
        }
        out
    }

    /// `paths.csv`: one row per point, `path,t,target,x,y` (path and target
    /// 1-based), then `group` when grouped.
    pub fn paths_csv(&self) -> String {
        let mut out = self.header(PATHS_HEADER);
        for (n, p) in self.paths.iter().enumerate() {
            let g = self.group_field(p.team);
            for q in &p.points {
                out.push_str(&format!("{},{:?},{},{:?},{:?}{g}\n", n + 1, p.t, p.target.0 + 1, q.x, q.y));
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
        /// The rows after the header `header` (or `header,group`: then
        /// true).
        fn rows<'a>(
            file: &'static str,
            text: &'a str,
            header: &str,
        ) -> Result<(Rows<'a>, bool), (&'static str, usize, String)> {
            let mut lines = text.lines().enumerate();
            let grouped = match lines.next() {
                Some((_, h)) if h == header => false,
                Some((_, h)) if h.strip_suffix(",group") == Some(header) => true,
                _ => return Err((file, 1, format!("expected the header {header:?} (or with \",group\")"))),
            };
            let n = header.split(',').count() + usize::from(grouped);
            lines
                .map(|(i, l)| {
                    let f: Vec<&str> = l.split(',').collect();
                    if f.len() == n { Ok((i + 1, f)) } else { Err((file, i + 1, format!("expected {n} fields"))) }
                })
                .collect::<Result<Rows<'a>, _>>()
                .map(|r| (r, grouped))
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
        let group = |file, line, f: &[&str], grouped: bool| match grouped {
            false => Ok(0),
            true => match count(file, line, f[f.len() - 1], "a group number")? {
                0 => Err((file, line, "group numbers start at 1".to_string())),
                g => Ok(g - 1),
            },
        };
        let u = GUIDANCE_FILE;
        let (update_rows, grouped) = rows(u, updates, UPDATES_HEADER)?;
        let mut log = GuidanceLog { grouped, ..GuidanceLog::default() };
        for (line, f) in update_rows {
            let carrot = match (f[2], f[3]) {
                ("", "") => None,
                (x, y) => Some(DVec2::new(num(u, line, x)?, num(u, line, y)?)),
            };
            let replanned = f[4].parse::<bool>().map_err(|_| (u, line, "expected true or false".to_string()))?;
            let own = count(u, line, f[5], "a count")?;
            let (t, target) = (num(u, line, f[0])?, target(u, line, f[1])?);
            let team = group(u, line, &f, grouped)?;
            log.updates.push(GuideUpdate { t, team, target, carrot, replanned, own });
        }
        let p = PATHS_FILE;
        let (path_rows, paths_grouped) = rows(p, paths, PATHS_HEADER)?;
        if paths_grouped != grouped {
            return Err((p, 1, format!("expected a group column as {u} has one, or none as it has none")));
        }
        for (line, f) in path_rows {
            let n = count(p, line, f[0], "a path number")?;
            if n == log.paths.len() + 1 {
                let (t, target) = (num(p, line, f[1])?, target(p, line, f[2])?);
                let team = group(p, line, &f, grouped)?;
                log.paths.push(PlannedPath { t, team, target, points: Vec::new() });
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
    /// last before it (of the last team to update, in a grouped run: see
    /// [`GuidanceLog::at_each`]).
    pub fn at(&self, t: f64) -> (Option<DVec2>, Option<&PlannedPath>) {
        let u = self.updates.partition_point(|u| u.t <= t);
        let p = self.paths.partition_point(|p| p.t <= t);
        let carrot = u.checked_sub(1).and_then(|i| self.updates[i].carrot);
        (carrot, p.checked_sub(1).map(|i| &self.paths[i]))
    }

    /// How many teams' guides the log holds: 1 without groups, else one
    /// past the highest team recorded (0 for an empty grouped log).
    pub fn teams(&self) -> usize {
        if !self.grouped {
            return 1;
        }
        let last = self.updates.iter().map(|u| u.team).chain(self.paths.iter().map(|p| p.team)).max();
        last.map_or(0, |g| g + 1)
    }

    /// Per team, in team order: its carrot in force at time `t` (s) and
    /// its path planned last before it; one entry, [`GuidanceLog::at`],
    /// without groups.
    pub fn at_each(&self, t: f64) -> Vec<(Option<DVec2>, Option<&PlannedPath>)> {
        if !self.grouped {
            return vec![self.at(t)];
        }
        let u = self.updates.partition_point(|u| u.t <= t);
        let p = self.paths.partition_point(|p| p.t <= t);
        (0..self.teams())
            .map(|g| {
                let carrot = self.updates[..u].iter().rev().find(|u| u.team == g).and_then(|u| u.carrot);
                (carrot, self.paths[..p].iter().rev().find(|p| p.team == g))
            })
            .collect()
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
                    team: 0,
                    target: TargetId(0),
                    carrot: Some(DVec2::new(0.1, -2.5)),
                    replanned: false,
                    own: 1,
                },
                GuideUpdate { t: 0.1, team: 0, target: TargetId(1), carrot: None, replanned: true, own: 0 },
            ],
            paths: vec![
                PlannedPath {
                    t: 0.0,
                    team: 0,
                    target: TargetId(0),
                    points: vec![DVec2::ZERO, DVec2::new(1.0 / 3.0, 2.0)],
                },
                PlannedPath { t: 0.1, team: 0, target: TargetId(1), points: vec![DVec2::X] },
            ],
            grouped: false,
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

    #[test]
    fn two_teams_logs_merge_in_time_order_and_read_back_with_their_groups() {
        let update = |t: f64, team: usize, target: usize, carrot: Option<DVec2>| GuideUpdate {
            t,
            team,
            target: TargetId(target),
            carrot,
            replanned: false,
            own: 0,
        };
        let path = |t: f64, team: usize, target: usize| PlannedPath {
            t,
            team,
            target: TargetId(target),
            points: vec![DVec2::new(t, team as f64)],
        };
        let east = GuidanceLog {
            updates: vec![update(0.0, 0, 0, Some(DVec2::X)), update(0.1, 0, 0, None)],
            paths: vec![path(0.0, 0, 0)],
            grouped: false,
        };
        let west = GuidanceLog {
            updates: vec![update(0.0, 1, 1, Some(DVec2::Y)), update(0.05, 1, 3, Some(DVec2::NEG_Y))],
            paths: vec![path(0.0, 1, 1), path(0.05, 1, 3)],
            grouped: false,
        };
        let log = GuidanceLog::merged(&[&east, &west]);
        assert!(log.grouped);
        let order: Vec<(f64, usize)> = log.updates.iter().map(|u| (u.t, u.team)).collect();
        assert_eq!(order, [(0.0, 0), (0.0, 1), (0.05, 1), (0.1, 0)]);
        assert!(
            log.updates_csv().starts_with("t,target,carrot_x,carrot_y,replanned,own,group\n0.0,1,1.0,0.0,false,0,1\n")
        );
        assert!(log.paths_csv().starts_with("path,t,target,x,y,group\n1,0.0,1,0.0,0.0,1\n2,0.0,2,0.0,1.0,2\n"));
        let back = GuidanceLog::parse(&log.updates_csv(), &log.paths_csv()).unwrap();
        assert_eq!(back, log);
        // Each team's carrot and path in force, whichever updated last.
        let at = log.at_each(0.07);
        assert_eq!((at.len(), log.teams(), east.teams()), (2, 2, 1));
        assert_eq!((at[0].0, at[0].1.map(|p| p.target)), (Some(DVec2::X), Some(TargetId(0))));
        assert_eq!((at[1].0, at[1].1.map(|p| p.target)), (Some(DVec2::NEG_Y), Some(TargetId(3))));
        // One team's files keep their header; a group column in one file
        // only is an error.
        assert_eq!(east.at_each(0.07), vec![east.at(0.07)]);
        assert!(!east.updates_csv().contains("group"));
        assert_eq!(GuidanceLog::parse(&log.updates_csv(), &east.paths_csv()).unwrap_err().0, PATHS_FILE);
        let zero = "t,target,carrot_x,carrot_y,replanned,own,group\n0.0,1,,,false,0,0\n";
        assert_eq!(GuidanceLog::parse(zero, "path,t,target,x,y,group\n").unwrap_err().1, 2);
    }
}
