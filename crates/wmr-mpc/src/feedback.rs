//! Input-output feedback linearization at an output point fixed on the body.
//!
//! The output is the world position of the point `P_r` at `(x_r, y_r)` in the
//! body frame at `P_c` (x forward, y left):
//!
//! ```text
//! y = h(q) = [ x_c + x_r cos phi - y_r sin phi ]
//!            [ y_c + x_r sin phi + y_r cos phi ]
//! ```
//!
//! Its velocity is `y' = J_h(q) S(q) nu = Phi(q) nu` with the decoupling matrix
//! `Phi = J_h S`, whose determinant is `-r^2 (d + x_r) / (2b)`: singular exactly
//! when the point lies on the wheel axle (`x_r = -d`; the printed paper says
//! `x_r = d`, which is wrong). Differentiating once more,
//! `y'' = Phi nu' + Phi' nu`, so the law
//!
//! ```text
//! nu' = Phi^-1 (v - Phi' nu),     tau = S'MS nu' + S'(M S' nu + V)
//! ```
//!
//! makes `y'' = v`: two decoupled double integrators. The heading is the
//! internal dynamics, stable for forward motion with the point ahead of the axle.
//!
//! For a given state the torque is affine in `v`: `tau = tau_0 + T_v v` with
//! `T_v = S'MS Phi^-1`, which is what wheel-level limits need.

use nalgebra::{Matrix2, Matrix2x5, Vector2};

use crate::error::{finite, Error, Result};
use crate::model::{RobotModel, RobotState};

/// The smallest accepted distance `|d + x_r|` (m) of the output point from
/// the wheel axle. Below it `Phi` is too ill-conditioned to invert safely.
pub const MIN_AXLE_DISTANCE: f64 = 1e-3;

/// Position of the output point `P_r` in the body frame at the centre of mass.
///
/// Default `x_r = 0.2 m, y_r = 0`: 0.2 m ahead of the centre of mass, so with
/// the default `d = 0.3 m` the point is 0.5 m ahead of the wheel axle.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct OutputPoint {
    /// Forward offset from `P_c` (m). Default 0.2.
    pub x_r: f64,
    /// Leftward offset from `P_c` (m). Default 0.
    pub y_r: f64,
}

impl Default for OutputPoint {
    fn default() -> Self {
        OutputPoint { x_r: 0.2, y_r: 0.0 }
    }
}

/// The linearizing controller's model: robot model plus output point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedbackLinearization {
    model: RobotModel,
    point: OutputPoint,
}

/// The torque law at one state as an affine map `tau = offset + gain * v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueMap {
    /// `tau_0 = S'(M S' nu + V) - S'MS Phi^-1 Phi' nu` (N m).
    pub offset: Vector2<f64>,
    /// `T_v = S'MS Phi^-1` (N m per m/s^2).
    pub gain: Matrix2<f64>,
}

impl TorqueMap {
    /// Torque for the output acceleration `v`.
    pub fn torque(&self, v: &Vector2<f64>) -> Vector2<f64> {
        self.offset + self.gain * v
    }
}

impl FeedbackLinearization {
    /// Builds the law; refuses an output point on or near the wheel axle.
    pub fn new(model: RobotModel, point: OutputPoint) -> Result<Self> {
        finite("controller.output_point.x_r", point.x_r)?;
        finite("controller.output_point.y_r", point.y_r)?;
        let d = model.params().d;
        let offset = d + point.x_r;
        if offset.abs() < MIN_AXLE_DISTANCE {
            return Err(Error::SingularOutputPoint {
                x_r: point.x_r,
                d,
                offset,
                min: MIN_AXLE_DISTANCE,
            });
        }
        Ok(FeedbackLinearization { model, point })
    }

    /// The robot model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The output point.
    pub fn point(&self) -> OutputPoint {
        self.point
    }

