//! The coverage router: flies the router towards the centre of the
//! sensors' minimum enclosing circle, leading the moving team
//! (`controller = "mec"`). Not in the paper; the strong geometric baseline
//! of docs/coverage.md, which comes close to the coverage bound that no
//! single router can beat ([`crate::enclosing`]).
//!
//! Each sensor's position is predicted `lead` seconds ahead from its
//! velocity, `q_i = p_i + lead v_i (cos theta_i, sin theta_i)`; with `c`
//! the centre of the minimum enclosing circle of the `q_i` and `c' = mean_i
//! v_i (cos theta_i, sin theta_i)` the team's mean velocity,
//! `u = k_p (c - p_r) + k_d (c' - p_r')` in the xy plane, scaled down to
//! `|u| <= accel`, `u_z = 0`.

use super::{Gain, RouterContext, RouterController};
use crate::agent::{MobileSensor, team_mean};
use crate::enclosing::min_enclosing_circle_in_place;
use glam::{DVec2, DVec3};

/// Gains of the coverage router (`[router.mec]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MecGains {
    /// `k_p` (1/s^2); default 36.
    pub kp: f64,
    /// `k_d` (1/s); default 9 (damping ratio `k_d / (2 sqrt(k_p))` = 0.75).
    pub kd: f64,
    /// How far ahead the sensors are predicted (s), > 0; default 0.05.
    pub lead: f64,
    /// The largest acceleration (m/s^2); default 10 (about 1 g, within a
    /// small multirotor's reach).
    pub accel: f64,
}

impl MecGains {
    /// The defaults: a stiff tracker, since a team as wide as the disk
    /// leaves no room for lag. Tuned on training sets only (the 200
    /// scenarios of `generate --seed 1` and 50 wide teams of `--seed 1
    /// --sensors 5..8` with a 0.7 m disk), never on the held-out sets
    /// (docs/coverage.md).
    pub const DEFAULT: MecGains = MecGains { kp: 36.0, kd: 9.0, lead: 0.05, accel: 10.0 };

    /// The keys of `mec = { ... }`, defaulting to [`Self::DEFAULT`].
    pub const KEYS: [Gain; 4] = [
        Gain { key: "kp", default: 36.0 },
        Gain { key: "kd", default: 9.0 },
        Gain { key: "lead", default: 0.05 },
        Gain { key: "accel", default: 10.0 },
    ];

    /// The gains from their values in the order of [`Self::KEYS`].
    pub fn from_values([kp, kd, lead, accel]: [f64; 4]) -> Self {
        MecGains { kp, kd, lead, accel }
    }

    /// The values in the order of [`Self::KEYS`].
    pub fn values(&self) -> [f64; 4] {
        [self.kp, self.kd, self.lead, self.accel]
    }
}

/// The law of the module documentation; `points` is scratch space.
pub fn mec_control(
    position: DVec3,
    velocity: DVec3,
    sensors: &[MobileSensor],
    gains: &MecGains,
    points: &mut Vec<DVec2>,
) -> DVec3 {
    points.clear();
    points.extend(sensors.iter().map(|s| s.position + s.velocity() * gains.lead));
    let Some(circle) = min_enclosing_circle_in_place(points) else { return DVec3::ZERO };
    let (_, w) = team_mean(sensors);
    let u = (circle.center - position.truncate()) * gains.kp + (w - velocity.truncate()) * gains.kd;
    let n = u.length();
    let u = if n > gains.accel { u * (gains.accel / n) } else { u };
    u.extend(0.0)
}

/// The coverage router as a [`RouterController`].
#[derive(Debug, Clone, PartialEq)]
pub struct MecRouter {
    /// Its gains.
    pub gains: MecGains,
    points: Vec<DVec2>,
}

impl MecRouter {
    /// A coverage router with `gains`.
    pub fn new(gains: MecGains) -> Self {
        MecRouter { gains, points: Vec::new() }
    }
}

impl RouterController for MecRouter {
    fn name(&self) -> &str {
        "mec"
    }

    fn control(&mut self, cx: &RouterContext<'_>) -> DVec3 {
        let r = cx.router();
        mec_control(r.position, r.velocity, cx.sensors, &self.gains, &mut self.points)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pd_towards_the_led_enclosing_centre_with_an_acceleration_limit() {
        // Two sensors at rest at (0, 0) and (2, 0): centre (1, 0).
        let sensors = [
            MobileSensor { position: DVec2::new(0.0, 0.0), heading: 0.0, speed: 0.0 },
            MobileSensor { position: DVec2::new(2.0, 0.0), heading: 0.0, speed: 0.0 },
        ];
        let g = MecGains { kp: 1.0, kd: 2.0, lead: 1.0, accel: 10.0 };
        let mut scratch = Vec::new();
        let u = mec_control(DVec3::new(1.0, 0.5, 1.0), DVec3::new(0.1, 0.0, 0.0), &sensors, &g, &mut scratch);
        // kp (1 - 1, 0 - 0.5) + kd (0 - 0.1, 0 - 0) = (-0.2, -0.5).
        assert!((u - DVec3::new(-0.2, -0.5, 0.0)).length() < 1e-15);
        // Moving at 0.5 m/s in +x, both predicted 0.5 m ahead: centre (1.5, 0).
        let moving = sensors.map(|s| MobileSensor { speed: 0.5, ..s });
        let u = mec_control(DVec3::new(1.5, 0.0, 1.0), DVec3::new(0.5, 0.0, 0.0), &moving, &g, &mut scratch);
        assert!(u.length() < 1e-15, "on the led centre at the team's speed: {u}");
        // The limit scales the vector down.
        let far =
            mec_control(DVec3::new(11.0, 0.0, 1.0), DVec3::ZERO, &sensors, &MecGains { accel: 1.0, ..g }, &mut scratch);
        assert!((far.length() - 1.0).abs() < 1e-15 && far.x < 0.0);
    }
}
