//! The control loop of a real robot: odometry in, a drive command out.
//!
//! A [`Tracker`] owns a controller, the controller's robot model, the
//! reference it follows and the output mode. Each period the robot's loop
//! calls [`Tracker::compute`] with the measured time and the odometry of
//! `base_link`; the tracker converts the odometry to the model's
//! centre-of-mass coordinates ([`super::odometry`]), runs the controller and
//! returns the command in the drive's terms ([`super::drive`]). Nothing is
//! allocated per call. A new plan from a planner replaces the reference
//! between two calls ([`Tracker::set_reference`]); the controller keeps its
//! warm start and the next command follows the new plan from the measured
//! state.
//!
//! ```
//! use std::sync::Arc;
//! use wmr_mpc::control::{DriveCommand, Motion, Odometry, OutputMode, Pose2, Tracker};
//! use wmr_mpc::model::{RobotModel, RobotParams};
//! use wmr_mpc::mpc::{FlMpc, MpcSettings};
//! use wmr_mpc::feedback::OutputPoint;
//! use wmr_mpc::reference::Circle;
//!
//! let model = RobotModel::new(RobotParams::default()).unwrap();
//! let settings = MpcSettings::default();
//! let controller = FlMpc::new(model, OutputPoint::default(), settings).unwrap();
//! let circle = Circle { center: nalgebra::Vector2::zeros(), radius: 2.0, rate: 1.0, phase: 0.0 };
//! let mut tracker = Tracker::new(
//!     Box::new(controller), model, Arc::new(circle), OutputMode::Twist, settings.dt,
//! ).unwrap();
//! let odometry = Odometry {
//!     pose: Pose2 { x: 2.2, y: 0.0, yaw: std::f64::consts::FRAC_PI_2 },
//!     motion: Motion::WheelSpeeds { right: 0.0, left: 0.0 },
//! };
//! let DriveCommand::Twist { v, w } = tracker.compute(0.0, &odometry).unwrap() else {
//!     unreachable!("the output mode is twist")
//! };
//! assert!(v.is_finite() && w.is_finite());
//! ```

use std::sync::Arc;

use nalgebra::Vector2;

use super::drive::{DriveCommand, OutputMode, Setpoints};
use super::odometry::Odometry;
use super::{Controller, Prediction, QpReport};
use crate::error::{positive, Error, Result};
use crate::model::{RobotModel, RobotState};
use crate::reference::Reference;

/// Everything about the last [`Tracker::compute`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerStep {
    /// Time of the call (s).
    pub t: f64,
    /// The odometry as the controller's model state (centre of mass).
    pub state: RobotState,
    /// The command in every form.
    pub setpoints: Setpoints,
    /// The commanded output acceleration `v` (m/s^2; NaN for controllers
    /// that have none).
    pub v: Vector2<f64>,
    /// The QP report, for controllers that solve QPs.
    pub qp: Option<QpReport>,
}

/// A controller on a robot: odometry in, drive command out (module docs).
pub struct Tracker {
    controller: Box<dyn Controller>,
    model: RobotModel,
    reference: Arc<dyn Reference>,
    output: OutputMode,
    dt: f64,
    last: Option<TrackerStep>,
}

impl Tracker {
    /// A tracker running `controller`, whose robot model is `model`, on
    /// `reference`, sending commands of `output` every `dt` seconds (the
    /// period the set-points of the velocity modes are integrated over).
    pub fn new(
        controller: Box<dyn Controller>,
        model: RobotModel,
        reference: Arc<dyn Reference>,
        output: OutputMode,
        dt: f64,
    ) -> Result<Self> {
        positive("controller.mpc.dt", dt)?;
        Ok(Tracker {
            controller,
            model,
            reference,
            output,
            dt,
            last: None,
        })
    }

    /// The command for the odometry measured at time `t` (s). An odometry
    /// with a NaN or infinite value is refused; so is a command that would
    /// not be finite (the controller diverged): the robot's loop then keeps
    /// its safe state.
    pub fn compute(&mut self, t: f64, odometry: &Odometry) -> Result<DriveCommand> {
        if !(t.is_finite() && odometry.is_finite()) {
            return Err(Error::invalid(
                "odometry",
                format!("{odometry:?} at t = {t}"),
                "must be finite",
            ));
        }
        let state = odometry.to_state(self.model.params());
        let command = self.controller.compute(t, &state, self.reference.as_ref());
        let setpoints = Setpoints::new(&self.model, &state, &command.tau, self.dt);
        self.last = Some(TrackerStep {
            t,
            state,
            setpoints,
            v: command.v,
            qp: command.qp,
        });
        let out = setpoints.command(self.output);
        if out.values().iter().all(|x| x.is_finite()) {
            Ok(out)
        } else {
            Err(Error::NonFiniteCommand {
                controller: self.controller.name(),
                t,
            })
        }
    }

    /// The last step, with the command in every form and the QP report.
    pub fn last_step(&self) -> Option<&TrackerStep> {
        self.last.as_ref()
    }

    /// The controller's plan over its horizon after the last step.
    pub fn prediction(&self) -> Option<Prediction<'_>> {
        self.controller.prediction()
    }

    /// Replaces the reference (a new plan); takes effect at the next
    /// [`compute`](Self::compute).
    pub fn set_reference(&mut self, reference: Arc<dyn Reference>) {
        self.reference = reference;
    }

    /// The reference being followed.
    pub fn reference(&self) -> &Arc<dyn Reference> {
        &self.reference
    }

    /// Forgets the controller's internal state and the last step.
    pub fn reset(&mut self) {
        self.controller.reset();
        self.last = None;
    }

    /// The controller.
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// Gives the controller back.
    pub fn into_controller(self) -> Box<dyn Controller> {
        self.controller
    }

    /// The controller's robot model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The output mode.
    pub fn output(&self) -> OutputMode {
        self.output
    }

    /// The control period `h` (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
}
