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

    /// Checks shapes, finiteness, symmetry and the penalty weights; the
    /// error names the offending entry and its value.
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
        check_matrix("H", &self.h)?;
        check_matrix("G", &self.g)?;
        check_symmetric(&self.h)?;
        for (row, p) in self.soft.iter().enumerate() {
            if let Some(p) = p {
                let linear_ok = p.linear > 0.0 && p.linear.is_finite();
                let quadratic_ok = p.quadratic >= 0.0 && p.quadratic.is_finite();
                if !(linear_ok && quadratic_ok) {
                    return Err(QpError::BadPenalty {
                        row,
                        linear: p.linear,
                        quadratic: p.quadratic,
                    });
                }
            }
        }
        Ok(())
    }

    /// Checks the data of one solve: `f` of length n with finite entries,
    /// `lo`, `hi` of length m without NaN, `lo_i < +inf`, `hi_i > -inf`,
    /// and `lo_i <= hi_i` on hard rows (a soft row may have `lo > hi`: its
    /// slack covers the gap). The error names the entry and its value.
    /// [`QpSolver::solve`] reports the same cases as
    /// [`QpStatus::InvalidData`] (crossed bounds of a hard row as
    /// [`QpStatus::Infeasible`]); [`QpSolver::try_solve`] returns this error.
    pub fn check_data(&self, f: &[f64], lo: &[f64], hi: &[f64]) -> Result<(), QpError> {
        let (n, m) = (self.num_variables(), self.num_rows());
        for (field, len, expected) in [("f", f.len(), n), ("lo", lo.len(), m), ("hi", hi.len(), m)]
        {
            if len != expected {
                return Err(QpError::Dimension {
                    field,
                    expected,
                    found: len,
                });
            }
        }
        if let Some((i, &value)) = f.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(QpError::NotFinite {
                field: "f",
                row: i,
                col: None,
                value,
            });
        }
        for i in 0..m {
            for (field, value, wrong) in [
                ("lo", lo[i], lo[i].is_nan() || lo[i] == f64::INFINITY),
                ("hi", hi[i], hi[i].is_nan() || hi[i] == f64::NEG_INFINITY),
            ] {
                if wrong {
                    return Err(QpError::NotFinite {
                        field,
                        row: i,
                        col: None,
                        value,
                    });
                }
            }
            if self.soft[i].is_none() && lo[i] > hi[i] {
                return Err(QpError::CrossedBounds {
                    row: i,
                    lo: lo[i],
                    hi: hi[i],
                });
            }
        }
        Ok(())
    }
}

/// Checks that `h` is symmetric to `1e-12` of its largest entry (at
/// least 1): [`QpError::NotSymmetric`] names the first pair that is not.
pub fn check_symmetric(h: &DMatrix<f64>) -> Result<(), QpError> {
    let scale = h.amax().max(1.0);
    for i in 0..h.nrows() {
        for j in 0..i {
            let (lower, upper) = (h[(i, j)], h[(j, i)]);
            if (lower - upper).abs() > 1e-12 * scale {
                return Err(QpError::NotSymmetric {
                    row: i,
                    col: j,
                    lower,
                    upper,
                });
            }
        }
    }
    Ok(())
}

/// [`QpError::NotFinite`] for the first NaN or infinite entry of `matrix`
/// (named `field`), if any.
pub fn check_matrix(field: &'static str, matrix: &DMatrix<f64>) -> Result<(), QpError> {
    for r in 0..matrix.nrows() {
        for c in 0..matrix.ncols() {
            let value = matrix[(r, c)];
            if !value.is_finite() {
                return Err(QpError::NotFinite {
                    field,
                    row: r,
                    col: Some(c),
                    value,
                });
            }
        }
    }
    Ok(())
}

