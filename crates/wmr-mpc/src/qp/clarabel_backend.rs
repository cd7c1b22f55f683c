//! The reference backend: the interior-point solver Clarabel (pure Rust).
//!
//! Each solve builds the conic form of the QP and solves it from scratch
//! (Clarabel has no warm start). Soft rows get an explicit slack variable;
//! rows with an infinite bound side are left out; a hard row with equal
//! bounds becomes an equality (zero cone). It allocates on every solve: it is
//! the accuracy reference and the fallback of the project, not the fast path.
//!
//! With [`ClarabelSettings::reuse`] the Clarabel solver of the last solve is
//! kept, and while the conic layout (which hard rows are equalities, which
//! bound sides are finite) stays the same, a solve only passes the new
//! linear cost and right-hand side through Clarabel's data-update API
//! (`update_q`, `update_b`: no new set-up, symbolic factorization or
//! equilibration) and solves again; a changed layout or `update_rows`
//! builds it anew.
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
    /// Keep Clarabel's solver between solves and update only `q` and `b`
    /// (module docs). Default `false`.
    pub reuse: bool,
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        ClarabelSettings {
            tolerance: 1e-13,
            max_iterations: 200,
            active_tolerance: 1e-7,
            check_tolerance: 1e-7,
            reuse: false,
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
    /// The conic rows of this solve and of the kept solver.
    layout: Vec<Conic>,
    kept: Option<Kept>,
    /// Solves that built a new Clarabel solver.
    builds: usize,
}

/// What a conic row holds: the upper or lower side of row `i`, row `i` as
/// an equality, or the sign constraint of slack `j`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Conic {
    Equal(usize),
    Upper(usize),
    Lower(usize),
    Slack(usize),
}

