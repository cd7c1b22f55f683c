//! The reference backend: the interior-point solver Clarabel (pure Rust).
//!
//! Each solve builds the conic form of the QP and solves it from scratch
//! (Clarabel has no warm start). Soft rows get an explicit slack variable;
//! rows with an infinite bound side are left out; a hard row with equal
//! bounds becomes an equality (zero cone). It allocates on every solve: it is
//! the accuracy reference and the fallback of the project, not the fast path.
//!
//! Statuses: Clarabel's `Solved` becomes [`QpStatus::Solved`] only if the
//! point also passes [`kkt_residual`] `<= check_tolerance` in the problem's
//! own units, else [`QpStatus::Inaccurate`]; `AlmostSolved` is
//! [`QpStatus::AlmostSolved`]; `PrimalInfeasible` is
//! [`QpStatus::Infeasible`] only if Clarabel's dual ray passes
//! [`certifies_infeasibility`], else [`QpStatus::NumericalError`] (as is
//! `AlmostPrimalInfeasible`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::DMatrix;

use wmr_qp::problem::{check_matrix, QpError, QpProblem, QpSolver, QpStatus, SolveInfo};
use wmr_qp::{certifies_infeasibility, kkt_residual};

/// Settings of [`ClarabelQp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClarabelSettings {
    /// Absolute and relative duality-gap and feasibility tolerance. Default `1e-13`.
    pub tolerance: f64,
    /// Interior-point iteration cap. Default 200.
    pub max_iterations: u32,
    /// Tolerance for reporting a row as active. Default `1e-7`.
    pub active_tolerance: f64,
    /// A `Solved` point must have [`kkt_residual`] at most this, and a dual
    /// ray must pass [`certifies_infeasibility`] with it. Default `1e-7`.
    pub check_tolerance: f64,
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        ClarabelSettings {
            tolerance: 1e-13,
            max_iterations: 200,
            active_tolerance: 1e-7,
            check_tolerance: 1e-7,
        }
    }
}

/// QP backend on Clarabel. On any status but `Solved` the solution is
/// Clarabel's last iterate if it is finite, else the previous solution (on
/// `Infeasible`: the previous solution; Clarabel's `z` is then a ray).
pub struct ClarabelQp {
    problem: QpProblem,
    settings: ClarabelSettings,
    u: Vec<f64>,
    y: Vec<f64>,
    s: Vec<f64>,
}

impl ClarabelQp {
    /// Sets the backend up for `problem`.
    pub fn new(problem: &QpProblem, settings: ClarabelSettings) -> Result<Self, QpError> {
        problem.check()?;
        if problem.h.clone().cholesky().is_none() {
            return Err(QpError::NotPositiveDefinite {
                row: 0,
                relative_pivot: 0.0,
            });
        }
        let (n, m) = (problem.num_variables(), problem.num_rows());
        Ok(ClarabelQp {
            problem: problem.clone(),
            settings,
            u: vec![0.0; n],
            y: vec![0.0; m],
            s: vec![0.0; m],
        })
    }

    fn soft_index(&self) -> Vec<Option<usize>> {
        let mut next = 0;
        self.problem
            .soft
            .iter()
            .map(|p| {
                p.map(|_| {
                    next += 1;
                    next - 1
                })
            })
            .collect()
    }
}

/// A conic row: coefficients on `(u, sigma)`, right-hand side, and where its
/// dual goes (row index, sign).
struct Row {
    coef: Vec<(usize, f64)>,
    rhs: f64,
    dual_of: Option<(usize, f64)>,
}

