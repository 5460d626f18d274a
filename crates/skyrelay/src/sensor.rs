//! The mobile sensor controller (Sec. 4.1): the potential `U_i = U_t + U_c +
//! U_o` of eq. (7) with the adaptive gains of Algorithm 1, turned into
//! unicycle controls by eqs. (13)-(14). docs/model.md §4 fixes our reading.

use crate::agent::{MobileSensor, SensorInput};
use crate::environment::Repeller;
use crate::geometry::wrap_angle;
use glam::DVec2;

/// When the team moves on to the next target (docs/model.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AdvanceRule {
    /// Every sensor has measured the current target (default).
    All,
    /// Any sensor has.
    Any,
}

/// A sensor's field of view: a circular sector centred on its heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldOfView {
    /// Range (m); default 0.6.
    pub range: f64,
    /// Half opening angle (rad), in `(0, pi]`; default 0.5236 (30 degrees).
    pub half_angle: f64,
}

impl FieldOfView {
    /// docs/model.md §7's default: 0.6 m, and 0.5236 rad as printed there
    /// (30 degrees to four places).
    #[allow(clippy::approx_constant)]
    pub const DEFAULT: FieldOfView = FieldOfView { range: 0.6, half_angle: 0.5236 };
}

/// Optional actuator limits of a mobile sensor (docs/model.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorLimits {
    /// Maximum speed `|v|` (m/s).
    pub v_max: Option<f64>,
    /// Maximum `|a|` (m/s^2).
    pub a_max: Option<f64>,
    /// Maximum `|omega|` (rad/s).
    pub omega_max: Option<f64>,
}

/// Parameters shared by every mobile sensor (Sec. 4.1; paper values Sec. 5).
/// [`SensorParams::PAPER`] has the paper scenario's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams {
    /// `d_osens` (m): a target is measured once `rho_t < d_sens`; paper 0.5.
    pub sensing_distance: f64,
    /// `d_ocol` (m): inter-sensor clearance of eq. (10); paper 0.2.
    pub collision_distance: f64,
    /// `d_oobj` (m): influence distance of obstacles, eq. (12); paper 0.3.
    pub obstacle_distance: f64,
    /// `beta_1 > beta_2 > beta_3 > 0` of Algorithm 1; paper (0.295, 0.125, 0.105).
    pub beta: [f64; 3],
    /// `k0` (1/s): speed damping of eq. (13); paper 0.75.
    pub k0: f64,
    /// `k1` (1/s): heading gain of eq. (14); paper 0.75.
    pub k1: f64,
    /// Body radius (m), for collisions only; 0.06 in the paper scenario.
    pub body_radius: f64,
    /// Field of view (drawing and reporting).
    pub fov: FieldOfView,
    /// Target advance rule.
    pub advance: AdvanceRule,
    /// Actuator limits; none by default.
    pub limits: ActuatorLimits,
    /// The pair distance (m) beyond which two sensors attract in eq. (10),
    /// `delta_r / 2` in the paper; `None` keeps the paper's coupling to the
    /// router's coverage radius (docs/studies.md: a study varying one
    /// without the other sets it).
    pub cohesion_radius: Option<f64>,
    /// The global guide of the target term (docs/guidance.md); the paper
    /// has none.
    pub guidance: GuidanceMode,
    /// The roadmap guide's parameters (used by the reachability check
    /// whether guidance is on or not).
    pub roadmap: RoadmapParams,
}

impl SensorParams {
    /// The paper's values (Sec. 5): `d_sens = 0.5`, `d_col = 0.2`, `d_obj =
    /// 0.3` m, `beta = (0.295, 0.125, 0.105)`, `k0 = k1 = 0.75`, a body
    /// radius of 0.06 m, the default field of view, `advance = "all"`, no
    /// actuator limits.
    pub const PAPER: SensorParams = SensorParams {
        sensing_distance: 0.5,
        collision_distance: 0.2,
        obstacle_distance: 0.3,
        beta: [0.295, 0.125, 0.105],
        k0: 0.75,
        k1: 0.75,
        body_radius: 0.06,
        fov: FieldOfView::DEFAULT,
        advance: AdvanceRule::All,
        limits: ActuatorLimits { v_max: None, a_max: None, omega_max: None },
        cohesion_radius: None,
        guidance: GuidanceMode::None,
        roadmap: RoadmapParams::DEFAULT,
    };

