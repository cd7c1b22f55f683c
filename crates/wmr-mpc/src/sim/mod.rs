//! The closed loop: the controller drives the full dynamic model.
//!
//! Every period `h`: measure the robot's odometry (the [`Sensor`]: the
//! `base_link` pose and wheel speeds of the true state, with noise and
//! delay), hand it to the [`Tracker`](crate::control::Tracker) as a robot's loop would, pass its
//! command to the plant's drive (torques, saturated; or wheel-speed
//! set-points for the velocity drive, a twist converted with the plant's
//! geometry), integrate the reduced dynamics over `h` with the command held
//! (RK4 at `h / substeps`, with the motor lag and the disturbances of
//! [`effects`]), record the step. The plant and the controller hold
//! separate parameter sets. The controller never reads the true state; the
//! records and the tracking error use it. A run stops early, with
//! [`Outcome::NonFinite`], at the first step whose reference, tracking
//! error, commanded or applied torque, or integrated state is NaN or
//! infinite; the records end before that step.
//!
//! The plant ([`Plant`], [`effects`]) is in every build; the closed loop,
//! the sensor and the log need the feature `scenario` (default).

#[cfg(feature = "scenario")]
mod closed_loop;
pub mod effects;
#[cfg(feature = "scenario")]
pub mod log;
mod plant;
#[cfg(feature = "scenario")]
mod sensor;

#[cfg(feature = "scenario")]
pub use closed_loop::{
    ClosedLoop, Outcome, PlanBuilder, ScheduledPlan, Simulation, StepRecord, StepView,
};
pub use effects::{Disturbances, ForcePulse, Frame, Mismatch, SensorNoise, Wheel, WheelSlip};
pub use plant::{rk4_step, Drive, DriveInput, Plant, PlantState};
#[cfg(feature = "scenario")]
pub use sensor::Sensor;