/// Misuse of a QP backend: bad set-up data, settings or per-solve data.
/// Outcomes of a solve are [`QpStatus`]. Every variant names the entry and
/// its value.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum QpError {
    /// Matrix sizes of the set-up data do not agree.
    Shape {
        /// Which sizes disagree.
        what: &'static str,
    },
    /// A vector of one solve has the wrong length.
    Dimension {
        /// `"f"`, `"lo"` or `"hi"`.
        field: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        found: usize,
    },
    /// An entry is NaN or infinite where it must be finite (a bound may be
    /// infinite on its own side only: `lo = -inf`, `hi = +inf`).
    NotFinite {
        /// `"H"`, `"G"`, `"f"`, `"lo"` or `"hi"`.
        field: &'static str,
        /// Row (or index of a vector entry).
        row: usize,
        /// Column, for a matrix.
        col: Option<usize>,
        /// The value.
        value: f64,
    },
    /// `H` is not symmetric: `H[row, col]` (`lower`, below the diagonal)
    /// differs from `H[col, row]` (`upper`) by more than `1e-12 max(1, max |H|)`.
    NotSymmetric {
        /// Row of the lower entry.
        row: usize,
        /// Column of the lower entry.
        col: usize,
        /// `H[row, col]`.
        lower: f64,
        /// `H[col, row]`.
        upper: f64,
    },
    /// `H` is not positive definite to working precision: its Cholesky
    /// factorization failed at `row`, or the pivot of `row` is below the
    /// backend's relative pivot tolerance (`relative_pivot` is
    /// `L_rr^2 / H_rr`, the share of `H_rr` left after the earlier rows;
    /// zero if the factorization failed).
    NotPositiveDefinite {
        /// First row whose pivot failed the test.
        row: usize,
        /// Its relative pivot.
        relative_pivot: f64,
    },
    /// The penalty of a soft row is not positive and finite.
    BadPenalty {
        /// The row.
        row: usize,
        /// Its `linear` weight (must be positive and finite).
        linear: f64,
        /// Its `quadratic` weight (must be non-negative and finite).
        quadratic: f64,
    },
    /// A hard row has `lo > hi`.
    CrossedBounds {
        /// The row.
        row: usize,
        /// Its lower bound.
        lo: f64,
        /// Its upper bound.
        hi: f64,
    },
    /// A setting is outside its range.
    BadSetting {
        /// The setting's name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The range it must lie in.
        range: &'static str,
    },
}

impl std::fmt::Display for QpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            QpError::Shape { what } => write!(f, "QP shape mismatch: {what}"),
            QpError::Dimension {
                field,
                expected,
                found,
            } => write!(f, "QP data {field} has length {found}, expected {expected}"),
            QpError::NotFinite {
                field,
                row,
                col: Some(col),
                value,
            } => write!(f, "QP data {field}[{row}, {col}] = {value} is not finite"),
            QpError::NotFinite {
                field, row, value, ..
            } => write!(f, "QP data {field}[{row}] = {value} is not allowed"),
            QpError::NotSymmetric {
                row,
                col,
                lower,
                upper,
            } => write!(
                f,
                "QP Hessian is not symmetric: H[{row}, {col}] = {lower} but H[{col}, {row}] = {upper}"
            ),
            QpError::NotPositiveDefinite {
                row,
                relative_pivot,
            } => write!(
                f,
                "QP Hessian is not positive definite to working precision: pivot of row {row} \
                 is {relative_pivot:e} of its diagonal"
            ),
            QpError::BadPenalty {
                row,
                linear,
                quadratic,
            } => write!(
                f,
                "soft row {row}: penalty linear = {linear}, quadratic = {quadratic} \
                 (linear must be positive, quadratic non-negative, both finite)"
            ),
            QpError::CrossedBounds { row, lo, hi } => {
                write!(f, "hard row {row} has lo = {lo} > hi = {hi}")
            }
            QpError::BadSetting {
                field,
                value,
                range,
            } => write!(f, "QP setting {field} = {value} must lie in {range}"),
        }
    }
}

impl std::error::Error for QpError {}