    /// The `delta_r` of eq. (10) for a router of coverage radius
    /// `coverage_radius` (m): twice the cohesion radius when one is set
    /// (exactly: doubling and halving are exact), else `coverage_radius`.
    pub fn eq10_delta_r(&self, coverage_radius: f64) -> f64 {
        self.cohesion_radius.map_or(coverage_radius, |c| 2.0 * c)
    }

    /// The clearance (m) a planned path keeps from every obstacle and a
    /// reachable target needs: the body radius plus the roadmap's margin.
    pub fn guidance_clearance(&self) -> f64 {
        self.body_radius + self.roadmap.margin
    }
}

/// Which global guide steers the sensors' target term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GuidanceMode {
    /// The paper: eq. (8) attracts to the target itself.
    None,
    /// A carrot on a planned path ([`crate::guidance`], docs/guidance.md).
    Roadmap,
}

impl GuidanceMode {
    /// The name in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            GuidanceMode::None => "none",
            GuidanceMode::Roadmap => "roadmap",
        }
    }
}

/// The roadmap guide's parameters (`[sensors.roadmap]`; also the
/// clearance the reachability check uses, guidance on or off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadmapParams {
    /// Clearance beyond the body radius the planned path keeps from every
    /// obstacle (m); default 0.05.
    pub margin: f64,
    /// Side of the planning grid's cells (m); default 0.05 (coarser over a
    /// workspace of more than [`crate::guidance::map::MAX_CELLS`] cells).
    pub resolution: f64,
    /// Time between carrot updates (s); default 0.1.
    pub update_period: f64,
    /// The carrot's least distance from the team (m); default 1.0.
    pub lookahead: f64,
    /// A team whose cost to go has not fallen by `stall_progress` for this
    /// long (s) is stalled: its carrot is pushed out (twice, up to 4x the
    /// lookahead), then the guide replans; default 5.
    pub stall_time: f64,
    /// Progress that counts (m); default 0.1.
    pub stall_progress: f64,
}

impl RoadmapParams {
    /// The defaults above.
    pub const DEFAULT: RoadmapParams = RoadmapParams {
        margin: 0.05,
        resolution: 0.05,
        update_period: 0.1,
        lookahead: 1.0,
        stall_time: 5.0,
        stall_progress: 0.1,
    };
}

impl Default for RoadmapParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Repulsive terms with `rho` below this use it instead (docs/model.md §9).
pub const MIN_REPULSION_DISTANCE: f64 = 1e-9;
/// `|grad U|` at or below which the heading command of eq. (14) is zero.
pub const MIN_STEERING_GRADIENT: f64 = 1e-12;

/// The scaling factors `eta_t, eta_c, eta_o` of Algorithm 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// `eta_t`: target attraction, eq. (8).
    pub target: f64,
    /// `eta_c`: inter-sensor connectivity and collision, eq. (10).
    pub connectivity: f64,
    /// `eta_o` (= `eta_rep`): obstacle repulsion, eq. (12).
    pub obstacle: f64,
}

/// The errors `e_t, e_c, e_o` that Algorithm 1 compares (lines 1-3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainErrors {
    /// `e_t` (m).
    pub target: f64,
    /// `e_c` (m), the largest over the other sensors.
    pub connectivity: f64,
    /// `e_o` (m), the largest over obstacles and walls.
    pub obstacle: f64,
}

/// Algorithm 1, line 1: `e_t = rho_t - d_sens` if `rho_t >= d_sens`, else 0.
pub fn target_error(rho_t: f64, d_sens: f64) -> f64 {
    if rho_t >= d_sens { rho_t - d_sens } else { 0.0 }
}

/// Algorithm 1, line 2, for one other sensor: `rho_s - delta_r/2` if `rho_s >
/// delta_r/2`; `d_col - rho_s` if `rho_s <= d_col`; else 0.
pub fn connectivity_error(rho_s: f64, delta_r: f64, d_col: f64) -> f64 {
    if rho_s > delta_r / 2.0 {
        rho_s - delta_r / 2.0
    } else if rho_s <= d_col {
        d_col - rho_s
    } else {
        0.0
    }
}

/// Algorithm 1, line 3, for one obstacle: `d_obj - rho_o` if `rho_o <=
/// d_obj`, else 0.
pub fn obstacle_error(rho_o: f64, d_obj: f64) -> f64 {
    if rho_o <= d_obj { d_obj - rho_o } else { 0.0 }
}

