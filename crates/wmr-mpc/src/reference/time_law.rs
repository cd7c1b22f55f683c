//! The time law of an untimed path: the fastest speed profile along the arc
//! length under speed, acceleration, lateral-acceleration and wheel-speed
//! limits, smoothed so that the reference is twice continuously
//! differentiable in time.
//!
//! # Limits along the path
//!
//! On the arc-length grid of the path (nodes `s_j`, curvature `kappa_j`)
//! every limit except the tangential acceleration is a bound `u <= U(s)`
//! on the path speed `u = ds/dt`:
//!
//! ```text
//! U(s) = min( v_max, cap(s), sqrt(a_lat / |kappa(s)|), r omega_max / g(alpha(s)) )
//! ```
//!
//! with `cap` the per-point speed caps (linear between points), `a_lat`
//! the lateral-acceleration limit (`u^2 |kappa|`), and the wheel-speed bound
//! from the kinematics of the output point.
//!
//! # The wheel-speed bound
//!
//! The output point `P` sits at `(l, y_r)` in the body frame of the axle
//! midpoint (`l = d + x_r`). With forward speed `v` and yaw rate `w` its
//! body-frame velocity is `(v - w y_r, w l)`. If `P` follows the path
//! exactly at speed `u`, that velocity is `u (cos alpha, sin alpha)` with
//! `alpha = theta - phi` the angle from the robot's heading `phi` to the
//! path's tangent `theta`. Hence
//!
//! ```text
//! w = u sin(alpha) / l,    v = u (cos(alpha) + (y_r / l) sin(alpha)),
//! omega_{r,l} = (v +- b w) / r = (u / r) (cos(alpha) + ((y_r +- b) / l) sin(alpha)),
//! ```
//!
//! so `max |omega_i| = (u / r) g(alpha)`, `g(alpha) = |cos alpha + (y_r/l)
//! sin alpha| + (b/l) |sin alpha|`. The angle obeys `alpha' = theta' -
//! phi' = u (kappa - sin(alpha) / l)`: in arc length,
//!
//! ```text
//! d alpha / ds = kappa(s) - sin(alpha) / l,
//! ```
//!
//! independent of the speed. The heading the robot needs is fixed by the
//! geometry and its heading at the start (`alpha(0) = 0` when it starts
//! aligned with the path), so `alpha(s)` is integrated once (RK4 on the
//! grid, in steps of at most `l/2`: the equation is stiff when the point is
//! near the axle) and the bound is `u <= r omega_max / g(alpha(s))`. On a circle of
//! curvature `kappa` the angle settles at `sin(alpha) = l kappa` (length
//! scale `l cos(alpha)`) and the bound is the familiar `r omega_max /
//! (sqrt(1 - l^2 kappa^2) + b |kappa|)` for `y_r = 0`.
//!
//! # Fastest profile
//!
//! On the grid, the standard forward/backward pass on `u^2` (the quantity
//! that is linear in `s` at constant acceleration, `d(u^2)/ds = 2 a_t`):
//! `u_j^2 = min(U_j^2, u_{j-1}^2 + 2 a (s_j - s_{j-1}))` forward from the
//! start speed, then `u_j^2 = min(u_j^2, u_{j+1}^2 + 2 a (s_{j+1} - s_j))`
//! backward from rest at the end. The result is the fastest profile with
//! `|a_t| <= a` and `u <= U` at the nodes, with constant acceleration
//! `(u_{j+1}^2 - u_j^2) / (2 (s_{j+1} - s_j))` per cell; its times are
//! `t_{j+1} = t_j + 2 (s_{j+1} - s_j) / (u_j + u_{j+1})` (exact at constant
//! acceleration), strictly increasing.
//!
//! # Smoothing
//!
//! That profile is bang-bang: its acceleration jumps between `-a`, 0 and
//! `a`, and a reference needs a continuous acceleration (the MPC feeds it
//! forward). The profile used is the moving average of the fast one's
//! position over a window of `T` (`smoothing`):
//!
//! ```text
//! s~(t) = 1/T int_{t-T/2}^{t+T/2} s(tau) dtau,
//! s~'(t) = (s(t+T/2) - s(t-T/2)) / T,      s~''(t) = (u(t+T/2) - u(t-T/2)) / T,
//! ```
//!
//! so `s~''` is continuous (the fast `u` is), the jerk is at most `2 a / T`,
//! and the reference `gamma(s~(t))` is C2 in time. What it keeps:
//!
//! - `|s~''|` is an average of the fast profile's accelerations: `<= a`.
//! - `s~'` is an average of fast speeds over the window. The positions the
//!   fast profile visits in the window lie within `D = T max U` of
//!   `s~(t)`, so the fast profile is computed under the *eroded* limit
//!   `U~(s) = min_{|z - s| <= D + one cell} U(z)`; then `s~' <= U(s~)`, and
//!   every bound above holds for the smoothed profile at its own position.
//! - The fast profile rests for `T/2` before it leaves (or, started at
//!   speed `u_0`, runs the first `u_0 T / 2` of the path at `u_0`), so the
//!   smoothed one leaves the start exactly at the start time with speed
//!   `u_0` and zero acceleration, and reaches the end at rest `T/2` after
//!   the fast one.
//!
//! The cost against the optimum: exactly `T` more in total (the average
//! lasts `T` longer; on a straight line that is all), plus what the
//! erosion loses where `U` dips (the profile slows down `D` earlier and
//! speeds up `D` later around a tight bend). With the default `T = 0.2 s`
//! that is 0.2 s per plan.