/// Outcome of one solve. Backends document which they use and what the
/// solution holds for each; [`Self::is_solved`] is true for `Solved` only.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum QpStatus {
    /// Solved, and the final point passed the backend's check of the KKT
    /// conditions in the problem's own units (see the backend's settings).
    Solved,
    /// The backend stopped at a reduced accuracy it calls almost solved
    /// (Clarabel's `AlmostSolved`); the point is near the optimum, not
    /// verified to the full tolerance.
    AlmostSolved,
    /// The backend finished, but the final point failed its check of the
    /// KKT conditions (rounding trouble: a nearly singular `H`, nearly
    /// parallel rows); the solution holds that point.
    Inaccurate,
    /// The iteration cap was reached; the solution holds the backend's
    /// documented fallback (see the backend).
    MaxIterations,
    /// The hard rows admit no point: a hard row's bounds contradict
    /// themselves, or the backend found a certificate (a dual ray) and
    /// verified it.
    Infeasible,
    /// The backend failed numerically (also: an infeasibility it could not
    /// verify); the solution holds its fallback.
    NumericalError,
    /// The per-step data (cost or bounds) was invalid: wrong length, NaN,
    /// an infinite cost, `lo = +inf` or `hi = -inf`
    /// ([`QpProblem::check_data`] names the entry).
    InvalidData,
}

impl QpStatus {
    /// Every status, from the most to the least trustworthy result.
    pub const ALL: [QpStatus; 7] = [
        QpStatus::Solved,
        QpStatus::AlmostSolved,
        QpStatus::Inaccurate,
        QpStatus::MaxIterations,
        QpStatus::Infeasible,
        QpStatus::NumericalError,
        QpStatus::InvalidData,
    ];

    /// Short lower-case name used in logs and summaries.
    pub fn as_str(self) -> &'static str {
        match self {
            QpStatus::Solved => "solved",
            QpStatus::AlmostSolved => "almost_solved",
            QpStatus::Inaccurate => "inaccurate",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::Infeasible => "infeasible",
            QpStatus::NumericalError => "numerical_error",
            QpStatus::InvalidData => "invalid_data",
        }
    }

    /// Whether the solution can be used as the optimum (`Solved` only).
    pub fn is_solved(self) -> bool {
        self == QpStatus::Solved
    }

    /// How little the solution can be trusted: 0 for `Solved`, then
    /// `AlmostSolved` (near the optimum), `Inaccurate` (a finished solve
    /// whose point failed the check), `MaxIterations` (an intermediate
    /// point), `Infeasible` (no point satisfies the hard rows),
    /// `NumericalError` (a fallback point), `InvalidData` (no new point at
    /// all). A step that solves several QPs reports the status of the
    /// highest severity ([`Self::worst`]).
    pub fn severity(self) -> u8 {
        match self {
            QpStatus::Solved => 0,
            QpStatus::AlmostSolved => 1,
            QpStatus::Inaccurate => 2,
            QpStatus::MaxIterations => 3,
            QpStatus::Infeasible => 4,
            QpStatus::NumericalError => 5,
            QpStatus::InvalidData => 6,
        }
    }

    /// The one of `self` and `other` with the higher [`Self::severity`].
    pub fn worst(self, other: QpStatus) -> QpStatus {
        if other.severity() > self.severity() {
            other
        } else {
            self
        }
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
    /// Data that [`QpProblem::check_data`] refuses gives
    /// [`QpStatus::InvalidData`] (a hard row with `lo > hi`:
    /// [`QpStatus::Infeasible`]); it never panics.
    fn solve(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> SolveInfo;

    /// [`Self::solve`], but data that [`QpProblem::check_data`] refuses is
    /// returned as that error (naming the entry) and nothing is solved.
    fn try_solve(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> Result<SolveInfo, QpError> {
        self.problem().check_data(f, lo, hi)?;
        Ok(self.solve(f, lo, hi))
    }

    /// The problem the backend was set up with (with the rows of the last
    /// [`Self::update_rows`]).
    fn problem(&self) -> &QpProblem;

    /// Primal solution `u` of the last solve (length n).
    fn solution(&self) -> &[f64];

    /// Row multipliers `y` of the last solve (length m), in the convention of
    /// the module docs.
    fn multipliers(&self) -> &[f64];

    /// Slacks `s` of the last solve (length m; zero for hard rows).
    fn slacks(&self) -> &[f64];

    /// Forgets the warm start and anything else carried over from earlier
    /// solves: the next solve is the one of a freshly set-up solver.
    fn reset(&mut self);

    /// Replaces the constraint matrix `G` (same shape, same soft rows) without
    /// a new set-up of `H`. Used when rows depend on the state (wheel limits).
    fn update_rows(&mut self, g: &DMatrix<f64>) -> Result<(), QpError>;
}
