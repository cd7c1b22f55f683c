//! Wheel and body limits of the torque-level model, and the maps that make
//! them linear in the MPC's inputs.
//!
//! # The maps
//!
//! The decoupling matrix factors as `Phi(phi) = R(phi) K` with `R` the
//! rotation by the heading and `K = Phi(0)` a constant matrix (the output
//! velocity is the body-frame velocity of the point, rotated). So for a
//! given heading and wheel speeds `nu`:
//!
//! ```text
//! wheel speeds        nu        = K^-1 R(-phi) y'                         (linear in y')
//! body speeds         (v, w)    = B nu,  B = [[r/2, r/2], [r/2b, -r/2b]]  (linear in y')
//! wheel torques       tau       = Mbar K^-1 R(-phi) v + q_tau(nu)         (affine in v)
//! body accelerations  (v', w')  = B K^-1 R(-phi) v + q_acc(nu)            (affine in v)
//! ```
//!
//! with `Mbar = S'MS` and the velocity terms `q_tau(nu) = S'(M S' nu + V) -
//! Mbar Phi^-1 Phi' nu` (the offset of [`TorqueMap`](crate::feedback::TorqueMap))
//! and `q_acc(nu) = -B Phi^-1 Phi' nu`. Both velocity terms are homogeneous
//! quadratic forms in `nu` and do not depend on the heading (the kinetic
//! energy is the same in every pose and `Phi^-1 Phi' = K^-1 [[0, -1], [1, 0]] K phi'`),
//! so [`RowMaps`] stores each as three vectors found by polarization at set-up:
//! `q(nu) = nu_1^2 q(e_1) + nu_2^2 q(e_2) + nu_1 nu_2 (q(e_1 + e_2) - q(e_1) - q(e_2))`.
//!
//! A DC motor's torque falls with its speed (back EMF): with the no-load
//! speed `omega_0` the motor gives `tau_i` in
//! `[-tau_max (1 + nu_i/omega_0), tau_max (1 - nu_i/omega_0)]`, i.e.
//! `|tau_i + (tau_max/omega_0) nu_i| <= tau_max` besides `|tau_i| <= tau_max`
//! (the plant's `wheel_speed_limit`). Torque and wheel speed being affine in
//! `v` and linear in `y'`, this envelope is one more linear row per wheel.
//!
//! Expressed in the frame of the current heading `phi_0` (world vectors
//! rotated by `-phi_0`), every map above depends on the heading only through
//! the change `delta = phi - phi_0`: `K^-1 R(-delta)`. The coupled QP
//! ([`super::coupled`]) builds its rows from these maps at the predicted
//! heading changes of the horizon.

use nalgebra::{Matrix2, Vector2, Vector5};

use crate::error::{non_negative, positive, Error, Result};
use crate::feedback::FeedbackLinearization;
use crate::model::RobotState;

/// How the MPC bounds its inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ConstraintMode {
    /// The paper's: one QP per axis with the box `|v_i| <= a_max` (and the
    /// optional output boxes). Default.
    #[default]
    Box,
    /// One coupled QP of both axes with the rows of [`Limits`]: exact wheel
    /// torque at the current step, wheel and body limits along the horizon.
    Wheel,
}

/// Wheel and body limits of `constraint_mode = "wheel"` (the table
/// `[controller.mpc.limits]`), named as in navigation stacks. Each limit is
/// optional (default none); a limit `x` means `|quantity| <= x`.
///
/// Defaults: no limit, `heading_tolerance = 0.01` rad.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct Limits {
    /// Wheel torque `|tau_i|` (N m). Hard at the current step (exact there),
    /// soft along the horizon. Default none.
    pub tau_max: Option<f64>,
    /// No-load wheel speed of the motors `omega_0` (rad/s): adds the DC-motor
    /// envelope `|tau_i + tau_max nu_i / omega_0| <= tau_max` to the torque
    /// rows (set it to the plant's `wheel_speed_limit`). Needs `tau_max`.
    /// Default none.
    pub no_load_speed: Option<f64>,
    /// Wheel speed `|nu_i|` (rad/s), soft on the predicted states. Default none.
    pub omega_max: Option<f64>,
    /// Forward speed of the axle midpoint `|v|` (m/s), soft on the predicted
    /// states. Default none.
    pub v_max: Option<f64>,
    /// Yaw rate `|w|` (rad/s), soft on the predicted states. Default none.
    pub w_max: Option<f64>,
    /// Forward acceleration of the axle midpoint `|v'|` (m/s^2), soft at
    /// every step. Default none.
    pub acc_max: Option<f64>,
    /// Yaw acceleration `|w'|` (rad/s^2), soft at every step. Default none.
    pub alpha_max: Option<f64>,
    /// The rows of a predicted step are rebuilt when its predicted heading
    /// change moves by more than this (rad) from the one they were built
    /// with; `0` rebuilds on every change. Default 0.01.
    pub heading_tolerance: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            tau_max: None,
            no_load_speed: None,
            omega_max: None,
            v_max: None,
            w_max: None,
            acc_max: None,
            alpha_max: None,
            heading_tolerance: 0.01,
        }
    }
}

