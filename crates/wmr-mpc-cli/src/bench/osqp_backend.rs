//! QP backend on OSQP (the C solver, through the `osqp` crate 0.6), built
//! with the cargo feature `osqp`. It is a point of comparison for
//! `wmr-mpc bench`, used the way the OSQP docs recommend for MPC: set up
//! once, then every step update the linear cost and the bounds, warm start
//! from the previous solution and solve.
//!
//! OSQP solves `min 1/2 x' P x + q' x` subject to `l <= A x <= u`, so a soft
//! row `i` of the [`QpProblem`] gets a slack variable `s_j` and three rows:
//! `G_i u + s_j >= lo_i`, `G_i u - s_j <= hi_i` and `s_j >= 0`, with the
//! penalty `rho1 s_j + 1/2 rho2 s_j^2` in `q` and `P`. Variables are
//! `x = (u, s)`; rows of `A`, in this order: one per row of `G` (hard: the
//! row itself; soft: its lower side with `+s_j`), then the upper sides of
//! the soft rows (`-s_j`), then the identity rows `s_j >= 0`. The
//! multiplier of row `i` of `G` is the sum of the multipliers of its rows in
//! `A` (OSQP uses the same sign convention as [`wmr_mpc::qp::problem`]).
//!
//! Settings: `eps_abs = eps_rel = eps` as given to
//! [`OsqpQp::with_tolerance`] (OSQP's default is `1e-3`), polishing on, warm start on,
//! `adaptive_rho_interval = 25` (OSQP's default of 0 picks the interval from
//! measured set-up time, which makes runs differ), everything else OSQP's
//! default. Status mapping: `Solved` → [`QpStatus::Solved`];
//! `SolvedInaccurate` → [`QpStatus::Inaccurate`] (the solution is
//! OSQP's iterate); `MaxIterationsReached`, `TimeLimitReached` →
//! [`QpStatus::MaxIterations`] (OSQP's iterate); primal infeasible (also
//! inaccurate) → [`QpStatus::Infeasible`]; anything else →
//! [`QpStatus::NumericalError`]. On every status but those with an iterate
//! the previous solution is kept.

use nalgebra::DMatrix;
use osqp::{CscMatrix, Problem, Settings, Status};
use wmr_mpc::qp::{QpError, QpProblem, QpSolver, QpStatus, SolveInfo};

/// OSQP's infinity: bounds beyond it are clipped to it.
pub(super) const OSQP_INFINITY: f64 = 1e30;

/// Tolerance for reporting a row as active (relative), as for Clarabel.
pub(super) const ACTIVE_TOLERANCE: f64 = 1e-7;

/// The [`QpSolver`] on OSQP; see the module docs.
pub struct OsqpQp {
    problem: QpProblem,
    /// Slack index of each row of `G` (`None` for hard rows).
    slack: Vec<Option<usize>>,
    /// Number of soft rows.
    k: usize,
    settings: Settings,
    solver: Problem,
    /// `q = (f, rho1)`, `l`, `u` of OSQP (buffers allocated once).
    q: Vec<f64>,
    l: Vec<f64>,
    u: Vec<f64>,
    /// Zero vectors for a cold restart.
    zero_x: Vec<f64>,
    zero_y: Vec<f64>,
    sol_u: Vec<f64>,
    sol_y: Vec<f64>,
    sol_s: Vec<f64>,
}

impl OsqpQp {
    /// Sets OSQP up for `problem` (bounds all infinite until the first
    /// solve) at `eps_abs = eps_rel = eps`.
    pub fn with_tolerance(problem: &QpProblem, eps: f64) -> Result<Self, QpError> {
        problem.check()?;
        let (n, m) = (problem.num_variables(), problem.num_rows());
        let mut slack = Vec::with_capacity(m);
        let mut k = 0;
        for p in &problem.soft {
            slack.push(p.map(|_| {
                k += 1;
                k - 1
            }));
        }
        let settings = settings(eps);
        let mut q = vec![0.0; n + k];
        for (i, p) in problem.soft.iter().enumerate() {
            if let (Some(p), Some(j)) = (p, slack[i]) {
                q[n + j] = p.linear;
            }
        }
        let rows = m + 2 * k;
        let mut l = vec![-OSQP_INFINITY; rows];
        let u = vec![OSQP_INFINITY; rows];
        l[m + k..].fill(0.0);
        let solver = setup(problem, &slack, k, &q, &l, &u, &settings)?;
        Ok(OsqpQp {
            problem: problem.clone(),
            slack,
            k,
            settings,
            solver,
            q,
            l,
            u,
            zero_x: vec![0.0; n + k],
            zero_y: vec![0.0; rows],
            sol_u: vec![0.0; n],
            sol_y: vec![0.0; m],
            sol_s: vec![0.0; m],
        })
    }

