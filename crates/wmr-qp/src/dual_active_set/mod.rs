//! Dense dual active-set QP solver (Goldfarb-Idnani / DAQP family) for the
//! problem class of [`crate::problem`].
//!
//! # Method
//!
//! **Least-distance form.** With the Cholesky factor `H = L L'` and
//! `v = L' u` the cost becomes `1/2 |v - v0|^2 + const`, `v0 = -L^{-1} f`,
//! and row `i` reads `lo_i <= m_i v <= hi_i` with `m_i = L^{-1} G_i'`. Each
//! row is normalised by `nu_i = |m_i| = sqrt(G_i H^{-1} G_i')`: the solver
//! works with `mh_i = m_i / nu_i`, the bounds `lo_i / nu_i`, `hi_i / nu_i` and
//! the scaled multipliers `yh_i = nu_i y_i`, so that the Gram matrix
//! `P = Mh Mh'` (precomputed, m x m) has a unit diagonal and all tolerances
//! are distances in the `H`-norm. Rows with `G_i = 0` are decided directly.
//!
//! **Dual.** With `v = v0 - Mh' yh` (stationarity `H u + f + G' y = 0`) the
//! dual problem is `min_y 1/2 yh' P yh - yh' Mh v0 + sum_i sigma_i(yh_i)`,
//! where `sigma_i` is the conjugate of row `i`'s indicator / penalty:
//!
//! * hard row: `sigma(y) = hi y` for `y >= 0`, `lo y` for `y <= 0`
//!   (`+inf` where the bound is infinite);
//! * soft row, `rho2 > 0`: as hard on `|y| <= rho1`, plus
//!   `(|y| - rho1)^2 / (2 rho2)` beyond (the slack is `(|y| - rho1) / rho2`);
//! * soft row, `rho2 = 0`: as hard, restricted to `|y| <= rho1`.
//!
//! So every multiplier lives on pieces separated by breakpoints `0` and
//! `+-rho1`, and the solver is a primal active-set method on this
//! piecewise-quadratic dual (which is what Goldfarb-Idnani and DAQP are).
//! A row is *inactive* (`y = 0`), *working* (in the working set `W`, on the
//! hard piece or, for `rho2 > 0`, on the quadratic slack piece) or *fixed*
//! (`y = +-rho1`: a soft row with `rho2 = 0` whose slack is positive; also
//! used to park a `rho2 > 0` row exactly at its kink). Working rows satisfy
//! `mh_j v - c_j yh_j = b_j` with `c_j = 0`, `b_j = bound` on the hard
//! piece and `c_j = 1 / rho2h`, `b_j = bound -+ rho1h / rho2h` on the slack
//! piece, i.e. the equality-constrained dual step solves
//!
//! ```text
//! (P_WW + C_W) yh_W = Mh_W v0 - P_WF yh_F - b_W .
//! ```
//!
//! This treats soft rows exactly for every `rho2 >= 0` without slack
//! variables: a soft row is a hard row until its multiplier reaches `rho1`;
//! then it either is fixed there (`rho2 = 0`, an exact bounded-multiplier
//! method) or moves onto the slack piece (`rho2 > 0`, one more diagonal
//! entry `1 / rho2h`).
//!
//! **Iteration.** From a dual-feasible `yh` the solver solves the system
//! above (an `L D L'` factorization of `K = P_WW + C_W`, updated in O(k^2)
//! per change, `factor::GramFactor`), and moves towards its solution; if a
//! multiplier would cross a breakpoint the step stops there and that row
//! changes piece (leaves `W` at 0, becomes fixed or moves to the slack piece
//! at `rho1`). After a full step the primal point `u = u0 - H^{-1} Gh' yh`
//! is formed and the most violated row (or a fixed row whose slack would be
//! negative) enters `W`. If the entering row makes `K` singular (it depends
//! linearly on the working hard rows: duplicates, equal bounds in both
//! directions, more than `n` rows) the solver takes a step along the null
//! vector `p = [-K^{-1} K_Wj; 1]` of the enlarged system, where the dual
//! objective decreases linearly, until a multiplier reaches a breakpoint;
//! if none does the dual is unbounded and the hard rows are infeasible.
//! Termination: all inactive rows satisfied within the primal tolerance,
//! then one step of iterative refinement of the working rows against
//! directly computed row values (`u` moves by the exact correction, which
//! can be far below the spacing of floats at large multipliers).
//!
//! **Rounding against degeneracy.** When the multipliers are large,
//! `u = u0 - H^{-1} Gh' yh` cancels large terms and the working rows hold
//! only to that rounding; a row that depends on them then looks violated by
//! the same amount, and entering it would make the dual look unbounded (a
//! false `Infeasible`). So before a row enters, the working rows are refined
//! if their residual is within three orders of magnitude of its violation,
//! and a row that is a copy of a working hard row (`|P_qj| >= 1 -
//! singular_tolerance / 2`: scaled, possibly negated) whose target lies
//! within its own bounds never enters (and is never appended as
//! independent, whatever rounding does to its pivot): it holds in exact
//! arithmetic wherever that row does.
//!
//! **Special rows.** A soft row with `lo > hi` (its single slack covers
//! both sides, `s >= (lo - hi) / 2`) is the soft equality row at the
//! midpoint with `rho1` raised by `rho2 (lo - hi) / 2`; a row with `G_i = 0`
//! only checks `lo <= 0 <= hi` (a soft one gets its slack directly).
//!
//! **Cost.** Set-up: O(n^3 + m n^2 + m^2 n) (`H^{-1}`, the products
//! `L^{-1} G'`, `H^{-1} G'` and the Gram matrix); [`QpSolver::update_rows`]:
//! O(m n) to find the changed rows plus O(c n^2 + c m n) for c changed rows.
//! A solve: O(n^2 + nnz(G)) for the unconstrained point `u0 = -H^{-1} f`
//! (a product with the stored `H^{-1}`) and its row values, or O(r (n + m))
//! when `f` lies in the span of the r <= 3 cost directions of recent solves,
//! whose minimisers are kept (`cost_basis`: MPC costs `f = F z0` do), then per
//! working-set change O(k^2) for the factor and the dual step, plus
//! O(nnz(G)) for the primal check after each full step. The normalised rows
//! are stored column by column with the runs of nonzero rows of each column
//! (`row_matrix`), so `Gh x` is a sum of contiguous vectorised `axpy`s that
//! skip the zero blocks; the per-row scans (scaling the bounds, the
//! feasibility test, the outputs) are branch-free, divisions are replaced
//! by stored reciprocals, and rows that need more (zero rows, soft rows
//! with `lo > hi`) are handled from short lists.
//!
//! **Warm start.** The working set (rows, sides, pieces) of the previous
//! solve, optionally shifted by one stage
//! ([`DualActiveSetSettings::shift_stride`]), is the starting working set
//! with `yh_W = 0` (`+-rho1` on slack pieces); rows that do not belong
//! there leave through the ratio test without a primal check. Its factor is
//! the previous one with the rows that changed removed or appended (rebuilt
//! from scratch every 32 solves, and when `update_rows` changed a working
//! row). A cold start begins from the simple bounds violated by the
//! unconstrained minimiser ([`DualActiveSetSettings::seed_simple_bounds`]).
//!
//! **Empty prediction.** When the warm start above predicts no row (most
//! MPC steps: nothing active), the unconstrained minimiser is tried first:
//! one branch-free scan of the rows gives its feasibility, its active rows
//! and the final check's row residuals, the stationarity is bounded in
//! O(n), and `u`, `w` are `u0`, `w0` (swapped, not copied). The prediction
//! comes from the working and fixed rows alone, in O(k) (between solves
//! they are exactly the rows that are not inactive, with the only nonzero
//! multipliers), and so does the warm start built from it.
//!
//! **Bounds path.** Before the dual iteration, a predicted working set
//! made of simple bounds only (hard rows with one nonzero), or an empty one
//! when every row is a simple bound (after the unconstrained minimiser
//! above failed a row), is tried in one shot from the reduced
//! system of the free variables (`bounds_path`); when every row is a simple
//! bound, a wrong prediction is corrected by up to four primal-dual
//! active-set passes (release the bounds with a wrong-sign multiplier, fix
//! the violated ones, solve again). A prediction with a general row skips
//! it. The dual iteration runs only if the point still fails a multiplier
//! sign, a row or the final check. In the dual iteration no product with
//! `G` is formed while no row has a multiplier (`w = w0`), and the search
//! for the entering row stops after one branch-free scan when no row is
//! outside its bounds and none is fixed.
//!
//! **Final check.** `Solved` is reported only after the final point passed
//! a check of the KKT conditions in the problem's own units (`verify`;
//! tolerance [`DualActiveSetSettings::check_tolerance`]; the stationarity
//! of the dual iteration's point is bounded in O(n + k) from the set-up
//! residuals of `H^{-1} G'` and the rounding of forming `u`, and formed only
//! when that bound exceeds the tolerance), else
//! [`QpStatus::Inaccurate`]; an infeasibility found by the iteration is
//! reported only with its dual ray verified
//! ([`DualActiveSet::certificate`]), else [`QpStatus::NumericalError`]. At
//! set-up `H` must pass a relative pivot test
//! ([`DualActiveSetSettings::pivot_tolerance`]): the method rests on
//! `H^{-1}`, which is rounding noise for an `H` singular to working
//! precision (there is no proximal-point loop for semidefinite `H`).
//!
//! **Outcomes.** See [`DualActiveSet`] for the fallbacks of every status.

