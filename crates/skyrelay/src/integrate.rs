//! Time integration of the agents' dynamics over one control step with the
//! controls held constant (zero-order hold, docs/model.md §6).
//!
//! - [`Method::Exact`]: the closed-form solution of the unicycle (5) and the
//!   double integrator (6) under constant controls.
//! - [`Method::Rk4`]: classical fourth-order Runge-Kutta, one step of `dt`.
//! - [`Method::Dopri5`]: Dormand-Prince 5(4) with adaptive sub-steps inside
//!   each control step (the method of MATLAB's `ode45`), over the joint state
//!   of the whole team as `ode45` would integrate it.
//!
//! Headings are wrapped to `(-pi, pi]` after every control step, never
//! inside one.

use crate::agent::{MobileRouter, MobileSensor, SensorInput};
use crate::geometry::wrap_angle;
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// From this many sensors the closed-form and RK4 steps integrate the
/// sensors in parallel (each sensor on its own, so the same bits for any
/// number of threads), as do the large-team stage's sensors, its grids'
/// cells and its searches for the row's nearest distances
/// ([`crate::swarm::Swarm::nearest`]), and the step's per-sensor work
/// around it: the router distances, eq. (15)'s terms (summed in order on
/// one thread), the commands copied out and the row's frames and finite
/// check; below it a hand-over to the thread
/// pool costs more than it saves (on a 2-core virtual machine, 125 sensors
/// stepped 39 % slower on two threads than on one when the large-team
/// stage handed them over from 48 sensors).
pub const PARALLEL_FROM: usize = 1024;

/// Whether a step of `sensors` sensors hands them to the thread pool.
pub(crate) fn parallel(sensors: usize) -> bool {
    sensors >= PARALLEL_FROM && rayon::current_num_threads() > 1
}

/// `f(i, &mut items[i])` for every item of a step's per-sensor output, in
/// parallel when [`parallel`] says so (each item on its own, so the same
/// result for any number of threads), else in a plain loop on this thread.
#[inline]
pub(crate) fn for_each_sensor<T: Send>(items: &mut [T], f: impl Fn(usize, &mut T) + Sync + Send) {
    if parallel(items.len()) {
        items.par_iter_mut().enumerate().for_each(|(i, x)| f(i, x));
    } else {
        items.iter_mut().enumerate().for_each(|(i, x)| f(i, x));
    }
}

/// Integration method (`[integrator].method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Closed form (default).
    #[default]
    Exact,
    /// Classical Runge-Kutta 4.
    Rk4,
    /// Adaptive Dormand-Prince 5(4).
    Dopri5,
}

impl Method {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Exact => "exact",
            Method::Rk4 => "rk4",
            Method::Dopri5 => "dopri5",
        }
    }
}

/// Integration settings (docs/model.md §6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegratorParams {
    /// The method.
    pub method: Method,
    /// Relative tolerance of `dopri5`; default 1e-6 (ode45's default 1e-3 is
    /// too loose to compare with the closed form).
    pub rtol: f64,
    /// Absolute tolerance of `dopri5`; default 1e-9.
    pub atol: f64,
}

impl IntegratorParams {
    /// docs/model.md §7 defaults: `exact`, `rtol = 1e-6`, `atol = 1e-9`.
    pub const DEFAULT: IntegratorParams = IntegratorParams { method: Method::Exact, rtol: 1e-6, atol: 1e-9 };
}

/// `|omega dt|` below which the closed form switches to its series.
const SERIES_THRESHOLD: f64 = 0.25;

/// Terms kept in the series of [`unicycle_kernels`]: for `|phi| < 0.25` the
/// first omitted term is below `0.25^14 / 14! ~ 4e-20`.
const SERIES_TERMS: usize = 14;

/// Taylor coefficients of the kernels: `F1 = sum (i phi)^n / (n + 1)!` and
/// `F2 = sum (i phi)^n / (n! (n + 2))`, as `[1/(n+1)!, 1/(n! (n+2))]`.
const SERIES: [[f64; 2]; SERIES_TERMS] = {
    let mut c = [[0.0; 2]; SERIES_TERMS];
    let mut factorial = 1.0; // n!
    let mut n = 0;
    while n < SERIES_TERMS {
        c[n] = [1.0 / (factorial * (n + 1) as f64), 1.0 / (factorial * (n + 2) as f64)];
        factorial *= (n + 1) as f64;
        n += 1;
    }
    c
};