/// Algorithm 1, lines 4-22: the decision tree, ties exactly as written.
pub fn adaptive_gains(e: GainErrors, beta: [f64; 3]) -> Gains {
    let [b1, b2, b3] = beta;
    let (et, ec, eo) = (e.target, e.connectivity, e.obstacle);
    let (target, connectivity, obstacle) = if et >= ec && et >= eo {
        if ec >= eo { (b1, b2, b3) } else { (b1, b3, b2) }
    } else if et < ec && et >= eo {
        (b2, b1, b3)
    } else if et >= ec && et < eo {
        (b2, b3, b1)
    } else if ec >= eo {
        (b3, b1, b2)
    } else {
        (b3, b2, b1)
    };
    Gains { target, connectivity, obstacle }
}

/// The target part of eq. (8): `rho_t = max(|p - o1|, |p - o2|)` and the point
/// `o_far` attaining it (`o1` on a tie).
pub fn target_distance(p: DVec2, points: [DVec2; 2]) -> (f64, DVec2) {
    let (d1, d2) = (p.distance(points[0]), p.distance(points[1]));
    if d1 >= d2 { (d1, points[0]) } else { (d2, points[1]) }
}

/// Gradient of eq. (8) divided by `eta_t`: `p - o_far` while `rho_t >=
/// d_sens`, else 0.
pub fn target_gradient(p: DVec2, rho_t: f64, o_far: DVec2, d_sens: f64) -> DVec2 {
    if rho_t >= d_sens { p - o_far } else { DVec2::ZERO }
}

/// The repulsive gradient shared by eqs. (10) and (12), divided by its gain:
/// `-(1/rho - 1/d) (p - c) / rho^3`, with the guard of docs/model.md §9 for
/// `rho < 1e-9`: `rho = 1e-9` and `(p - c)/rho` replaced by the unit
/// direction `direction`.
fn repulsion(offset: DVec2, rho: f64, d: f64, direction: impl FnOnce() -> DVec2) -> DVec2 {
    if rho >= MIN_REPULSION_DISTANCE {
        offset * (-(1.0 / rho - 1.0 / d) / (rho * rho * rho))
    } else {
        let r = MIN_REPULSION_DISTANCE;
        direction() * (-(1.0 / r - 1.0 / d) / (r * r))
    }
}

/// Gradient of eq. (10) for one other sensor, divided by `eta_c`. `offset =
/// p_i - p_l`, `rho_s = |offset|`. Two sensors at exactly the same point
/// exert no force on each other (docs/model.md §9).
pub fn pair_gradient(offset: DVec2, rho_s: f64, delta_r: f64, d_col: f64) -> DVec2 {
    if rho_s > delta_r / 2.0 {
        offset
    } else if rho_s <= d_col {
        if rho_s == 0.0 {
            return DVec2::ZERO;
        }
        repulsion(offset, rho_s, d_col, || offset / rho_s)
    } else {
        DVec2::ZERO
    }
}

/// Gradient of eq. (12) for one obstacle or wall, divided by `eta_o`. Inside
/// the region (`rho_o = 0`) the direction is the outward normal of its
/// nearest edge (docs/model.md §9).
pub fn obstacle_gradient(p: DVec2, repeller: &Repeller, rho_o: f64, closest: DVec2, d_obj: f64) -> DVec2 {
    if rho_o > d_obj {
        return DVec2::ZERO;
    }
    let offset = p - closest;
    repulsion(offset, rho_o, d_obj, || {
        let len = offset.length();
        if rho_o == 0.0 || len == 0.0 { repeller.shape.escape_normal(p) } else { offset / len }
    })
}

/// Eqs. (13)-(14) with docs/model.md §4's reading of (14) (steer toward `-grad
/// U`): `a = -(cos theta g_x + sin theta g_y) - k0 v`, `omega = k1
/// wrap(atan2(-g_y, -g_x) - theta)` when `|g| > 1e-12`, else 0.
/// `heading_trig` is `(sin theta, cos theta)`.
pub fn control_law(g: DVec2, heading: f64, heading_trig: (f64, f64), speed: f64, k0: f64, k1: f64) -> SensorInput {
    let (sin, cos) = heading_trig;
    let accel = -(cos * g.x + sin * g.y) - k0 * speed;
    let omega = if g.length() > MIN_STEERING_GRADIENT { k1 * wrap_angle((-g.y).atan2(-g.x) - heading) } else { 0.0 };
    SensorInput { accel, omega }
}

