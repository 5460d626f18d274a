//! Safe exploration: a shield between the learner and the router
//! (docs/lspi.md, "The shield").
//!
//! A router that learns online explores, and an exploratory action (or the
//! greedy action of a policy still learning) can fly the router away from
//! the team. Before an action is applied, the shield predicts, for every
//! action of the grid, where the router would be relative to each sensor
//! after holding it for one decision interval, and where it would then stop
//! if it braked at full acceleration; an action whose prediction leaves a
//! sensor outside the coverage disk shrunk by a margin is rejected. The
//! learner's choice is applied when it is admissible; otherwise the
//! admissible action with the highest Q-value is. When no action is safe
//! (the team is already partly uncovered, or spread wider than the disk),
//! the admissible actions are those that come closest: the shield then
//! flies the router back towards the team. The learner learns from the
//! action that was applied.
//!
//! The prediction, per sensor `i` with position `p_i` and velocity `s_i`
//! (held constant over the look-ahead), for the router at `p`, `v` and an
//! action `u` held for `T` seconds:
//! - relative position and velocity `r = p - p_i`, `w = v - s_i`;
//! - after the interval, `r_1 = r + w T + u T^2 / 2`, `w_1 = w + u T`
//!   (the double integrator of eq. (5), exactly);
//! - braking each axis at `a_b` (the action grid's largest component)
//!   until the relative velocity is zero moves it by `w_1 |w_1| / (2 a_b)`,
//!   so it stops at `r_2 = r_1 + w_1 |w_1| / (2 a_b)`; each coordinate is
//!   monotone while braking, so the whole braking path lies in the box
//!   spanned by `r_1` and `r_2`, whose farthest corner from the sensor is at
//!   `f = (max(|r_1x|, |r_2x|), max(|r_1y|, |r_2y|))`;
//! - the excess `|f| - (1 - margin) delta_r` (m); the action's excess is
//!   the worst over the sensors.
//!
//! Distances are in the xy plane, as coverage is (Def. 3.1). The look-ahead
//! brakes towards each sensor on its own, which the router cannot do for
//! all at once when they move apart: it is a one-decision look-ahead with a
//! stopping check, not a proof of safety.

use crate::agent::MobileSensor;
use glam::DVec2;

/// The shield's one parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shield {
    /// The fraction of the coverage radius kept in reserve, in [0, 1): an
    /// action is safe when every predicted distance is at most `(1 -
    /// margin) delta_r`.
    pub margin: f64,
}

impl Shield {
    /// Default margin: 10 % of the coverage radius.
    pub const MARGIN: f64 = 0.1;

    /// The default shield.
    pub const DEFAULT: Shield = Shield { margin: Self::MARGIN };
}

/// What the look-ahead needs: the router's xy state, the sensors, the disk,
/// the interval and the braking acceleration.
#[derive(Debug, Clone, Copy)]
pub struct Lookahead<'a> {
    /// Router xy position (m).
    pub position: DVec2,
    /// Router xy velocity (m/s).
    pub velocity: DVec2,
    /// The sensors (their velocity is held constant).
    pub sensors: &'a [MobileSensor],
    /// `delta_r` (m).
    pub coverage_radius: f64,
    /// How long the action is held (s).
    pub hold: f64,
    /// Braking acceleration per axis (m/s^2), > 0.
    pub brake: f64,
}

impl Shield {
    /// The worst predicted excess (m) over the sensors of holding `u`
    /// (m/s^2): positive when the look-ahead leaves some sensor outside the
    /// shrunk disk (see the module documentation).
    pub fn excess(&self, look: &Lookahead<'_>, u: DVec2) -> f64 {
        let (t, safe) = (look.hold, (1.0 - self.margin) * look.coverage_radius);
        let mut worst = f64::NEG_INFINITY;
        for s in look.sensors {
            let r = look.position - s.position;
            let w = look.velocity - s.velocity();
            let r1 = r + w * t + 0.5 * u * t * t;
            let w1 = w + u * t;
            let r2 = r1 + w1 * w1.abs() / (2.0 * look.brake);
            let far = DVec2::new(r1.x.abs().max(r2.x.abs()), r1.y.abs().max(r2.y.abs()));
            worst = worst.max(far.length() - safe);
        }
        worst
    }