use nalgebra::DMatrix;

use crate::problem::{QpError, QpProblem, QpSolver, QpStatus, SolveInfo};

mod bounds_check;
mod bounds_path;
mod bounds_predict;
mod cost_basis;
mod factor;
mod hessian;
mod outputs;
#[cfg(test)]
mod prediction_tests;
mod reduced_factor;
mod row_matrix;
mod settings;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_bounds_caches;
mod unconstrained;
mod verify;
mod working_set;

pub use settings::DualActiveSetSettings;

use factor::{axpy, dot, max_abs, max_abs_finite, CholeskyFactor, GramFactor};
use row_matrix::RowMatrix;

/// How a row's slack is priced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Hard,
    /// Soft with `rho2 = 0`: bounded multiplier.
    SoftLinear,
    /// Soft with `rho2 > 0`: quadratic slack piece beyond `rho1`.
    SoftQuad,
}

/// Which bound a row (or its multiplier's sign) refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Lower,
    Upper,
}

/// Where a row's multiplier sits (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RowState {
    Inactive,
    Working { side: Side, quad: bool },
    Fixed { side: Side },
}

/// Whether bounds `lo`, `hi` form a valid, uncrossed row: neither is NaN,
/// `lo < +inf`, `hi > -inf` and `lo <= hi`. One subtraction decides it:
/// `lo - hi` is NaN for a NaN bound and for equal infinities (`lo = hi =
/// +-inf`, each invalid), `+inf` for `lo = +inf` or `hi = -inf` with the
/// other bound finite or opposite, `-inf` for the valid infinite cases, and
/// for finite bounds it has the sign of `lo - hi` (IEEE subtraction rounds
/// to zero only when `lo = hi`, and overflows keep the sign).
#[inline]
fn plain_row(lo: f64, hi: f64) -> bool {
    lo - hi <= 0.0
}

