//! The router reward, eqs. (15)-(18) (docs/model.md §5).

use glam::DVec3;

/// Router reward parameters, eqs. (15)-(18).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardParams {
    /// `zeta` of eq. (15) (the paper's "eta = 0.5").
    pub zeta: f64,
    /// `tau` (m) of eq. (15); paper 0.275.
    pub tau: f64,
    /// Diagonal `(a, b, c)` of `R_r`, eq. (17); paper 0.5 each.
    pub weights: [f64; 3],
}

impl RewardParams {
    /// The paper's values (Sec. 5; docs/model.md §5 and §7 defaults).
    pub const PAPER: RewardParams = RewardParams { zeta: 0.5, tau: 0.275, weights: [0.5; 3] };
}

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

/// Eq. (16): `rho_r(i) = |p_r - p_i| - delta_r` (m), from the xy distance
/// `|p_r - p_i|` ([`crate::comms::router_distance`]).
pub fn separation(distance: f64, delta_r: f64) -> f64 {
    distance - delta_r
}

/// Eq. (15): `rho_c = sum_i zeta exp(-rho_r(i) / tau)`, over each sensor's xy
/// distance to the router (m).
pub fn connectivity_reward(distances: impl IntoIterator<Item = f64>, delta_r: f64, p: &RewardParams) -> f64 {
    distances.into_iter().map(|d| connectivity_term(d, delta_r, p)).sum()
}

/// One sensor's term of eq. (15), `zeta exp(-rho_r(i) / tau)`.
fn connectivity_term(distance: f64, delta_r: f64, p: &RewardParams) -> f64 {
    p.zeta * (-separation(distance, delta_r) / p.tau).exp()
}

/// Eq. (15) as [`connectivity_reward`] sums it, bit for bit: for a large
/// team (from [`crate::integrate::PARALLEL_FROM`] sensors, on more than one
/// thread) the terms, an `exp` each, are computed in parallel into `terms`
/// and then summed in order, one thread.
pub fn connectivity_reward_of(distances: &[f64], delta_r: f64, p: &RewardParams, terms: &mut Vec<f64>) -> f64 {
    use rayon::prelude::*;
    if !crate::integrate::parallel(distances.len()) {
        return connectivity_reward(distances.iter().copied(), delta_r, p);
    }
    terms.clear();
    terms.par_extend(distances.par_iter().map(|&d| connectivity_term(d, delta_r, p)));
    terms.iter().sum()
}

/// Eq. (17): `u_r^T R u_r` with `R = diag(a, b, c)`.
pub fn effort_cost(u: DVec3, p: &RewardParams) -> f64 {
    let [a, b, c] = p.weights;
    a * u.x * u.x + b * u.y * u.y + c * u.z * u.z
}

impl Reward {
    /// Eq. (18) from `rho_c` (eq. 15, already computed) and the control.
    pub fn new(connectivity: f64, u: DVec3, p: &RewardParams) -> Reward {
        let effort = effort_cost(u, p);
        Reward { connectivity, effort, total: connectivity - effort }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comms::router_distance;
    use glam::DVec2;

    const PAPER: RewardParams = RewardParams { zeta: 0.5, tau: 0.275, weights: [0.5, 0.5, 0.5] };

    #[test]
    fn a_large_teams_terms_computed_in_parallel_sum_to_the_same_bits() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(15);
        for n in [1, 1023, 1024, 5000] {
            let distances: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..40.0)).collect();
            let serial = connectivity_reward(distances.iter().copied(), 1.0, &PAPER);
            let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
            let mut terms = Vec::new();
            let parallel = pool.install(|| connectivity_reward_of(&distances, 1.0, &PAPER, &mut terms));
            assert_eq!(parallel.to_bits(), serial.to_bits(), "{n} sensors");
            // The parallel path was taken from PARALLEL_FROM on.
            assert_eq!(terms.len(), if n >= crate::integrate::PARALLEL_FROM { n } else { 0 });
        }
    }

    #[test]
    fn hand_computed_reward() {
        let r = DVec2::ZERO;
        // One sensor on the coverage boundary: exp(0) * 0.5 = 0.5.
        // One at distance 1.275: rho_r = 0.275, 0.5 * e^-1.
        let sensors = [DVec2::new(1.0, 0.0), DVec2::new(0.0, 1.275)];
        let distances = sensors.map(|s| router_distance(r, s));
        let u = DVec3::new(0.2, -0.4, 0.0);
        let out = Reward::new(connectivity_reward(distances, 1.0, &PAPER), u, &PAPER);
        let expected_c = 0.5 + 0.5 * (-1.0f64).exp();
        assert!((out.connectivity - expected_c).abs() < 1e-15);
        assert!((out.effort - 0.5 * (0.04 + 0.16)).abs() < 1e-15);
        assert!((out.total - (expected_c - 0.1)).abs() < 1e-15);
        assert!((separation(distances[1], 1.0) - 0.275).abs() < 1e-15);
    }

    #[test]
    fn weights_are_per_axis() {
        let p = RewardParams { weights: [1.0, 2.0, 3.0], ..PAPER };
        assert_eq!(effort_cost(DVec3::new(1.0, 1.0, 1.0), &p), 6.0);
    }
}
