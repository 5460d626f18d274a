//! The per-run numbers a study compares, taken from a [`Summary`].

use crate::metrics::Summary;

/// Which way is better for a metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    /// Larger is better (connected fraction, reward).
    Higher,
    /// Smaller is better (outage, effort).
    Lower,
    /// Not a router's merit (the coverage bound, fixed by the sensors).
    Neither,
}

/// One metric of a run (equal when named alike).
#[derive(Debug, Clone, Copy)]
pub struct Metric {
    /// Its name in `cells.csv`, `summary.csv` and `paired.csv`.
    pub name: &'static str,
    /// Which way is better.
    pub better: Better,
    value: fn(&Summary) -> Option<f64>,
}

impl PartialEq for Metric {
    fn eq(&self, other: &Metric) -> bool {
        self.name == other.name
    }
}

impl Eq for Metric {}

impl Metric {
    /// The metric of `summary`; `None` where it does not exist (the
    /// completion time of an unfinished mission, a bound not computed).
    pub fn of(&self, summary: &Summary) -> Option<f64> {
        (self.value)(summary).filter(|v| v.is_finite())
    }

    /// The metric named `name`.
    pub fn named(name: &str) -> Option<Metric> {
        METRICS.iter().copied().find(|m| m.name == name)
    }

    /// Whether `a` beats `b` strictly (never for [`Better::Neither`]).
    pub fn beats(&self, a: f64, b: f64) -> bool {
        match self.better {
            Better::Higher => a > b,
            Better::Lower => a < b,
            Better::Neither => false,
        }
    }
}

/// Every metric, in the order of the files' columns and rows.
pub const METRICS: [Metric; 11] = [
    Metric { name: "connected_fraction", better: Better::Higher, value: |s| Some(s.connected_fraction) },
    Metric { name: "coverage_bound", better: Better::Neither, value: |s| s.coverage_bound },
    Metric {
        name: "gap_to_bound",
        better: Better::Lower,
        value: |s| s.coverage_bound.map(|b| b - s.connected_fraction),
    },
    Metric { name: "longest_outage", better: Better::Lower, value: |s| Some(s.longest_outage) },
    Metric { name: "reward_mean", better: Better::Higher, value: |s| Some(s.reward_mean) },
    Metric { name: "reward_min", better: Better::Higher, value: |s| Some(s.reward_min) },
    Metric { name: "router_effort", better: Better::Lower, value: |s| Some(s.router_effort) },
    Metric {
        name: "mission_complete",
        better: Better::Higher,
        value: |s| Some(if s.mission_complete { 1.0 } else { 0.0 }),
    },
    Metric { name: "completion_time", better: Better::Lower, value: |s| s.completion_time },
    Metric { name: "collisions", better: Better::Lower, value: |s| Some(s.collisions as f64) },
    Metric { name: "min_obstacle_clearance", better: Better::Higher, value: |s| s.min_obstacle_clearance },
];