use nalgebra::Vector2;

use super::arc_length::ArcLengthCurve;
use super::lookup::IntervalIndex;
use crate::error::{finite, non_negative, number, positive, Error, Result};
use crate::feedback::OutputPoint;
use crate::model::RobotParams;

/// A bound on the wheel speeds, with the robot geometry it needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelSpeedLimit {
    /// Largest wheel speed `|omega_i|` (rad/s).
    pub max_wheel_speed: f64,
    /// Wheel radius `r` (m).
    pub wheel_radius: f64,
    /// Half the distance between the wheels `b` (m).
    pub half_track: f64,
    /// Distance of the output point ahead of the axle midpoint `l = d + x_r` (m).
    pub forward_offset: f64,
    /// Leftward offset of the output point `y_r` (m).
    pub lateral_offset: f64,
}

impl WheelSpeedLimit {
    /// The bound `max_wheel_speed` (rad/s) for `robot` controlled at `point`.
    pub fn new(robot: &RobotParams, point: OutputPoint, max_wheel_speed: f64) -> Self {
        WheelSpeedLimit {
            max_wheel_speed,
            wheel_radius: robot.r,
            half_track: robot.b,
            forward_offset: robot.d + point.x_r,
            lateral_offset: point.y_r,
        }
    }

    /// Largest wheel speed per unit path speed, `g(alpha) / r` (rad/m), at
    /// heading offset `alpha` (path tangent minus robot heading).
    pub fn wheel_speed_per_speed(&self, alpha: f64) -> f64 {
        let (s, c) = alpha.sin_cos();
        let l = self.forward_offset;
        ((c + self.lateral_offset / l * s).abs() + (self.half_track / l * s).abs())
            / self.wheel_radius
    }

    fn validate(&self, prefix: &str) -> Result<()> {
        positive(&format!("{prefix}.wheel_speed"), self.max_wheel_speed)?;
        positive(
            &format!("{prefix}.wheel_speed.wheel_radius"),
            self.wheel_radius,
        )?;
        positive(&format!("{prefix}.wheel_speed.half_track"), self.half_track)?;
        finite(
            &format!("{prefix}.wheel_speed.lateral_offset"),
            self.lateral_offset,
        )?;
        let l = self.forward_offset;
        if !(l.is_finite() && l.abs() > 1e-9) {
            return Err(Error::invalid(
                format!("{prefix}.wheel_speed.forward_offset"),
                l,
                "must be finite and non-zero (the output point off the wheel axle)",
            ));
        }
        Ok(())
    }
}