    /// Output `y = h(q)`.
    pub fn output(&self, state: &RobotState) -> Vector2<f64> {
        let (s, c) = state.phi().sin_cos();
        let OutputPoint { x_r, y_r } = self.point;
        Vector2::new(
            state.q[0] + x_r * c - y_r * s,
            state.q[1] + x_r * s + y_r * c,
        )
    }

    /// Jacobian `J_h = dh/dq` (2 x 5).
    pub fn output_jacobian(&self, phi: f64) -> Matrix2x5<f64> {
        let (s, c) = phi.sin_cos();
        let OutputPoint { x_r, y_r } = self.point;
        Matrix2x5::new(
            1.0,
            0.0,
            -(x_r * s + y_r * c),
            0.0,
            0.0,
            0.0,
            1.0,
            x_r * c - y_r * s,
            0.0,
            0.0,
        )
    }

    /// Decoupling matrix `Phi = J_h S` (2 x 2).
    pub fn decoupling(&self, phi: f64) -> Matrix2<f64> {
        let (s, co) = phi.sin_cos();
        let p = self.model.params();
        let c = p.c();
        let (b, dx, yr) = (p.b, p.d + self.point.x_r, self.point.y_r);
        Matrix2::new(
            c * ((b - yr) * co - dx * s),
            c * ((b + yr) * co + dx * s),
            c * ((b - yr) * s + dx * co),
            c * ((b + yr) * s - dx * co),
        )
    }

    /// Time derivative `Phi' = dPhi/dphi * phi'`.
    pub fn decoupling_dot(&self, phi: f64, phi_dot: f64) -> Matrix2<f64> {
        let (s, co) = phi.sin_cos();
        let p = self.model.params();
        let c = p.c() * phi_dot;
        let (b, dx, yr) = (p.b, p.d + self.point.x_r, self.point.y_r);
        Matrix2::new(
            c * (-(b - yr) * s - dx * co),
            c * (-(b + yr) * s + dx * co),
            c * ((b - yr) * co - dx * s),
            c * ((b + yr) * co + dx * s),
        )
    }

    /// `Phi^-1` in closed form (`det Phi = -r^2 (d + x_r) / (2b)` is never zero
    /// for an accepted output point).
    pub fn decoupling_inv(&self, phi: f64) -> Matrix2<f64> {
        let m = self.decoupling(phi);
        // The determinant does not depend on phi: one division, no rounding
        // of the cancelling products.
        let p = self.model.params();
        let det = -p.r * p.r * (p.d + self.point.x_r) / (2.0 * p.b);
        Matrix2::new(m[(1, 1)], -m[(0, 1)], -m[(1, 0)], m[(0, 0)]) * (1.0 / det)
    }

    /// Output velocity `y' = Phi nu`.
    pub fn output_velocity(&self, state: &RobotState) -> Vector2<f64> {
        self.decoupling(state.phi()) * state.nu
    }

    /// Wheel speeds that give the output velocity `y_dot` at heading `phi`:
    /// `nu = Phi^-1 y'`.
    pub fn wheel_speeds_for(&self, phi: f64, y_dot: &Vector2<f64>) -> Vector2<f64> {
        self.decoupling_inv(phi) * y_dot
    }

    /// The torque law at `state` as an affine map of `v`.
    pub fn torque_map(&self, state: &RobotState) -> TorqueMap {
        let phi = state.phi();
        let phi_dot = self.model.heading_rate(&state.nu);
        let inv = self.decoupling_inv(phi);
        let mbar = self.model.reduced_mass();
        let drift = inv * (self.decoupling_dot(phi, phi_dot) * state.nu);
        TorqueMap {
            offset: self.model.reduced_velocity_terms(&state.nu) - mbar * drift,
            gain: mbar * inv,
        }
    }

    /// Linearizing torque: applied to the model it gives `y'' = v`.
    pub fn torque(&self, state: &RobotState, v: &Vector2<f64>) -> Vector2<f64> {
        self.torque_map(state).torque(v)
    }
}