impl Limits {
    /// The limits in row order with their field names.
    fn named(&self) -> [(&'static str, Option<f64>); 7] {
        [
            ("tau_max", self.tau_max),
            ("no_load_speed", self.no_load_speed),
            ("omega_max", self.omega_max),
            ("v_max", self.v_max),
            ("w_max", self.w_max),
            ("acc_max", self.acc_max),
            ("alpha_max", self.alpha_max),
        ]
    }

    /// Whether no limit is set.
    pub fn is_empty(&self) -> bool {
        self.named().iter().all(|(_, v)| v.is_none())
    }

    /// Checks every value; `prefix` is the settings path (e.g.
    /// `"controller.mpc.limits"`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        for (name, value) in self.named() {
            if let Some(x) = value {
                positive(&format!("{prefix}.{name}"), x)?;
            }
        }
        if self.no_load_speed.is_some() && self.tau_max.is_none() {
            return Err(Error::Inconsistent {
                fields: format!("{prefix}.no_load_speed, {prefix}.tau_max"),
                reason: "the motor envelope of no_load_speed needs tau_max".into(),
            });
        }
        non_negative(
            &format!("{prefix}.heading_tolerance"),
            self.heading_tolerance,
        )
    }

    /// The row kinds of one step of the horizon, in row order (see [`RowKind`]).
    pub fn row_kinds(&self) -> Vec<RowKind> {
        let mut kinds = Vec::new();
        if let Some(x) = self.tau_max {
            kinds.push(RowKind::Torque { wheel: 0, max: x });
            kinds.push(RowKind::Torque { wheel: 1, max: x });
            if let Some(w) = self.no_load_speed {
                for wheel in 0..2 {
                    kinds.push(RowKind::MotorEnvelope {
                        wheel,
                        max: x,
                        slope: x / w,
                    });
                }
            }
        }
        if let Some(x) = self.acc_max {
            kinds.push(RowKind::BodyAcceleration { which: 0, max: x });
        }
        if let Some(x) = self.alpha_max {
            kinds.push(RowKind::BodyAcceleration { which: 1, max: x });
        }
        if let Some(x) = self.omega_max {
            kinds.push(RowKind::WheelSpeed { wheel: 0, max: x });
            kinds.push(RowKind::WheelSpeed { wheel: 1, max: x });
        }
        if let Some(x) = self.v_max {
            kinds.push(RowKind::BodySpeed { which: 0, max: x });
        }
        if let Some(x) = self.w_max {
            kinds.push(RowKind::BodySpeed { which: 1, max: x });
        }
        kinds
    }
}

/// One row of a step `j` of the horizon. Input rows act on the input `v_j`
/// at the state `x_j`; state rows on the predicted state `x_{j+1}`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RowKind {
    /// `|tau_wheel| <= max` (input row; wheel 0 right, 1 left).
    Torque {
        /// 0 right, 1 left.
        wheel: usize,
        /// The limit (N m).
        max: f64,
    },
    /// `|tau_wheel + slope nu_wheel| <= max` (input row with a part on the
    /// state `x_j`; wheel 0 right, 1 left).
    MotorEnvelope {
        /// 0 right, 1 left.
        wheel: usize,
        /// The torque limit (N m).
        max: f64,
        /// `tau_max / omega_0` (N m s/rad).
        slope: f64,
    },
    /// `|v'| <= max` (`which = 0`) or `|w'| <= max` (`which = 1`) (input row).
    BodyAcceleration {
        /// 0 forward, 1 yaw.
        which: usize,
        /// The limit (m/s^2 or rad/s^2).
        max: f64,
    },
    /// `|nu_wheel| <= max` (state row).
    WheelSpeed {
        /// 0 right, 1 left.
        wheel: usize,
        /// The limit (rad/s).
        max: f64,
    },
    /// `|v| <= max` (`which = 0`) or `|w| <= max` (`which = 1`) (state row).
    BodySpeed {
        /// 0 forward, 1 yaw.
        which: usize,
        /// The limit (m/s or rad/s).
        max: f64,
    },
}