/// The limits of the time law.
///
/// Defaults: `speed = 1 m/s`, `acceleration = 0.5 m/s^2`,
/// `lateral_acceleration = 0.5 m/s^2`, no wheel-speed limit, `smoothing =
/// 0.2 s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedLimits {
    /// Path speed `|y*'|` (m/s). Default 1.
    pub speed: f64,
    /// Tangential acceleration `|d|y*'|/dt|` (m/s^2). Default 0.5.
    pub acceleration: f64,
    /// Lateral acceleration `|y*'|^2 |kappa|` (m/s^2); `inf` for none. Default 0.5.
    pub lateral_acceleration: f64,
    /// Wheel speeds along the path. Default none.
    pub wheel_speed: Option<WheelSpeedLimit>,
    /// Window `T` of the moving average that makes the profile C2 (s):
    /// jerk at most `2 acceleration / T`, the plan `T` longer. Default 0.2.
    pub smoothing: f64,
}

impl Default for SpeedLimits {
    fn default() -> Self {
        SpeedLimits {
            speed: 1.0,
            acceleration: 0.5,
            lateral_acceleration: 0.5,
            wheel_speed: None,
            smoothing: 0.2,
        }
    }
}

impl SpeedLimits {
    /// Checks every value; `prefix` is the settings path used in messages.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        check_limit_values(
            prefix,
            self.speed,
            self.acceleration,
            self.lateral_acceleration,
            self.smoothing,
        )?;
        if let Some(w) = &self.wheel_speed {
            w.validate(prefix)?;
        }
        Ok(())
    }
}

/// Checks the plain limit values (shared with the scenario's `[reference.limits]`).
pub(crate) fn check_limit_values(
    prefix: &str,
    speed: f64,
    acceleration: f64,
    lateral_acceleration: f64,
    smoothing: f64,
) -> Result<()> {
    let f = |name: &str| format!("{prefix}.{name}");
    positive(&f("speed"), speed)?;
    positive(&f("acceleration"), acceleration)?;
    if lateral_acceleration.is_nan() || lateral_acceleration <= 0.0 {
        return Err(Error::invalid(
            f("lateral_acceleration"),
            number(lateral_acceleration),
            "must be positive (inf for none)",
        ));
    }
    positive(&f("smoothing"), smoothing)
}

/// Where and how an untimed path's profile starts.
///
/// Default: at `t = 0`, at rest, the robot aligned with the path.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Start {
    /// Time the profile leaves the first point (s). Default 0.
    pub time: f64,
    /// Path speed at that time (m/s), e.g. the robot's speed when a new plan
    /// replaces the old one. Default 0.
    pub speed: f64,
    /// The robot's heading at the start (rad), for the wheel-speed bound;
    /// `None`: aligned with the path's first tangent. Default none.
    pub heading: Option<f64>,
}

impl Start {
    fn validate(&self) -> Result<()> {
        finite("start.time", self.time)?;
        non_negative("start.speed", self.speed)?;
        if let Some(h) = self.heading {
            finite("start.heading", h)?;
        }
        Ok(())
    }
}

/// The smoothed profile at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfilePoint {
    /// Time (s).
    pub time: f64,
    /// Arc length travelled `s~` (m).
    pub arc_length: f64,
    /// Path speed `s~'` (m/s).
    pub speed: f64,
    /// Tangential acceleration `s~''` (m/s^2).
    pub acceleration: f64,
}

/// The time law of an untimed path: the fast (bang-bang) profile as knots
/// with constant acceleration in between, the limit curve it was computed
/// under, and the smoothed profile the path follows ([`Self::sample`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedProfile {
    /// Arc length of the grid nodes (m).
    grid: Vec<f64>,
    /// The speed limit `U` at the nodes (m/s).
    limit: Vec<f64>,
    /// Knot times of the fast profile (s), strictly increasing.
    time: Vec<f64>,
    /// Lookup of `time`.
    index: IntervalIndex,
    /// Knot arc lengths (m).
    arc: Vec<f64>,
    /// Knot speeds (m/s).
    speed: Vec<f64>,
    /// Acceleration on each knot interval (m/s^2).
    accel: Vec<f64>,
    /// `int s dt` from the first knot to each knot (m s).
    area: Vec<f64>,
    /// Smoothing window `T` (s).
    window: f64,
    start: Start,
    length: f64,
}

