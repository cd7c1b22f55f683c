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

pub mod control;
pub mod discrete;
pub mod error;
pub mod feedback;
mod fixed_array;
pub mod metrics;
pub mod model;
pub mod mpc;
pub mod qp;
pub mod reference;
pub mod scenario;
pub mod sim;
pub mod sweep;
pub mod tuning;
pub mod uncertainty;

pub use error::{Error, Result};