/// Dense dual active-set QP solver; see the [module docs](self) for the method.
///
/// Set up once with [`DualActiveSet::new`]; every [`QpSolver::solve`] is free
/// of heap allocation.
///
/// Fallbacks: on [`QpStatus::MaxIterations`] the solution is the primal
/// point `u = -H^{-1} (f + G' y)` of the last dual-feasible multipliers `y`
/// (reported by `multipliers`); after a full dual step that is the minimiser
/// of the cost with the working rows held at their bounds. It may violate
/// other rows (the caller may clip it); the working set is kept as the next
/// warm start, so the next solve continues from it.
/// On [`QpStatus::Infeasible`] it is the primal point of the last iterate as
/// well (the unconstrained minimiser if the bounds alone are contradictory)
/// and the next solve starts cold. On [`QpStatus::InvalidData`] nothing is
/// changed: solution, multipliers, slacks and warm start are the previous
/// ones. On [`QpStatus::NumericalError`] the solution is the unconstrained
/// minimiser and the next solve starts cold. On [`QpStatus::Inaccurate`]
/// the solution is the final point that failed the check (its residual:
/// [`DualActiveSet::last_residual`]) and the next solve starts cold.
#[derive(Clone, Debug)]
pub struct DualActiveSet {
    n: usize,
    m: usize,
    settings: DualActiveSetSettings,
    chol: CholeskyFactor,
    /// Where [`Self::update_hessian`] factors a new `H` before it replaces `chol`.
    chol_spare: CholeskyFactor,
    /// `L^{-1}` column by column (n x n), formed by [`Self::update_hessian`].
    l_inv: Vec<f64>,
    kind: Vec<Kind>,
    rho1: Vec<f64>,
    rho2: Vec<f64>,
    /// `G` as last set (row-major m x n), to find the rows `update_rows` changes.
    g_raw: Vec<f64>,
    /// `nu_i`, zero for a zero row.
    norm: Vec<f64>,
    /// `1 / nu_i`, zero for a zero row.
    inv_norm: Vec<f64>,
    /// `H^{-1}` (n x n, symmetric), for the unconstrained minimiser.
    h_inv: Vec<f64>,
    /// Rows `first..last` holding the nonzeros of each column of `H^{-1}`
    /// (half of it is zero for the two decoupled axes of the coupled MPC).
    h_inv_span: Vec<(usize, usize)>,
    /// Normalised rows `G_i / nu_i`, stored for products `Gh x`.
    gh: RowMatrix,
    /// Columns `first..last` holding the nonzeros of each row of `G`.
    span: Vec<(usize, usize)>,
    /// Scratch (m x n): `compute_rows` forms `L^{-1} G_i' / nu_i` of a row
    /// there on the way to `zc`, [`Self::update_hessian`] the transpose of
    /// `zc` for the Gram matrix; nothing reads it later.
    mh: Vec<f64>,
    /// `H^{-1} G_i' / nu_i`, one block of n per row.
    zc: Vec<f64>,
    /// `P = Mh Mh' = Gh H^{-1} Gh'` (m x m, exactly symmetric).
    gram: Vec<f64>,
    // Per-solve data in normalised units.
    /// Normalised bounds `lo_i / nu_i`, `hi_i / nu_i`.
    lo_s: Vec<f64>,
    hi_s: Vec<f64>,
    /// Normalised `rho1h = nu_i rho1_i` (infinite for hard rows) of this
    /// solve, and as set up (a soft row with `lo > hi` raises it).
    r1: Vec<f64>,
    r1_base: Vec<f64>,
    /// Whether `r1` may differ from `r1_base` (a crossed soft row raised
    /// it, or `r1_base` changed): then `prepare` copies it again.
    r1_stale: bool,
    /// `rho2h = nu_i^2 rho2_i`.
    rho2h: Vec<f64>,
    /// `1 / rho2h`, zero if `rho2_i = 0`.
    cq: Vec<f64>,
    /// Whether a row is hard (`kind == Hard`), for branch-free scans.
    hard: Vec<bool>,
    /// Soft rows and zero rows (`G_i = 0`): the rows that need more than
    /// the scaled bounds in `prepare` and `finish`.
    soft_rows: Vec<usize>,
    zero_rows: Vec<usize>,
    /// Whether this solve has a soft row with `lo > hi` or a zero row.
    special: bool,
    /// Normalised row values at the unconstrained minimiser and at `u`.
    w0: Vec<f64>,
    w: Vec<f64>,
    /// Unconstrained minimiser `-H^{-1} f` and current primal point.
    u0: Vec<f64>,
    u: Vec<f64>,
    /// Normalised multipliers `nu_i y_i`.
    yh: Vec<f64>,
    // Outputs in the problem's units.
    y: Vec<f64>,
    s: Vec<f64>,
    // Working set.
    state: Vec<RowState>,
    /// Target states while the warm start is built.
    state_prev: Vec<RowState>,
    /// The rows whose state in `state_prev` is not inactive, in row order
    /// (written with it by `predict` and the seed of a cold start).
    targets: Vec<usize>,
    /// Working rows in factor order.
    ws: Vec<usize>,
    /// Fixed rows.
    fixed: Vec<usize>,
    factor: GramFactor,
    /// Whether `factor` belongs to the current `G` (false once `update_rows`
    /// changed one of its rows).
    factor_valid: bool,
    /// Warm starts since the factor was last built from scratch.
    factor_age: u32,
    /// Scratch flags, one per row (all false between uses).
    mark: Vec<bool>,
    /// Rows that the current working set satisfies in exact arithmetic
    /// although they look violated (copies of a working row), and their list;
    /// cleared when the working set changes.
    skip: Vec<bool>,
    skipped: Vec<usize>,
    /// Working rows on the hard piece (at most n are independent).
    n_hard: usize,
    /// Buffers of length `factor.capacity()`: the coupling column of a
    /// candidate row and `L^{-1}` of it (then `K^{-1}` of it for the
    /// null-space step); between working-set changes the ratio test keeps
    /// the working rows' intervals in them.
    col: Vec<f64>,
    zbuf: Vec<f64>,
    ystar: Vec<f64>,
    /// The set-up data in the problem's units and the buffers of the final
    /// check and of the infeasibility certificate.
    check: verify::Check,
    /// Set-up data and buffers of the bounds path.
    bounds: bounds_path::BoundsPath,
    /// Whether `check.ray` holds the dual ray of the last `Infeasible` solve.
    has_certificate: bool,
    /// The final check's residual of the last solve (infinite if none).
    residual: f64,
    /// Whether `u0`, `w0` belong to this solve's `f` already.
    u0_fresh: bool,
    /// Whether every entry of `u0` is finite.
    u0_finite: bool,
    /// Whether `y` and `s` are all zero (set where they are zeroed for the
    /// unconstrained point, cleared before any other path of a solve).
    outputs_zero: bool,
    /// Whether this solve's prediction has a row that is not a working
    /// simple bound (then the bounds path does not apply).
    predicted_general: bool,
    /// `max |u0_j|` of the last `unconstrained`, and the terms of the
    /// bound on its `H u0 + f`.
    u0_max: f64,
    u0_bound: cost_basis::Bound,
    /// Recent cost directions and their minimisers.
    basis: cost_basis::CostBasis,
    /// Bounds on the rounding error of `u` against `u0 - sum_j c_j zc_j`
    /// (max norm; `c_j` the coefficients applied to `zc_j` since `u` was
    /// last formed from `u0`) and on `sum_j |gh_j|_inf |c_j - yh_j|`, kept
    /// by `primal` and `refine` for the stationarity bound of the final
    /// check (verify module docs); `u_err` is infinite when `u` was formed
    /// otherwise.
    u_err: f64,
    coef_err: f64,
}

