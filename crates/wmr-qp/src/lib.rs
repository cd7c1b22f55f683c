#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! [`problem`] states the problem class, the sign conventions and the
//! types every backend reports with; [`dual_active_set`] the method of
//! [`DualActiveSet`] (least-distance form, dual active-set iteration,
//! warm start, the bounds path, the final check); [`kkt_residual`] and
//! [`certifies_infeasibility`] are the checks in the problem's own units
//! for callers that want to judge an answer themselves.

pub mod dual_active_set;
mod kkt;
pub mod problem;

pub use dual_active_set::{DualActiveSet, DualActiveSetSettings};
pub use kkt::{certifies_infeasibility, kkt_residual};
pub use problem::{QpError, QpProblem, QpSolver, QpStatus, SoftPenalty, SolveInfo};