impl SpeedProfile {
    /// The profile along `curve` under `limits` (validated by the caller),
    /// with optional speed caps at the curve's points.
    pub(crate) fn new(
        curve: &ArcLengthCurve,
        caps: Option<&[f64]>,
        limits: &SpeedLimits,
        start: Start,
    ) -> Result<SpeedProfile> {
        start.validate()?;
        let nodes = curve.nodes();
        let length = curve.length();
        let grid: Vec<f64> = nodes.iter().map(|n| n.s).collect();
        let mut limit: Vec<f64> = nodes
            .iter()
            .map(|n| {
                let lateral = (limits.lateral_acceleration / n.curvature.abs()).sqrt();
                let cap = caps.map_or(f64::INFINITY, |c| {
                    cap_at(c, curve.knots(), n.interval, n.lambda)
                });
                limits.speed.min(lateral).min(cap)
            })
            .collect();
        if let Some(w) = &limits.wheel_speed {
            let theta0 = curve.eval(0.0).d1;
            let alpha0 = start
                .heading
                .map_or(0.0, |h| wrap(theta0[1].atan2(theta0[0]) - h));
            for (j, a) in heading_offsets(curve, w.forward_offset, alpha0)
                .into_iter()
                .enumerate()
            {
                limit[j] = limit[j].min(w.max_wheel_speed / w.wheel_speed_per_speed(a));
            }
        }
        let window = limits.smoothing;
        let u_max = limit.iter().copied().fold(0.0, f64::max);
        let cell = grid.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        let eroded = erode(&grid, &limit, window * u_max + cell);
        let (time, arc, speed) =
            fastest(&grid, &eroded, limits.acceleration, start, window, length)?;
        let duration = time[time.len() - 1] - time[0];
        if !duration.is_finite() {
            return Err(Error::Inconsistent {
                fields: "path limits".into(),
                reason: format!("the profile's duration {duration:e} s is not finite"),
            });
        }
        if let Some(k) = time.windows(2).position(|w| w[1] <= w[0]) {
            return Err(Error::Inconsistent {
                fields: "path limits".into(),
                reason: format!(
                    "the profile's times cannot be told apart at t = {:e} s (a window of {window:e} s \
                     or limits this small do not fit a float's precision)",
                    time[k]
                ),
            });
        }
        let n = time.len();
        let mut accel = Vec::with_capacity(n - 1);
        let mut area = Vec::with_capacity(n);
        area.push(0.0);
        for k in 0..n - 1 {
            let dt = time[k + 1] - time[k];
            let a = (speed[k + 1] - speed[k]) / dt;
            accel.push(a);
            area.push(area[k] + dt * (arc[k] + dt * (speed[k] / 2.0 + dt * a / 6.0)));
        }
        if !area[n - 1].is_finite() {
            return Err(Error::Inconsistent {
                fields: "path limits".into(),
                reason: format!("the profile's duration {duration:e} s is not finite"),
            });
        }
        Ok(SpeedProfile {
            grid,
            limit,
            index: IntervalIndex::new(&time),
            time,
            arc,
            speed,
            accel,
            area,
            window,
            start,
            length,
        })
    }

    /// Time the path starts (s).
    pub fn start_time(&self) -> f64 {
        self.start.time
    }

    /// Time the path reaches its end at rest (s).
    pub fn end_time(&self) -> f64 {
        self.time[self.time.len() - 1] + 0.5 * self.window
    }

    /// Path length (m).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Arc length of the grid nodes the limits are evaluated at (m).
    pub fn limit_arc_length(&self) -> &[f64] {
        &self.grid
    }