/// `sum_n c_n (i phi)^n` for the real coefficients `c_n = SERIES[n][k]`,
/// split into its even (real) and odd (imaginary) parts and evaluated by
/// Horner's rule in `-phi^2`.
fn series(phi: f64, k: usize) -> DVec2 {
    let x = -phi * phi;
    let (mut re, mut im) = (0.0, 0.0);
    let mut n = SERIES_TERMS;
    while n >= 2 {
        n -= 2;
        re = re * x + SERIES[n][k];
        im = im * x + SERIES[n + 1][k];
    }
    DVec2::new(re, phi * im)
}

/// `F1(phi) = integral_0^1 e^{i phi u} du` and `F2(phi) = integral_0^1 u e^{i
/// phi u} du` as (re, im) pairs: the kernels of the unicycle's closed form.
/// A Taylor series for `|phi| < 0.25` avoids the cancellation of the closed
/// expressions near `phi = 0`.
#[inline(always)]
fn unicycle_kernels(phi: f64) -> (DVec2, DVec2) {
    if phi.abs() < SERIES_THRESHOLD {
        (series(phi, 0), series(phi, 1))
    } else {
        let (s, c) = phi.sin_cos();
        let half = (0.5 * phi).sin();
        // F1 = (sin phi + i (1 - cos phi)) / phi.
        let f1 = DVec2::new(s, 2.0 * half * half) / phi;
        // F2 = e^{i phi} / (i phi) + (e^{i phi} - 1) / phi^2.
        let f2 = DVec2::new(s / phi + (c - 1.0) / (phi * phi), -c / phi + s / (phi * phi));
        (f1, f2)
    }
}

/// Exact solution of the unicycle (5) over `dt` under constant `a, omega`:
/// `(x + i y)(dt) = (x + i y)(0) + e^{i theta_0} (v_0 dt F1(phi) + a dt^2
/// F2(phi))`, `phi = omega dt`, with a Taylor series near
/// `phi = 0` so nothing divides by a tiny `omega`.
pub fn unicycle_exact(s: MobileSensor, u: SensorInput, dt: f64) -> MobileSensor {
    unicycle_exact_with(s, u, dt, s.heading.sin_cos())
}

/// One classical RK4 step of the unicycle (5) under held controls.
fn unicycle_rk4(s: MobileSensor, u: SensorInput, dt: f64) -> MobileSensor {
    let y = [s.position.x, s.position.y, s.heading, s.speed];
    let z = rk4(y, dt, |y, out| unicycle_rhs(y, u, out));
    MobileSensor { position: DVec2::new(z[0], z[1]), heading: wrap_angle(z[2]), speed: z[3] }
}

/// [`unicycle_exact`] given `(sin theta_0, cos theta_0)`, which the
/// controller has already computed for eq. (13).
#[inline(always)]
fn unicycle_exact_with(s: MobileSensor, u: SensorInput, dt: f64, (sin0, cos0): (f64, f64)) -> MobileSensor {
    let (f1, f2) = unicycle_kernels(u.omega * dt);
    let w = f1 * (s.speed * dt) + f2 * (u.accel * dt * dt);
    let displacement = DVec2::new(cos0 * w.x - sin0 * w.y, sin0 * w.x + cos0 * w.y);
    MobileSensor {
        position: s.position + displacement,
        heading: wrap_angle(s.heading + u.omega * dt),
        speed: s.speed + u.accel * dt,
    }
}

/// Exact solution of the double integrator (6) over `dt` under constant `u`.
pub fn router_exact(r: MobileRouter, u: DVec3, dt: f64) -> MobileRouter {
    MobileRouter { position: r.position + r.velocity * dt + u * (0.5 * dt * dt), velocity: r.velocity + u * dt }
}

/// Right-hand side of (5): `[x, y, theta, v]' = [v cos theta, v sin theta,
/// omega, a]`.
fn unicycle_rhs(y: &[f64], u: SensorInput, out: &mut [f64]) {
    let (s, c) = y[2].sin_cos();
    out[0] = y[3] * c;
    out[1] = y[3] * s;
    out[2] = u.omega;
    out[3] = u.accel;
}

