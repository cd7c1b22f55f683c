//! The simulated robot: the reduced dynamic model integrated with RK4, with
//! the actuator and the disturbances of [`effects`](super::effects).
//!
//! Per control period `h` the plant makes `substeps` RK4 steps of
//! `h / substeps`, each split further at the start and end times of pulses
//! and slips so that the right-hand side is smooth on every piece. The
//! motor lag `T_m tau' = u - tau` under the held, saturated command `u` is
//! solved exactly, `tau(s) = u + (tau_0 - u) exp(-s / T_m)`, and the RK4
//! stages use its values at their times. Without motor lag and disturbances
//! the plant does exactly what [`Plant::advance`] does.

use nalgebra::{Vector2, Vector5};

use super::effects::{self, Disturbances};
use crate::model::{RobotModel, RobotState};

/// The plant: its own (true) model, torque saturation, motor lag,
/// disturbances and the number of RK4 steps per control period.
#[derive(Clone, Debug)]
pub struct Plant {
    model: RobotModel,
    torque_limit: Option<f64>,
    wheel_speed_limit: Option<f64>,
    substeps: usize,
    motor_lag: Option<f64>,
    disturbances: Disturbances,
}

/// The plant's state beyond the robot's: the motors' torques and the slip
/// factors the wheel speeds are consistent with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// The robot.
    pub robot: RobotState,
    /// Torques the motors deliver now (N m): the lag's state; without motor
    /// lag the saturated command of the last step (zero at the start).
    pub motor: Vector2<f64>,
    /// Effective-radius factors `(1 - s_r, 1 - s_l)` of the constraint the
    /// velocities satisfy.
    pub wheel_factors: Vector2<f64>,
}

impl Plant {
    /// A plant with `substeps >= 1` RK4 steps per control period and, if
    /// given, `|tau_i| <= torque_limit`; no motor lag, no disturbances.
    pub fn new(model: RobotModel, torque_limit: Option<f64>, substeps: usize) -> Self {
        Plant {
            model,
            torque_limit,
            wheel_speed_limit: None,
            substeps: substeps.max(1),
            motor_lag: None,
            disturbances: Disturbances::default(),
        }
    }

    /// The same plant with a first-order motor lag of time constant
    /// `time_constant` (s; `None` or a non-positive value: none).
    pub fn with_motor_lag(mut self, time_constant: Option<f64>) -> Self {
        self.motor_lag = time_constant.filter(|&t| t > 0.0);
        self
    }

    /// The same plant with motors whose torque falls linearly with speed, as
    /// a DC motor's does (back EMF): at wheel speed `nu` the motor can give
    /// torques in `tau_max [-1 - nu/omega_max, 1 - nu/omega_max]`, clipped to
    /// `[-tau_max, tau_max]`, so no torque can drive a wheel beyond
    /// `omega_max` (rad/s). Needs a torque limit; `None`: no such limit.
    pub fn with_wheel_speed_limit(mut self, omega_max: Option<f64>) -> Self {
        self.wheel_speed_limit = omega_max;
        self
    }

    /// The same plant with `disturbances`.
    pub fn with_disturbances(mut self, disturbances: Disturbances) -> Self {
        self.disturbances = disturbances;
        self
    }

    /// The plant's model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The torque the motor drivers pass on for the command `tau` at wheel
    /// speeds `nu` (saturated; the speed-dependent limit of
    /// [`with_wheel_speed_limit`](Self::with_wheel_speed_limit) is evaluated
    /// at the start of the control period and held over it).
    pub fn applied_torque(&self, tau: &Vector2<f64>, nu: &Vector2<f64>) -> Vector2<f64> {
        let Some(l) = self.torque_limit else {
            return *tau;
        };
        let mut out = *tau;
        for i in 0..2 {
            let (lo, hi) = match self.wheel_speed_limit {
                Some(w) => {
                    let ratio = nu[i] / w;
                    ((-l * (1.0 + ratio)).max(-l), (l * (1.0 - ratio)).min(l))
                }
                None => (-l, l),
            };
            out[i] = tau[i].clamp(lo.min(hi), hi);
        }
        out
    }

    /// The torque the motors deliver at the start of a step in `state` with
    /// the saturated command `tau`: `tau` itself without motor lag.
    pub fn delivered_torque(&self, state: &PlantState, tau: &Vector2<f64>) -> Vector2<f64> {
        match self.motor_lag {
            Some(_) => state.motor,
            None => *tau,
        }
    }