/// `out = -X x` for the stored symmetric `X = H^{-1}` (row-major, the
/// nonzeros of column `c` in rows `span[c]`): a sum of its columns.
fn minus_inverse_times(x_inv: &[f64], span: &[(usize, usize)], x: &[f64], out: &mut [f64]) {
    let n = out.len();
    out.fill(0.0);
    for (c, xc) in x.iter().enumerate() {
        let (a, b) = span[c];
        axpy(-xc, &x_inv[c * n + a..c * n + b], &mut out[a..b]);
    }
}

/// The Cholesky factor of `h`, refused when a pivot is below
/// `pivot_tolerance` times its diagonal (or the factorization fails).
fn cholesky(h: &DMatrix<f64>, pivot_tolerance: f64) -> Result<DMatrix<f64>, QpError> {
    let n = h.nrows();
    let Some(chol) = nalgebra::Cholesky::new(h.clone()) else {
        // Find the row where it failed, for the message.
        let mut row = 0;
        for k in 1..=n {
            if nalgebra::Cholesky::new(h.view((0, 0), (k, k)).into_owned()).is_none() {
                row = k - 1;
                break;
            }
        }
        return Err(QpError::NotPositiveDefinite {
            row,
            relative_pivot: 0.0,
        });
    };
    let l = chol.l();
    for i in 0..n {
        let relative_pivot = l[(i, i)] * l[(i, i)] / h[(i, i)];
        if !(relative_pivot >= pivot_tolerance && l[(i, i)].is_finite()) {
            return Err(QpError::NotPositiveDefinite {
                row: i,
                relative_pivot,
            });
        }
    }
    Ok(l)
}