/// Right-hand side of (6): `[q, q']' = [q', u]`.
fn router_rhs(y: &[f64], u: DVec3, out: &mut [f64]) {
    out[..3].copy_from_slice(&y[3..6]);
    out[3..6].copy_from_slice(&u.to_array());
}

/// The whole team's held controls: the ODE right-hand side of one step.
struct TeamRhs<'a> {
    inputs: &'a [SensorInput],
    router_inputs: &'a [DVec3],
}

impl TeamRhs<'_> {
    /// Joint state layout: `[x, y, theta, v]` per sensor, then each
    /// router's `[x, y, z, vx, vy, vz]`.
    fn eval(&self, y: &[f64], out: &mut [f64]) {
        let n = 4 * self.inputs.len();
        for (i, u) in self.inputs.iter().enumerate() {
            unicycle_rhs(&y[4 * i..4 * i + 4], *u, &mut out[4 * i..4 * i + 4]);
        }
        for (r, u) in self.router_inputs.iter().enumerate() {
            let at = n + 6 * r;
            router_rhs(&y[at..at + 6], *u, &mut out[at..at + 6]);
        }
    }
}

fn pack(sensors: &[MobileSensor], routers: &[MobileRouter], y: &mut Vec<f64>) {
    y.clear();
    for s in sensors {
        y.extend_from_slice(&[s.position.x, s.position.y, s.heading, s.speed]);
    }
    for r in routers {
        y.extend_from_slice(&r.position.to_array());
        y.extend_from_slice(&r.velocity.to_array());
    }
}

fn unpack(y: &[f64], sensors: &mut [MobileSensor], routers: &mut [MobileRouter]) {
    for (i, s) in sensors.iter_mut().enumerate() {
        let z = &y[4 * i..4 * i + 4];
        *s = MobileSensor { position: DVec2::new(z[0], z[1]), heading: wrap_angle(z[2]), speed: z[3] };
    }
    let n = 4 * sensors.len();
    for (r, router) in routers.iter_mut().enumerate() {
        let at = n + 6 * r;
        router.position = DVec3::from_slice(&y[at..at + 3]);
        router.velocity = DVec3::from_slice(&y[at + 3..at + 6]);
    }
}

// Dormand-Prince 5(4) tableau. The nodes c_s are not needed: under held
// controls the right-hand side does not depend on time.
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
/// 5th-order solution minus the embedded 4th-order one.
const E: [f64; 7] =
    [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];

/// The team's controls, held over one step.
#[derive(Debug, Clone, Copy)]
pub struct HeldControls<'a> {
    /// Each sensor's `[a, omega]`.
    pub sensors: &'a [SensorInput],
    /// `(sin, cos)` of each sensor's heading at the start of the step, when
    /// the caller has them (the sensor controller computes them for eq. 13);
    /// the closed form then does not compute them again.
    pub heading_trig: Option<&'a [(f64, f64)]>,
    /// Each router's acceleration `u_r` (m/s^2), in router order.
    pub routers: &'a [DVec3],
}

/// Why a control step could not be integrated.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IntegrateError {
    /// The cancellation flag was raised during the step.
    #[error("cancelled during an integration step")]
    Cancelled,
    /// `dopri5` needed more than [`MAX_SUBSTEPS`] sub-steps for one control
    /// step: the tolerances cannot be met in double precision, or the team
    /// is too stiff for them.
    #[error("dopri5 took more than {MAX_SUBSTEPS} sub-steps over one control step; loosen rtol and atol, or use exact")]
    TooManySubsteps,
}

/// The most `dopri5` sub-steps (accepted and rejected) over one control
/// step. The paper scenario takes 1 to 3 at the default tolerances; a step
/// that needs 100,000 is one whose tolerances double precision cannot meet,
/// and it would otherwise run for hours.
pub const MAX_SUBSTEPS: u64 = 100_000;

/// The smallest `rtol` a scenario may ask for: 1e-13, about 450 times the
/// machine epsilon. Below it the error estimate of a step is round-off, and
/// the step size collapses.
pub const MIN_RTOL: f64 = 1e-13;

/// The smallest `atol` a scenario may ask for: 1e-15 (m, m/s, rad), the
/// round-off of the team's O(1) states.
pub const MIN_ATOL: f64 = 1e-15;

