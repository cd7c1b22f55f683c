//! An optional state and disturbance observer for `fl-mpc`
//! (`[controller.mpc.observer]`; off by default, so the paper's controller
//! stays the paper's).
//!
//! The linearizing law cancels the dynamics of the controller's model; on a
//! robot whose mass or inertia differ, what is left is a disturbance. The
//! observer models it as an unknown wheel acceleration `d` (constant between
//! updates) added to the model's: `nu' = (S'MS)^-1 (tau - S'(M S' nu + V)) + d`,
//! estimates it from the measured wheel speeds, and the controller adds the
//! torque `-S'MS d^` to cancel it. It also filters the noisy wheel speeds
//! (which give the output velocity `y' = Phi nu`) and, if the measurements
//! arrive `delay` periods late, predicts the state forward over the delay
//! with the model and the torques it commanded meanwhile.
//!
//! Per step, with the measurement `z` of the state `delay` periods ago:
//!
//! 1. prior: the last estimate propagated over one period with the torque
//!    commanded then and the disturbance estimate (RK4);
//! 2. correction, with the innovation `e = nu_z - nu^-`:
//!    `nu^ = nu^- + L_1 e`, `d^ += (L_2 / h) e`; the pose is taken from `z`;
//! 3. prediction over the `delay` periods with the torques commanded since.
//!
//! The gains place both poles of the error dynamics of each wheel at
//! `p = exp(-bandwidth h)`: `L_1 = 1 - p^2`, `L_2 = (1 - p)^2` (with
//! `disturbance = false`, `L_2 = 0`: a wheel-speed filter with its pole at
//! `p^2`). A constant
//! disturbance is estimated without steady-state error, so on a circle (where
//! the wheel speeds and torques are constant once settled) the mismatch is
//! cancelled.

use nalgebra::Vector2;

use crate::error::{positive, Error, Result};
use crate::model::{RobotModel, RobotState};
use crate::sim::rk4_step;

/// RK4 steps per control period of the observer's predictions.
const SUBSTEPS: usize = 4;

/// Settings of the observer. Defaults: bandwidth 10 rad/s, no delay,
/// disturbance estimated.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ObserverSettings {
    /// Bandwidth of the wheel-speed and disturbance estimate (rad/s): both
    /// poles at `exp(-bandwidth h)`. Default 10.
    pub bandwidth: f64,
    /// Measurement delay to compensate (control periods, at most 100). Default 0.
    pub delay: usize,
    /// Estimate and cancel the disturbance (else only filter the wheel
    /// speeds and predict over the delay). Default true.
    pub disturbance: bool,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        ObserverSettings {
            bandwidth: 10.0,
            delay: 0,
            disturbance: true,
        }
    }
}

impl ObserverSettings {
    /// Checks the values; `prefix` is the settings path used in messages.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        positive(&format!("{prefix}.bandwidth"), self.bandwidth)?;
        if self.delay > 100 {
            return Err(Error::invalid(
                format!("{prefix}.delay"),
                self.delay,
                "must be at most 100",
            ));
        }
        Ok(())
    }
}

/// The observer's state (buffers allocated once).
#[derive(Clone, Debug)]
pub struct Observer {
    model: RobotModel,
    h: f64,
    l1: f64,
    l2: f64,
    delay: usize,
    /// Estimate at the time of the last measurement.
    estimate: RobotState,
    /// Disturbance estimate (wheel accelerations, rad/s^2).
    disturbance: Vector2<f64>,
    /// The last `delay + 1` commanded torques, oldest at `head`.
    torques: Vec<Vector2<f64>>,
    head: usize,
    started: bool,
}

impl Observer {
    /// An observer on the controller's `model` for the control period `h`.
    pub fn new(model: RobotModel, settings: &ObserverSettings, h: f64) -> Self {
        let p = (-settings.bandwidth * h).exp();
        Observer {
            model,
            h,
            l1: 1.0 - p * p,
            l2: if settings.disturbance {
                (1.0 - p) * (1.0 - p)
            } else {
                0.0
            },
            delay: settings.delay,
            estimate: RobotState::at_rest(0.0, 0.0, 0.0),
            disturbance: Vector2::zeros(),
            torques: vec![Vector2::zeros(); settings.delay + 1],
            head: 0,
            started: false,
        }
    }

    /// Forgets everything (the robot is taken to have been at rest, with zero
    /// torque, before the next measurement).
    pub fn reset(&mut self) {
        self.torques.fill(Vector2::zeros());
        self.head = 0;
        self.disturbance = Vector2::zeros();
        self.started = false;
    }

    /// The measurement delay it compensates (control periods).
    pub fn delay(&self) -> usize {
        self.delay
    }

    /// The disturbance estimate `d^` (wheel accelerations, rad/s^2).
    pub fn disturbance(&self) -> Vector2<f64> {
        self.disturbance
    }

    /// The torque that cancels the estimated disturbance: `-S'MS d^`.
    pub fn compensation(&self) -> Vector2<f64> {
        -(self.model.reduced_mass() * self.disturbance)
    }

    fn propagate(&self, x: &RobotState, tau: &Vector2<f64>) -> RobotState {
        let total = tau - self.compensation();
        let dt = self.h / SUBSTEPS as f64;
        let mut s = *x;
        for _ in 0..SUBSTEPS {
            s = rk4_step(&self.model, &s, &total, dt);
        }
        s
    }

    /// The estimate of the current state from `measured`, the state of
    /// `delay` periods ago (module docs). Call once per control step, then
    /// [`commanded`](Self::commanded) with the torque applied.
    pub fn update(&mut self, measured: &RobotState) -> RobotState {
        if self.started {
            let prior = self.propagate(&self.estimate, &self.torques[self.head]);
            let innovation = measured.nu - prior.nu;
            self.estimate = RobotState {
                q: measured.q,
                nu: prior.nu + innovation * self.l1,
            };
            self.disturbance += innovation * (self.l2 / self.h);
        } else {
            self.estimate = *measured;
            self.started = true;
        }
        let n = self.torques.len();
        let mut x = self.estimate;
        for i in 1..n {
            x = self.propagate(&x, &self.torques[(self.head + i) % n]);
        }
        x
    }

    /// Records the torque commanded at this step (after the compensation).
    pub fn commanded(&mut self, tau: &Vector2<f64>) {
        let n = self.torques.len();
        self.torques[self.head] = *tau;
        self.head = (self.head + 1) % n;
    }
}
