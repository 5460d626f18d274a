//! The learning router: online least-squares policy iteration (Sec. 4.2,
//! Algorithm 2, docs/model.md §5), which the paper proposed and did not
//! implement.
//!
//! - [`features`]: normalised Gaussian RBFs over the learner's state.
//! - [`learner`]: LSTD-Q (eqs. 22-23) with an incremental Sherman-Morrison
//!   solver, and Algorithm 2 itself, independent of the robots.
//! - [`RouterMdp`] (here): what the learner sees and does: the state (the
//!   router relative to the team), the discrete accelerations, the decision
//!   period, the discount.
//! - [`policy`]: `theta` with its [`RouterMdp`] in a versioned file.
//! - [`pilot`]: the controller that flies the router inside a
//!   [`crate::Simulation`], deciding every decision period and learning from
//!   the reward (eq. 18) when asked to.
//!
//! The training loop, many episodes over many scenarios with one learner,
//! is [`crate::train`].
//!
//! `docs/lspi.md` explains the MDP and the parameters, with results.

pub mod features;
pub mod learner;
pub mod pilot;
pub mod policy;
pub mod shield;
pub mod statistics;

use crate::agent::{MobileRouter, MobileSensor, team_mean};
use features::{Axis, RbfGrid};
use glam::DVec2;

/// Dimension of the learner's state.
pub const STATE_DIM: usize = 4;

/// The decision period `period` (s) as a whole number of control steps
/// `dt` (s), if it is one (to 1e-9 relative).
pub fn steps_per_decision(period: f64, dt: f64) -> Option<usize> {
    let steps = period / dt;
    let whole = steps.round();
    (whole >= 1.0 && (steps - whole).abs() <= 1e-9 * steps).then_some(whole as usize)
}

/// Which velocity the learner's state holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityFrame {
    /// `q_r' - mean_i v_i (cos theta_i, sin theta_i)`: the router's velocity
    /// relative to the team's mean velocity (default).
    Relative,
    /// `q_r'` itself.
    Absolute,
}

impl VelocityFrame {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            VelocityFrame::Relative => "relative",
            VelocityFrame::Absolute => "absolute",
        }
    }
}

/// The point of the team the router's offset `e` is measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reference {
    /// The sensors' centroid `mean_i p_i` (default).
    #[default]
    Centroid,
    /// The centre of the sensors' minimum enclosing circle
    /// ([`crate::enclosing`]): what the coverage bound and the `mec` router
    /// look at (docs/coverage.md).
    Mec,
}

impl Reference {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Reference::Centroid => "centroid",
            Reference::Mec => "mec",
        }
    }
}

/// The router's decision problem as the learner sees it: everything needed
/// to rebuild the features and actions of a policy (docs/model.md §5).
///
/// - State `x = [e_x, e_y, w_x, w_y]`, with `e = p_r - c` (m), `c` the
///   team's [`Reference`] point (the centroid `mean_i p_i` by default), and
///   `w` the router's xy velocity, relative to the team's mean velocity
///   ([`VelocityFrame`], m/s).
/// - Actions: the `levels x levels` grid of xy accelerations with each
///   component in `linspace(-accel, accel, levels)` (m/s^2), `u_z = 0`;
///   index `ix levels + iy`.
/// - Held for `decision_period` (s); one transition per decision.
/// - Discount `gamma` per decision.
/// - With `mirror` (default), the features see the state reflected into the
///   quadrant `e_x >= 0, e_y >= 0` (each axis whose `e` is negative has `e`
///   and `w` negated), and the chosen action is reflected back. The router's
///   dynamics and the reward are unchanged by these reflections, so the
///   Q-function of the reflected problem is the same; the learner sees four
///   times the data per feature, and its policy is symmetric by
///   construction.
#[derive(Debug, Clone, PartialEq)]
pub struct RouterMdp {
    /// Seconds between decisions (a whole number of steps).
    pub decision_period: f64,
    /// Largest acceleration component (m/s^2).
    pub accel: f64,
    /// Acceleration levels per axis, >= 2.
    pub levels: usize,
    /// The velocity in the state.
    pub velocity: VelocityFrame,
    /// RBFs over `x`, in the order `e_x, e_y, w_x, w_y`.
    pub grid: RbfGrid,
    /// `gamma` in [0, 1).
    pub gamma: f64,
    /// Learn on the mirror-reflected state (see above).
    pub mirror: bool,
    /// The team's point `e` is measured from.
    pub reference: Reference,
}