/// Integrates the team over one control step with the chosen method.
#[derive(Debug, Clone)]
pub struct Integrator {
    method: Method,
    rtol: f64,
    atol: f64,
    /// Polled between `dopri5` sub-steps: raised, the step stops.
    cancel: Option<Arc<AtomicBool>>,
    /// `dopri5`: the step size suggested by the last accepted sub-step (s).
    next_h: Option<f64>,
    /// Scratch space: the joint state and the stages.
    y: Vec<f64>,
    work: Vec<f64>,
    /// `dopri5` statistics: accepted and rejected sub-steps.
    accepted: u64,
    rejected: u64,
}

impl Integrator {
    /// An integrator for `method` with `dopri5`'s tolerances.
    pub fn new(method: Method, rtol: f64, atol: f64) -> Self {
        Self {
            method,
            rtol,
            atol,
            cancel: None,
            next_h: None,
            y: Vec::new(),
            work: Vec::new(),
            accepted: 0,
            rejected: 0,
        }
    }

    /// Stops a step between `dopri5` sub-steps once `flag` is raised.
    pub fn set_cancel(&mut self, flag: Option<Arc<AtomicBool>>) {
        self.cancel = flag;
    }

    /// `dopri5`'s accepted and rejected sub-step counts so far.
    pub fn substeps(&self) -> (u64, u64) {
        (self.accepted, self.rejected)
    }

    /// Advances every agent by `dt` (s) with the controls held.
    pub fn advance(
        &mut self,
        sensors: &mut [MobileSensor],
        routers: &mut [MobileRouter],
        controls: &HeldControls<'_>,
        dt: f64,
    ) -> Result<(), IntegrateError> {
        let (inputs, router_inputs) = (controls.sensors, controls.routers);
        match self.method {
            Method::Exact => {
                let trig =
                    |i: usize, s: &MobileSensor| controls.heading_trig.map_or_else(|| s.heading.sin_cos(), |t| t[i]);
                if parallel(sensors.len()) {
                    let each = sensors.par_iter_mut().zip(inputs).enumerate();
                    each.for_each(|(i, (s, u))| *s = unicycle_exact_with(*s, *u, dt, trig(i, s)));
                } else {
                    // A plain loop on one thread: the closed form inlined into it.
                    for (i, (s, u)) in sensors.iter_mut().zip(inputs).enumerate() {
                        *s = unicycle_exact_with(*s, *u, dt, trig(i, s));
                    }
                }
                for (r, u) in routers.iter_mut().zip(router_inputs) {
                    *r = router_exact(*r, *u, dt);
                }
            }
            Method::Rk4 => {
                // The agents' equations are decoupled under held controls, so
                // one RK4 step per agent equals one step of the joint system.
                if parallel(sensors.len()) {
                    sensors.par_iter_mut().zip(inputs).for_each(|(s, u)| *s = unicycle_rk4(*s, *u, dt));
                } else {
                    for (s, u) in sensors.iter_mut().zip(inputs) {
                        *s = unicycle_rk4(*s, *u, dt);
                    }
                }
                for (router, u) in routers.iter_mut().zip(router_inputs) {
                    let mut y = [0.0; 6];
                    y[..3].copy_from_slice(&router.position.to_array());
                    y[3..].copy_from_slice(&router.velocity.to_array());
                    let z = rk4(y, dt, |y, out| router_rhs(y, *u, out));
                    router.position = DVec3::from_slice(&z[..3]);
                    router.velocity = DVec3::from_slice(&z[3..]);
                }
            }
            Method::Dopri5 => {
                let mut y = std::mem::take(&mut self.y);
                pack(sensors, routers, &mut y);
                let rhs = TeamRhs { inputs, router_inputs };
                let done = self.dopri5(&rhs, &mut y, dt);
                unpack(&y, sensors, routers);
                self.y = y;
                return done;
            }
        }
        Ok(())
    }

