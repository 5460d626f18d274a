//! The potential router, eqs. (24)-(26), the controller the paper simulated
//! (docs/model.md §5): `controller = "potential"`.

use super::{Gain, RouterContext, RouterController};
use glam::{DVec2, DVec3};

/// Gains of the potential router, eqs. (24)-(26).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PotentialGains {
    /// `eta_r` (1/s^2 per m of potential); paper 0.425.
    pub eta: f64,
    /// `k3`; paper 0.95.
    pub k3: f64,
    /// `k4` (1/s), velocity damping (docs/model.md §5 reading); paper 0.85.
    pub k4: f64,
}

impl PotentialGains {
    /// The paper's gains (Sec. 5; docs/model.md §7 defaults).
    pub const PAPER: PotentialGains = PotentialGains { eta: 0.425, k3: 0.95, k4: 0.85 };

    /// The keys of `potential = { ... }`, defaulting to [`Self::PAPER`].
    pub const KEYS: [Gain; 3] =
        [Gain { key: "eta", default: 0.425 }, Gain { key: "k3", default: 0.95 }, Gain { key: "k4", default: 0.85 }];

    /// The gains from their values in the order of [`Self::KEYS`].
    pub fn from_values([eta, k3, k4]: [f64; 3]) -> Self {
        PotentialGains { eta, k3, k4 }
    }

    /// The values in the order of [`Self::KEYS`].
    pub fn values(&self) -> [f64; 3] {
        [self.eta, self.k3, self.k4]
    }

    /// The most sensors beyond `delta_r / 2` whose pull the control loop
    /// holds at step `dt` (s): eqs. (24)-(26) are then a spring of
    /// stiffness `k3 eta_r N` on the double integrator, damped by `k4` and
    /// held over each step, which settles only while `N < 2 k4 / (dt k3
    /// eta_r)` (docs/model.md, "How stiff a barrier the 100 Hz loop
    /// holds"): 421.05 at the paper's gains and step. Infinite when `k3
    /// eta_r <= 0` (no spring).
    pub fn loop_bound(&self, dt: f64) -> f64 {
        let spring = self.k3 * self.eta * dt;
        if spring > 0.0 { 2.0 * self.k4 / spring } else { f64::INFINITY }
    }

    /// The `eta_r` at which [`Self::loop_bound`] is `sensors`.
    pub fn eta_holding(&self, sensors: usize, dt: f64) -> f64 {
        2.0 * self.k4 / (dt * self.k3 * sensors as f64)
    }
}

/// The potential router as a [`RouterController`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PotentialRouter {
    /// Its gains.
    pub gains: PotentialGains,
}

impl RouterController for PotentialRouter {
    fn name(&self) -> &str {
        "potential"
    }

    fn control(&mut self, cx: &RouterContext<'_>) -> DVec3 {
        let r = cx.router();
        let sensors = cx.sensors.iter().map(|s| s.position).zip(cx.distances.iter().copied());
        potential_router_control(r.position, r.velocity, sensors, &self.gains, cx.coverage_radius)
    }
}

/// Gradient of `U_r = sum_i 1/2 eta_r rho_rs^2` over the sensors with `rho_rs
/// >= delta_r / 2` (eq. 24), with respect to the router's xy position:
/// `sum eta_r (p_r - p_i)`. `sensors` yields each sensor's xy position and
/// its xy distance `rho_rs` to the router (m).
pub fn router_potential_gradient(
    router: DVec2,
    sensors: impl IntoIterator<Item = (DVec2, f64)>,
    eta: f64,
    delta_r: f64,
) -> DVec2 {
    sensors.into_iter().filter(|(_, rho_rs)| *rho_rs >= delta_r / 2.0).map(|(s, _)| (router - s) * eta).sum()
}

/// Eqs. (25)-(26) as docs/model.md §5 reads them:
/// `u_r = -k3 [dU_r/dx, dU_r/dy, 0] - k4 q_r'` (velocity damping; the paper's
/// `+ k4 u_r''` is not realisable).
pub fn potential_router_control(
    position: DVec3,
    velocity: DVec3,
    sensors: impl IntoIterator<Item = (DVec2, f64)>,
    gains: &PotentialGains,
    delta_r: f64,
) -> DVec3 {
    let g = router_potential_gradient(position.truncate(), sensors, gains.eta, delta_r);
    DVec3::new(-gains.k3 * g.x, -gains.k3 * g.y, 0.0) - velocity * gains.k4
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::MobileRouter;

    #[test]
    fn only_far_sensors_attract() {
        let gains = PotentialGains { eta: 0.5, k3: 2.0, k4: 0.1 };
        let sensors = [DVec2::new(1.0, 0.0), DVec2::new(0.0, 0.2), DVec2::new(0.0, -0.5)].map(|s| (s, s.length()));
        // delta_r = 1: sensors at 1.0 and 0.5 count (>= 0.5), the one at 0.2 does not.
        let g = router_potential_gradient(DVec2::ZERO, sensors, 0.5, 1.0);
        assert_eq!(g, DVec2::new(-0.5, 0.25));
        let u = potential_router_control(DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.2, 0.0, 0.0), sensors, &gains, 1.0);
        assert!((u - DVec3::new(1.0 - 0.02, -0.5, 0.0)).length() < 1e-15);
    }

    #[test]
    fn the_paper_gains_hold_the_router_only_while_few_sensors_pull() {
        // Eqs. (24)-(26) with every sensor beyond delta_r / 2 are a spring
        // of stiffness k3 eta N on a double integrator damped by k4; held
        // over each step (eq. 6's exact step), it settles only while
        // k3 eta N < 2 k4 / dt (docs/model.md, "How stiff a barrier the
        // 100 Hz loop holds"): N < 2 (0.85) / (0.01 (0.95) (0.425)) = 421.05
        // sensors at the paper's gains and step. Half the sensors 100 m to
        // either side, so their pull stays linear in the router's position;
        // over 60 s the router's offset falls to 0.28x at N = 400 and grows
        // 5.8x at N = 450, as the step's determinant says.
        let gains = PotentialGains::PAPER;
        assert!((gains.loop_bound(0.01) - 421.0526).abs() < 1e-3, "{}", gains.loop_bound(0.01));
        assert_eq!(PotentialGains { eta: 0.0, ..gains }.loop_bound(0.01), f64::INFINITY);
        for (n, settles) in [(400, true), (450, false)] {
            let sensors: Vec<(DVec2, f64)> =
                (0..n).map(|i| DVec2::new(if i % 2 == 0 { 100.0 } else { -100.0 }, 0.0)).map(|s| (s, 100.0)).collect();
            let mut r = MobileRouter { position: DVec3::new(1.0, 0.0, 1.0), velocity: DVec3::ZERO };
            for _ in 0..6000 {
                let u = potential_router_control(r.position, r.velocity, sensors.iter().copied(), &gains, 1.0);
                r = crate::integrate::router_exact(r, u, 0.01);
            }
            // The oscillation's amplitude: sqrt(x^2 + v^2 / K).
            let stiffness = gains.k3 * gains.eta * n as f64;
            let amplitude = r.position.x.hypot(r.velocity.x / stiffness.sqrt());
            assert!(if settles { amplitude < 0.5 } else { amplitude > 2.0 }, "N = {n}: {amplitude}");
        }
    }
}