    /// The speed limit `U(s)` at those nodes (m/s): the smallest of the
    /// speed, lateral-acceleration, wheel-speed and per-point limits.
    pub fn speed_limit(&self) -> &[f64] {
        &self.limit
    }

    /// Knot times of the fast (bang-bang, before smoothing) profile (s).
    pub fn fast_time(&self) -> &[f64] {
        &self.time
    }

    /// Knot arc lengths of the fast profile (m).
    pub fn fast_arc_length(&self) -> &[f64] {
        &self.arc
    }

    /// Knot speeds of the fast profile (m/s).
    pub fn fast_speed(&self) -> &[f64] {
        &self.speed
    }

    /// The smoothed profile at time `t`: at the start (at rest) before the
    /// start time, at the end at rest after the end time. Allocation-free,
    /// two `O(1)` lookups.
    pub fn sample(&self, t: f64) -> ProfilePoint {
        let rest = |s| ProfilePoint {
            time: t,
            arc_length: s,
            speed: 0.0,
            acceleration: 0.0,
        };
        if t.is_nan() || t < self.start.time {
            return rest(0.0);
        }
        if t >= self.end_time() {
            return rest(self.length);
        }
        let h = 0.5 * self.window;
        let (a, b) = (self.fast(t - h), self.fast(t + h));
        ProfilePoint {
            time: t,
            arc_length: ((b.2 - a.2) / self.window).clamp(0.0, self.length),
            speed: ((b.0 - a.0) / self.window).max(0.0),
            acceleration: (b.1 - a.1) / self.window,
        }
    }

    /// The smoothed profile every `dt` from the start to the end time (for
    /// a figure).
    pub fn samples(&self, dt: f64) -> Vec<ProfilePoint> {
        let (t0, t1) = (self.start_time(), self.end_time());
        let n = if dt > 0.0 {
            ((t1 - t0) / dt).ceil() as usize
        } else {
            0
        };
        (0..=n)
            .map(|k| self.sample((t0 + k as f64 * dt).min(t1)))
            .collect()
    }

    /// Arc length, speed and `int s dt` of the fast profile at `tau`
    /// (extended at constant speed before the first knot and at rest after
    /// the last).
    fn fast(&self, tau: f64) -> (f64, f64, f64) {
        let n = self.time.len();
        if tau >= self.time[n - 1] {
            return (
                self.length,
                0.0,
                self.area[n - 1] + self.length * (tau - self.time[n - 1]),
            );
        }
        let k = self.index.interval(&self.time, tau);
        let dt = tau - self.time[k];
        let (s, u, a) = (self.arc[k], self.speed[k], self.accel[k]);
        (
            s + dt * (u + 0.5 * a * dt),
            u + a * dt,
            self.area[k] + dt * (s + dt * (u / 2.0 + dt * a / 6.0)),
        )
    }
}

/// Angle wrapped to `(-pi, pi]`.
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

/// The per-point speed cap at spline parameter `lambda` on interval `i`:
/// linear between the two points.
fn cap_at(caps: &[f64], knots: &[f64], i: usize, lambda: f64) -> f64 {
    let w = ((lambda - knots[i]) / (knots[i + 1] - knots[i])).clamp(0.0, 1.0);
    caps[i] + w * (caps[i + 1] - caps[i])
}

/// Most integration steps of the heading offset per grid cell.
const MAX_HEADING_STEPS: f64 = 256.0;