    /// Dormand-Prince 5(4) from 0 to `dt`, adaptive, ending exactly at `dt`.
    /// Error per component is scaled by `atol + rtol max(|y|, |y_new|)` and
    /// the max norm must not exceed 1; the step controller is the standard
    /// `h * clamp(0.9 err^(-1/5), 0.2, 5)`. A sub-step is never shorter than
    /// `dt * 1e-12` (one that short is accepted whatever its error, and the
    /// next is no shorter), and a control step takes at most
    /// [`MAX_SUBSTEPS`] of them.
    fn dopri5(&mut self, rhs: &TeamRhs<'_>, y: &mut [f64], dt: f64) -> Result<(), IntegrateError> {
        let n = y.len();
        self.work.resize(9 * n, 0.0);
        let (k, rest) = self.work.split_at_mut(7 * n);
        let (y_stage, y_new) = rest.split_at_mut(n);
        let min_h = dt * 1e-12;
        let mut t = 0.0;
        let mut h = self.next_h.unwrap_or(dt).min(dt);
        rhs.eval(y, &mut k[..n]);
        let mut substeps = 0u64;
        loop {
            substeps += 1;
            if substeps > MAX_SUBSTEPS {
                return Err(IntegrateError::TooManySubsteps);
            }
            if self.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(IntegrateError::Cancelled);
            }
            let last = t + h >= dt;
            if last {
                h = dt - t;
            }
            for s in 1..7 {
                for i in 0..n {
                    let mut acc = 0.0;
                    for (j, a) in A[s][..s].iter().enumerate() {
                        acc += a * k[j * n + i];
                    }
                    y_stage[i] = y[i] + h * acc;
                }
                let (_, out) = k.split_at_mut(s * n);
                rhs.eval(y_stage, &mut out[..n]);
            }
            // Stage 7 was evaluated at the 5th-order solution (FSAL).
            y_new.copy_from_slice(y_stage);
            let mut err: f64 = 0.0;
            for i in 0..n {
                let mut e = 0.0;
                for (j, ej) in E.iter().enumerate() {
                    e += ej * k[j * n + i];
                }
                let scale = self.atol + self.rtol * y[i].abs().max(y_new[i].abs());
                err = err.max((h * e).abs() / scale);
            }
            let factor = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
            if err <= 1.0 || h <= min_h {
                self.accepted += 1;
                y.copy_from_slice(y_new);
                let (first, seventh) = k.split_at_mut(6 * n);
                first[..n].copy_from_slice(&seventh[..n]);
                // A step accepted at the floor (its error above 1) must not
                // shrink the next below it, or the end is never reached.
                self.next_h = Some((h * factor).max(min_h).min(dt));
                if last {
                    return Ok(());
                }
                t += h;
                h = (h * factor).max(min_h);
            } else {
                self.rejected += 1;
                h *= factor;
            }
        }
    }
}

