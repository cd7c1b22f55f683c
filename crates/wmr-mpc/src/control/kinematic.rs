//! The kinematic view shared by the kinematic baselines (Kanayama, LTV-MPC,
//! NMPC, pure pursuit): the axle-midpoint pose of the robot and the
//! *reference robot* that turns the output point's reference into a pose
//! reference.
//!
//! **The unicycle.** The axle midpoint `P_0 = P_c - d (cos phi, sin phi)`
//! moves as a unicycle, `P_0' = v (cos phi, sin phi)`, `phi' = omega`, with
//! `(v, omega)` the body speeds of [`RobotModel::body_velocity`]. The output
//! point is `P_r = P_0 + R(phi) (l, y_r)` with lever `l = d + x_r`, so
//! `P_r' = R(phi) (v - omega y_r, l omega)`: it is *not* a unicycle point
//! (it moves sideways at `l omega`).
//!
//! **Which point tracks.** The scenario's reference `y*(t)` is for `P_r`,
//! and every controller is judged there. The kinematic controllers track a
//! pose reference `(x_0*, y_0*, phi*)` for the axle midpoint chosen so that
//! the robot in that pose has its output point on `y*`:
//! `P_0* = y* - R(phi*) (l, y_r)`. Two choices of `phi*` ([`ReferencePose`]):
//!
//! - [`ReferencePose::Feasible`] (default): `phi*` is the heading of a
//!   *reference robot* whose output point moves exactly along `y*`. Solving
//!   `R(phi*) (v* - omega* y_r, l omega*) = y*'` gives
//!   `omega* = [R(-phi*) y*']_2 / l`, `v* = [R(-phi*) y*']_1 + omega* y_r`:
//!   the heading obeys `phi*' = |y*'| sin(theta_r - phi*) / l`, the zero
//!   dynamics of the output (stable for forward motion with `l > 0`). It is
//!   integrated online (RK4, steps of at most 5 ms) from
//!   `phi*(t_0) = theta_r(t_0)`, the heading of the reference velocity at
//!   the first call. Then `P_0*` is an exact unicycle trajectory with inputs
//!   `(v*, omega*)`, so zero pose error means zero output-point error. On the
//!   paper's circle `phi*` settles `asin(l / R) = 14.5 deg` behind the
//!   tangent of the reference (turned outward) within about a second.
//! - [`ReferencePose::Tangent`]: `phi* = theta_r = atan2(y*')` (the heading of
//!   the reference velocity), `v* = |y*'|`, `omega* =` the turn rate of
//!   `y*'` ([`RefSample::heading`], [`speed`](RefSample::speed),
//!   [`turn_rate`](RefSample::turn_rate)). Simple, but not a feasible
//!   unicycle trajectory when `l omega* != 0`: on a circle the controllers
//!   keep a steady offset (in equilibrium Kanayama's law needs
//!   `k_y e_y = -k_theta sin e_theta` with `e_theta` near 14.5 deg; with its
//!   defaults the output point stays 7.5 cm off the paper's circle).
//!   Kept for comparison.

use nalgebra::Vector2;

use crate::feedback::OutputPoint;
use crate::model::{RobotModel, RobotState};
use crate::reference::{RefSample, Reference};

/// Largest RK4 step (s) of the reference robot's heading.
const MAX_STEP: f64 = 0.005;
/// Gaps longer than this many steps restart the reference robot.
const MAX_STEPS_PER_ADVANCE: f64 = 100_000.0;

/// How the kinematic controllers turn the output point's reference into a
/// pose reference (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ReferencePose {
    /// Heading of a reference robot whose output point follows `y*` exactly
    /// (integrated zero dynamics). Default.
    #[default]
    Feasible,
    /// Heading along the reference velocity (not feasible when turning).
    Tangent,
}

/// Planar pose of the axle midpoint `P_0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position of `P_0` (m).
    pub p: Vector2<f64>,
    /// Heading (rad).
    pub phi: f64,
}

/// The reference robot at one time: its axle-midpoint pose and body speeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseRef {
    /// Pose of the reference robot's axle midpoint.
    pub pose: Pose,
    /// Forward speed of the axle midpoint `v*` (m/s).
    pub v: f64,
    /// Yaw rate `omega*` (rad/s).
    pub omega: f64,
}

/// Wraps an angle into `(-pi, pi]` (NaN stays NaN).
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}

/// The axle-midpoint pose `P_0 = P_c - d (cos phi, sin phi)` of `state`.
pub fn axle_pose(model: &RobotModel, state: &RobotState) -> Pose {
    let phi = state.phi();
    let d = model.params().d;
    Pose {
        p: Vector2::new(state.q[0] - d * phi.cos(), state.q[1] - d * phi.sin()),
        phi,
    }
}

/// Pose error of `pose` with respect to `reference` in the robot frame
/// (Kanayama's convention): `(e_x, e_y, e_theta)` with
/// `(e_x, e_y) = R(-phi) (P_0* - P_0)` and `e_theta = wrap(phi* - phi)`.
pub fn robot_frame_error(pose: &Pose, reference: &Pose) -> [f64; 3] {
    let (s, c) = pose.phi.sin_cos();
    let d = reference.p - pose.p;
    [
        c * d[0] + s * d[1],
        -s * d[0] + c * d[1],
        wrap_angle(reference.phi - pose.phi),
    ]
}

/// The reference robot of the module docs: a heading state advanced along
/// the reference's time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceRobot {
    mode: ReferencePose,
    /// Lever `(l, y_r)` of the output point from the axle midpoint, body frame.
    lever: Vector2<f64>,
    /// Time and heading of the state, `None` before the first call.
    state: Option<(f64, f64)>,
}