impl DualActiveSet {
    /// Sets the solver up for `problem`: checks it, factors `H`, forms the
    /// normalised rows and their Gram matrix and allocates every buffer.
    ///
    /// Errors: those of [`QpProblem::check`] and
    /// [`DualActiveSetSettings::validate`], and
    /// [`QpError::NotPositiveDefinite`] if the Cholesky factorization of `H`
    /// fails or a pivot is below
    /// [`DualActiveSetSettings::pivot_tolerance`] of its diagonal.
    pub fn new(problem: &QpProblem, settings: DualActiveSetSettings) -> Result<Self, QpError> {
        problem.check()?;
        settings.validate()?;
        let n = problem.num_variables();
        let m = problem.num_rows();
        let l = cholesky(&problem.h, settings.pivot_tolerance)?;
        let mut kind = Vec::with_capacity(m);
        let mut rho1 = Vec::with_capacity(m);
        let mut rho2 = Vec::with_capacity(m);
        for p in &problem.soft {
            let (k, a, b) = match p {
                None => (Kind::Hard, f64::INFINITY, 0.0),
                Some(p) if p.quadratic > 0.0 => (Kind::SoftQuad, p.linear, p.quadratic),
                Some(p) => (Kind::SoftLinear, p.linear, 0.0),
            };
            kind.push(k);
            rho1.push(a);
            rho2.push(b);
        }
        let n_quad = kind.iter().filter(|k| **k == Kind::SoftQuad).count();
        let cap = m.min(n + n_quad);
        let chol = CholeskyFactor::from_lower(&l);
        let mut h_inv = vec![0.0; n * n];
        chol.inverse(&mut h_inv);
        let h_inv_span = h_inv
            .chunks_exact(n)
            .map(|col| {
                let first = col.iter().position(|&x| x != 0.0).unwrap_or(0);
                let last = col.iter().rposition(|&x| x != 0.0).map_or(0, |r| r + 1);
                (first, last.max(first))
            })
            .collect();
        let residual_bound = verify::inverse_residual_bound(&problem.h, &h_inv);
        let mut solver = Self {
            n,
            m,
            settings,
            chol_spare: chol.clone(),
            l_inv: vec![0.0; n * n],
            chol,
            h_inv,
            h_inv_span,
            kind,
            rho1,
            rho2,
            g_raw: vec![0.0; m * n],
            norm: vec![0.0; m],
            inv_norm: vec![0.0; m],
            gh: RowMatrix::new(m, n),
            span: vec![(0, 0); m],
            mh: vec![0.0; m * n],
            zc: vec![0.0; m * n],
            gram: vec![0.0; m * m],
            lo_s: vec![0.0; m],
            hi_s: vec![0.0; m],
            r1: vec![0.0; m],
            r1_base: vec![0.0; m],
            r1_stale: true,
            rho2h: vec![0.0; m],
            cq: vec![0.0; m],
            hard: Vec::with_capacity(m),
            soft_rows: Vec::with_capacity(m),
            zero_rows: Vec::with_capacity(m),
            special: false,
            w0: vec![0.0; m],
            w: vec![0.0; m],
            u0: vec![0.0; n],
            u: vec![0.0; n],
            yh: vec![0.0; m],
            y: vec![0.0; m],
            s: vec![0.0; m],
            state: vec![RowState::Inactive; m],
            state_prev: vec![RowState::Inactive; m],
            targets: Vec::with_capacity(m),
            ws: Vec::with_capacity(cap),
            fixed: Vec::with_capacity(m),
            factor: GramFactor::new(cap),
            factor_valid: true,
            factor_age: 0,
            mark: vec![false; m],
            skip: vec![false; m],
            skipped: Vec::with_capacity(m),
            n_hard: 0,
            col: vec![0.0; cap],
            zbuf: vec![0.0; cap],
            ystar: vec![0.0; cap],
            check: verify::Check::new(problem, residual_bound),
            bounds: bounds_path::BoundsPath::new(n, m),
            has_certificate: false,
            residual: f64::INFINITY,
            u0_fresh: false,
            u0_finite: true,
            outputs_zero: true,
            predicted_general: false,
            u0_max: 0.0,
            u0_bound: cost_basis::Bound::default(),
            basis: cost_basis::CostBasis::new(n, m),
            u_err: f64::INFINITY,
            coef_err: 0.0,
        };
        solver.hard = solver.kind.iter().map(|k| *k == Kind::Hard).collect();
        solver.soft_rows = (0..m).filter(|&i| !solver.hard[i]).collect();
        solver.mark.fill(true);
        solver.compute_rows(&problem.g);
        Ok(solver)
    }