    /// Advances `state` by `h` with `tau` (already saturated) held constant,
    /// on the nominal model: no motor lag, no disturbances.
    pub fn advance(&self, state: &RobotState, tau: &Vector2<f64>, h: f64) -> RobotState {
        let dt = h / self.substeps as f64;
        let mut x = *state;
        for _ in 0..self.substeps {
            x = rk4_step(&self.model, &x, tau, dt);
        }
        x
    }

    /// The plant's state for the robot state `robot` at `t = 0`: motors at
    /// zero torque, the slip factors of `t = 0`.
    pub fn initial_state(&self, robot: RobotState) -> PlantState {
        PlantState {
            robot,
            motor: Vector2::zeros(),
            wheel_factors: self.disturbances.wheel_factors(0.0),
        }
    }

    /// Advances `state` from `t` to `t + h` under the saturated command
    /// `tau` held constant, with every effect of the plant.
    pub fn step(&self, t: f64, state: &PlantState, tau: &Vector2<f64>, h: f64) -> PlantState {
        if self.motor_lag.is_none() && self.disturbances.is_empty() {
            return PlantState {
                robot: self.advance(&state.robot, tau, h),
                motor: *tau,
                wheel_factors: state.wheel_factors,
            };
        }
        let dt = h / self.substeps as f64;
        let mut x = *state;
        for i in 0..self.substeps {
            let end = t + (i + 1) as f64 * dt;
            let mut a = t + i as f64 * dt;
            while a < end {
                let b = self.disturbances.next_breakpoint(a, end);
                let k = self.disturbances.wheel_factors(0.5 * (a + b));
                if k != x.wheel_factors {
                    x.robot.nu =
                        effects::switch_constraint(&self.model, &x.robot, &x.wheel_factors, &k);
                    x.wheel_factors = k;
                }
                x = self.piece(&x, 0.5 * (a + b), b - a, tau);
                a = b;
            }
        }
        x
    }

    /// One RK4 step of length `dt` over a piece on which the pulses and slips
    /// do not change (`t_mid` inside it).
    fn piece(&self, x: &PlantState, t_mid: f64, dt: f64, command: &Vector2<f64>) -> PlantState {
        let motor_at = |s: f64| match self.motor_lag {
            Some(lag) => command + (x.motor - command) * (-s / lag).exp(),
            None => *command,
        };
        let k = x.wheel_factors;
        let rolling = k == Vector2::new(1.0, 1.0);
        let f = |s: &RobotState, tau: &Vector2<f64>| {
            let force = self.disturbances.generalized_force(t_mid, s.phi());
            if rolling {
                let tau_q = tau + self.model.null_space(s.phi()).transpose() * force;
                self.model.derivative(s, &tau_q)
            } else {
                effects::derivative(&self.model, s, tau, &force, &k)
            }
        };
        let tau_mid = motor_at(0.5 * dt);
        let robot = rk4(&x.robot, dt, |s, stage| {
            let tau = match stage {
                0 => motor_at(0.0),
                3 => motor_at(dt),
                _ => tau_mid,
            };
            f(s, &tau)
        });
        PlantState {
            robot,
            motor: motor_at(dt),
            wheel_factors: k,
        }
    }
}

type Derivative = (Vector5<f64>, Vector2<f64>);

/// Classical RK4 of `x' = f(x, stage)` (`stage` 0 to 3 tells the time: start,
/// middle twice, end).
fn rk4(x: &RobotState, dt: f64, f: impl Fn(&RobotState, usize) -> Derivative) -> RobotState {
    let shift = |s: &RobotState, k: &Derivative, a: f64| RobotState {
        q: s.q + k.0 * a,
        nu: s.nu + k.1 * a,
    };
    let k1 = f(x, 0);
    let k2 = f(&shift(x, &k1, 0.5 * dt), 1);
    let k3 = f(&shift(x, &k2, 0.5 * dt), 2);
    let k4 = f(&shift(x, &k3, dt), 3);
    RobotState {
        q: x.q + (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0) * (dt / 6.0),
        nu: x.nu + (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1) * (dt / 6.0),
    }
}

/// One classical Runge-Kutta step of the reduced model.
pub fn rk4_step(model: &RobotModel, x: &RobotState, tau: &Vector2<f64>, dt: f64) -> RobotState {
    rk4(x, dt, |s, _| model.derivative(s, tau))
}
