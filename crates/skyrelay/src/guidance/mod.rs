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

pub use guide::{Guide, Pursuit};
pub use map::ClearanceMap;
pub use reach::{TargetReach, reachability};

use crate::environment::TargetId;
use glam::DVec2;

/// Which global guide steers the sensors' target term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GuidanceMode {
    /// The paper: eq. (8) attracts to the target itself.
    None,
    /// A carrot on a planned path (docs/guidance.md).
    Roadmap,
}

impl GuidanceMode {
    /// The name in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            GuidanceMode::None => "none",
            GuidanceMode::Roadmap => "roadmap",
        }
    }
}

/// The roadmap guide's parameters (`[sensors.roadmap]`; also the
/// clearance the reachability check uses, guidance on or off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadmapParams {
    /// Clearance beyond the body radius the planned path keeps from every
    /// obstacle (m); default 0.05.
    pub margin: f64,
    /// Side of the planning grid's cells (m); default 0.05 (coarser over a
    /// workspace of more than [`map::MAX_CELLS`] cells).
    pub resolution: f64,
    /// Time between carrot updates (s); default 0.1.
    pub update_period: f64,
    /// The carrot's least distance from the team (m); default 1.0.
    pub lookahead: f64,
    /// A team whose cost to go has not fallen by `stall_progress` for this
    /// long (s) replans; default 5.
    pub stall_time: f64,
    /// Progress that counts (m); default 0.1.
    pub stall_progress: f64,
}

impl RoadmapParams {
    /// The defaults above.
    pub const DEFAULT: RoadmapParams = RoadmapParams {
        margin: 0.05,
        resolution: 0.05,
        update_period: 0.1,
        lookahead: 1.0,
        stall_time: 5.0,
        stall_progress: 0.1,
    };
}

impl Default for RoadmapParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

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
