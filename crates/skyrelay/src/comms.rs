//! Communication: which sensors are covered and whether the network is
//! connected, decided by a [`CommsModel`] that sees the whole team and the
//! environment.
//!
//! The default, [`DiskModel`], is the paper's (Definitions 3.1-3.3,
//! docs/model.md §3): sensor `i` is covered iff its xy position lies in the
//! open disk of radius `delta_r` around a router's xy position; two sensors
//! can talk iff both are covered (Def. 3.1); a sensor reaches the base
//! station iff it is covered (Def. 3.2, the router-base link always holds);
//! the network is connected iff every sensor is covered (Def. 3.3).
//!
//! Another model (line of sight past the obstacles' heights, path loss) is
//! a new implementation of [`CommsModel`], handed to
//! [`crate::sim::Simulation::builder`]. `delta_r` stays a parameter of the
//! controllers and the reward, where the paper uses it.

use crate::agent::{MobileRouter, MobileSensor};
use crate::environment::Prism;
use glam::{DVec2, DVec3};
use std::fmt::Debug;

/// What a communication model sees at one instant.
#[derive(Debug, Clone, Copy)]
pub struct NetworkView<'a> {
    /// Each sensor's state; its 3-D position is
    /// [`MobileSensor::position3`] (on the ground, `z = 0`).
    pub sensors: &'a [MobileSensor],
    /// Each router's state (its `position` is 3-D, m).
    pub routers: &'a [MobileRouter],
    /// Each router's coverage radius `delta_r` (m).
    pub coverage_radii: &'a [f64],
    /// The xy distance `|p_r - p_i|` (m) of sensor `i` to router `r`, at
    /// `r * sensors.len() + i` (computed once per step for the reward and
    /// the controllers as well).
    pub distances: &'a [f64],
    /// The base station (m).
    pub base_station: DVec3,
    /// The obstacles, with their heights.
    pub obstacles: &'a [Prism],
}

impl NetworkView<'_> {
    /// The xy distance of sensor `i` to router `r` (m).
    pub fn distance(&self, r: usize, i: usize) -> f64 {
        self.distances[r * self.sensors.len() + i]
    }
}

/// Decides coverage and connectivity from the whole team's state.
pub trait CommsModel: Debug + Send + Sync {
    /// A short name for files and messages, e.g. `"disk"`.
    fn name(&self) -> &str;

    /// Writes whether each sensor is covered into `covered` (one entry per
    /// sensor) and returns whether the network is connected.
    fn evaluate(&self, view: &NetworkView<'_>, covered: &mut [bool]) -> bool;
}

/// The paper's model, Defs. 3.1-3.3: open coverage disks around the
/// routers, router-base links assumed to hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DiskModel;

impl CommsModel for DiskModel {
    fn name(&self) -> &str {
        "disk"
    }