    /// The excess of each action in `actions` (m/s^2).
    pub fn excesses(&self, look: &Lookahead<'_>, actions: impl IntoIterator<Item = DVec2>) -> Vec<f64> {
        actions.into_iter().map(|u| self.excess(look, u)).collect()
    }
}

/// The admission threshold for a set of excesses: an action is admissible
/// when its excess is at most this, i.e. when it is safe (excess <= 0), or,
/// when none is, when it comes closest.
pub fn threshold(excesses: &[f64]) -> f64 {
    excesses.iter().copied().fold(f64::INFINITY, f64::min).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensor(x: f64, y: f64, heading: f64, speed: f64) -> MobileSensor {
        MobileSensor { position: DVec2::new(x, y), heading, speed }
    }

    #[test]
    fn excess_by_hand() {
        // One sensor at rest at the origin, the router at (0.5, 0) moving
        // at +0.2 m/s in x; T = 0.1 s, brake 1 m/s^2, radius 1, margin 0.1.
        let sensors = [sensor(0.0, 0.0, 0.0, 0.0)];
        let look = Lookahead {
            position: DVec2::new(0.5, 0.0),
            velocity: DVec2::new(0.2, 0.0),
            sensors: &sensors,
            coverage_radius: 1.0,
            hold: 0.1,
            brake: 1.0,
        };
        let shield = Shield::DEFAULT;
        // u = (1, 0): r1 = 0.5 + 0.02 + 0.005 = 0.525, w1 = 0.3,
        // r2 = 0.525 + 0.09 / 2 = 0.57; excess 0.57 - 0.9.
        assert!((shield.excess(&look, DVec2::new(1.0, 0.0)) - (0.57 - 0.9)).abs() < 1e-12);
        // u = (-1, 0): r1 = 0.515, w1 = 0.1, r2 = 0.52.
        assert!((shield.excess(&look, DVec2::new(-1.0, 0.0)) - (0.52 - 0.9)).abs() < 1e-12);
        // The braking box: u = (0, 1) adds y: r1 = (0.52, 0.005), w1 = (0.2, 0.1),
        // r2 = (0.54, 0.01); far corner (0.54, 0.01).
        let e = shield.excess(&look, DVec2::new(0.0, 1.0));
        assert!((e - (0.54f64.hypot(0.01) - 0.9)).abs() < 1e-12);
    }

    #[test]
    fn a_moving_sensor_counts_relative_velocity() {
        // The sensor drives away at 0.5 m/s; the router hovers 0.8 m behind
        // it: braking to its velocity from rest needs 0.125 m more.
        let sensors = [sensor(0.8, 0.0, 0.0, 0.5)];
        let look = Lookahead {
            position: DVec2::ZERO,
            velocity: DVec2::ZERO,
            sensors: &sensors,
            coverage_radius: 1.0,
            hold: 0.1,
            brake: 1.0,
        };
        let shield = Shield { margin: 0.0 };
        let hover = shield.excess(&look, DVec2::ZERO);
        // r1 = -0.8 - 0.05 = -0.85, w1 = -0.5, r2 = -0.85 - 0.125 = -0.975.
        assert!((hover - (0.975 - 1.0)).abs() < 1e-12);
        let chase = shield.excess(&look, DVec2::new(1.0, 0.0));
        assert!(chase < hover);
    }

    #[test]
    fn threshold_admits_the_safe_or_else_the_best() {
        assert_eq!(threshold(&[0.3, -0.2, 0.1]), 0.0);
        assert_eq!(threshold(&[0.3, 0.2, 0.4]), 0.2);
    }
}
