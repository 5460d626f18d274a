//! The centroid router: a PD law that flies the router over the sensors'
//! centroid at its own altitude (`controller = "centroid"`). Not in the
//! paper; a geometric baseline for the potential and LSPI routers
//! (docs/model.md §5).
//!
//! With the team's centroid `c = mean_i p_i` and its velocity
//! `c' = mean_i v_i (cos theta_i, sin theta_i)` ([`team_mean`]).
//! `u_r = [k_p (c - p_r) + k_d (c' - p_r'), 0]` in the xy plane, `u_z = 0`.

use super::{Gain, RouterContext, RouterController};
use crate::agent::{MobileSensor, team_mean};
use glam::DVec3;

/// Gains of the centroid router (`[router.centroid]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentroidGains {
    /// `k_p` (1/s^2): acceleration per metre of xy offset from the
    /// centroid; default 1.
    pub kp: f64,
    /// `k_d` (1/s): acceleration per m/s of velocity relative to the
    /// centroid's; default 2 (critically damped with `k_p = 1`).
    pub kd: f64,
}

impl CentroidGains {
    /// The defaults: `k_p = 1`, `k_d = 2`.
    pub const DEFAULT: CentroidGains = CentroidGains { kp: 1.0, kd: 2.0 };

    /// The keys of `centroid = { ... }`, defaulting to [`Self::DEFAULT`].
    pub const KEYS: [Gain; 2] = [Gain { key: "kp", default: 1.0 }, Gain { key: "kd", default: 2.0 }];

    /// The gains from their values in the order of [`Self::KEYS`].
    pub fn from_values([kp, kd]: [f64; 2]) -> Self {
        CentroidGains { kp, kd }
    }

    /// The values in the order of [`Self::KEYS`].
    pub fn values(&self) -> [f64; 2] {
        [self.kp, self.kd]
    }
}

/// The PD law of the module documentation for a router at `position` with
/// `velocity` (m, m/s).
pub fn centroid_control(position: DVec3, velocity: DVec3, sensors: &[MobileSensor], gains: &CentroidGains) -> DVec3 {
    let (c, w) = team_mean(sensors);
    let u = (c - position.truncate()) * gains.kp + (w - velocity.truncate()) * gains.kd;
    u.extend(0.0)
}

/// The centroid router as a [`RouterController`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentroidRouter {
    /// Its gains.
    pub gains: CentroidGains,
}

impl RouterController for CentroidRouter {
    fn name(&self) -> &str {
        "centroid"
    }

    fn control(&mut self, cx: &RouterContext<'_>) -> DVec3 {
        let r = cx.router();
        centroid_control(r.position, r.velocity, cx.sensors, &self.gains)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn pd_towards_the_centroid() {
        let sensors = [
            MobileSensor { position: DVec2::new(1.0, 0.0), heading: 0.0, speed: 0.2 },
            MobileSensor { position: DVec2::new(-1.0, 2.0), heading: std::f64::consts::FRAC_PI_2, speed: 0.4 },
        ];
        // c = (0, 1); c' = (0.1, 0.2) up to rounding of cos(pi/2).
        let (c, w) = team_mean(&sensors);
        assert_eq!(c, DVec2::new(0.0, 1.0));
        assert!((w - DVec2::new(0.1, 0.2)).length() < 1e-15);
        let gains = CentroidGains { kp: 2.0, kd: 0.5 };
        let u = centroid_control(DVec3::new(1.0, 1.0, 1.2), DVec3::new(0.3, 0.0, 0.0), &sensors, &gains);
        // 2 (0 - 1, 1 - 1) + 0.5 (0.1 - 0.3, 0.2 - 0) = (-2.1, 0.1).
        assert!((u - DVec3::new(-2.1, 0.1, 0.0)).length() < 1e-15);
        assert_eq!(u.z, 0.0);
    }

    #[test]
    fn at_rest_over_a_still_centroid_it_hovers() {
        let sensors = [MobileSensor { position: DVec2::new(0.5, -0.5), heading: 1.0, speed: 0.0 }];
        let u = centroid_control(DVec3::new(0.5, -0.5, 1.0), DVec3::ZERO, &sensors, &CentroidGains::DEFAULT);
        assert_eq!(u, DVec3::ZERO);
    }
}
