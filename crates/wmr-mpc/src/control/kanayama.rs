//! `kanayama`: the kinematic tracking law of Kanayama, Kimura, Miyazaki &
//! Noguchi, "A stable tracking control method for an autonomous mobile
//! robot", ICRA 1990, on the torque-level [`InnerLoop`].
//!
//! With the reference pose `(x*, y*, phi*)` and speeds `(v_r, omega_r)` of
//! the axle midpoint (the reference robot of [`super::kinematic`], whose
//! output point lies on the scenario's reference) and the error in the robot
//! frame
//!
//! ```text
//! [e_x]   [ cos phi  sin phi  0] [x* - x  ]
//! [e_y] = [-sin phi  cos phi  0] [y* - y  ]
//! [e_t]   [ 0        0        1] [phi* - phi]   (e_t wrapped to (-pi, pi])
//! ```
//!
//! the law is
//!
//! ```text
//! v     = v_r cos e_t + k_x e_x
//! omega = omega_r + v_r (k_y e_y + k_t sin e_t)
//! ```
//!
//! Kanayama et al. prove the reference asymptotically stable for
//! `k_x, k_y, k_t > 0` and `v_r > 0` with the Lyapunov function
//! `V = (e_x^2 + e_y^2) / 2 + (1 - cos e_t) / k_y`. The body-speed command
//! goes to the [`InnerLoop`] (finite-difference feedforward).
//!
//! **Which point.** The law acts on the axle midpoint `P_0`, the unicycle
//! point; its reference is the pose that puts the output point on `y*`
//! ([`ReferencePose`], default `feasible`), so the output point converges too.
//!
//! **Tuning.** The three gains and the wheel-speed gain come from
//! `wmr-mpc tune` (docs/tuning.md: the same criterion, scenarios and budget
//! for every controller).

use nalgebra::Vector2;

use super::inner_loop::InnerLoop;
use super::kinematic::{axle_pose, robot_frame_error, ReferencePose, ReferenceRobot};
use super::{Command, Controller};
use crate::error::{positive, Result};
use crate::feedback::{FeedbackLinearization, OutputPoint};
use crate::model::{RobotModel, RobotState};
use crate::reference::Reference;

/// Settings of [`Kanayama`].
///
/// Defaults: `k_x = 5.61 1/s`, `k_y = 9.12 1/m^2`, `k_t = 6.17 1/m`,
/// reference pose `feasible`, wheel-speed gain `5.31 1/s`. The gains were
/// found by `wmr-mpc tune --controller kanayama --budget 200` on the
/// tuning scenarios [`crate::tuning::SCENARIOS`] (docs/tuning.md).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct KanayamaSettings {
    /// Gain on the along-track error `k_x` (1/s). Default 5.61.
    pub k_x: f64,
    /// Gain on the cross-track error `k_y` (1/m^2). Default 9.12.
    pub k_y: f64,
    /// Gain on the heading error `k_t` (1/m). Default 6.17.
    pub k_theta: f64,
    /// How the pose reference is built from the output point's reference.
    /// Default `feasible`.
    pub reference_pose: ReferencePose,
    /// Gain `k_w` of the wheel-speed inner loop (1/s). Default 5.31.
    pub wheel_gain: f64,
}

impl Default for KanayamaSettings {
    fn default() -> Self {
        KanayamaSettings {
            // wmr-mpc tune --controller kanayama --budget 200
            //   --scenarios paper-circle,figure-eight,line-offset,lemniscate,rounded-square (best.toml)
            k_x: 5.607810967679802,
            k_y: 9.121184210579257,
            k_theta: 6.174700334052963,
            reference_pose: ReferencePose::Feasible,
            wheel_gain: 5.30597291541318,
        }
    }
}

impl KanayamaSettings {
    /// Checks every value; `prefix` is the settings path used in messages
    /// (e.g. `"controller.kanayama"`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        positive(&format!("{prefix}.k_x"), self.k_x)?;
        positive(&format!("{prefix}.k_y"), self.k_y)?;
        positive(&format!("{prefix}.k_theta"), self.k_theta)?;
        positive(&format!("{prefix}.wheel_gain"), self.wheel_gain)
    }
}

/// Kanayama's kinematic tracking law on a computed-torque wheel loop (`kanayama`).
#[derive(Clone, Copy, Debug)]
pub struct Kanayama {
    settings: KanayamaSettings,
    reference_robot: ReferenceRobot,
    inner: InnerLoop,
}

impl Kanayama {
    /// Builds the controller for the controller's robot `model`, output
    /// point `point` and `settings`.
    pub fn new(model: RobotModel, point: OutputPoint, settings: KanayamaSettings) -> Result<Self> {
        settings.validate("controller.kanayama")?;
        FeedbackLinearization::new(model, point)?;
        Ok(Kanayama {
            settings,
            reference_robot: ReferenceRobot::new(&model, point, settings.reference_pose),
            inner: InnerLoop::new(model, settings.wheel_gain, "controller.kanayama.wheel_gain")?,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &KanayamaSettings {
        &self.settings
    }

    /// Body-speed command `(v, omega)` for `state` at `t` (advances the
    /// reference robot to `t`).
    pub fn body_command(
        &mut self,
        t: f64,
        state: &RobotState,
        reference: &dyn Reference,
    ) -> Vector2<f64> {
        let r = self.reference_robot.advance_to(t, reference);
        let pose = axle_pose(self.inner.model(), state);
        let [e_x, e_y, e_t] = robot_frame_error(&pose, &r.pose);
        let s = &self.settings;
        Vector2::new(
            r.v * e_t.cos() + s.k_x * e_x,
            r.omega + r.v * (s.k_y * e_y + s.k_theta * e_t.sin()),
        )
    }
}

impl Controller for Kanayama {
    fn name(&self) -> &'static str {
        "kanayama"
    }

    fn reset(&mut self) {
        self.reference_robot.reset();
        self.inner.reset();
    }

    fn compute(&mut self, t: f64, state: &RobotState, reference: &dyn Reference) -> Command {
        let u = self.body_command(t, state, reference);
        self.inner.command(t, state, &u, None, None)
    }
}