impl RowKind {
    /// This input row's share of the velocity terms `torque` (the
    /// [`RowMaps::torque_terms`]) and `acceleration` (the
    /// [`RowMaps::acceleration_terms`]) of one step; zero for state rows.
    pub fn velocity_term(&self, torque: &Vector2<f64>, acceleration: &Vector2<f64>) -> f64 {
        match *self {
            RowKind::Torque { wheel, .. } | RowKind::MotorEnvelope { wheel, .. } => torque[wheel],
            RowKind::BodyAcceleration { which, .. } => acceleration[which],
            _ => 0.0,
        }
    }

    /// Whether the row acts on the input of its step (else on the next state).
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            RowKind::Torque { .. }
                | RowKind::MotorEnvelope { .. }
                | RowKind::BodyAcceleration { .. }
        )
    }

    /// The limit `max` of `|quantity| <= max`.
    pub fn max(&self) -> f64 {
        match *self {
            RowKind::Torque { max, .. }
            | RowKind::MotorEnvelope { max, .. }
            | RowKind::BodyAcceleration { max, .. }
            | RowKind::WheelSpeed { max, .. }
            | RowKind::BodySpeed { max, .. } => max,
        }
    }
}

/// A homogeneous quadratic form `R^2 -> R^2` stored by polarization.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Quadratic {
    c11: Vector2<f64>,
    c22: Vector2<f64>,
    c12: Vector2<f64>,
}

impl Quadratic {
    fn of(q: impl Fn(&Vector2<f64>) -> Vector2<f64>) -> Self {
        let c11 = q(&Vector2::new(1.0, 0.0));
        let c22 = q(&Vector2::new(0.0, 1.0));
        let c12 = q(&Vector2::new(1.0, 1.0)) - c11 - c22;
        Quadratic { c11, c22, c12 }
    }

    fn eval(&self, nu: &Vector2<f64>) -> Vector2<f64> {
        self.c11 * (nu[0] * nu[0]) + self.c22 * (nu[1] * nu[1]) + self.c12 * (nu[0] * nu[1])
    }
}

/// The maps of the [module docs](self) for one robot model and output point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowMaps {
    law: FeedbackLinearization,
    /// `Mbar = S'MS`.
    mbar: Matrix2<f64>,
    /// `B`: wheel speeds to `(v, w)`.
    body: Matrix2<f64>,
    torque_terms: Quadratic,
    acceleration_terms: Quadratic,
}

impl RowMaps {
    /// The maps of the law `law`.
    pub fn new(law: &FeedbackLinearization) -> Self {
        let model = *law.model();
        let body = Matrix2::from_columns(&[
            model.body_velocity(&Vector2::new(1.0, 0.0)),
            model.body_velocity(&Vector2::new(0.0, 1.0)),
        ]);
        let at_rest = |nu: &Vector2<f64>| RobotState {
            q: Vector5::zeros(),
            nu: *nu,
        };
        let torque_terms = Quadratic::of(|nu| law.torque_map(&at_rest(nu)).offset);
        let acceleration_terms = Quadratic::of(|nu| {
            let phi_dot = model.heading_rate(nu);
            -(body * (law.decoupling_inv(0.0) * (law.decoupling_dot(0.0, phi_dot) * nu)))
        });
        RowMaps {
            law: *law,
            mbar: *model.reduced_mass(),
            body,
            torque_terms,
            acceleration_terms,
        }
    }

    /// `Phi(delta)^-1 = K^-1 R(-delta)`: wheel speeds per output velocity in
    /// the frame of a heading `delta` behind the robot's.
    pub fn wheel_speed_gain(&self, delta: f64) -> Matrix2<f64> {
        self.law.decoupling_inv(delta)
    }

    /// `Mbar Phi(delta)^-1`: wheel torques per output acceleration.
    pub fn torque_gain(&self, delta: f64) -> Matrix2<f64> {
        self.mbar * self.law.decoupling_inv(delta)
    }

    /// `B Phi(delta)^-1`: body speeds per output velocity, and body
    /// accelerations per output acceleration.
    pub fn body_gain(&self, delta: f64) -> Matrix2<f64> {
        self.body * self.law.decoupling_inv(delta)
    }

    /// Velocity terms of the torque `q_tau(nu)` (N m), any heading.
    pub fn torque_terms(&self, nu: &Vector2<f64>) -> Vector2<f64> {
        self.torque_terms.eval(nu)
    }

    /// Velocity terms of the body accelerations `q_acc(nu)`, any heading.
    pub fn acceleration_terms(&self, nu: &Vector2<f64>) -> Vector2<f64> {
        self.acceleration_terms.eval(nu)
    }

