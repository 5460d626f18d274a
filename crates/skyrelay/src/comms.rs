//! Connectivity (Definitions 3.1-3.3, SPEC section 3).
//!
//! Sensor `i` is covered iff its xy position lies in the open ball of radius
//! `delta_r` around the router's xy position. Two sensors can talk iff both
//! are covered (Def. 3.1); a sensor can talk to the base station iff it is
//! covered (Def. 3.2, the router-base link always holds); the network is
//! connected iff every sensor is covered (Def. 3.3).

use glam::DVec2;

/// The xy distance `|p_r - p_i|` (m) between the router and a sensor, which
/// coverage, the router potential and the reward all use.
pub fn router_distance(router: DVec2, sensor: DVec2) -> f64 {
    router.distance(sensor)
}

/// Def. 3.2: whether a sensor at xy distance `distance` (m) from the router
/// is covered by its ball of radius `delta_r` (m); the ball is open.
pub fn is_covered(distance: f64, delta_r: f64) -> bool {
    distance < delta_r
}

/// Def. 3.1: sensors `i` and `l` can talk iff both are covered.
pub fn can_talk(covered_i: bool, covered_l: bool) -> bool {
    covered_i && covered_l
}

/// Def. 3.3: the network is connected iff every sensor is covered.
pub fn is_connected(covered: impl IntoIterator<Item = bool>) -> bool {
    covered.into_iter().all(|c| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_ball_is_open() {
        let r = DVec2::new(0.0, 0.0);
        let covered = |x: f64, y: f64| is_covered(router_distance(r, DVec2::new(x, y)), 1.0);
        assert!(covered(0.6, 0.79));
        assert!(!covered(0.6, 0.8)); // exactly on the boundary
        assert!(!covered(1.0, 0.1));
    }

    #[test]
    fn connectivity_needs_every_sensor() {
        assert!(can_talk(true, true) && !can_talk(true, false));
        assert!(is_connected([true, true, true]));
        assert!(!is_connected([true, false, true]));
    }
}
