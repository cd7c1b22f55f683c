//! The problem class every QP backend solves, and the types they report with.
//!
//! A dense, strictly convex quadratic programme with general two-sided rows
//!
//! ```text
//! minimize    1/2 u' H u + f' u  +  sum_{i soft} (rho1_i s_i + 1/2 rho2_i s_i^2)
//! subject to  lo_i       <= G_i u <= hi_i          for hard rows i
//!             lo_i - s_i <= G_i u <= hi_i + s_i,   s_i >= 0   for soft rows i
//! ```
//!
//! `H` (n x n, symmetric positive definite) and `G` (m x n) are given once at
//! set-up; every solve takes a new linear cost `f` and new bounds `lo`, `hi`
//! (entries may be `-inf` / `+inf`). A soft row carries one slack `s_i` for
//! both of its sides. With `rho1_i` larger than the row's multiplier in the
//! hard problem the penalty is exact: whenever the hard problem is feasible
//! the soft problem has the same solution and all slacks are zero.
//!
//! Multipliers follow one sign convention in every backend: `y` (length m)
//! satisfies the stationarity condition `H u + f + G' y = 0`, with `y_i < 0`
//! when row `i` is at its lower bound and `y_i > 0` at its upper bound.

use nalgebra::DMatrix;

/// Exact-penalty weights of a soft row: the cost `linear * s + 1/2 quadratic * s^2`
/// of its slack `s >= 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftPenalty {
    /// Weight of the slack itself (the exact L1 part). Must be positive.
    pub linear: f64,
    /// Weight of the squared slack (keeps the problem strictly convex). Must be
    /// non-negative.
    pub quadratic: f64,
}

/// The fixed part of a QP: Hessian, constraint rows, which rows are soft.
#[derive(Clone, Debug)]
pub struct QpProblem {
    /// Hessian `H` (n x n), symmetric positive definite.
    pub h: DMatrix<f64>,
    /// Constraint matrix `G` (m x n); m may be zero.
    pub g: DMatrix<f64>,
    /// One entry per row of `G`: `None` for a hard row, the penalty for a soft one.
    pub soft: Vec<Option<SoftPenalty>>,
}

impl QpProblem {
    /// Number of decision variables `n`.
    pub fn num_variables(&self) -> usize {
        self.h.nrows()
    }

    /// Number of constraint rows `m`.
    pub fn num_rows(&self) -> usize {
        self.g.nrows()
    }

    /// Whether row `i` is active at `(u, s)` for the bounds `lo`, `hi`: its
    /// slack exceeds `tol`, or `G_i u` lies within `tol` (relative,
    /// `tol (1 + |b|)`) of a finite bound `b` moved by the slack. The count of
    /// these is [`SolveInfo::active_rows`] of the backends.
    pub fn row_is_active(
        &self,
        i: usize,
        u: &[f64],
        s: &[f64],
        lo: &[f64],
        hi: &[f64],
        tol: f64,
    ) -> bool {
        let gu: f64 = (0..self.g.ncols()).map(|c| self.g[(i, c)] * u[c]).sum();
        let near = |b: f64| b.is_finite() && (gu - b).abs() <= tol * (1.0 + b.abs());
        s[i] > tol || near(lo[i] - s[i]) || near(hi[i] + s[i])
    }

    /// The number of rows active at `(u, s)` ([`Self::row_is_active`]).
    pub fn active_rows(&self, u: &[f64], s: &[f64], lo: &[f64], hi: &[f64], tol: f64) -> u32 {
        let count = (0..self.num_rows())
            .filter(|&i| self.row_is_active(i, u, s, lo, hi, tol))
            .count();
        count as u32
    }