/// Optional actuator limits (docs/model.md §4): `omega` and `a` clipped to
/// their limits, then `a` clipped so that `|v| <= v_max` holds through the
/// step (speed is linear in time under constant `a`).
pub fn apply_limits(u: SensorInput, speed: f64, limits: &ActuatorLimits, dt: f64) -> SensorInput {
    let mut out = u;
    if let Some(w) = limits.omega_max {
        out.omega = out.omega.clamp(-w, w);
    }
    if let Some(a) = limits.a_max {
        out.accel = out.accel.clamp(-a, a);
    }
    if let Some(v) = limits.v_max {
        let (lo, hi) = ((-v - speed) / dt, (v - speed) / dt);
        out.accel = out.accel.max(lo).min(hi);
    }
    out
}

/// Everything the controller decided for one sensor at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorCommand {
    /// Applied controls (after limits).
    pub input: SensorInput,
    /// Gains chosen by Algorithm 1.
    pub gains: Gains,
    /// The errors Algorithm 1 compared.
    pub errors: GainErrors,
    /// `grad_p U_i` with the chosen gains.
    pub gradient: DVec2,
    /// `(sin theta_i, cos theta_i)` at this step, as eq. (13) used them.
    pub heading_trig: (f64, f64),
}

/// What one sensor's controller reads besides the team's states.
#[derive(Debug, Clone, Copy)]
pub struct SensorContext<'a> {
    /// Shared sensor parameters.
    pub params: &'a SensorParams,
    /// `delta_r` (m) of eq. (10): the router's coverage radius, or twice
    /// the sensors' cohesion radius ([`SensorParams::eq10_delta_r`]).
    pub coverage_radius: f64,
    /// `o1, o2` of the current target, `None` once the mission is complete.
    pub target: Option<[DVec2; 2]>,
    /// Each sensor's own stand-in for `o1, o2` (the roadmap guide's,
    /// [`crate::guidance`]), used instead of `target` while there is one.
    pub guided: Option<&'a [[DVec2; 2]]>,
    /// Obstacles then walls.
    pub repellers: &'a [Repeller],
    /// Control step (s), for the speed limit.
    pub dt: f64,
}

/// The full controller of sensor `i` (eqs. 7-14 with Algorithm 1): errors and
/// unscaled gradients in one pass over target, sensors and repellers, then
/// the gains, then the controls. `rho_o` of each repeller is written to
/// `repeller_distances` for collision checks and metrics.
pub fn sensor_control(
    i: usize,
    sensors: &[MobileSensor],
    cx: &SensorContext<'_>,
    repeller_distances: &mut [f64],
) -> SensorCommand {
    let p = sensors[i].position;
    let prm = cx.params;
    let (e_t, g_t) = target_term(i, p, cx);

    let (mut e_c, mut g_c) = (0.0_f64, DVec2::ZERO);
    for (l, other) in sensors.iter().enumerate() {
        if l == i {
            continue;
        }
        let offset = p - other.position;
        let rho_s = offset.length();
        e_c = e_c.max(connectivity_error(rho_s, cx.coverage_radius, prm.collision_distance));
        g_c += pair_gradient(offset, rho_s, cx.coverage_radius, prm.collision_distance);
    }

    let (mut e_o, mut g_o) = (0.0_f64, DVec2::ZERO);
    for (k, rep) in cx.repellers.iter().enumerate() {
        let prox = rep.shape.proximity(p);
        repeller_distances[k] = prox.distance;
        // Beyond d_obj both the error and the gradient of eq. (12) are zero.
        if prox.distance <= prm.obstacle_distance {
            e_o = e_o.max(obstacle_error(prox.distance, prm.obstacle_distance));
            g_o += obstacle_gradient(p, rep, prox.distance, prox.closest, prm.obstacle_distance);
        }
    }
    command(&sensors[i], cx, GainErrors { target: e_t, connectivity: e_c, obstacle: e_o }, [g_t, g_c, g_o])
}

