//! The torque-level inner loop shared by the kinematic controllers.
//!
//! A kinematic controller commands body speeds `u_c = (v_c, omega_c)` of the
//! axle midpoint (the unicycle of [`super::kinematic`]). The wheel speeds
//! that realize them are
//!
//! ```text
//! nu_c = ( (v_c + b omega_c) / r,  (v_c - b omega_c) / r )
//! ```
//!
//! and the inner loop makes the wheel speeds follow `nu_c` by computed torque
//! on the controller's reduced dynamic model `S'MS nu' + S'(M S' nu + V) = tau`:
//!
//! ```text
//! nu'_d = nu_c' + k_w (nu_c - nu),      tau = RobotModel::torque_for(state, nu'_d)
//! ```
//!
//! On the model, the wheel-speed error then decays as `e' = -k_w e`
//! (continuous time); with the torque held over a control period `h` it
//! decays by `1 - k_w h` per period, so `k_w < 2 / h` is required
//! (`40 1/s` at `h = 0.05 s`) and `k_w = 1 / h` is dead-beat. Each
//! controller has its own `wheel_gain` setting, tuned with its other gains
//! (5 to 30 1/s): a controller whose commands jump (pure pursuit after the
//! start) does best with a soft loop under torque limits, the MPCs, whose
//! commands respect acceleration bounds, with a stiff one.
//!
//! The feedforward `nu_c'` comes from the command's time derivative when the
//! controller knows it (the MPCs take it from their predicted next input),
//! else from the finite difference of successive commands
//! `(nu_c(t_k) - nu_c(t_{k-1})) / (t_k - t_{k-1})`; zero for the first command
//! after a reset or after a gap of more than 1 s.

use nalgebra::Vector2;

use crate::error::{positive, Result};
use crate::model::{RobotModel, RobotState};

/// Longest time between two commands over which their difference is used
/// as feedforward (s).
const MAX_DIFFERENCE_GAP: f64 = 1.0;

/// Computed-torque wheel-speed loop (see the module docs).
#[derive(Clone, Copy, Debug)]
pub struct InnerLoop {
    model: RobotModel,
    gain: f64,
    /// Time and wheel-speed command of the last call (finite ones only).
    previous: Option<(f64, Vector2<f64>)>,
}

impl InnerLoop {
    /// An inner loop on the controller's `model` with wheel-speed gain
    /// `gain` (1/s; positive and finite). `field` names the gain in errors.
    pub fn new(model: RobotModel, gain: f64, field: &str) -> Result<Self> {
        positive(field, gain)?;
        Ok(InnerLoop {
            model,
            gain,
            previous: None,
        })
    }

    /// The controller's model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The wheel-speed gain `k_w` (1/s).
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// Forgets the previous command.
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// Wheel speeds `(nu_r, nu_l)` for the body speeds `u = (v, omega)`.
    pub fn wheel_speeds(&self, u: &Vector2<f64>) -> Vector2<f64> {
        let p = self.model.params();
        Vector2::new(u[0] + p.b * u[1], u[0] - p.b * u[1]) / p.r
    }

    /// The [`Command`](super::Command) of a body-speed controller: the
    /// [`torque`](Self::torque) for `u`, no output acceleration (NaN), and
    /// the QP report `qp` if the controller solved one.
    pub fn command(
        &mut self,
        t: f64,
        state: &RobotState,
        u: &Vector2<f64>,
        u_dot: Option<Vector2<f64>>,
        qp: Option<super::QpReport>,
    ) -> super::Command {
        super::Command {
            tau: self.torque(t, state, u, u_dot),
            v: Vector2::repeat(f64::NAN),
            qp,
        }
    }

    /// Wheel torques at time `t` (s) that make the wheels of `state` follow
    /// the body-speed command `u = (v, omega)`; `u_dot` is its time
    /// derivative if known (else the finite difference of commands is used).
    /// A NaN state or command gives NaN torques (and is not remembered).
    pub fn torque(
        &mut self,
        t: f64,
        state: &RobotState,
        u: &Vector2<f64>,
        u_dot: Option<Vector2<f64>>,
    ) -> Vector2<f64> {
        let nu_c = self.wheel_speeds(u);
        let feedforward = match (u_dot, self.previous) {
            (Some(ud), _) => self.wheel_speeds(&ud),
            (None, Some((t0, nu0))) if t > t0 && t - t0 <= MAX_DIFFERENCE_GAP => {
                (nu_c - nu0) / (t - t0)
            }
            _ => Vector2::zeros(),
        };
        self.previous = nu_c.iter().all(|x| x.is_finite()).then_some((t, nu_c));
        let nu_dot = feedforward + self.gain * (nu_c - state.nu);
        self.model.torque_for(state, &nu_dot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotParams;
    use crate::sim::Plant;

    /// On the exact model the wheels reach a constant command geometrically.
    #[test]
    fn wheel_speeds_follow_a_constant_command() {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        let plant = Plant::new(model, None, 10);
        let mut inner = InnerLoop::new(model, 10.0, "gain").unwrap();
        let u = Vector2::new(1.0, 0.5);
        let mut state = RobotState::at_rest(0.0, 0.0, 0.3);
        let h = 0.05;
        for k in 0..60 {
            let tau = inner.torque(k as f64 * h, &state, &u, None);
            state = plant.advance(&state, &tau, h);
        }
        let body = model.body_velocity(&state.nu);
        assert!((body - u).amax() < 1e-6, "{body}");
    }

    #[test]
    fn nan_state_gives_nan_torque_and_is_forgotten() {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        let mut inner = InnerLoop::new(model, 10.0, "gain").unwrap();
        let mut state = RobotState::at_rest(0.0, 0.0, 0.0);
        state.nu[0] = f64::NAN;
        let tau = inner.torque(0.0, &state, &Vector2::new(f64::NAN, 0.0), None);
        assert!(tau.iter().any(|x| x.is_nan()));
        let ok = RobotState::at_rest(0.0, 0.0, 0.0);
        let tau = inner.torque(0.05, &ok, &Vector2::new(1.0, 0.0), None);
        assert!(tau.iter().all(|x| x.is_finite()));
        assert!(InnerLoop::new(model, 0.0, "g").is_err());
    }
}
