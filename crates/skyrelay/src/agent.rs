//! The agents' states and their typed identities: mobile sensors (unicycles,
//! eq. 5) and mobile routers (double integrators, eq. 6). Agents are held
//! in vectors indexed by [`SensorId`] and [`RouterId`], so a second router
//! is data, not code.

use glam::{DVec2, DVec3};

/// A typed 0-based index (1-based in files and messages, see `number`).
macro_rules! typed_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub struct $name(pub usize);

        impl $name {
            /// The 1-based number used in files and messages.
            pub fn number(self) -> usize {
                self.0 + 1
            }
        }
    };
}
pub(crate) use typed_id;

typed_id!(
    /// Index of a mobile sensor (0-based inside the library; 1-based in files).
    SensorId
);
typed_id!(
    /// Index of a mobile router (0-based inside the library; 1-based in files).
    RouterId
);

/// State of a mobile sensor, unicycle model (5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MobileSensor {
    /// `(x_i, y_i)` (m).
    pub position: DVec2,
    /// `theta_i` (rad), kept in `(-pi, pi]`.
    pub heading: f64,
    /// `v_i` (m/s), signed.
    pub speed: f64,
}

impl MobileSensor {
    /// The sensor's position in 3-D: it drives on the ground, `z = 0` (m).
    pub fn position3(&self) -> DVec3 {
        self.position.extend(0.0)
    }

    /// Its velocity in the plane, `v_i (cos theta_i, sin theta_i)` (m/s).
    pub fn velocity(&self) -> DVec2 {
        let (sin, cos) = self.heading.sin_cos();
        DVec2::new(self.speed * cos, self.speed * sin)
    }
}

/// The team's centroid `mean_i p_i` (m) and mean velocity
/// `mean_i v_i (cos theta_i, sin theta_i)` (m/s); zero for no sensors.
pub fn team_mean(sensors: &[MobileSensor]) -> (DVec2, DVec2) {
    let n = sensors.len().max(1) as f64;
    let centroid = sensors.iter().map(|s| s.position).sum::<DVec2>() / n;
    let velocity = sensors.iter().map(MobileSensor::velocity).sum::<DVec2>() / n;
    (centroid, velocity)
}

/// Control of a mobile sensor, `u_i = [a_i, omega_i]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorInput {
    /// Linear acceleration `a_i` (m/s^2).
    pub accel: f64,
    /// Angular velocity `omega_i` (rad/s).
    pub omega: f64,
}

/// State of a mobile router, double integrator (6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MobileRouter {
    /// `q_r` (m).
    pub position: DVec3,
    /// `q_r'` (m/s).
    pub velocity: DVec3,
}