    /// The largest relative KKT residual of the last solve's final check
    /// (verify module docs; where the stationarity was bounded rather than
    /// formed, the bound stands for it); infinite when the last solve did
    /// not end in a check (any status but `Solved` and `Inaccurate`).
    pub fn last_residual(&self) -> f64 {
        self.residual
    }

    /// The dual ray `r` (one entry per row, problem units) that certified
    /// the last solve's [`QpStatus::Infeasible`]: `G' r = 0` and
    /// `sum_i (hi_i max(r_i, 0) + lo_i min(r_i, 0)) < 0` within
    /// [`DualActiveSetSettings::check_tolerance`]. `None` after any other
    /// status, and when the data alone was contradictory (a hard row with
    /// `lo > hi`, or a hard zero row with `0` outside `[lo, hi]`).
    pub fn certificate(&self) -> Option<&[f64]> {
        self.has_certificate.then_some(&self.check.ray[..])
    }

    /// The settings in use.
    pub fn settings(&self) -> &DualActiveSetSettings {
        &self.settings
    }

    /// Replaces the settings (e.g. to switch the warm-start shift off for a
    /// re-solve at the same time step). Errors as in [`Self::new`].
    pub fn set_settings(&mut self, settings: DualActiveSetSettings) -> Result<(), QpError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// Forms `nu`, the normalised rows, `H^{-1} Gh'` and the Gram entries of
    /// the rows flagged in `mark` (and clears the flags). O(c n^2 + c m n)
    /// for c flagged rows, no allocation.
    fn compute_rows(&mut self, g: &DMatrix<f64>) {
        let (n, m) = (self.n, self.m);
        for i in 0..m {
            if !self.mark[i] {
                continue;
            }
            let raw = &mut self.g_raw[i * n..(i + 1) * n];
            for (c, x) in raw.iter_mut().enumerate() {
                *x = g[(i, c)];
            }
            let first = raw.iter().position(|&x| x != 0.0).unwrap_or(0);
            let last = raw.iter().rposition(|&x| x != 0.0).map_or(0, |c| c + 1);
            self.span[i] = (first, last.max(first));
            let mh = &mut self.mh[i * n..(i + 1) * n];
            mh.copy_from_slice(raw);
            self.chol.solve_lower(mh);
            let nu = dot(mh, mh).sqrt();
            let zc = &mut self.zc[i * n..(i + 1) * n];
            if nu > 0.0 && nu.is_finite() {
                self.norm[i] = nu;
                self.inv_norm[i] = 1.0 / nu;
                for (z, x) in zc.iter_mut().zip(mh.iter_mut()) {
                    *x /= nu;
                    *z = *x;
                }
                self.chol.solve_upper(zc);
                self.gh.set_row_divided(i, raw, nu);
                self.check.set_zc_row(i, zc, raw, 1.0 / nu);
            } else {
                self.norm[i] = 0.0;
                self.inv_norm[i] = 0.0;
                mh.fill(0.0);
                zc.fill(0.0);
                self.gh.clear_row(i);
            }
            self.scale_row(i);
        }
        self.rows_changed();
        // P_ij = G_j (H^{-1} Gh_i') / nu_j over the columns of row j only.
        for i in 0..m {
            for j in i..m {
                if self.mark[i] || self.mark[j] {
                    let (a, b) = self.span[j];
                    let p = dot(
                        &self.g_raw[j * n + a..j * n + b],
                        &self.zc[i * n + a..i * n + b],
                    ) * self.inv_norm[j];
                    self.gram[i * m + j] = p;
                    self.gram[j * m + i] = p;
                }
            }
        }
        self.mark.fill(false);
    }

