//! The controller interface every tracking controller of the bench
//! implements, and the robot-facing loop around it.
//!
//! [`Controller`] is the model-level interface: reset, compute wheel
//! torques for a state in the model's coordinates (centre of mass) and the
//! reference, report status and the plan. Its shape follows what navigation
//! stacks use. [`Tracker`] is what runs on a robot: it takes the odometry of
//! `base_link` ([`odometry`]), runs a controller on the reference it owns
//! (replaceable between calls) and returns wheel torques, wheel-speed
//! set-points or a body twist ([`drive`]). The simulator runs the same
//! `Tracker`.

pub mod drive;
pub mod fl_pd;
pub mod inner_loop;
pub mod kanayama;
pub mod kinematic;
#[cfg(feature = "clarabel")]
pub mod ltv_mpc;
#[cfg(feature = "nmpc")]
pub mod nmpc;
pub mod odometry;
pub mod pure_pursuit;
pub mod tracker;

pub use drive::{DriveCommand, OutputMode, Setpoints};
pub use fl_pd::{FlPd, FlPdSettings};
pub use inner_loop::InnerLoop;
pub use kanayama::{Kanayama, KanayamaSettings};
pub use kinematic::ReferencePose;
#[cfg(feature = "clarabel")]
pub use ltv_mpc::{LtvMpc, LtvMpcSettings, LtvSolver};
#[cfg(feature = "nmpc")]
pub use nmpc::{Nmpc, NmpcSettings};
pub use odometry::{Motion, Odometry, Pose2};
pub use pure_pursuit::{PurePursuit, PurePursuitSettings};
pub use tracker::{Tracker, TrackerStep};

use nalgebra::Vector2;

use crate::model::RobotState;
use crate::qp::QpStatus;
use crate::reference::Reference;

/// What the QP solves of one control step report (both axes together).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpReport {
    /// The worst status of the step's QPs (`Solved` when all solved).
    pub status: QpStatus,
    /// Iterations, summed over the step's QPs.
    pub iterations: u32,
    /// Active rows at the solutions, summed.
    pub active_rows: u32,
    /// Wall-clock time of the step's QP solves (microseconds).
    pub solve_us: f64,
}

/// The command of one control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Wheel torques `(tau_r, tau_l)` (N m).
    pub tau: Vector2<f64>,
    /// Commanded output acceleration `v` (m/s^2); NaN for controllers that
    /// have none.
    pub v: Vector2<f64>,
    /// QP statistics, for controllers that solve QPs.
    pub qp: Option<QpReport>,
}

/// A controller's plan over its horizon, as of its last
/// [`Controller::compute`]: borrowed from the controller's own buffers (no
/// allocation), valid until the next call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction<'a> {
    /// Time of the first sample: the `t` of the last `compute` (s).
    pub t0: f64,
    /// Time between samples (s).
    pub dt: f64,
    /// Predicted positions of the output point in the world frame at
    /// `t0 + j dt`, `j = 0 ..= N` (m); entry 0 is the output point of the
    /// state the controller acted on (the measurement, or its estimate).
    pub outputs: &'a [Vector2<f64>],
    /// The planned inputs `v_j` over `[t0 + j dt, t0 + (j + 1) dt)`,
    /// `j = 0 .. N` (output accelerations, world frame, m/s^2); entry 0 is
    /// the commanded `v`.
    pub inputs: &'a [Vector2<f64>],
}

/// A tracking controller.
pub trait Controller: Send {
    /// Short name as used on the command line (`fl-mpc`, ...).
    fn name(&self) -> &'static str;

    /// Forgets all internal state (warm starts, integrators).
    fn reset(&mut self);

    /// Wheel torques for the measured `state` at time `t` (s), tracking
    /// `reference` with the output point.
    fn compute(&mut self, t: f64, state: &RobotState, reference: &dyn Reference) -> Command;

    /// The plan of the last [`compute`](Self::compute) over the horizon, for
    /// controllers that predict one (`None` before the first call and for
    /// controllers without a horizon).
    fn prediction(&self) -> Option<Prediction<'_>> {
        None
    }
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn name(&self) -> &'static str {
        (**self).name()
    }

    fn reset(&mut self) {
        (**self).reset()
    }

    fn compute(&mut self, t: f64, state: &RobotState, reference: &dyn Reference) -> Command {
        (**self).compute(t, state, reference)
    }

    fn prediction(&self) -> Option<Prediction<'_>> {
        (**self).prediction()
    }
}