/// One classical RK4 step of `y' = f(y)` (autonomous under held controls).
fn rk4<const N: usize>(y: [f64; N], h: f64, f: impl Fn(&[f64], &mut [f64])) -> [f64; N] {
    let mut k1 = [0.0; N];
    let mut k2 = [0.0; N];
    let mut k3 = [0.0; N];
    let mut k4 = [0.0; N];
    let mut tmp = [0.0; N];
    f(&y, &mut k1);
    for i in 0..N {
        tmp[i] = y[i] + 0.5 * h * k1[i];
    }
    f(&tmp, &mut k2);
    for i in 0..N {
        tmp[i] = y[i] + 0.5 * h * k2[i];
    }
    f(&tmp, &mut k3);
    for i in 0..N {
        tmp[i] = y[i] + h * k3[i];
    }
    f(&tmp, &mut k4);
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensor(heading: f64, speed: f64) -> MobileSensor {
        MobileSensor { position: DVec2::new(0.5, -0.25), heading, speed }
    }

    /// The textbook closed form for omega != 0, evaluated directly.
    fn closed_form(s: MobileSensor, u: SensorInput, t: f64) -> DVec2 {
        let (th0, th1) = (s.heading, s.heading + u.omega * t);
        let (v0, v1, w, a) = (s.speed, s.speed + u.accel * t, u.omega, u.accel);
        DVec2::new(
            s.position.x + (v1 * th1.sin() - v0 * th0.sin()) / w + a * (th1.cos() - th0.cos()) / (w * w),
            s.position.y - (v1 * th1.cos() - v0 * th0.cos()) / w + a * (th1.sin() - th0.sin()) / (w * w),
        )
    }

    #[test]
    fn straight_line_with_constant_acceleration() {
        let s = sensor(0.0, 0.2);
        let out = unicycle_exact(s, SensorInput { accel: 0.4, omega: 0.0 }, 0.5);
        // x = 0.5 + 0.2 * 0.5 + 0.5 * 0.4 * 0.25 = 0.65
        assert!((out.position.x - 0.65).abs() < 1e-15);
        assert_eq!(out.position.y, -0.25);
        assert!((out.speed - 0.4).abs() < 1e-15);
    }

    #[test]
    fn constant_turn_is_a_circle() {
        // v = 1, omega = 1, a = 0 for pi/2 s from heading 0: quarter circle of radius 1.
        let s = MobileSensor { position: DVec2::ZERO, heading: 0.0, speed: 1.0 };
        let out = unicycle_exact(s, SensorInput { accel: 0.0, omega: 1.0 }, std::f64::consts::FRAC_PI_2);
        assert!((out.position - DVec2::new(1.0, 1.0)).length() < 1e-15);
        assert!((out.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }

    #[test]
    fn closed_form_matches_textbook_formula_away_from_zero() {
        let s = sensor(0.7, 0.3);
        let u = SensorInput { accel: -0.2, omega: 1.3 };
        let out = unicycle_exact(s, u, 0.4);
        assert!((out.position - closed_form(s, u, 0.4)).length() < 1e-14);
    }

    #[test]
    fn series_coefficients() {
        assert_eq!(SERIES[0], [1.0, 0.5]);
        assert_eq!(SERIES[1], [0.5, 1.0 / 3.0]);
        assert!((SERIES[3][0] - 1.0 / 24.0).abs() < 1e-18 && (SERIES[3][1] - 1.0 / 30.0).abs() < 1e-18);
        // F1(0) = 1, F2(0) = 1/2.
        assert_eq!(unicycle_kernels(0.0), (DVec2::new(1.0, 0.0), DVec2::new(0.5, 0.0)));
    }

    #[test]
    fn series_and_closed_form_agree_at_the_switch() {
        let s = sensor(-2.0, 0.3);
        for phi in [0.2499999, 0.2500001, -0.2500001] {
            let u = SensorInput { accel: 0.5, omega: phi / 0.01 };
            let out = unicycle_exact(s, u, 0.01);
            assert!((out.position - closed_form(s, u, 0.01)).length() < 1e-15, "phi = {phi}");
        }
    }

    #[test]
    fn near_zero_omega_is_continuous_and_finite() {
        let s = sensor(1.0, 0.3);
        let u0 = SensorInput { accel: 0.2, omega: 0.0 };
        let base = unicycle_exact(s, u0, 0.01);
        for omega in [1e-300, 1e-12, 1e-8, -1e-8] {
            let out = unicycle_exact(s, SensorInput { omega, ..u0 }, 0.01);
            assert!(out.position.is_finite());
            // Displacement changes by O(v dt^2 omega).
            assert!((out.position - base.position).length() <= 1e-3 * omega.abs() + 1e-18);
        }
        // Against a fine RK4 reference at small omega.
        let u = SensorInput { accel: 0.2, omega: 1e-4 };
        let mut y = [s.position.x, s.position.y, s.heading, s.speed];
        for _ in 0..100 {
            y = rk4(y, 1e-4, |y, out| unicycle_rhs(y, u, out));
        }
        let exact = unicycle_exact(s, u, 0.01);
        assert!((exact.position - DVec2::new(y[0], y[1])).length() < 1e-15);
    }

    #[test]
    fn router_double_integrator() {
        let r = MobileRouter { position: DVec3::new(1.0, 2.0, 1.0), velocity: DVec3::new(0.5, 0.0, 0.0) };
        let out = router_exact(r, DVec3::new(0.0, 2.0, 0.0), 0.5);
        assert_eq!(out.position, DVec3::new(1.25, 2.25, 1.0));
        assert_eq!(out.velocity, DVec3::new(0.5, 1.0, 0.0));
    }

    #[test]
    fn rk4_and_dopri5_match_the_closed_form_over_one_step() {
        let mut sensors = vec![sensor(0.3, 0.1), sensor(-2.9, -0.2)];
        let inputs = [SensorInput { accel: 0.3, omega: 0.8 }, SensorInput { accel: -0.1, omega: -2.0 }];
        let mut router = [MobileRouter { position: DVec3::new(0.0, 0.0, 1.0), velocity: DVec3::new(0.1, -0.2, 0.0) }];
        let u_r = [DVec3::new(0.3, 0.2, 0.0)];
        let mut exact_s = sensors.clone();
        let mut exact_r = router;
        let held = HeldControls { sensors: &inputs, heading_trig: None, routers: &u_r };
        Integrator::new(Method::Exact, 1e-6, 1e-9).advance(&mut exact_s, &mut exact_r, &held, 0.05).unwrap();
        for method in [Method::Rk4, Method::Dopri5] {
            let (mut s, mut r) = (sensors.clone(), router);
            Integrator::new(method, 1e-10, 1e-12).advance(&mut s, &mut r, &held, 0.05).unwrap();
            for (a, b) in s.iter().zip(&exact_s) {
                assert!((a.position - b.position).length() < 1e-9, "{method:?}");
                assert!((a.heading - b.heading).abs() < 1e-12);
                assert!((a.speed - b.speed).abs() < 1e-12);
            }
            assert!((r[0].position - exact_r[0].position).length() < 1e-12);
        }
        // Heading wraps across pi.
        sensors[0].heading = 3.1;
        Integrator::new(Method::Exact, 1e-6, 1e-9).advance(&mut sensors, &mut router, &held, 0.1).unwrap();
        assert!(sensors[0].heading < 0.0);
    }

    #[test]
    fn dopri5_takes_substeps_for_a_long_step() {
        let mut sensors = vec![MobileSensor { position: DVec2::ZERO, heading: 0.0, speed: 1.0 }];
        let inputs = [SensorInput { accel: 0.0, omega: 3.0 }];
        let mut router = [MobileRouter { position: DVec3::ZERO, velocity: DVec3::ZERO }];
        let mut exact = sensors.clone();
        let mut exact_r = router;
        let mut integ = Integrator::new(Method::Dopri5, 1e-9, 1e-12);
        let held = HeldControls { sensors: &inputs, heading_trig: None, routers: &[DVec3::ZERO] };
        integ.advance(&mut sensors, &mut router, &held, 2.0).unwrap();
        Integrator::new(Method::Exact, 0.0, 0.0).advance(&mut exact, &mut exact_r, &held, 2.0).unwrap();
        assert!(integ.substeps().0 > 5);
        assert!((sensors[0].position - exact[0].position).length() < 1e-7);
    }

    /// Found by the robustness audit: tolerances far below round-off made
    /// steps accepted at the smallest size shrink the next one, so the end
    /// of the control step was never reached. Now the step ends, or fails
    /// after MAX_SUBSTEPS.
    #[test]
    fn dopri5_with_impossible_tolerances_stops() {
        let mut sensors = vec![MobileSensor { position: DVec2::new(0.3, -0.2), heading: 0.5, speed: 1.0 }];
        let inputs = [SensorInput { accel: 0.1, omega: 3.0 }];
        let mut router = [MobileRouter { position: DVec3::ZERO, velocity: DVec3::X }];
        let held = HeldControls { sensors: &inputs, heading_trig: None, routers: &[DVec3::Y] };
        let mut integ = Integrator::new(Method::Dopri5, 1e-30, 5e-324);
        let out = integ.advance(&mut sensors, &mut router, &held, 1e-2);
        assert_eq!(out, Err(IntegrateError::TooManySubsteps));
        assert!(integ.substeps().0 + integ.substeps().1 <= MAX_SUBSTEPS);
        // At the floor of the tolerances the step still ends.
        let mut integ = Integrator::new(Method::Dopri5, MIN_RTOL, MIN_ATOL);
        integ.advance(&mut sensors, &mut router, &held, 1e-2).unwrap();
        assert!(sensors[0].position.is_finite());
    }

    #[test]
    fn a_raised_flag_stops_dopri5() {
        let mut sensors = vec![MobileSensor { position: DVec2::ZERO, heading: 0.0, speed: 1.0 }];
        let inputs = [SensorInput { accel: 0.0, omega: 3.0 }];
        let mut router = [MobileRouter { position: DVec3::ZERO, velocity: DVec3::ZERO }];
        let held = HeldControls { sensors: &inputs, heading_trig: None, routers: &[DVec3::ZERO] };
        let mut integ = Integrator::new(Method::Dopri5, 1e-6, 1e-9);
        integ.set_cancel(Some(Arc::new(AtomicBool::new(true))));
        assert_eq!(integ.advance(&mut sensors, &mut router, &held, 0.01), Err(IntegrateError::Cancelled));
    }
}