impl RouterMdp {
    /// Default decision period (s), docs/model.md §5.
    pub const DECISION_PERIOD: f64 = 0.1;
    /// Default largest acceleration (m/s^2).
    pub const ACCEL: f64 = 1.0;
    /// Default levels per axis: `{-a, 0, a}`.
    pub const LEVELS: usize = 3;
    /// Default discount per decision (a horizon of about 10 s).
    pub const GAMMA: f64 = 0.99;

    /// Default centres of the (mirrored, so non-negative) position error
    /// `e` (m), per axis.
    pub fn default_position_axis() -> Axis {
        Axis { centres: vec![0.0, 0.5, 1.0], width: 0.25 }
    }

    /// Default centres of the velocity `w` (m/s), per axis.
    pub fn default_velocity_axis() -> Axis {
        Axis { centres: vec![-0.5, 0.0, 0.5], width: 0.25 }
    }

    /// The default grid: [`Self::default_position_axis`] for `e_x, e_y`,
    /// [`Self::default_velocity_axis`] for `w_x, w_y`.
    pub fn default_grid() -> RbfGrid {
        let (p, v) = (Self::default_position_axis(), Self::default_velocity_axis());
        RbfGrid::new(vec![p.clone(), p, v.clone(), v]).expect("the default grid is valid")
    }

    /// The documented defaults.
    pub fn defaults() -> Self {
        RouterMdp {
            decision_period: Self::DECISION_PERIOD,
            accel: Self::ACCEL,
            levels: Self::LEVELS,
            velocity: VelocityFrame::Relative,
            grid: Self::default_grid(),
            gamma: Self::GAMMA,
            mirror: true,
            reference: Reference::Centroid,
        }
    }

    /// `|A| = levels^2`.
    pub fn n_actions(&self) -> usize {
        self.levels * self.levels
    }

    /// `m = n_rbf |A|`.
    pub fn n_features(&self) -> usize {
        self.grid.len() * self.n_actions()
    }

    /// The xy acceleration of action `index` (m/s^2).
    pub fn action(&self, index: usize) -> DVec2 {
        let level = |i: usize| -self.accel + 2.0 * self.accel * i as f64 / (self.levels - 1) as f64;
        DVec2::new(level(index / self.levels), level(index % self.levels))
    }