/// `alpha` at the grid nodes: RK4 on `d alpha/ds = kappa - sin(alpha) / l`
/// from `alpha0`. The equation is stiff when the output point is near the
/// axle (rate `1/l`), so each cell is cut into steps of at most `l/2` (RK4
/// is stable up to `2.78 l`; past [`MAX_HEADING_STEPS`] steps, backward
/// Euler, stable at any step), with the curvature quadratic through its
/// values at the cell's ends and middle (from the spline).
fn heading_offsets(curve: &ArcLengthCurve, l: f64, alpha0: f64) -> Vec<f64> {
    let nodes = curve.nodes();
    let mut alpha = Vec::with_capacity(nodes.len());
    alpha.push(alpha0);
    let f = |k: f64, a: f64| k - a.sin() / l;
    for w in nodes.windows(2) {
        let (n0, n1) = (w[0], w[1]);
        let h = n1.s - n0.s;
        let (k0, k1) = (n0.curvature, n1.curvature);
        let km = curve.curvature_at(n0.interval, 0.5 * (n0.lambda + n1.lambda));
        let kappa =
            |x: f64| k0 + x * ((4.0 * km - 3.0 * k0 - k1) + x * (2.0 * (k0 + k1) - 4.0 * km));
        let wanted = (2.0 * h / l.abs()).ceil().max(1.0);
        let steps = wanted.min(MAX_HEADING_STEPS);
        let dx = 1.0 / steps;
        let hs = h * dx;
        let mut a = alpha[alpha.len() - 1];
        for q in 0..steps as usize {
            let x = q as f64 * dx;
            if wanted > MAX_HEADING_STEPS {
                // Cells far longer than l: backward Euler, stable at any
                // step (Newton on a - a_n - hs f(kappa, a) = 0).
                let (an, k) = (a, kappa(x + dx));
                for _ in 0..8 {
                    let r = a - an - hs * f(k, a);
                    a -= r / (1.0 + hs * a.cos() / l);
                }
                continue;
            }
            let k1 = f(kappa(x), a);
            let k2 = f(kappa(x + 0.5 * dx), a + 0.5 * hs * k1);
            let k3 = f(kappa(x + 0.5 * dx), a + 0.5 * hs * k2);
            let k4 = f(kappa(x + dx), a + hs * k3);
            a += hs / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        alpha.push(a);
    }
    alpha
}

/// `min { u[i] : |s[i] - s[j]| <= radius }` for every `j` (sliding-window
/// minimum over sorted `s` with a monotone queue, `O(n)`).
fn erode(s: &[f64], u: &[f64], radius: f64) -> Vec<f64> {
    let n = s.len();
    let mut out = vec![0.0; n];
    let mut queue = std::collections::VecDeque::new();
    let mut next = 0;
    for j in 0..n {
        while next < n && s[next] <= s[j] + radius {
            while queue.back().is_some_and(|&b: &usize| u[b] >= u[next]) {
                queue.pop_back();
            }
            queue.push_back(next);
            next += 1;
        }
        while queue.front().is_some_and(|&f: &usize| s[f] < s[j] - radius) {
            queue.pop_front();
        }
        out[j] = u[*queue.front().expect("j itself is in the window")];
    }
    out
}

/// The fast profile's knots `(t, s, u)`: the start knot, the constant-speed
/// lead-in of `T/2`, then the forward/backward pass under `limit` on the
/// grid nodes past the lead-in.
fn fastest(
    grid: &[f64],
    limit: &[f64],
    acceleration: f64,
    start: Start,
    window: f64,
    length: f64,
) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let u0 = start.speed;
    let lead = u0 * window / 2.0;
    let too_fast = |at: f64, limit: f64| Error::Inconsistent {
        fields: "start.speed, path limits".into(),
        reason: format!(
            "the start speed {} m/s exceeds the path's speed limit {} m/s at s = {} m \
             (within the first {} m, run at the start speed)",
            number(u0),
            number(limit),
            number(at),
            number(lead)
        ),
    };
    // Grid nodes past the lead-in, and the lead-in's end.
    let first = grid.partition_point(|&s| s <= lead + 1e-9 * length);
    if first >= grid.len() {
        return Err(too_fast(length, 0.0));
    }
    for j in 0..first.max(1) {
        if limit[j] < u0 {
            return Err(too_fast(grid[j], limit[j]));
        }
    }
    let mut s = Vec::with_capacity(grid.len() - first + 1);
    let mut cap = Vec::with_capacity(s.capacity());
    s.push(lead);
    cap.push(u0);
    s.extend_from_slice(&grid[first..]);
    cap.extend_from_slice(&limit[first..]);
    let m = s.len() - 1;
    cap[m] = 0.0;
    // Forward and backward passes on u^2.
    let mut v2: Vec<f64> = cap.iter().map(|u| u * u).collect();
    for k in 1..=m {
        v2[k] = v2[k].min(v2[k - 1] + 2.0 * acceleration * (s[k] - s[k - 1]));
    }
    for k in (0..m).rev() {
        v2[k] = v2[k].min(v2[k + 1] + 2.0 * acceleration * (s[k + 1] - s[k]));
    }
    if v2[0] < u0 * u0 * (1.0 - 1e-12) {
        return Err(Error::Inconsistent {
            fields: "start.speed, path limits".into(),
            reason: format!(
                "from the start speed {u0} m/s the path cannot be followed within its \
                 acceleration limit {acceleration} m/s^2 (it would need to start at most at {} m/s)",
                v2[0].sqrt()
            ),
        });
    }
    let speed_of = |k: usize| if k == 0 { u0 } else { v2[k].sqrt() };
    let mut time = Vec::with_capacity(m + 2);
    let mut arc = Vec::with_capacity(m + 2);
    let mut speed = Vec::with_capacity(m + 2);
    time.push(start.time);
    arc.push(0.0);
    speed.push(u0);
    time.push(start.time + 0.5 * window);
    arc.push(lead);
    speed.push(u0);
    for k in 1..=m {
        let (a, b) = (speed_of(k - 1), speed_of(k));
        time.push(time[time.len() - 1] + 2.0 * (s[k] - s[k - 1]) / (a + b));
        arc.push(s[k]);
        speed.push(b);
    }
    Ok((time, arc, speed))
}