impl ReferenceRobot {
    /// A reference robot for the robot `model` and output point `point`.
    /// `d + x_r` is non-zero for any point [`crate::feedback::FeedbackLinearization`] accepts.
    pub fn new(model: &RobotModel, point: OutputPoint, mode: ReferencePose) -> Self {
        ReferenceRobot {
            mode,
            lever: Vector2::new(model.params().d + point.x_r, point.y_r),
            state: None,
        }
    }

    /// Forgets the state; the next call starts again with the heading of the
    /// reference velocity.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Time of the state, if started.
    pub fn time(&self) -> Option<f64> {
        self.state.map(|s| s.0)
    }

    /// Heading rate of the feasible reference robot at heading `phi` for the
    /// reference velocity `vel`.
    fn rate(&self, phi: f64, vel: &Vector2<f64>) -> f64 {
        let (s, c) = phi.sin_cos();
        (-s * vel[0] + c * vel[1]) / self.lever[0]
    }

    /// Advances the state to time `t` and returns the reference pose there.
    /// A time earlier than the state's, or a gap of more than 500 s, restarts
    /// the reference robot at `t`.
    pub fn advance_to(&mut self, t: f64, reference: &dyn Reference) -> PoseRef {
        let sample = reference.sample(t);
        if self.mode == ReferencePose::Tangent {
            self.state = Some((t, sample.heading()));
            return self.pose_at(&sample);
        }
        let phi = match self.state {
            Some((t0, phi0)) if t >= t0 && (t - t0) / MAX_STEP <= MAX_STEPS_PER_ADVANCE => {
                let steps = ((t - t0) / MAX_STEP).ceil().max(1.0) as usize;
                let h = (t - t0) / steps as f64;
                let mut phi = phi0;
                let mut tk = t0;
                let mut v0 = reference.sample(tk).velocity;
                for _ in 0..steps {
                    let vm = reference.sample(tk + 0.5 * h).velocity;
                    let v1 = reference.sample(tk + h).velocity;
                    let k1 = self.rate(phi, &v0);
                    let k2 = self.rate(phi + 0.5 * h * k1, &vm);
                    let k3 = self.rate(phi + 0.5 * h * k2, &vm);
                    let k4 = self.rate(phi + h * k3, &v1);
                    phi += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
                    tk += h;
                    v0 = v1;
                }
                phi
            }
            _ => sample.heading(),
        };
        self.state = Some((t, phi));
        self.pose_at(&sample)
    }

    /// The reference pose for `sample` at the state's heading (or, in
    /// `tangent` mode, at the sample's heading).
    fn pose_at(&self, sample: &RefSample) -> PoseRef {
        let (l, y_r) = (self.lever[0], self.lever[1]);
        let (phi, v, omega) = match self.mode {
            ReferencePose::Tangent => (sample.heading(), sample.speed(), sample.turn_rate()),
            ReferencePose::Feasible => {
                let phi = self.state.map_or_else(|| sample.heading(), |s| s.1);
                let (s, c) = phi.sin_cos();
                let vel = &sample.velocity;
                let omega = (-s * vel[0] + c * vel[1]) / l;
                (phi, c * vel[0] + s * vel[1] + omega * y_r, omega)
            }
        };
        let (s, c) = phi.sin_cos();
        let p = sample.position - Vector2::new(c * l - s * y_r, s * l + c * y_r);
        PoseRef {
            pose: Pose { p, phi },
            v,
            omega,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::feedback::FeedbackLinearization;
    use crate::model::RobotParams;
    use crate::reference::Circle;

    #[test]
    fn wrap_angle_range() {
        use std::f64::consts::PI;
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    /// The feasible reference robot, driven by its own `(v*, omega*)`, keeps
    /// its output point on the reference, and settles inside the tangent.
    #[test]
    fn feasible_reference_puts_the_point_on_the_reference() {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        let point = OutputPoint { x_r: 0.2, y_r: 0.1 };
        let law = FeedbackLinearization::new(model, point).unwrap();
        let circle = Circle {
            center: Vector2::zeros(),
            radius: 2.0,
            rate: 1.0,
            phase: 0.0,
        };
        let mut robot = ReferenceRobot::new(&model, point, ReferencePose::Feasible);
        let mut r = robot.advance_to(0.0, &circle);
        let h = 1e-3;
        for k in 1..=5000 {
            let t = k as f64 * h;
            let next = robot.advance_to(t, &circle);
            // Unicycle consistency: P_0*' = v* (cos phi*, sin phi*).
            let mid = 0.5 * (r.pose.phi + next.pose.phi);
            let vm = 0.5 * (r.v + next.v);
            let step = vm * h * Vector2::new(mid.cos(), mid.sin());
            assert!((next.pose.p - r.pose.p - step).norm() < 1e-6, "t = {t}");
            r = next;
        }
        // Output point of a robot in the reference pose is on the reference.
        let d = model.params().d;
        let mut state = RobotState::at_rest(0.0, 0.0, r.pose.phi);
        state.q[0] = r.pose.p[0] + d * r.pose.phi.cos();
        state.q[1] = r.pose.p[1] + d * r.pose.phi.sin();
        let y = law.output(&state);
        assert!((y - circle.sample(5.0).position).norm() < 1e-12);
        // The heading settles behind the reference's tangent (l = 0.5 on a
        // circle of radius 2, with a lateral offset of 0.1).
        let tangent = circle.sample(5.0).heading();
        let lag = wrap_angle(tangent - r.pose.phi);
        assert!(lag > 0.1 && lag < 0.4, "lag {lag}");
    }
}