    /// What follows from row `i`'s `nu_i`: its row in the bounds path and
    /// its normalised penalties.
    fn scale_row(&mut self, i: usize) {
        let n = self.n;
        let nu = self.norm[i];
        let hard = self.kind[i] == Kind::Hard && nu > 0.0;
        self.bounds
            .set_row(i, &self.g_raw[i * n..(i + 1) * n], self.span[i], hard);
        self.scale_penalties(i);
    }

    /// Row `i`'s normalised penalties from its `nu_i`.
    fn scale_penalties(&mut self, i: usize) {
        let nu = self.norm[i];
        self.r1_base[i] = if nu > 0.0 { self.rho1[i] * nu } else { 0.0 };
        self.r1_stale = true;
        self.rho2h[i] = self.rho2[i] * nu * nu;
        self.cq[i] = if self.rho2h[i] > 0.0 {
            1.0 / self.rho2h[i]
        } else {
            0.0
        };
    }

    /// After rows changed: the runs of `Gh` and the list of zero rows.
    fn rows_changed(&mut self) {
        self.gh.update_runs();
        self.zero_rows.clear();
        for i in 0..self.m {
            if self.norm[i] == 0.0 {
                self.zero_rows.push(i);
            }
        }
    }

    /// Checks the per-step data and forms the unconstrained minimiser, the
    /// normalised bounds and the row values at the unconstrained minimiser.
    fn prepare(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> Result<(), QpStatus> {
        let (n, m) = (self.n, self.m);
        if f.len() != n || lo.len() != m || hi.len() != m {
            return Err(QpStatus::InvalidData);
        }
        // One branch-free scan of the bounds (it vectorises): the scaled
        // bounds, and whether every row is valid and uncrossed, which is
        // exactly `lo - hi <= 0` (`plain_row`). Only if a row is not are the
        // invalid and the crossed rows told apart (rare).
        let bad_cost = f.iter().fold(false, |a, x| a | !x.is_finite());
        let mut plain = true;
        let rows = lo
            .iter()
            .zip(hi)
            .zip(&self.inv_norm)
            .zip(self.lo_s.iter_mut().zip(self.hi_s.iter_mut()));
        for (((&l, &h), &inv), (ls, hs)) in rows {
            plain &= plain_row(l, h);
            *ls = l * inv;
            *hs = h * inv;
        }
        let (mut bad, mut crossing) = (bad_cost, false);
        if !plain {
            for (&l, &h) in lo.iter().zip(hi) {
                // NaN, `lo = +inf` or `hi = -inf`.
                bad |= l.is_nan() | h.is_nan() | (l == f64::INFINITY) | (h == f64::NEG_INFINITY);
                crossing |= l > h;
            }
        }
        if bad {
            return Err(QpStatus::InvalidData);
        }
        // Rows with `lo > hi` (rare): a hard one is infeasible, a soft one
        // is handled below.
        let (mut infeasible, mut crossed) = (false, false);
        if crossing {
            for ((&l, &h), &hard) in lo.iter().zip(hi).zip(&self.hard) {
                infeasible |= hard & (l > h);
                crossed |= !hard & (l > h);
            }
        }
        let ptol = self.settings.primal_tolerance;
        if self.r1_stale {
            self.r1.copy_from_slice(&self.r1_base);
            self.r1_stale = false;
        }
        self.special = !self.zero_rows.is_empty();
        for &i in &self.zero_rows {
            // A zero row: 0 must lie in [lo, hi] if it is hard.
            let (l, h) = (lo[i], hi[i]);
            if self.hard[i] && (l > ptol * (1.0 + l.abs()) || h < -ptol * (1.0 + h.abs())) {
                infeasible = true;
            }
            (self.lo_s[i], self.hi_s[i]) = (0.0, 0.0);
        }
        // Only a soft row with `lo > hi` can have `lo_s > hi_s` (the
        // scaling by `1 / nu_i > 0` is monotonic).
        for &i in self.soft_rows.iter().filter(|_| crossed) {
            let (ls, hs) = (self.lo_s[i], self.hi_s[i]);
            if ls > hs && self.norm[i] > 0.0 {
                self.r1_stale = true;
                // lo - s <= Gu <= hi + s with lo > hi: the same as the equality
                // row at the midpoint with rho1 raised by rho2 (lo - hi) / 2.
                self.r1[i] += self.rho2h[i] * 0.5 * (ls - hs);
                let mid = 0.5 * (ls + hs);
                self.lo_s[i] = mid;
                self.hi_s[i] = mid;
                self.special = true;
            }
        }
        if infeasible {
            Err(QpStatus::Infeasible)
        } else {
            Ok(())
        }
    }

    /// Forgets the working set in O(k): between solves only the working
    /// and fixed rows are not inactive or have multipliers
    /// (`state_consistent`).
    fn drop_working_set(&mut self) {
        for q in 0..self.ws.len() + self.fixed.len() {
            let j = if q < self.ws.len() {
                self.ws[q]
            } else {
                self.fixed[q - self.ws.len()]
            };
            self.state[j] = RowState::Inactive;
            self.yh[j] = 0.0;
        }
        self.ws.clear();
        self.fixed.clear();
        self.factor.clear();
        self.n_hard = 0;
        debug_assert!(self.state_consistent());
    }

    /// Forgets the working set.
    fn clear_working_set(&mut self) {
        self.state.fill(RowState::Inactive);
        self.ws.clear();
        self.fixed.clear();
        self.factor.clear();
        self.n_hard = 0;
        self.yh.fill(0.0);
    }
}

impl QpSolver for DualActiveSet {
    fn name(&self) -> &'static str {
        "dual-active-set"
    }

