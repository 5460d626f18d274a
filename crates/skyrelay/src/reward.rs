//! The router reward, eqs. (15)-(18) (SPEC section 5).

use crate::scenario::RewardParams;
use glam::{DVec2, DVec3};

/// The terms of eq. (18) at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reward {
    /// `rho_c`, eq. (15).
    pub connectivity: f64,
    /// `u_r^T R u_r`, eq. (17).
    pub effort: f64,
    /// `Upsilon = rho_c - u_r^T R u_r`, eq. (18).
    pub total: f64,
}

/// Eq. (16): `rho_r(i) = |p_r - p_i| - delta_r` (xy, m).
pub fn separation(router: DVec2, sensor: DVec2, delta_r: f64) -> f64 {
    router.distance(sensor) - delta_r
}

/// Eq. (15): `rho_c = sum_i zeta exp(-rho_r(i) / tau)`.
pub fn connectivity_reward(
    router: DVec2,
    sensors: impl IntoIterator<Item = DVec2>,
    delta_r: f64,
    p: &RewardParams,
) -> f64 {
    sensors.into_iter().map(|s| p.zeta * (-separation(router, s, delta_r) / p.tau).exp()).sum()
}

/// Eq. (17): `u_r^T R u_r` with `R = diag(a, b, c)`.
pub fn effort_cost(u: DVec3, p: &RewardParams) -> f64 {
    let [a, b, c] = p.weights;
    a * u.x * u.x + b * u.y * u.y + c * u.z * u.z
}

/// Eq. (18): `Upsilon(q_r, u_r) = rho_c(q_r) - rho_r(u_r)`.
pub fn reward(
    router: DVec2,
    sensors: impl IntoIterator<Item = DVec2>,
    u: DVec3,
    delta_r: f64,
    p: &RewardParams,
) -> Reward {
    let connectivity = connectivity_reward(router, sensors, delta_r, p);
    let effort = effort_cost(u, p);
    Reward { connectivity, effort, total: connectivity - effort }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: RewardParams = RewardParams { zeta: 0.5, tau: 0.275, weights: [0.5, 0.5, 0.5] };

    #[test]
    fn hand_computed_reward() {
        let r = DVec2::ZERO;
        // One sensor on the coverage boundary: exp(0) * 0.5 = 0.5.
        // One at distance 1.275: rho_r = 0.275, 0.5 * e^-1.
        let sensors = [DVec2::new(1.0, 0.0), DVec2::new(0.0, 1.275)];
        let u = DVec3::new(0.2, -0.4, 0.0);
        let out = reward(r, sensors, u, 1.0, &PAPER);
        let expected_c = 0.5 + 0.5 * (-1.0f64).exp();
        assert!((out.connectivity - expected_c).abs() < 1e-15);
        assert!((out.effort - 0.5 * (0.04 + 0.16)).abs() < 1e-15);
        assert!((out.total - (expected_c - 0.1)).abs() < 1e-15);
        assert!((separation(r, sensors[1], 1.0) - 0.275).abs() < 1e-15);
    }

    #[test]
    fn weights_are_per_axis() {
        let p = RewardParams { weights: [1.0, 2.0, 3.0], ..PAPER };
        assert_eq!(effort_cost(DVec3::new(1.0, 1.0, 1.0), &p), 6.0);
    }
}