impl QpSolver for ClarabelQp {
    fn name(&self) -> &'static str {
        "clarabel"
    }

    fn solve(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> SolveInfo {
        let (n, m) = (self.problem.num_variables(), self.problem.num_rows());
        let report = |status| SolveInfo {
            status,
            iterations: 0,
            active_rows: 0,
        };
        match self.problem.check_data(f, lo, hi) {
            Ok(()) => {}
            Err(QpError::CrossedBounds { .. }) => return report(QpStatus::Infeasible),
            Err(_) => return report(QpStatus::InvalidData),
        }
        let soft = self.soft_index();
        let k = soft.iter().flatten().count();
        let g_row = |i: usize, sign: f64| -> Vec<(usize, f64)> {
            (0..n)
                .filter(|&j| self.problem.g[(i, j)] != 0.0)
                .map(|j| (j, sign * self.problem.g[(i, j)]))
                .collect()
        };
        let mut eq_rows = Vec::new();
        let mut ineq_rows = Vec::new();
        for i in 0..m {
            match soft[i] {
                None if lo[i] == hi[i] => eq_rows.push(Row {
                    coef: g_row(i, 1.0),
                    rhs: hi[i],
                    dual_of: Some((i, 1.0)),
                }),
                _ => {
                    let extra = |mut c: Vec<(usize, f64)>| {
                        if let Some(j) = soft[i] {
                            c.push((n + j, -1.0));
                        }
                        c
                    };
                    if hi[i].is_finite() {
                        ineq_rows.push(Row {
                            coef: extra(g_row(i, 1.0)),
                            rhs: hi[i],
                            dual_of: Some((i, 1.0)),
                        });
                    }
                    if lo[i].is_finite() {
                        ineq_rows.push(Row {
                            coef: extra(g_row(i, -1.0)),
                            rhs: -lo[i],
                            dual_of: Some((i, -1.0)),
                        });
                    }
                }
            }
        }
        for j in 0..k {
            ineq_rows.push(Row {
                coef: vec![(n + j, -1.0)],
                rhs: 0.0,
                dual_of: None,
            });
        }
        let nv = n + k;
        let mut p = DMatrix::<f64>::zeros(nv, nv);
        p.view_mut((0, 0), (n, n)).copy_from(&self.problem.h);
        let mut q = vec![0.0; nv];
        q[..n].copy_from_slice(f);
        for (i, pen) in self.problem.soft.iter().enumerate() {
            if let (Some(pen), Some(j)) = (pen, soft[i]) {
                p[(n + j, n + j)] = pen.quadratic;
                q[n + j] = pen.linear;
            }
        }
        let p_csc = dense_upper_to_csc(&p);
        let rows: Vec<&Row> = eq_rows.iter().chain(ineq_rows.iter()).collect();
        let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
        for (r, row) in rows.iter().enumerate() {
            for &(j, v) in &row.coef {
                ii.push(r);
                jj.push(j);
                vv.push(v);
            }
        }
        let a = CscMatrix::new_from_triplets(rows.len(), nv, ii, jj, vv);
        let b: Vec<f64> = rows.iter().map(|r| r.rhs).collect();
        let mut cones = Vec::new();
        if !eq_rows.is_empty() {
            cones.push(SupportedConeT::ZeroConeT(eq_rows.len()));
        }
        if !ineq_rows.is_empty() {
            cones.push(SupportedConeT::NonnegativeConeT(ineq_rows.len()));
        }
        let tol = self.settings.tolerance;
        let settings = DefaultSettings {
            verbose: false,
            max_iter: self.settings.max_iterations,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_feas: tol,
            tol_ktratio: tol.max(1e-12),
            presolve_enable: false,
            ..DefaultSettings::default()
        };
        let mut solver = match DefaultSolver::new(&p_csc, &q, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(_) => return report(QpStatus::NumericalError),
        };
        solver.solve();
        let sol = &solver.solution;
        let mut status = match sol.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
            SolverStatus::PrimalInfeasible => QpStatus::Infeasible,
            _ => QpStatus::NumericalError,
        };
        // Row multipliers (or the dual ray) from Clarabel's z.
        let mut y = vec![0.0; m];
        for (r, row) in rows.iter().enumerate() {
            if let Some((i, sign)) = row.dual_of {
                y[i] += sign * sol.z[r];
            }
        }
        let tol = self.settings.check_tolerance;
        if status == QpStatus::Infeasible
            && !certifies_infeasibility(&self.problem, lo, hi, &y, tol)
        {
            status = QpStatus::NumericalError;
        }
        if sol.x.iter().all(|x| x.is_finite()) && status != QpStatus::Infeasible {
            self.u.copy_from_slice(&sol.x[..n]);
            self.y.copy_from_slice(&y);
            self.s.iter_mut().for_each(|s| *s = 0.0);
            for i in 0..m {
                if let Some(j) = soft[i] {
                    self.s[i] = sol.x[n + j].max(0.0);
                }
            }
        }
        if status == QpStatus::Solved
            && kkt_residual(&self.problem, f, lo, hi, &self.u, &self.y, &self.s) > tol
        {
            status = QpStatus::Inaccurate;
        }
        let active =
            self.problem
                .active_rows(&self.u, &self.s, lo, hi, self.settings.active_tolerance);
        SolveInfo {
            status,
            iterations: sol.iterations,
            active_rows: active,
        }
    }

    fn problem(&self) -> &QpProblem {
        &self.problem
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
        self.u.iter_mut().for_each(|x| *x = 0.0);
    }

    fn update_rows(&mut self, g: &DMatrix<f64>) -> Result<(), QpError> {
        if g.shape() != self.problem.g.shape() {
            return Err(QpError::Shape {
                what: "new G must have the shape of the old one",
            });
        }
        check_matrix("G", g)?;
        self.problem.g.copy_from(g);
        Ok(())
    }
}

fn dense_upper_to_csc(p: &DMatrix<f64>) -> CscMatrix<f64> {
    let n = p.ncols();
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..n {
        for i in 0..=j {
            if p[(i, j)] != 0.0 {
                rowval.push(i);
                nzval.push(p[(i, j)]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(p.nrows(), n, colptr, rowval, nzval)
}