/// The reference of an untimed path at time `t` from its curve and profile.
pub(crate) fn along(
    curve: &ArcLengthCurve,
    p: &ProfilePoint,
) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
    let g = curve.eval(p.arc_length);
    (
        g.value,
        g.d1 * p.speed,
        g.d2 * (p.speed * p.speed) + g.d1 * p.acceleration,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erosion_is_a_sliding_minimum() {
        let s: Vec<f64> = (0..50).map(|i| (i as f64).powf(1.3) * 0.1).collect();
        let u: Vec<f64> = (0..50).map(|i| ((i * 37) % 11) as f64 + 1.0).collect();
        let e = erode(&s, &u, 0.8);
        for j in 0..50 {
            let brute = (0..50)
                .filter(|&i| (s[i] - s[j]).abs() <= 0.8)
                .map(|i| u[i])
                .fold(f64::INFINITY, f64::min);
            assert_eq!(e[j], brute, "node {j}");
        }
    }

    #[test]
    fn wrap_angle() {
        assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap(-0.5) + 0.5).abs() < 1e-15);
        assert!((wrap(7.0) - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }

    /// `g(alpha)` is the largest wheel speed of the kinematic map, per unit
    /// output-point speed.
    #[test]
    fn wheel_speed_per_speed_matches_the_kinematics() {
        let w = WheelSpeedLimit {
            max_wheel_speed: 1.0,
            wheel_radius: 0.15,
            half_track: 0.75,
            forward_offset: 0.5,
            lateral_offset: 0.1,
        };
        for alpha in [-1.0, -0.2, 0.0, 0.3, 1.2, 2.5] {
            // The robot heading 0, the point moving at unit speed at angle alpha:
            // solve (v - w y_r, w l) = (cos alpha, sin alpha) for (v, w).
            let (s, c) = f64::sin_cos(alpha);
            let yaw = s / w.forward_offset;
            let v = c + yaw * w.lateral_offset;
            let right = (v + w.half_track * yaw) / w.wheel_radius;
            let left = (v - w.half_track * yaw) / w.wheel_radius;
            let expected = right.abs().max(left.abs());
            assert!((w.wheel_speed_per_speed(alpha) - expected).abs() < 1e-12);
        }
    }
}