/// A Clarabel solver kept for [`ClarabelSettings::reuse`], its layout and
/// the buffers of `q` and `b`.
struct Kept {
    solver: DefaultSolver<f64>,
    layout: Vec<Conic>,
    q: Vec<f64>,
    b: Vec<f64>,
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
            layout: Vec::with_capacity(2 * m + n),
            kept: None,
            builds: 0,
        })
    }

    /// How many solves built a new Clarabel solver (with
    /// [`ClarabelSettings::reuse`]: the first and those whose layout changed).
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// The conic rows for bounds `lo`, `hi` into `self.layout`: equalities
    /// (hard rows with `lo = hi`), then the finite sides of the other rows,
    /// then the slacks' sign rows.
    fn write_layout(&mut self, lo: &[f64], hi: &[f64]) {
        self.layout.clear();
        let soft = &self.problem.soft;
        for i in 0..lo.len() {
            if soft[i].is_none() && lo[i] == hi[i] {
                self.layout.push(Conic::Equal(i));
            }
        }
        for i in 0..lo.len() {
            if soft[i].is_some() || lo[i] != hi[i] {
                if hi[i].is_finite() {
                    self.layout.push(Conic::Upper(i));
                }
                if lo[i].is_finite() {
                    self.layout.push(Conic::Lower(i));
                }
            }
        }
        let k = soft.iter().flatten().count();
        self.layout.extend((0..k).map(Conic::Slack));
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

impl ClarabelQp {
    /// A Clarabel solver for the conic form of `self.layout` (`soft`: the
    /// slack index of each row, `nv` variables), right-hand side zero.
    fn build(&self, soft: &[Option<usize>], nv: usize) -> Result<Kept, QpStatus> {
        let n = self.problem.num_variables();
        let mut p = DMatrix::<f64>::zeros(nv, nv);
        p.view_mut((0, 0), (n, n)).copy_from(&self.problem.h);
        for (i, pen) in self.problem.soft.iter().enumerate() {
            if let (Some(pen), Some(j)) = (pen, soft[i]) {
                p[(n + j, n + j)] = pen.quadratic;
            }
        }
        let p_csc = dense_upper_to_csc(&p);
        let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
        let g = &self.problem.g;
        for (r, c) in self.layout.iter().enumerate() {
            let (i, sign) = match *c {
                Conic::Equal(i) | Conic::Upper(i) => (i, 1.0),
                Conic::Lower(i) => (i, -1.0),
                Conic::Slack(j) => {
                    ii.push(r);
                    jj.push(n + j);
                    vv.push(-1.0);
                    continue;
                }
            };
            for j in (0..n).filter(|&j| g[(i, j)] != 0.0) {
                ii.push(r);
                jj.push(j);
                vv.push(sign * g[(i, j)]);
            }
            if let (Some(j), false) = (soft[i], matches!(c, Conic::Equal(_))) {
                ii.push(r);
                jj.push(n + j);
                vv.push(-1.0);
            }
        }
        let rows = self.layout.len();
        let a = CscMatrix::new_from_triplets(rows, nv, ii, jj, vv);
        let eq = self
            .layout
            .iter()
            .filter(|c| matches!(c, Conic::Equal(_)))
            .count();
        let mut cones = Vec::new();
        if eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(eq));
        }
        if rows > eq {
            cones.push(SupportedConeT::NonnegativeConeT(rows - eq));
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
            input_sparse_dropzeros: false,
            ..DefaultSettings::default()
        };
        let (q, b) = (vec![0.0; nv], vec![0.0; rows]);
        let solver = DefaultSolver::new(&p_csc, &q, &a, &b, &cones, settings)
            .map_err(|_| QpStatus::NumericalError)?;
        Ok(Kept {
            solver,
            layout: self.layout.clone(),
            q,
            b,
        })
    }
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
        let nv = n + k;
        self.write_layout(lo, hi);
        let reuse = self.settings.reuse
            && self
                .kept
                .as_ref()
                .is_some_and(|kept| kept.layout == self.layout);
        if !reuse {
            match self.build(&soft, nv) {
                Ok(kept) => self.kept = Some(kept),
                Err(status) => return report(status),
            }
            self.builds += 1;
        }
        let Some(kept) = self.kept.as_mut() else {
            return report(QpStatus::NumericalError);
        };
        kept.q[..n].copy_from_slice(f);
        for (i, pen) in self.problem.soft.iter().enumerate() {
            if let (Some(pen), Some(j)) = (pen, soft[i]) {
                kept.q[n + j] = pen.linear;
            }
        }
        for (r, c) in self.layout.iter().enumerate() {
            kept.b[r] = match *c {
                Conic::Equal(i) | Conic::Upper(i) => hi[i],
                Conic::Lower(i) => -lo[i],
                Conic::Slack(_) => 0.0,
            };
        }
        let solver = &mut kept.solver;
        if solver.update_q(&kept.q).is_err() || solver.update_b(&kept.b).is_err() {
            return report(QpStatus::NumericalError);
        }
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
        for (r, c) in self.layout.iter().enumerate() {
            match *c {
                Conic::Equal(i) | Conic::Upper(i) => y[i] += sol.z[r],
                Conic::Lower(i) => y[i] -= sol.z[r],
                Conic::Slack(_) => {}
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
        self.kept = None;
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

#[cfg(test)]
mod tests {
    use super::*;
    use wmr_qp::SoftPenalty;

    /// With `reuse` the kept solver, given only new `q` and `b`, returns
    /// the solutions of a solver built afresh for every solve, and builds
    /// again only when the layout changes.
    #[test]
    fn reuse_solves_like_a_fresh_set_up() {
        let n = 4;
        let h = DMatrix::from_fn(n, n, |i, j| if i == j { 2.0 } else { 0.3 });
        let mut g = DMatrix::zeros(n + 1, n);
        for i in 0..n {
            g[(i, i)] = 1.0;
            g[(n, i)] = 1.0;
        }
        let mut soft = vec![None; n + 1];
        soft[n] = Some(SoftPenalty {
            linear: 2.0,
            quadratic: 1.0,
        });
        let problem = QpProblem { h, g, soft };
        let reuse = ClarabelSettings {
            reuse: true,
            ..ClarabelSettings::default()
        };
        let mut kept = ClarabelQp::new(&problem, reuse).unwrap();
        for step in 0..8 {
            let t = step as f64;
            let f: Vec<f64> = (0..n).map(|i| (t + i as f64).sin() * 3.0).collect();
            let mut lo = vec![-0.5 - 0.1 * t; n + 1];
            let mut hi = vec![0.5 + 0.05 * t; n + 1];
            lo[n] = -0.4;
            hi[n] = 0.4;
            if step == 5 {
                // An equality row: a new layout.
                lo[1] = 0.2;
                hi[1] = 0.2;
            }
            let a = kept.solve(&f, &lo, &hi);
            let mut fresh = ClarabelQp::new(&problem, ClarabelSettings::default()).unwrap();
            let b = fresh.solve(&f, &lo, &hi);
            assert_eq!((a.status, b.status), (QpStatus::Solved, QpStatus::Solved));
            for (x, y) in kept.solution().iter().zip(fresh.solution()) {
                assert!((x - y).abs() < 1e-9, "step {step}: {x} vs {y}");
            }
            assert!(
                kkt_residual(
                    &problem,
                    &f,
                    &lo,
                    &hi,
                    kept.solution(),
                    kept.multipliers(),
                    kept.slacks()
                ) < 1e-9
            );
        }
        // The first solve, the equality step and the step after it.
        assert_eq!(kept.builds(), 3);
    }
}
