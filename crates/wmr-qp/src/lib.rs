//! Small dense convex QPs for model predictive control: the problem class,
//! the backend interface ([`QpSolver`]) and a warm-started dual active-set
//! solver ([`DualActiveSet`]).
//!
//! The crate depends on `nalgebra` only. See [`problem`] for the problem
//! class and the sign conventions, [`dual_active_set`] for the method.

pub mod dual_active_set;
mod kkt;
pub mod problem;

pub use dual_active_set::{DualActiveSet, DualActiveSetSettings};
pub use kkt::{certifies_infeasibility, kkt_residual};
pub use problem::{QpError, QpProblem, QpSolver, QpStatus, SoftPenalty, SolveInfo};