    /// Rows of `G` within the tolerance of a bound, or with a positive slack.
    fn active_rows(&self, lo: &[f64], hi: &[f64]) -> u32 {
        self.problem
            .active_rows(&self.sol_u, &self.sol_s, lo, hi, ACTIVE_TOLERANCE)
    }
}

/// Where OSQP's iterate goes, in the problem's terms: `u` starts at
/// `u_at` and the slacks at `s_at` in OSQP's `x`; the rows of `G` start at
/// `row_at` in OSQP's rows, the upper sides of the soft rows right after
/// them (the layout of the module docs, shifted).
pub(super) struct Outputs<'a> {
    pub slack: &'a [Option<usize>],
    pub u_at: usize,
    pub s_at: usize,
    pub row_at: usize,
    pub u: &'a mut [f64],
    pub y: &'a mut [f64],
    pub s: &'a mut [f64],
}

impl Outputs<'_> {
    /// Copies OSQP's iterate `x`, `y`.
    pub fn take(self, x: &[f64], y: &[f64]) {
        let (n, m, r) = (self.u.len(), self.y.len(), self.row_at);
        self.u.copy_from_slice(&x[self.u_at..self.u_at + n]);
        for i in 0..m {
            match self.slack[i] {
                None => {
                    self.y[i] = y[r + i];
                    self.s[i] = 0.0;
                }
                Some(j) => {
                    self.y[i] = y[r + i] + y[r + m + j];
                    self.s[i] = x[self.s_at + j].max(0.0);
                }
            }
        }
    }
}

/// OSQP's settings of the module docs at `eps_abs = eps_rel = eps`.
pub(super) fn settings(eps: f64) -> Settings {
    Settings::default()
        .verbose(false)
        .eps_abs(eps)
        .eps_rel(eps)
        .polish(true)
        .warm_start(true)
        .adaptive_rho_interval(Some(25))
}

/// Writes the bounds of the rows of `G` (at `row_at`) and of the upper
/// sides of the soft rows (after them) into `l`, `u`; row `i` is shifted by
/// `shift(i)`. `Err` with [`QpStatus::Infeasible`] for a hard row with
/// `lo > hi`.
pub(super) fn write_bounds(
    slack: &[Option<usize>],
    (lo, hi): (&[f64], &[f64]),
    shift: impl Fn(usize) -> f64,
    row_at: usize,
    (l, u): (&mut [f64], &mut [f64]),
) -> Result<(), QpStatus> {
    let m = lo.len();
    let clip = |x: f64| x.clamp(-OSQP_INFINITY, OSQP_INFINITY);
    for i in 0..m {
        let d = shift(i);
        match slack[i] {
            None => {
                if lo[i] > hi[i] {
                    return Err(QpStatus::Infeasible);
                }
                l[row_at + i] = clip(lo[i] + d);
                u[row_at + i] = clip(hi[i] + d);
            }
            Some(j) => {
                l[row_at + i] = clip(lo[i] + d);
                u[row_at + i] = OSQP_INFINITY;
                l[row_at + m + j] = -OSQP_INFINITY;
                u[row_at + m + j] = clip(hi[i] + d);
            }
        }
    }
    Ok(())
}