    /// Checks shapes, finiteness, symmetry and the penalty weights.
    pub fn check(&self) -> Result<(), QpError> {
        let n = self.h.nrows();
        if n == 0 || self.h.ncols() != n {
            return Err(QpError::Shape {
                what: "H must be square and non-empty",
            });
        }
        if self.g.nrows() > 0 && self.g.ncols() != n {
            return Err(QpError::Shape {
                what: "G must have as many columns as H",
            });
        }
        if self.soft.len() != self.g.nrows() {
            return Err(QpError::Shape {
                what: "soft must have one entry per row of G",
            });
        }
        if self.h.iter().chain(self.g.iter()).any(|x| !x.is_finite()) {
            return Err(QpError::NotFinite);
        }
        let scale = self.h.amax().max(1.0);
        for i in 0..n {
            for j in 0..i {
                if (self.h[(i, j)] - self.h[(j, i)]).abs() > 1e-12 * scale {
                    return Err(QpError::NotSymmetric);
                }
            }
        }
        for p in self.soft.iter().flatten() {
            let linear_ok = p.linear > 0.0 && p.linear.is_finite();
            let quadratic_ok = p.quadratic >= 0.0 && p.quadratic.is_finite();
            if !(linear_ok && quadratic_ok) {
                return Err(QpError::BadPenalty);
            }
        }
        Ok(())
    }
}

/// Misuse of a QP backend (bad set-up data). Outcomes of a solve are [`QpStatus`].
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum QpError {
    /// Matrix or vector sizes do not agree.
    Shape {
        /// Which sizes disagree.
        what: &'static str,
    },
    /// `H` or `G` holds a NaN or infinite entry.
    NotFinite,
    /// `H` is not symmetric.
    NotSymmetric,
    /// `H` is not positive definite (its Cholesky factorization failed).
    NotPositiveDefinite,
    /// A soft-row penalty is not positive and finite.
    BadPenalty,
}

impl std::fmt::Display for QpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            QpError::Shape { what } => write!(f, "QP shape mismatch: {what}"),
            QpError::NotFinite => write!(f, "QP data holds a NaN or infinite entry"),
            QpError::NotSymmetric => write!(f, "QP Hessian is not symmetric"),
            QpError::NotPositiveDefinite => write!(f, "QP Hessian is not positive definite"),
            QpError::BadPenalty => write!(f, "soft-row penalty must be positive and finite"),
        }
    }
}

impl std::error::Error for QpError {}

/// Outcome of one solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum QpStatus {
    /// Solved to the backend's tolerance.
    Solved,
    /// The iteration cap was reached; the solution holds the backend's
    /// documented fallback (see the backend).
    MaxIterations,
    /// The hard rows admit no point (e.g. `lo > hi` on a hard row).
    Infeasible,
    /// The backend failed numerically; the solution holds its fallback.
    NumericalError,
    /// The per-step data (cost or bounds) held a NaN.
    InvalidData,
}

impl QpStatus {
    /// Short lower-case name used in logs and summaries.
    pub fn as_str(self) -> &'static str {
        match self {
            QpStatus::Solved => "solved",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::Infeasible => "infeasible",
            QpStatus::NumericalError => "numerical_error",
            QpStatus::InvalidData => "invalid_data",
        }
    }

    /// Whether the solution can be used as the optimum.
    pub fn is_solved(self) -> bool {
        self == QpStatus::Solved
    }
}

/// What one solve reports besides the solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveInfo {
    /// Outcome.
    pub status: QpStatus,
    /// Iterations used (active-set changes, or interior-point iterations).
    pub iterations: u32,
    /// Rows of `G` at one of their bounds (or with a positive slack) at the solution.
    pub active_rows: u32,
}

/// A QP backend: set up once with a [`QpProblem`], then solved every control
/// step with a new linear cost and new bounds.
///
/// Implementations keep the previous solution (and, if they can, the previous
/// active set) as the warm start of the next solve.
pub trait QpSolver: Send {
    /// Short name of the backend ("dual-active-set", "clarabel", ...).
    fn name(&self) -> &'static str;

    /// Solves with linear cost `f` (length n) and bounds `lo`, `hi` (length m).
    /// Slices of the wrong length give [`QpStatus::InvalidData`].
    fn solve(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> SolveInfo;

    /// Primal solution `u` of the last solve (length n).
    fn solution(&self) -> &[f64];

    /// Row multipliers `y` of the last solve (length m), in the convention of
    /// the module docs.
    fn multipliers(&self) -> &[f64];

    /// Slacks `s` of the last solve (length m; zero for hard rows).
    fn slacks(&self) -> &[f64];

    /// Forgets the warm start (the next solve starts cold).
    fn reset(&mut self);

    /// Replaces the constraint matrix `G` (same shape, same soft rows) without
    /// a new set-up of `H`. Used when rows depend on the state (wheel limits).
    fn update_rows(&mut self, g: &DMatrix<f64>) -> Result<(), QpError>;
}