/// The controller of sensor `i` with eq. (10)'s `delta_r` toward sensor `l`
/// given by `delta_r(l)`: [`sensor_control`]'s pass, for teams of groups.
/// `sensor_control` keeps its own copy of the loop: through this function
/// the paper's run executes 0.45 % more instructions (callgrind).
#[inline(always)]
fn control_with(
    i: usize,
    sensors: &[MobileSensor],
    cx: &SensorContext<'_>,
    repeller_distances: &mut [f64],
    delta_r: impl Fn(usize) -> f64,
) -> SensorCommand {
    let p = sensors[i].position;
    let prm = cx.params;
    let (e_t, g_t) = target_term(i, p, cx);

    let (mut e_c, mut g_c) = (0.0_f64, DVec2::ZERO);
    for (l, other) in sensors.iter().enumerate() {
        if l == i {
            continue;
        }
        let offset = p - other.position;
        let rho_s = offset.length();
        let delta_r = delta_r(l);
        e_c = e_c.max(connectivity_error(rho_s, delta_r, prm.collision_distance));
        g_c += pair_gradient(offset, rho_s, delta_r, prm.collision_distance);
    }

    let (mut e_o, mut g_o) = (0.0_f64, DVec2::ZERO);
    for (k, rep) in cx.repellers.iter().enumerate() {
        let prox = rep.shape.proximity(p);
        repeller_distances[k] = prox.distance;
        // Beyond d_obj both the error and the gradient of eq. (12) are zero.
        if prox.distance <= prm.obstacle_distance {
            e_o = e_o.max(obstacle_error(prox.distance, prm.obstacle_distance));
            g_o += obstacle_gradient(p, rep, prox.distance, prox.closest, prm.obstacle_distance);
        }
    }
    command(&sensors[i], cx, GainErrors { target: e_t, connectivity: e_c, obstacle: e_o }, [g_t, g_c, g_o])
}

/// [`sensor_control`] in a scenario with groups (docs/network.md,
/// "Groups"): eq. (10) in full toward the sensors of `i`'s own team
/// (`teams[l]`, with that team's `delta_r`, `cx.coverage_radius`), and only
/// its collision branch (`rho_s <= d_col`) toward the others, so that teams
/// hold together by themselves and still keep clear of each other. `cx`
/// is `i`'s team's context (its target).
pub fn sensor_control_in_teams(
    i: usize,
    sensors: &[MobileSensor],
    teams: &[usize],
    cx: &SensorContext<'_>,
    repeller_distances: &mut [f64],
) -> SensorCommand {
    // Another team's sensor: an infinite delta_r leaves the collision branch
    // of eq. (10) alone.
    let own = teams[i];
    control_with(
        i,
        sensors,
        cx,
        repeller_distances,
        |l| if teams[l] == own { cx.coverage_radius } else { f64::INFINITY },
    )
}

/// Eqs. (7)-(8) for sensor `i` at `p`: the target error and unscaled
/// gradient (zero once the mission is complete), toward its guided points
/// when the guide gives some.
#[inline]
pub fn target_term(i: usize, p: DVec2, cx: &SensorContext<'_>) -> (f64, DVec2) {
    let target = match cx.guided {
        Some(points) => cx.target.map(|_| points[i]),
        None => cx.target,
    };
    match target {
        Some(points) => {
            let (rho_t, o_far) = target_distance(p, points);
            let d = cx.params.sensing_distance;
            (target_error(rho_t, d), target_gradient(p, rho_t, o_far, d))
        }
        None => (0.0, DVec2::ZERO),
    }
}

