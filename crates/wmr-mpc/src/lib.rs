//! # wmr-mpc
//!
//! Trajectory-tracking model predictive control of differential-drive
//! wheeled mobile robots, after "Model Predictive Tracking Control of Wheeled
//! Mobile Robots" (with the paper's printed errors corrected):
//!
//! 1. [`model`]: the Lagrange dynamic model with three nonholonomic
//!    constraints, `M(q) q'' + V(q, q') = E tau - A(q)' lambda`, reduced to the
//!    wheel speeds `nu`: `S'MS nu' + S'(M S' nu + V) = tau`.
//! 2. [`feedback`]: input-output feedback linearization at an output point
//!    `P_r` on the body: `y = h(q)`, `y' = Phi(q) nu`, and the torque law
//!    `tau = S'MS Phi^-1 (v - Phi' nu) + S'(M S' nu + V)` giving `y'' = v`.
//! 3. [`discrete`]: exact zero-order-hold discretization of the two double
//!    integrators.
//! 4. [`mpc`]: a linear MPC per axis, with input and (soft) output bounds,
//!    tracking a time-varying reference known over the horizon.
//! 5. [`sim`]: the closed loop in which the controller drives the full
//!    dynamic model (RK4), with [`metrics`] of the run.
//!
//! Units are SI, angles radians, frames as in ROS REP 103 (x forward, y left).
//!
//! ```
//! use wmr_mpc::{metrics::Metrics, scenario::Scenario};
//!
//! let mut scenario = Scenario::default(); // the paper's circle
//! scenario.duration = 2.0;
//! let sim = scenario.simulate().unwrap();
//! let metrics = Metrics::of(&sim);
//! assert!(metrics.completed);
//! ```
//!
//! ## On a robot
//!
//! [`control::Tracker`] is the controller a robot's loop calls: odometry of
//! `base_link` in ([`control::Odometry`]: the axle pose and the wheel speeds
//! or the body twist), a wheel-torque, wheel-speed or twist command out
//! ([`control::OutputMode`]), at the measured time; its reference can be a
//! planner's path ([`reference::Path`]) and be replaced between two calls
//! ([`control::Tracker::set_reference`]). The example
//! `examples/external_loop.rs`, run here as a test, is such a loop around
//! the library's plant standing in for the robot: a path from a CSV file, a
//! period that jitters by up to 30 %, and the check that the tracking error
//! stays under 1 cm over the last 5 s.
//!

#![cfg_attr(feature = "scenario", doc = concat!("```\n", include_str!("../examples/external_loop.rs"), "```"))]

pub mod control;
pub mod discrete;
pub mod error;
pub mod feedback;
#[cfg(feature = "serde")]
mod fixed_array;
#[cfg(feature = "scenario")]
pub mod metrics;
pub mod model;
pub mod mpc;
pub mod qp;
pub mod reference;
#[cfg(feature = "scenario")]
pub mod scenario;
pub mod sim;
#[cfg(feature = "scenario")]
pub mod sweep;
#[cfg(feature = "scenario")]
pub mod tuning;
#[cfg(feature = "scenario")]
pub mod uncertainty;

pub use error::{Error, Result};