    /// Body speeds `(v, w) = B nu`.
    pub fn body_speeds(&self, nu: &Vector2<f64>) -> Vector2<f64> {
        self.body * nu
    }

    /// The coefficients of row `kind` at heading change `delta`: the row is
    /// `a . z` with `z` the input (input rows) or the output velocity (state
    /// rows) in the frame of the current heading.
    pub fn coefficients(&self, kind: &RowKind, delta: f64) -> Vector2<f64> {
        let (m, i) = match *kind {
            RowKind::Torque { wheel, .. } | RowKind::MotorEnvelope { wheel, .. } => {
                (self.torque_gain(delta), wheel)
            }
            RowKind::BodyAcceleration { which, .. } => (self.body_gain(delta), which),
            RowKind::WheelSpeed { wheel, .. } => (self.wheel_speed_gain(delta), wheel),
            RowKind::BodySpeed { which, .. } => (self.body_gain(delta), which),
        };
        Vector2::new(m[(i, 0)], m[(i, 1)])
    }

    /// The coefficients `b` of the part of row `kind` on the output velocity
    /// `y'_j` of its own step (nonzero for the motor envelope only).
    pub fn state_coefficients(&self, kind: &RowKind, delta: f64) -> Vector2<f64> {
        match *kind {
            RowKind::MotorEnvelope { wheel, slope, .. } => {
                let m = self.wheel_speed_gain(delta);
                Vector2::new(m[(wheel, 0)], m[(wheel, 1)]) * slope
            }
            _ => Vector2::zeros(),
        }
    }

    /// The velocity term of an input row at wheel speeds `nu` (zero for
    /// state rows, which are linear).
    pub fn velocity_term(&self, kind: &RowKind, nu: &Vector2<f64>) -> f64 {
        kind.velocity_term(&self.torque_terms(nu), &self.acceleration_terms(nu))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::feedback::OutputPoint;
    use crate::model::{RobotModel, RobotParams};

    fn law(y_r: f64) -> FeedbackLinearization {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        FeedbackLinearization::new(model, OutputPoint { x_r: 0.2, y_r }).unwrap()
    }

    #[test]
    fn velocity_terms_match_the_law_at_any_heading() {
        for y_r in [0.0, 0.15] {
            let law = law(y_r);
            let maps = RowMaps::new(&law);
            for k in 0..20 {
                let phi = -7.0 + 0.9 * k as f64;
                let nu = Vector2::new(13.0 * (0.7 * k as f64).sin(), 9.0 - k as f64);
                let state = RobotState {
                    q: Vector5::new(1.0, -2.0, phi, 0.3, 0.4),
                    nu,
                };
                let map = law.torque_map(&state);
                let scale = 1.0 + map.offset.amax();
                assert!((maps.torque_terms(&nu) - map.offset).amax() < 1e-12 * scale);
                // Body accelerations through the law: B nu' for v = 0.
                let model = law.model();
                let nu_dot = model.wheel_acceleration(&state, &map.offset);
                let acc = maps.body_speeds(&nu_dot);
                let scale = 1.0 + acc.amax();
                assert!((maps.acceleration_terms(&nu) - acc).amax() < 1e-12 * scale);
            }
        }
    }

    #[test]
    fn gains_are_the_law_in_the_rotated_frame() {
        let law = law(0.1);
        let maps = RowMaps::new(&law);
        let (phi0, delta) = (0.8, -0.35);
        let state = RobotState {
            q: Vector5::new(0.0, 0.0, phi0 + delta, 0.0, 0.0),
            nu: Vector2::zeros(),
        };
        // World gain times the rotation into the world frame of phi0.
        let rot = nalgebra::Rotation2::new(phi0).into_inner();
        let world = law.torque_map(&state).gain * rot;
        assert!((maps.torque_gain(delta) - world).amax() < 1e-12 * world.amax());
        let speeds = law.decoupling_inv(phi0 + delta) * rot;
        assert!((maps.wheel_speed_gain(delta) - speeds).amax() < 1e-12 * speeds.amax());
    }

    #[test]
    fn validate_names_the_field() {
        let l = Limits {
            omega_max: Some(-1.0),
            ..Limits::default()
        };
        let e = l.validate("controller.mpc.limits").unwrap_err().to_string();
        assert!(e.contains("controller.mpc.limits.omega_max = -1"), "{e}");
        let l = Limits {
            heading_tolerance: f64::NAN,
            ..Limits::default()
        };
        let e = l.validate("p").unwrap_err().to_string();
        assert!(e.contains("p.heading_tolerance"), "{e}");
        assert!(Limits::default().is_empty());
    }
}
