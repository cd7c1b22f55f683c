//! The simulated robot: the reduced dynamic model integrated with RK4.

use nalgebra::Vector2;

use crate::model::{RobotModel, RobotState};

/// The plant: its own (true) model, optional torque saturation and the
/// number of RK4 steps per control period.
#[derive(Clone, Copy, Debug)]
pub struct Plant {
    model: RobotModel,
    torque_limit: Option<f64>,
    substeps: usize,
}

impl Plant {
    /// A plant with `substeps >= 1` RK4 steps per control period and, if
    /// given, `|tau_i| <= torque_limit`.
    pub fn new(model: RobotModel, torque_limit: Option<f64>, substeps: usize) -> Self {
        Plant {
            model,
            torque_limit,
            substeps: substeps.max(1),
        }
    }

    /// The plant's model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The torque the actuators deliver for the command `tau` (saturated).
    pub fn applied_torque(&self, tau: &Vector2<f64>) -> Vector2<f64> {
        match self.torque_limit {
            Some(l) => tau.map(|x| x.clamp(-l, l)),
            None => *tau,
        }
    }

    /// Advances `state` by `h` with `tau` (already saturated) held constant.
    pub fn advance(&self, state: &RobotState, tau: &Vector2<f64>, h: f64) -> RobotState {
        let dt = h / self.substeps as f64;
        let mut x = *state;
        for _ in 0..self.substeps {
            x = rk4_step(&self.model, &x, tau, dt);
        }
        x
    }
}

/// One classical Runge-Kutta step of the reduced model.
pub fn rk4_step(model: &RobotModel, x: &RobotState, tau: &Vector2<f64>, dt: f64) -> RobotState {
    let f = |s: &RobotState| model.derivative(s, tau);
    let shift = |s: &RobotState, k: &(nalgebra::Vector5<f64>, Vector2<f64>), a: f64| RobotState {
        q: s.q + k.0 * a,
        nu: s.nu + k.1 * a,
    };
    let k1 = f(x);
    let k2 = f(&shift(x, &k1, 0.5 * dt));
    let k3 = f(&shift(x, &k2, 0.5 * dt));
    let k4 = f(&shift(x, &k3, dt));
    RobotState {
        q: x.q + (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0) * (dt / 6.0),
        nu: x.nu + (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1) * (dt / 6.0),
    }
}
