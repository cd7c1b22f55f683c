//! Small dense QPs for the MPC: the problem class, the backend interface and
//! the backends.
//!
//! This module depends on nothing else in the crate (only on `nalgebra` and
//! the backends' crates), so that it could become a crate of its own.
//! See [`problem`] for the problem class and the sign conventions.

mod clarabel_backend;
mod dual_active_set;
pub mod problem;

pub use clarabel_backend::{ClarabelQp, ClarabelSettings};
pub use dual_active_set::{DualActiveSet, DualActiveSetSettings};
pub use problem::{QpError, QpProblem, QpSolver, QpStatus, SoftPenalty, SolveInfo};

/// Largest violation of the KKT conditions of `problem` at `(u, y, s)` for
/// the linear cost `f` and bounds `lo`, `hi`: stationarity, primal
/// feasibility (with slacks), sign and complementarity of the multipliers,
/// and the slack conditions of soft rows. Entries are scaled by
/// `1 + |data|` so the value is a relative residual.
pub fn kkt_residual(
    problem: &QpProblem,
    f: &[f64],
    lo: &[f64],
    hi: &[f64],
    u: &[f64],
    y: &[f64],
    s: &[f64],
) -> f64 {
    let n = problem.num_variables();
    let m = problem.num_rows();
    let mut worst: f64 = 0.0;
    // Stationarity H u + f + G' y = 0.
    for i in 0..n {
        let mut r = f[i];
        let mut scale = 1.0 + f[i].abs();
        for j in 0..n {
            r += problem.h[(i, j)] * u[j];
            scale += (problem.h[(i, j)] * u[j]).abs();
        }
        for k in 0..m {
            r += problem.g[(k, i)] * y[k];
            scale += (problem.g[(k, i)] * y[k]).abs();
        }
        worst = worst.max(r.abs() / scale);
    }
    for k in 0..m {
        let gu: f64 = (0..n).map(|j| problem.g[(k, j)] * u[j]).sum();
        let scale = 1.0 + gu.abs();
        let slack = s[k];
        // Primal feasibility.
        worst = worst.max((lo[k] - slack - gu).max(0.0) / (scale + lo[k].abs().min(1e300)));
        worst = worst.max((gu - hi[k] - slack).max(0.0) / (scale + hi[k].abs().min(1e300)));
        // Complementarity: y < 0 only at the lower bound, y > 0 only at the upper.
        let violation = if y[k] < 0.0 {
            if lo[k].is_finite() {
                (gu - (lo[k] - slack)).abs() * -y[k]
            } else {
                -y[k]
            }
        } else if y[k] > 0.0 {
            if hi[k].is_finite() {
                (hi[k] + slack - gu).abs() * y[k]
            } else {
                y[k]
            }
        } else {
            0.0
        };
        worst = worst.max(violation / (1.0 + scale));
        match problem.soft[k] {
            None => worst = worst.max(slack.abs()),
            Some(p) => {
                // s >= 0; |y| <= rho1 + rho2 s, with equality when s > 0.
                worst = worst.max((-slack).max(0.0));
                let cap = p.linear + p.quadratic * slack;
                worst = worst.max((y[k].abs() - cap).max(0.0) / (1.0 + cap));
                if slack > 0.0 {
                    worst = worst.max(slack * (cap - y[k].abs()).abs() / (1.0 + cap));
                }
            }
        }
    }
    worst
}