    fn solve(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> SolveInfo {
        self.has_certificate = false;
        match self.prepare(f, lo, hi) {
            Ok(()) => {}
            Err(QpStatus::InvalidData) => {
                return SolveInfo {
                    status: QpStatus::InvalidData,
                    iterations: 0,
                    active_rows: 0,
                }
            }
            Err(status) => {
                self.unconstrained(f);
                return self.fallback_unconstrained(status, 0);
            }
        }
        self.u0_fresh = false;
        // The bounds path from the working set itself when it holds simple
        // bounds only (`bounds_predict`); otherwise `predict`, the
        // unconstrained minimiser for an empty prediction, and the bounds
        // path where it applies.
        let mut tried = false;
        let cold = match self.bounds_path_shifted(f, lo, hi) {
            bounds_predict::Shifted::Solved(info) => return info,
            bounds_predict::Shifted::Declined => self.predict(),
            bounds_predict::Shifted::NotApplicable => {
                let cold = self.predict();
                // An empty prediction: the unconstrained minimiser first.
                tried = cold && !self.special;
                if tried {
                    self.unconstrained(f);
                    if let Some(info) = self.accept_unconstrained(f, lo, hi) {
                        return info;
                    }
                }
                // Every other path writes multipliers and slacks.
                self.outputs_zero = false;
                // The bounds path takes a prediction of simple bounds only,
                // or an empty one when every row is a simple bound (its
                // passes fix the violated ones); nothing else.
                let bounds = !self.special
                    && if cold {
                        self.bounds.all_simple()
                    } else {
                        !self.predicted_general
                    };
                if bounds {
                    if let Some(info) = self.bounds_path(f, lo, hi, cold) {
                        return info;
                    }
                }
                cold
            }
        };
        if !self.u0_fresh {
            self.unconstrained(f);
        }
        if !tried && self.unconstrained_is_feasible() {
            self.clear_working_set();
            self.u.copy_from_slice(&self.u0);
            self.w.copy_from_slice(&self.w0);
            (self.u_err, self.coef_err) = (0.0, 0.0);
            return self.finish(QpStatus::Solved, 0, f, lo, hi);
        }
        self.warm_start(cold);
        let (status, iterations) = self.run();
        self.finish(status, iterations, f, lo, hi)
    }

    fn problem(&self) -> &QpProblem {
        &self.check.problem
    }

    fn solution(&self) -> &[f64] {
        &self.u
    }

    fn multipliers(&self) -> &[f64] {
        &self.y
    }

    fn slacks(&self) -> &[f64] {
        &self.s
    }

    fn reset(&mut self) {
        self.clear_working_set();
        self.basis.clear();
    }

    fn update_rows(&mut self, g: &DMatrix<f64>) -> Result<(), QpError> {
        if g.nrows() != self.m || (self.m > 0 && g.ncols() != self.n) {
            return Err(QpError::Shape {
                what: "new G must have the shape of the set-up G",
            });
        }
        crate::problem::check_matrix("G", g)?;
        self.check.set_rows(g);
        // Only rows that changed are recomputed; the working-set factor stays
        // valid unless one of its rows changed (the working set itself stays
        // as the warm start either way).
        let n = self.n;
        for i in 0..self.m {
            let raw = &self.g_raw[i * n..(i + 1) * n];
            self.mark[i] = raw.iter().enumerate().any(|(c, x)| *x != g[(i, c)]);
        }
        if self.ws.iter().any(|&j| self.mark[j]) {
            self.factor_valid = false;
        }
        self.compute_rows(g);
        Ok(())
    }
}