/// Solves and maps OSQP's status (module docs); copies the iterate into
/// `out` when there is a finite one. Returns the status and OSQP's
/// iteration count.
pub(super) fn solve_into(solver: &mut Problem, out: Outputs<'_>) -> (QpStatus, u32) {
    let result = solver.solve();
    let iterations = result.iter();
    let (status, iterate) = match result {
        Status::Solved(s) => (QpStatus::Solved, Some(s)),
        Status::SolvedInaccurate(s) => (QpStatus::Inaccurate, Some(s)),
        Status::MaxIterationsReached(s) | Status::TimeLimitReached(s) => {
            (QpStatus::MaxIterations, Some(s))
        }
        Status::PrimalInfeasible(_) | Status::PrimalInfeasibleInaccurate(_) => {
            (QpStatus::Infeasible, None)
        }
        _ => (QpStatus::NumericalError, None),
    };
    if let Some(sol) = iterate.filter(|s| s.x().iter().all(|v| v.is_finite())) {
        out.take(sol.x(), sol.y());
    }
    (status, iterations)
}

/// Sets OSQP up on dense `P` (upper triangle used) and `A`.
pub(super) fn new_problem(
    p: &DMatrix<f64>,
    q: &[f64],
    a: &DMatrix<f64>,
    (l, u): (&[f64], &[f64]),
    settings: &Settings,
) -> Result<Problem, QpError> {
    let nv = p.ncols();
    let mut upper = p.clone();
    for c in 0..nv {
        for r in c + 1..nv {
            upper[(r, c)] = 0.0;
        }
    }
    // Column-major iteration; exact zeros are left out of the pattern.
    let p_csc = CscMatrix::from_column_iter(nv, nv, upper.iter().copied());
    let a_csc = CscMatrix::from_column_iter(a.nrows(), nv, a.iter().copied());
    Problem::new(p_csc, q, a_csc, l, u, settings).map_err(|_| QpError::NotPositiveDefinite {
        row: 0,
        relative_pivot: 0.0,
    })
}

/// `P = blkdiag(H, diag(rho2))` (upper triangle) and `A` of the module docs.
fn setup(
    problem: &QpProblem,
    slack: &[Option<usize>],
    k: usize,
    q: &[f64],
    l: &[f64],
    u: &[f64],
    settings: &Settings,
) -> Result<Problem, QpError> {
    let (n, m) = (problem.num_variables(), problem.num_rows());
    let nv = n + k;
    let mut p = DMatrix::<f64>::zeros(nv, nv);
    for c in 0..n {
        for r in 0..=c {
            p[(r, c)] = problem.h[(r, c)];
        }
    }
    let mut a = DMatrix::<f64>::zeros(m + 2 * k, nv);
    for i in 0..m {
        for c in 0..n {
            a[(i, c)] = problem.g[(i, c)];
        }
        if let (Some(j), Some(pen)) = (slack[i], problem.soft[i]) {
            p[(n + j, n + j)] = pen.quadratic;
            a[(i, n + j)] = 1.0;
            for c in 0..n {
                a[(m + j, c)] = problem.g[(i, c)];
            }
            a[(m + j, n + j)] = -1.0;
            a[(m + k + j, n + j)] = 1.0;
        }
    }
    new_problem(&p, q, &a, (l, u), settings)
}