    /// Action indices by increasing `|u|`, then index: the tie-breaking
    /// order of the greedy policy, so an untrained policy hovers.
    pub fn preference(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.n_actions()).collect();
        order.sort_by(|&a, &b| {
            self.action(a).length_squared().total_cmp(&self.action(b).length_squared()).then(a.cmp(&b))
        });
        order
    }

    /// The state the features see and the reflections that gave it: with
    /// `mirror`, each axis whose `e` is negative is negated (see
    /// [`RouterMdp`]); the flags say which.
    pub fn canonical(&self, x: [f64; STATE_DIM]) -> ([f64; STATE_DIM], [bool; 2]) {
        let flip = [self.mirror && x[0] < 0.0, self.mirror && x[1] < 0.0];
        let sign = |f: bool| if f { -1.0 } else { 1.0 };
        let (sx, sy) = (sign(flip[0]), sign(flip[1]));
        ([sx * x[0], sy * x[1], sx * x[2], sy * x[3]], flip)
    }

    /// Action `index` with its components negated on the `flip`ped axes
    /// (an involution: it maps canonical actions to actual ones and back).
    pub fn reflect_action(&self, index: usize, flip: [bool; 2]) -> usize {
        let (mut ix, mut iy) = (index / self.levels, index % self.levels);
        if flip[0] {
            ix = self.levels - 1 - ix;
        }
        if flip[1] {
            iy = self.levels - 1 - iy;
        }
        ix * self.levels + iy
    }

    /// The learner's state `x` (see [`RouterMdp`]).
    pub fn state(&self, router: &MobileRouter, sensors: &[MobileSensor]) -> [f64; STATE_DIM] {
        let (centroid, team_velocity) = team_mean(sensors);
        let c = match self.reference {
            Reference::Centroid => centroid,
            Reference::Mec => {
                let points: Vec<DVec2> = sensors.iter().map(|s| s.position).collect();
                crate::enclosing::min_enclosing_circle(&points).map_or(centroid, |circle| circle.center)
            }
        };
        let e = router.position.truncate() - c;
        let mut w = router.velocity.truncate();
        if self.velocity == VelocityFrame::Relative {
            w -= team_velocity;
        }
        [e.x, e.y, w.x, w.y]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn actions_are_the_grid() {
        let mdp = RouterMdp { accel: 2.0, ..RouterMdp::defaults() };
        assert_eq!(mdp.n_actions(), 9);
        assert_eq!(mdp.action(0), DVec2::new(-2.0, -2.0));
        assert_eq!(mdp.action(4), DVec2::ZERO);
        assert_eq!(mdp.action(5), DVec2::new(0.0, 2.0));
        assert_eq!(mdp.action(8), DVec2::new(2.0, 2.0));
        let pref = mdp.preference();
        assert_eq!(pref[0], 4);
        assert_eq!(&pref[1..5], &[1, 3, 5, 7]);
        assert_eq!(mdp.n_features(), 81 * 9);
        assert!(mdp.mirror);
    }

    #[test]
    fn mirroring_reflects_state_and_actions() {
        let mdp = RouterMdp::defaults();
        let (x, flip) = mdp.canonical([-0.5, 0.25, 0.1, -0.2]);
        assert_eq!((x, flip), ([0.5, 0.25, -0.1, -0.2], [true, false]));
        // (-a, +a) on a flipped x axis is (+a, +a).
        assert_eq!(mdp.reflect_action(2, flip), 8);
        for a in 0..9 {
            assert_eq!(mdp.reflect_action(mdp.reflect_action(a, [true, true]), [true, true]), a);
            assert_eq!(mdp.action(mdp.reflect_action(a, [true, true])), -mdp.action(a));
        }
        let plain = RouterMdp { mirror: false, ..mdp };
        assert_eq!(plain.canonical([-0.5, 0.25, 0.1, -0.2]).1, [false, false]);
    }

    #[test]
    fn state_is_relative_to_the_team() {
        let sensors = [
            MobileSensor { position: DVec2::new(1.0, 0.0), heading: 0.0, speed: 0.2 },
            MobileSensor { position: DVec2::new(-1.0, 2.0), heading: std::f64::consts::FRAC_PI_2, speed: 0.4 },
        ];
        let router = MobileRouter { position: DVec3::new(0.5, 0.5, 1.0), velocity: DVec3::new(0.3, -0.1, 0.0) };
        let mdp = RouterMdp::defaults();
        let x = mdp.state(&router, &sensors);
        // centroid (0, 1); team velocity ((0.2 + 0) / 2, (0 + 0.4) / 2) = (0.1, 0.2).
        assert_eq!(x[0], 0.5);
        assert_eq!(x[1], -0.5);
        assert!((x[2] - 0.2).abs() < 1e-15);
        assert!((x[3] + 0.3).abs() < 1e-15);
        let abs = RouterMdp { velocity: VelocityFrame::Absolute, ..mdp.clone() }.state(&router, &sensors);
        assert_eq!([abs[2], abs[3]], [0.3, -0.1]);
        // From the enclosing circle's centre: two sensors are a diameter,
        // centre (0, 1), which here is also the centroid; a third sensor
        // inside the circle moves the centroid but not the centre.
        let three = [sensors[0], sensors[1], MobileSensor { position: DVec2::new(0.0, 1.5), ..sensors[0] }];
        let mec = RouterMdp { reference: Reference::Mec, ..mdp.clone() }.state(&router, &three);
        assert!((mec[0] - 0.5).abs() < 1e-12 && (mec[1] + 0.5).abs() < 1e-12, "{mec:?}");
        let cen = mdp.state(&router, &three);
        assert!((cen[1] - (0.5 - 3.5 / 3.0)).abs() < 1e-12, "{cen:?}");
    }
}