/// Algorithm 1's gains from the `errors`, the field of eq. (9) from the
/// unscaled gradients `[target, connectivity, obstacle]`, and the controls
/// of eqs. (13)-(14) with the actuator limits.
#[inline(always)]
pub fn command(sensor: &MobileSensor, cx: &SensorContext<'_>, errors: GainErrors, g: [DVec2; 3]) -> SensorCommand {
    let prm = cx.params;
    let gains = adaptive_gains(errors, prm.beta);
    let gradient = g[0] * gains.target + g[1] * gains.connectivity + g[2] * gains.obstacle;
    let heading_trig = sensor.heading.sin_cos();
    let raw = control_law(gradient, sensor.heading, heading_trig, sensor.speed, prm.k0, prm.k1);
    let input = apply_limits(raw, sensor.speed, &prm.limits, cx.dt);
    SensorCommand { input, gains, errors, gradient, heading_trig }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::environment::{ObstacleId, RepellerId};
    use crate::geometry::{OrientedBox, Shape, Wall};

    const BETA: [f64; 3] = [0.3, 0.2, 0.1];

    fn gains(et: f64, ec: f64, eo: f64) -> (f64, f64, f64) {
        let g = adaptive_gains(GainErrors { target: et, connectivity: ec, obstacle: eo }, BETA);
        (g.target, g.connectivity, g.obstacle)
    }

    #[test]
    fn algorithm1_every_branch() {
        // Lines 4-7: e_t largest, e_c >= e_o.
        assert_eq!(gains(3.0, 2.0, 1.0), (0.3, 0.2, 0.1));
        // Lines 8-9: e_t largest, e_c < e_o.
        assert_eq!(gains(3.0, 1.0, 2.0), (0.3, 0.1, 0.2));
        // Line 11-12: e_t < e_c, e_t >= e_o.
        assert_eq!(gains(2.0, 3.0, 1.0), (0.2, 0.3, 0.1));
        // Lines 13-14: e_t >= e_c, e_t < e_o.
        assert_eq!(gains(2.0, 1.0, 3.0), (0.2, 0.1, 0.3));
        // Lines 15-18: e_t smallest, e_c >= e_o.
        assert_eq!(gains(1.0, 3.0, 2.0), (0.1, 0.3, 0.2));
        // Lines 19-20: e_t smallest, e_c < e_o.
        assert_eq!(gains(1.0, 2.0, 3.0), (0.1, 0.2, 0.3));
    }

    #[test]
    fn algorithm1_ties() {
        // All equal (e.g. all zero): line 4 and line 6 hold.
        assert_eq!(gains(0.0, 0.0, 0.0), (0.3, 0.2, 0.1));
        // e_t = e_c > e_o: line 4 (>=), then e_c >= e_o.
        assert_eq!(gains(2.0, 2.0, 1.0), (0.3, 0.2, 0.1));
        // e_t = e_o > e_c: line 4, then e_c < e_o: line 9.
        assert_eq!(gains(2.0, 1.0, 2.0), (0.3, 0.1, 0.2));
        // e_c = e_o > e_t: line 15, then e_c >= e_o: line 18.
        assert_eq!(gains(1.0, 2.0, 2.0), (0.1, 0.3, 0.2));
        // e_t = e_o < e_c: line 11 (e_t >= e_o holds).
        assert_eq!(gains(1.0, 2.0, 1.0), (0.2, 0.3, 0.1));
        // e_t = e_c < e_o: line 13.
        assert_eq!(gains(1.0, 1.0, 2.0), (0.2, 0.1, 0.3));
    }

    #[test]
    fn error_terms() {
        assert_eq!(target_error(0.8, 0.5), 0.8 - 0.5);
        assert_eq!(target_error(0.5, 0.5), 0.0);
        assert_eq!(target_error(0.4, 0.5), 0.0);
        // delta_r = 1, d_col = 0.2
        assert_eq!(connectivity_error(0.7, 1.0, 0.2), 0.7 - 0.5);
        assert_eq!(connectivity_error(0.5, 1.0, 0.2), 0.0);
        assert_eq!(connectivity_error(0.3, 1.0, 0.2), 0.0);
        assert_eq!(connectivity_error(0.2, 1.0, 0.2), 0.0);
        assert_eq!(connectivity_error(0.15, 1.0, 0.2), 0.2 - 0.15);
        assert_eq!(obstacle_error(0.1, 0.3), 0.3 - 0.1);
        assert_eq!(obstacle_error(0.3, 0.3), 0.0);
        assert_eq!(obstacle_error(0.31, 0.3), 0.0);
    }

    #[test]
    fn target_distance_takes_the_far_point_first_on_tie() {
        let pts = [DVec2::new(1.0, 0.0), DVec2::new(-1.0, 0.0)];
        assert_eq!(target_distance(DVec2::new(0.0, 1.0), pts), (2f64.sqrt(), pts[0]));
        assert_eq!(target_distance(DVec2::new(2.0, 0.0), pts), (3.0, pts[1]));
        // Eq. (8): gradient p - o_far, zero inside the sensing distance.
        let g = target_gradient(DVec2::new(2.0, 0.0), 3.0, pts[1], 0.5);
        assert_eq!(g, DVec2::new(3.0, 0.0));
        assert_eq!(target_gradient(DVec2::ZERO, 0.4, pts[0], 0.5), DVec2::ZERO);
    }

    #[test]
    fn pair_gradient_cases_of_eq10() {
        // Attractive beyond delta_r/2: eta_c (p_i - p_l).
        let off = DVec2::new(0.6, 0.0);
        assert_eq!(pair_gradient(off, 0.6, 1.0, 0.2), off);
        // Dead band.
        assert_eq!(pair_gradient(DVec2::new(0.3, 0.0), 0.3, 1.0, 0.2), DVec2::ZERO);
        // Repulsive at rho = 0.1: -(1/0.1 - 1/0.2) * 0.1 / 0.001 = -500 along x.
        let g = pair_gradient(DVec2::new(0.1, 0.0), 0.1, 1.0, 0.2);
        assert!((g.x + 500.0).abs() < 1e-9 && g.y == 0.0);
        // Coincident sensors: no force.
        assert_eq!(pair_gradient(DVec2::ZERO, 0.0, 1.0, 0.2), DVec2::ZERO);
        // Below the guard: rho = 1e-9, direction kept.
        let tiny = pair_gradient(DVec2::new(0.0, 1e-12), 1e-12, 1.0, 0.2);
        let expected = -(1e9 - 5.0) / 1e-18;
        assert!(tiny.x == 0.0 && ((tiny.y - expected) / expected).abs() < 1e-15);
    }

    fn unit_box() -> Repeller {
        Repeller {
            id: RepellerId::Obstacle(ObstacleId(0)),
            shape: Shape::Box(OrientedBox::new(DVec2::ZERO, DVec2::new(2.0, 2.0), 0.0)),
        }
    }

    #[test]
    fn obstacle_gradient_of_eq12() {
        let rep = unit_box();
        // p = (1.1, 0): rho_o = 0.1, c = (1, 0); -(10 - 1/0.3) * 0.1 / 0.001.
        let p = DVec2::new(1.1, 0.0);
        let prox = rep.shape.proximity(p);
        let g = obstacle_gradient(p, &rep, prox.distance, prox.closest, 0.3);
        let expected = -(1.0 / 0.1 - 1.0 / 0.3) * 0.1 / 0.1f64.powi(3);
        assert!(((g.x - expected) / expected).abs() < 1e-12 && g.y.abs() < 1e-12);
        // Beyond the influence distance: nothing.
        assert_eq!(obstacle_gradient(DVec2::new(1.5, 0.0), &rep, 0.5, DVec2::new(1.0, 0.0), 0.3), DVec2::ZERO);
        // Inside: finite, pushes out through the nearest edge (+x here).
        let p = DVec2::new(0.9, 0.1);
        let g = obstacle_gradient(p, &rep, 0.0, p, 0.3);
        assert!(g.is_finite() && g.x < 0.0 && g.y == 0.0, "{g}");
        let wall =
            Repeller { id: RepellerId::Wall(Wall::XMin), shape: Shape::HalfPlane { wall: Wall::XMin, bound: -2.0 } };
        let p = DVec2::new(-2.5, 0.0);
        let g = obstacle_gradient(p, &wall, 0.0, p, 0.3);
        // -grad pushes toward +x, into the workspace.
        assert!(g.is_finite() && g.x < 0.0);
    }

    #[test]
    fn control_law_of_eqs_13_14() {
        // Gradient pointing -x: force along +x, heading 0, at rest.
        let u = control_law(DVec2::new(-2.0, 0.0), 0.0, f64::sin_cos(0.0), 0.0, 0.75, 0.75);
        assert_eq!(u.accel, 2.0);
        assert_eq!(u.omega, 0.0);
        // Heading pi/2, force along +x: turn right by pi/2; a = -(0*g_x + 1*0) - k0 v.
        let u = control_law(
            DVec2::new(-2.0, 0.0),
            std::f64::consts::FRAC_PI_2,
            f64::sin_cos(std::f64::consts::FRAC_PI_2),
            0.4,
            0.75,
            0.5,
        );
        assert!((u.accel - (-(std::f64::consts::FRAC_PI_2.cos() * -2.0) - 0.3)).abs() < 1e-15);
        assert!((u.omega + 0.5 * std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        // Force along -y from heading 3: the wrapped error takes the short way.
        let u = control_law(DVec2::new(0.0, 1.0), 3.0, f64::sin_cos(3.0), 0.0, 1.0, 1.0);
        let expected = wrap_angle(-std::f64::consts::FRAC_PI_2 - 3.0);
        assert!((u.omega - expected).abs() < 1e-15 && expected > 0.0);
        // Vanishing gradient: no steering.
        assert_eq!(control_law(DVec2::new(1e-13, 0.0), 1.0, f64::sin_cos(1.0), 0.0, 1.0, 1.0).omega, 0.0);
    }

    /// `n` steps of eqs. (13)-(14) under the exact (held-control) step,
    /// gradient `g(p)`, the paper's `k0 = 0.75`, within `limits`.
    fn sampled_loop(
        mut s: MobileSensor,
        k1: f64,
        dt: f64,
        n: usize,
        limits: &ActuatorLimits,
        g: impl Fn(DVec2) -> DVec2,
    ) -> MobileSensor {
        for _ in 0..n {
            let u = control_law(g(s.position), s.heading, s.heading.sin_cos(), s.speed, 0.75, k1);
            s = crate::integrate::unicycle_exact(s, apply_limits(u, s.speed, limits, dt), dt);
        }
        s
    }

    #[test]
    fn the_sampled_loop_holds_a_spring_only_below_two_k0_over_dt() {
        // Along a fixed heading (k1 = 0) the step maps (x, v) by a matrix
        // of determinant 1 - k0 dt + K dt^2 / 2 (docs/model.md, "How stiff
        // a barrier the 100 Hz loop holds"): |lambda| < 1 iff K < 2 k0 / dt,
        // 150 s^-2 at dt = 0.01 s, 300 at 0.005. Over 60 s, 7 % off the
        // bound, the amplitude falls or grows by e^{+-1.5} (0.22x, 4.5x).
        for (stiffness, dt, settles) in
            [(140.0, 0.01, true), (160.0, 0.01, false), (280.0, 0.005, true), (320.0, 0.005, false)]
        {
            let start = MobileSensor { position: DVec2::new(0.01, 0.0), heading: 0.0, speed: 0.0 };
            let n = (60.0 / dt) as usize;
            let end = sampled_loop(start, 0.0, dt, n, &ActuatorLimits::default(), |p| p * stiffness);
            // The oscillation's amplitude, sqrt(x^2 + v^2 / K), against the start's.
            let ratio = end.position.x.hypot(end.speed / f64::sqrt(stiffness)) / 0.01;
            assert!(if settles { ratio < 0.5 } else { ratio > 2.0 }, "K {stiffness} dt {dt}: {ratio}");
        }
    }

    #[test]
    fn a_sensor_pressed_into_the_barrier_of_eq12_is_flung_when_the_step_is_too_coarse() {
        // A box face at x = 1, eta_o = beta_1 of the paper (0.295), a
        // constant pull `f` toward it, steering on (k1 = 0.75). The pull
        // balances eq. (12) at rho = 0.217 m for f = 8 (stiffness there
        // 0.295 (3 / rho^4 - 2 / (d_obj rho^3)) = 207 s^-2) and at 0.201 m
        // for f = 12 (300 s^-2).
        let face = &unit_box();
        let start = MobileSensor { position: DVec2::new(1.28, 0.0), heading: std::f64::consts::PI, speed: 0.0 };
        let press = |f: f64| {
            move |p: DVec2| {
                let prox = face.shape.proximity(p);
                DVec2::new(f, 0.0) + 0.295 * obstacle_gradient(p, face, prox.distance, prox.closest, 0.3)
            }
        };
        let free = ActuatorLimits::default();
        let at_rest = |s: MobileSensor, rho: f64| s.speed.abs() < 1e-3 && (s.position.x - 1.0 - rho).abs() < 1e-3;
        let end = sampled_loop(start, 0.75, 0.01, 3000, &free, press(8.0));
        assert!(at_rest(end, 0.2169), "{end:?}");
        // At 300 s^-2 the 100 Hz loop rocks it with growing amplitude until
        // a step lands it inside the box, through which the pull drives it
        // (hundreds of metres away within 30 s)...
        let end = sampled_loop(start, 0.75, 0.01, 3000, &free, press(12.0));
        let away = end.position.distance(start.position);
        assert!(away > 10.0 || away.is_nan(), "{end:?}");
        // ...which half the step holds.
        let end = sampled_loop(start, 0.75, 0.005, 6000, &free, press(12.0));
        assert!(at_rest(end, 0.2010), "{end:?}");
        // Actuator limits (the generator's for large teams) bound its speed
        // but do not hold it: it still ends on the box's far side.
        let limited = ActuatorLimits { v_max: Some(0.3), a_max: Some(0.5), omega_max: Some(2.0) };
        let end = sampled_loop(start, 0.75, 0.01, 3000, &limited, press(12.0));
        assert!(end.speed.abs() <= 0.3 + 1e-12 && end.position.x < -1.0, "{end:?}");
    }

    #[test]
    fn limits_clip_then_keep_speed_bounded() {
        let limits = ActuatorLimits { v_max: Some(0.1), a_max: Some(1.0), omega_max: Some(0.5) };
        let u = apply_limits(SensorInput { accel: 5.0, omega: -3.0 }, 0.095, &limits, 0.01);
        assert_eq!(u.omega, -0.5);
        // a_max gives 1.0, then v_max: (0.1 - 0.095) / 0.01 = 0.5.
        assert!((u.accel - 0.5).abs() < 1e-12);
        let u = apply_limits(SensorInput { accel: -5.0, omega: 0.0 }, -0.1, &limits, 0.01);
        assert_eq!(u.accel, 0.0);
        let none = ActuatorLimits::default();
        assert_eq!(
            apply_limits(SensorInput { accel: 5.0, omega: 9.0 }, 3.0, &none, 0.01),
            SensorInput { accel: 5.0, omega: 9.0 }
        );
    }
}
