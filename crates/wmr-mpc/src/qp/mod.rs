//! Small dense QPs for the MPC: the problem class, the backend interface and
//! the backends.
//!
//! The problem class, the dual active-set solver and the KKT residual live
//! in the crate [`wmr_qp`] (it depends on `nalgebra` only) and are
//! re-exported here; the Clarabel backend ([`ClarabelQp`]) stays in this
//! crate because it depends on `clarabel`.

mod clarabel_backend;

pub use clarabel_backend::{ClarabelQp, ClarabelSettings};
pub use wmr_qp::{dual_active_set, kkt_residual, problem};
pub use wmr_qp::{
    DualActiveSet, DualActiveSetSettings, QpError, QpProblem, QpSolver, QpStatus, SoftPenalty,
    SolveInfo,
};