impl QpSolver for OsqpQp {
    fn name(&self) -> &'static str {
        "osqp"
    }

    fn solve(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> SolveInfo {
        let (n, m, k) = (self.sol_u.len(), self.sol_y.len(), self.k);
        let report = |status| SolveInfo {
            status,
            iterations: 0,
            active_rows: 0,
        };
        if f.len() != n || lo.len() != m || hi.len() != m {
            return report(QpStatus::InvalidData);
        }
        if f.iter().any(|x| !x.is_finite()) || lo.iter().chain(hi).any(|x| x.is_nan()) {
            return report(QpStatus::InvalidData);
        }
        if let Err(status) = write_bounds(
            &self.slack,
            (lo, hi),
            |_| 0.0,
            0,
            (&mut self.l, &mut self.u),
        ) {
            return report(status);
        }
        debug_assert_eq!(self.l.len(), m + 2 * k);
        self.q[..n].copy_from_slice(f);
        self.solver.update_lin_cost(&self.q);
        self.solver.update_bounds(&self.l, &self.u);
        let out = Outputs {
            slack: &self.slack,
            u_at: 0,
            s_at: n,
            row_at: 0,
            u: &mut self.sol_u,
            y: &mut self.sol_y,
            s: &mut self.sol_s,
        };
        let (status, iterations) = solve_into(&mut self.solver, out);
        SolveInfo {
            status,
            iterations,
            active_rows: self.active_rows(lo, hi),
        }
    }

    fn problem(&self) -> &QpProblem {
        &self.problem
    }

    fn solution(&self) -> &[f64] {
        &self.sol_u
    }

    fn multipliers(&self) -> &[f64] {
        &self.sol_y
    }

    fn slacks(&self) -> &[f64] {
        &self.sol_s
    }

    fn reset(&mut self) {
        self.solver.warm_start(&self.zero_x, &self.zero_y);
    }

    fn update_rows(&mut self, g: &DMatrix<f64>) -> Result<(), QpError> {
        if g.shape() != self.problem.g.shape() {
            return Err(QpError::Shape {
                what: "new G must have the shape of the old one",
            });
        }
        wmr_mpc::qp::problem::check_matrix("G", g)?;
        // The sparsity pattern may change: set OSQP up anew (allocates).
        self.problem.g.copy_from(g);
        self.solver = setup(
            &self.problem,
            &self.slack,
            self.k,
            &self.q,
            &self.l,
            &self.u,
            &self.settings,
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wmr_mpc::qp::{ClarabelQp, ClarabelSettings, SoftPenalty};

    fn problem() -> QpProblem {
        let h = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 2.0]);
        let g = DMatrix::from_row_slice(
            4,
            3,
            &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.5, -1.0, 0.0],
        );
        let pen = SoftPenalty {
            linear: 50.0,
            quadratic: 1.0,
        };
        QpProblem {
            h,
            g,
            soft: vec![None, None, Some(pen), Some(pen)],
        }
    }

    #[test]
    fn matches_clarabel_with_hard_and_soft_rows_active() {
        let p = problem();
        let mut osqp = OsqpQp::with_tolerance(&p, 1e-5).unwrap();
        let mut clarabel = ClarabelQp::new(&p, ClarabelSettings::default()).unwrap();
        let f = [-8.0, -6.0, -4.0];
        let inf = f64::INFINITY;
        for (lo, hi) in [
            ([-1.0, -1.0, -inf, -inf], [1.0, 1.0, 1.5, inf]),
            ([-1.0, -1.0, -inf, 0.5], [1.0, 1.0, 1.0, 0.6]),
            // A soft row with lo > hi (its slack covers both sides).
            ([-0.2, -1.0, 2.0, -inf], [0.2, 1.0, 1.0, inf]),
        ] {
            let a = osqp.solve(&f, &lo, &hi);
            let b = clarabel.solve(&f, &lo, &hi);
            assert_eq!((a.status, b.status), (QpStatus::Solved, QpStatus::Solved));
            for (x, y) in osqp.solution().iter().zip(clarabel.solution()) {
                assert!((x - y).abs() < 1e-6, "{x} vs {y}");
            }
            for (x, y) in osqp.multipliers().iter().zip(clarabel.multipliers()) {
                assert!((x - y).abs() < 1e-4 * (1.0 + y.abs()), "{x} vs {y}");
            }
            for (x, y) in osqp.slacks().iter().zip(clarabel.slacks()) {
                assert!((x - y).abs() < 1e-6, "{x} vs {y}");
            }
            assert_eq!(a.active_rows, b.active_rows);
        }
    }

    #[test]
    fn statuses() {
        let p = problem();
        let mut osqp = OsqpQp::with_tolerance(&p, 1e-5).unwrap();
        let f = [0.0; 3];
        let (lo, hi) = ([1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 1.0, 1.0]);
        assert_eq!(osqp.solve(&f, &lo, &hi).status, QpStatus::Infeasible);
        let nan = [f64::NAN, 0.0, 0.0];
        assert_eq!(osqp.solve(&nan, &hi, &hi).status, QpStatus::InvalidData);
        assert_eq!(osqp.solve(&f, &lo[1..], &hi).status, QpStatus::InvalidData);
        assert_eq!(osqp.solve(&f, &hi, &hi).status, QpStatus::Solved);
    }
}
