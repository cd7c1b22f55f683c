//! `fl-pd`: input-output feedback linearization with a PD law plus
//! feedforward, the input-output linearizing controller of Coelho & Nunes,
//! "Path-following control of mobile robots in presence of uncertainties",
//! IEEE T-RO 21(2), 2005.
//!
//! The same linearization as the paper's controller
//! ([`FeedbackLinearization`]) leaves the output point `P_r` as two double
//! integrators `y'' = v`; instead of the MPC, each axis gets
//!
//! ```text
//! v = y*'' + k_d (y*' - y') + k_p (y* - y),     |v_i| <= a_max (clipped per axis)
//! ```
//!
//! so the error obeys `e'' + k_d e' + k_p e = 0` while the bound is inactive.
//! The point is the scenario's output point, tracked directly.
//!
//! **Tuning.** `k_p` and `k_d` come from `wmr-mpc tune` (the criterion and
//! scenarios every controller is tuned on: docs/tuning.md); `a_max` is the
//! MPC's bound and is not tuned.

use nalgebra::Vector2;

use super::{Command, Controller};
use crate::error::{positive, Result};
use crate::feedback::{FeedbackLinearization, OutputPoint};
use crate::model::{RobotModel, RobotState};
use crate::reference::Reference;

/// Settings of [`FlPd`].
///
/// Defaults: `k_p = 18.69 1/s^2`, `k_d = 6.38 1/s` (damping ratio 0.74,
/// natural frequency 4.3 rad/s), `a_max = 3 m/s^2` (the MPC's default
/// bound). The gains were found by `wmr-mpc tune --controller fl-pd
/// --budget 200` on the tuning scenarios [`crate::tuning::SCENARIOS`]
/// (docs/tuning.md).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct FlPdSettings {
    /// Position gain `k_p` (1/s^2). Default 18.69.
    pub kp: f64,
    /// Velocity gain `k_d` (1/s). Default 6.38.
    pub kd: f64,
    /// Bound on each component of the output acceleration `|v_i|` (m/s^2).
    /// Default 3.
    pub a_max: f64,
}

impl Default for FlPdSettings {
    fn default() -> Self {
        FlPdSettings {
            // wmr-mpc tune --controller fl-pd --budget 200
            //   --scenarios paper-circle,figure-eight,line-offset,lemniscate,rounded-square (best.toml)
            kp: 18.68760022283333,
            kd: 6.375217664953503,
            a_max: 3.0,
        }
    }
}

impl FlPdSettings {
    /// Checks every value; `prefix` is the settings path used in messages
    /// (e.g. `"controller.fl_pd"`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        positive(&format!("{prefix}.kp"), self.kp)?;
        positive(&format!("{prefix}.kd"), self.kd)?;
        positive(&format!("{prefix}.a_max"), self.a_max)
    }
}

/// Feedback linearization plus PD with feedforward (`fl-pd`).
#[derive(Clone, Copy, Debug)]
pub struct FlPd {
    law: FeedbackLinearization,
    settings: FlPdSettings,
}

impl FlPd {
    /// Builds the controller for the controller's robot `model`, output
    /// point `point` and `settings`.
    pub fn new(model: RobotModel, point: OutputPoint, settings: FlPdSettings) -> Result<Self> {
        settings.validate("controller.fl_pd")?;
        Ok(FlPd {
            law: FeedbackLinearization::new(model, point)?,
            settings,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &FlPdSettings {
        &self.settings
    }

    /// The linearizing law.
    pub fn law(&self) -> &FeedbackLinearization {
        &self.law
    }

    /// Commanded output acceleration for `state` at `t`.
    pub fn output_acceleration(
        &self,
        t: f64,
        state: &RobotState,
        reference: &dyn Reference,
    ) -> Vector2<f64> {
        let r = reference.sample(t);
        let s = &self.settings;
        let e = r.position - self.law.output(state);
        let e_dot = r.velocity - self.law.output_velocity(state);
        let v = r.acceleration + s.kd * e_dot + s.kp * e;
        v.map(|x| x.clamp(-s.a_max, s.a_max))
    }
}

impl Controller for FlPd {
    fn name(&self) -> &'static str {
        "fl-pd"
    }

    fn reset(&mut self) {}

    fn compute(&mut self, t: f64, state: &RobotState, reference: &dyn Reference) -> Command {
        let v = self.output_acceleration(t, state, reference);
        Command {
            tau: self.law.torque(state, &v),
            v,
            qp: None,
        }
    }
}