    #[inline]
    fn evaluate(&self, view: &NetworkView<'_>, covered: &mut [bool]) -> bool {
        let mut connected = true;
        if let [delta_r] = view.coverage_radii {
            // One router, as in the paper: one comparison per sensor (a
            // large team's in parallel).
            if crate::integrate::parallel(covered.len()) {
                use rayon::prelude::*;
                let each = covered.par_iter_mut().zip(view.distances).map(|(c, d)| {
                    *c = is_covered(*d, *delta_r);
                    *c
                });
                return each.reduce(|| true, |a, b| a & b);
            }
            for (c, d) in covered.iter_mut().zip(view.distances) {
                *c = is_covered(*d, *delta_r);
                connected &= *c;
            }
            return connected;
        }
        for (i, c) in covered.iter_mut().enumerate() {
            *c = (0..view.routers.len()).any(|r| is_covered(view.distance(r, i), view.coverage_radii[r]));
            connected &= *c;
        }
        connected
    }
}

/// The xy distance `|p_r - p_i|` (m) between a router and a sensor, which
/// coverage, the router potential and the reward all use.
pub fn router_distance(router: DVec2, sensor: DVec2) -> f64 {
    router.distance(sensor)
}

/// Def. 3.2: whether a sensor at xy distance `distance` (m) from the router
/// is covered by its disk of radius `delta_r` (m); the disk is open.
pub fn is_covered(distance: f64, delta_r: f64) -> bool {
    distance < delta_r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_disk_is_open() {
        let r = DVec2::new(0.0, 0.0);
        let covered = |x: f64, y: f64| is_covered(router_distance(r, DVec2::new(x, y)), 1.0);
        assert!(covered(0.6, 0.79));
        assert!(!covered(0.6, 0.8)); // exactly on the boundary
        assert!(!covered(1.0, 0.1));
    }

    #[test]
    fn a_large_teams_coverage_in_parallel_is_the_same() {
        let n = crate::integrate::PARALLEL_FROM + 7;
        let sensors: Vec<MobileSensor> = (0..n)
            .map(|i| MobileSensor { position: DVec2::new(i as f64 * 1e-3, 0.0), heading: 0.0, speed: 0.0 })
            .collect();
        let routers = [MobileRouter { position: DVec3::new(0.0, 0.0, 1.0), velocity: DVec3::ZERO }];
        let distances: Vec<f64> = sensors.iter().map(|s| router_distance(DVec2::ZERO, s.position)).collect();
        let view = |radius: &'static [f64]| NetworkView {
            sensors: &sensors,
            routers: &routers,
            coverage_radii: radius,
            distances: &distances,
            base_station: DVec3::ZERO,
            obstacles: &[],
        };
        for radius in [&[2.0][..], &[0.5][..]] {
            let evaluate = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let mut covered = vec![false; n];
                let connected = pool.install(|| DiskModel.evaluate(&view(radius), &mut covered));
                (connected, covered)
            };
            let (one, three) = (evaluate(1), evaluate(3));
            assert_eq!(one, three);
            // 0.5 m covers the sensors up to 0.5 m out, not the rest.
            assert_eq!(one.0, radius[0] == 2.0);
            assert_eq!(one.1.iter().filter(|c| **c).count(), if radius[0] == 2.0 { n } else { 500 });
        }
    }

    #[test]
    fn connectivity_needs_every_sensor() {
        let at = |x, y| MobileSensor { position: DVec2::new(x, y), heading: 0.0, speed: 0.0 };
        let sensors = [at(0.5, 0.0), at(0.0, 0.99), at(1.0, 0.0)];
        let routers = [MobileRouter { position: DVec3::new(0.0, 0.0, 1.0), velocity: DVec3::ZERO }];
        let distances: Vec<f64> =
            sensors.iter().map(|s| router_distance(routers[0].position.truncate(), s.position)).collect();
        let view = NetworkView {
            sensors: &sensors,
            routers: &routers,
            coverage_radii: &[1.0],
            distances: &distances,
            base_station: DVec3::ZERO,
            obstacles: &[],
        };
        let mut covered = [false; 3];
        assert!(!DiskModel.evaluate(&view, &mut covered));
        assert_eq!(covered, [true, true, false]);
        assert!(DiskModel.evaluate(&NetworkView { coverage_radii: &[1.01], ..view }, &mut covered));
        assert_eq!(covered, [true; 3]);
        // Two routers: covered by either disk.
        let routers = [routers[0], MobileRouter { position: DVec3::new(1.0, 0.0, 1.0), velocity: DVec3::ZERO }];
        let mut both = distances.clone();
        both.extend(sensors.iter().map(|s| router_distance(routers[1].position.truncate(), s.position)));
        let two = NetworkView { routers: &routers, coverage_radii: &[0.6, 0.1], distances: &both, ..view };
        assert!(!DiskModel.evaluate(&two, &mut covered));
        assert_eq!(covered, [true, false, true]);
    }
}
