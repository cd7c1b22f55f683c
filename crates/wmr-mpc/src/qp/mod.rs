//! Small dense QPs for the MPC: the problem class, the backend interface and
//! the backends.
//!
//! The problem class, the dual active-set solver and the KKT residual live
//! in the crate [`wmr_qp`] (it depends on `nalgebra` only) and are
//! re-exported here; the Clarabel backend ([`ClarabelQp`]) stays in this
//! crate because it depends on `clarabel` (feature `clarabel`, default).

#[cfg(feature = "clarabel")]
mod clarabel_backend;

#[cfg(feature = "clarabel")]
pub use clarabel_backend::{ClarabelQp, ClarabelSettings};
pub use wmr_qp::{dual_active_set, kkt_residual, problem};
pub use wmr_qp::{
    DualActiveSet, DualActiveSetSettings, QpError, QpProblem, QpSolver, QpStatus, SoftPenalty,
    SolveInfo,
};

/// The Clarabel backend for `problem` at its default settings, the
/// `solver = "clarabel"` of the MPC settings; an error naming the setting
/// in a build without the feature `clarabel`.
pub(crate) fn clarabel_solver(problem: &QpProblem) -> crate::Result<Box<dyn QpSolver>> {
    #[cfg(feature = "clarabel")]
    {
        Ok(Box::new(ClarabelQp::new(
            problem,
            ClarabelSettings::default(),
        )?))
    }
    #[cfg(not(feature = "clarabel"))]
    {
        let _ = problem;
        Err(crate::Error::invalid(
            "controller.mpc.solver",
            "\"clarabel\"",
            "needs the feature `clarabel` of wmr-mpc (this build has none)",
        ))
    }
}
