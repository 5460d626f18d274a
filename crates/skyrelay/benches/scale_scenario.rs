//! Large synthetic scenarios for the scale benchmark and example: `l`
//! sensors on a 1 m grid with actuator limits (0.3 m/s, 0.5 m/s^2, 2 rad/s),
//! `r` circular obstacles between them, one target
//! beyond the team, a router that covers everyone (its `eta_r` scaled down
//! for large teams), 1 s or more of simulated time. Built from typed values
//! and validated like a file.

use glam::{DVec2, DVec3};
use skyrelay::Scenario;
use skyrelay::environment::{Prism, Target, Workspace};
use skyrelay::geometry::{OrientedBox, Shape};
use skyrelay::router::potential::PotentialGains;
use skyrelay::router::registry::RouterSpec;
use skyrelay::scenario::{RouterParams, SensorStart};
use skyrelay::sensor::ActuatorLimits;

/// `l` sensors, `r` obstacles, `duration` seconds at `dt = 0.01`.
pub fn scale_scenario(l: usize, r: usize, duration: f64) -> Scenario {
    let side = (l as f64).sqrt().ceil() as usize;
    let half = side as f64 / 2.0 + 3.0;
    let workspace = Workspace { min: DVec3::new(-half, -half, 0.0), max: DVec3::new(half, half, 1.5), walls: true };
    let at = |i: usize| DVec2::new((i % side) as f64 - side as f64 / 2.0, (i / side) as f64 - side as f64 / 2.0);
    let starts = (0..l).map(|i| SensorStart { position: at(i), heading: 0.7, speed: 0.0, group: None }).collect();
    // A coverage radius over twice the team's extent: no pair is far enough
    // apart for the connectivity attraction of eq. (10), which with
    // hundreds of sensors would fling the team together.
    // The sensors' cohesion (eq. 10) is held at that reach, while the
    // router's disk stops at 20 m: its reward, zeta exp(delta_r / tau)
    // per sensor, would overflow for a 100 m team.
    let router = RouterParams {
        position: DVec3::new(0.0, 0.0, 1.0),
        velocity: DVec3::ZERO,
        coverage_radius: (3.0 * side as f64).min(20.0),
        controller: RouterSpec::Potential(PotentialGains::PAPER),
        group: None,
    };
    let mut s = Scenario::new(&format!("scale-{l}-{r}"), workspace, starts, router);
    // The router's gains are the paper's but for eta_r, held at half of
    // what the control loop holds with every sensor pulling
    // (`PotentialGains::loop_bound`): with the paper's 0.425 a router over
    // more than 421 sensors swings out without bound (10,000 sensors left
    // double precision at 39 s).
    let paper = PotentialGains::PAPER;
    let eta = paper.eta.min(0.5 * paper.eta_holding(l, s.dt));
    s.router_mut().controller = RouterSpec::Potential(PotentialGains { eta, ..paper });
    s.duration = duration;
    s.base_station = DVec3::ZERO;
    // Obstacles sit between grid points, spread over the whole grid.
    s.obstacles = (0..r)
        .map(|k| {
            let center = at(k * (side * side) / r.max(1)) + DVec2::splat(0.5);
            Prism { footprint: Shape::Circle { center, radius: 0.15 }, height: 0.5 }
        })
        .collect();
    let target = Shape::Box(OrientedBox::new(DVec2::splat(half - 1.5), DVec2::splat(0.4), 0.0));
    s.targets = vec![Target::new(Prism { footprint: target, height: 0.3 })];
    s.sensors.cohesion_radius = Some(1.5 * side as f64);
    s.sensors.limits = ActuatorLimits { v_max: Some(0.3), a_max: Some(0.5), omega_max: Some(2.0) };
    s.validate().unwrap_or_else(|e| panic!("{e}"))
}
