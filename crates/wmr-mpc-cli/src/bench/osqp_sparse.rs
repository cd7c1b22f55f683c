//! OSQP on the per-axis QP in the sparse state-space MPC form (the form
//! OSQP's documentation recommends for MPC), the same QP as the condensed
//! one of [`super::osqp_backend`].
//!
//! Variables `x = (z_0, ..., z_N, u_0, ..., u_{N-1}, s)`: the states of the
//! double integrator `z_{j+1} = A z_j + B u_j` (`A`, `B` of
//! [`Condensed`]), the inputs and the slacks of the soft rows. Cost
//! `1/2 sum_{j=1}^{N} z_j' Q_j z_j + 1/2 r |u|^2 + q_u' u` plus the soft
//! penalties `rho1 s_j + 1/2 rho2 s_j^2`: `P` is block diagonal (`0` on
//! `z_0`, the weights `Q_j` of [`Condensed::weights`], `r`, `rho2`). With
//! `Z = Psi z_0 + Theta U` this is the condensed cost
//! `1/2 U' H U + (F z_0 + q_u)' U`, so `q_u = f - F z_0` (`F` =
//! [`Condensed::cost_gain`]); it is zero in the error formulation (to
//! rounding) and carries the reference term in the literal one.
//!
//! Rows of `A`, in this order: `z_0 = z_0,measured` (2 equality rows,
//! `l = u`), the dynamics `z_{j+1} - A z_j - B u_j = 0` (2N equality rows),
//! then one row per row of the condensed `G`: an input row (`G` row `e_i`)
//! becomes `u_i` with the same bounds; an output row (`G` row = row `rho`
//! of `Theta`, a component of `z_{j+1}`) becomes that state component with
//! bounds shifted by `(Psi z_0)_rho` (the condensed bounds are the output
//! bounds minus the free response), plus `+s_j` when soft; then the upper
//! sides of the soft rows (`-s_j`) and `s_j >= 0`, as in the condensed
//! wrapper. Set up once; per solve only `q` and `(l, u)` change
//! (`update_lin_cost`, `update_bounds`), warm-started; settings, statuses
//! and multipliers as in [`super::osqp_backend`] (the multiplier of a
//! state row is that of the condensed row it replaces).

use nalgebra::{DMatrix, Vector2};
use osqp::{Problem, Settings};
use wmr_mpc::mpc::prediction::Condensed;
use wmr_mpc::qp::{QpError, QpProblem, QpSolver, QpStatus, SolveInfo};

use super::osqp_backend::{
    new_problem, settings, solve_into, write_bounds, Outputs, ACTIVE_TOLERANCE, OSQP_INFINITY,
};

/// What a row of the condensed `G` constrains in the sparse form.
#[derive(Clone, Copy, Debug)]
enum RowKind {
    /// Input `u_i`.
    Input(usize),
    /// Row `rho` of `Theta`: component `rho % 2` of `z_{rho / 2 + 1}`.
    State(usize),
}

/// OSQP on the sparse form; see the module docs. Set the initial state
/// with [`set_initial_state`](Self::set_initial_state) before each solve.
pub struct OsqpSparse {
    problem: QpProblem,
    n: usize,
    kinds: Vec<RowKind>,
    slack: Vec<Option<usize>>,
    /// `Psi` (2N x 2) and `F` (N x 2).
    psi: DMatrix<f64>,
    cost_gain: DMatrix<f64>,
    z0: Vector2<f64>,
    solver: Problem,
    q: Vec<f64>,
    l: Vec<f64>,
    u: Vec<f64>,
    zero_x: Vec<f64>,
    zero_y: Vec<f64>,
    sol_u: Vec<f64>,
    sol_y: Vec<f64>,
    sol_s: Vec<f64>,
}

/// Index of `z_j`'s first component in OSQP's `x`.
fn state(j: usize) -> usize {
    2 * j
}

impl OsqpSparse {
    /// Sets OSQP up for the sparse form of `problem`, the condensed QP of
    /// `condensed`, at `eps_abs = eps_rel = eps`. Refuses a `G` row that is
    /// neither a unit row nor a row of `Theta`.
    pub fn new(problem: &QpProblem, condensed: &Condensed, eps: f64) -> Result<Self, QpError> {
        Self::with_settings(problem, condensed, settings(eps))
    }

    /// [`new`](Self::new) with OSQP settings of one's own.
    fn with_settings(
        problem: &QpProblem,
        condensed: &Condensed,
        settings: Settings,
    ) -> Result<Self, QpError> {
        problem.check()?;
        let n = condensed.horizon;
        let m = problem.num_rows();
        if problem.num_variables() != n {
            return Err(QpError::Shape {
                what: "the condensed QP must have N variables",
            });
        }
        let kinds = (0..m)
            .map(|i| row_kind(&problem.g, &condensed.theta, i))
            .collect::<Option<Vec<_>>>()
            .ok_or(QpError::Shape {
                what: "a row of G is neither an input nor a row of Theta",
            })?;
        let mut k = 0;
        let slack: Vec<Option<usize>> = problem
            .soft
            .iter()
            .map(|p| {
                p.map(|_| {
                    k += 1;
                    k - 1
                })
            })
            .collect();
        // 2 (N + 1) states before u; 2 + 2N equality rows before the rows of G.
        let (nx, u_at) = (2 * (n + 1), 2 * (n + 1));
        let s_at = u_at + n;
        let nv = s_at + k;
        let g_at = 2 + 2 * n;
        let rows = g_at + m + 2 * k;
        let mut p = DMatrix::<f64>::zeros(nv, nv);
        let mut a = DMatrix::<f64>::zeros(rows, nv);
        let mut q = vec![0.0; nv];
        for (j, w) in condensed.weights.iter().enumerate() {
            p.view_mut((state(j + 1), state(j + 1)), (2, 2))
                .copy_from(w);
        }
        for i in 0..n {
            p[(u_at + i, u_at + i)] = condensed.r;
        }
        a[(0, 0)] = 1.0;
        a[(1, 1)] = 1.0;
        for j in 0..n {
            for r in 0..2 {
                let row = 2 + 2 * j + r;
                a[(row, state(j + 1) + r)] = 1.0;
                for c in 0..2 {
                    a[(row, state(j) + c)] = -condensed.a[(r, c)];
                }
                a[(row, u_at + j)] = -condensed.b[r];
            }
        }
        for (i, kind) in kinds.iter().enumerate() {
            let col = match *kind {
                RowKind::Input(c) => u_at + c,
                RowKind::State(rho) => state(rho / 2 + 1) + rho % 2,
            };
            a[(g_at + i, col)] = 1.0;
            if let (Some(j), Some(pen)) = (slack[i], problem.soft[i]) {
                p[(s_at + j, s_at + j)] = pen.quadratic;
                q[s_at + j] = pen.linear;
                a[(g_at + i, s_at + j)] = 1.0;
                a[(g_at + m + j, col)] = 1.0;
                a[(g_at + m + j, s_at + j)] = -1.0;
                a[(g_at + m + k + j, s_at + j)] = 1.0;
            }
        }
        let mut l = vec![-OSQP_INFINITY; rows];
        let mut u = vec![OSQP_INFINITY; rows];
        l[..nx].fill(0.0);
        u[..nx].fill(0.0);
        l[g_at + m + k..].fill(0.0);
        let solver = new_problem(&p, &q, &a, (&l, &u), &settings)?;
        Ok(OsqpSparse {
            problem: problem.clone(),
            n,
            kinds,
            slack,
            psi: condensed.psi.clone(),
            cost_gain: condensed.cost_gain(),
            z0: Vector2::zeros(),
            solver,
            q,
            l,
            u,
            zero_x: vec![0.0; nv],
            zero_y: vec![0.0; rows],
            sol_u: vec![0.0; n],
            sol_y: vec![0.0; m],
            sol_s: vec![0.0; m],
        })
    }

    /// The QP's initial state `z_0` for the next solve.
    pub fn set_initial_state(&mut self, z0: [f64; 2]) {
        self.z0 = Vector2::from(z0);
    }
}

/// What row `i` of `g` is: a unit row, or (exactly) a row of `theta`.
fn row_kind(g: &DMatrix<f64>, theta: &DMatrix<f64>, i: usize) -> Option<RowKind> {
    let row = g.row(i);
    let nonzero: Vec<usize> = (0..row.len()).filter(|&c| row[c] != 0.0).collect();
    if let [c] = nonzero[..] {
        if row[c] == 1.0 {
            return Some(RowKind::Input(c));
        }
    }
    (0..theta.nrows())
        .find(|&rho| theta.row(rho) == row)
        .map(RowKind::State)
}

impl QpSolver for OsqpSparse {
    fn name(&self) -> &'static str {
        "osqp-sparse"
    }

    fn solve(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> SolveInfo {
        let (n, m) = (self.n, self.sol_y.len());
        let report = |status| SolveInfo {
            status,
            iterations: 0,
            active_rows: 0,
        };
        if f.len() != n || lo.len() != m || hi.len() != m {
            return report(QpStatus::InvalidData);
        }
        let z0 = self.z0;
        if f.iter().chain(z0.iter()).any(|x| !x.is_finite())
            || lo.iter().chain(hi).any(|x| x.is_nan())
        {
            return report(QpStatus::InvalidData);
        }
        // 2 + 2N equality rows before the rows of G; 2 (N + 1) states before u.
        let (g_at, u_at) = (2 * (n + 1), 2 * (n + 1));
        let (psi, kinds) = (&self.psi, &self.kinds);
        let shift = |i: usize| match kinds[i] {
            RowKind::Input(_) => 0.0,
            RowKind::State(rho) => psi[(rho, 0)] * z0[0] + psi[(rho, 1)] * z0[1],
        };
        if let Err(status) = write_bounds(
            &self.slack,
            (lo, hi),
            shift,
            g_at,
            (&mut self.l, &mut self.u),
        ) {
            return report(status);
        }
        for c in 0..2 {
            self.l[c] = z0[c];
            self.u[c] = z0[c];
        }
        for i in 0..n {
            self.q[u_at + i] =
                f[i] - self.cost_gain[(i, 0)] * z0[0] - self.cost_gain[(i, 1)] * z0[1];
        }
        self.solver.update_lin_cost(&self.q);
        self.solver.update_bounds(&self.l, &self.u);
        let out = Outputs {
            slack: &self.slack,
            u_at,
            s_at: u_at + n,
            row_at: g_at,
            u: &mut self.sol_u,
            y: &mut self.sol_y,
            s: &mut self.sol_s,
        };
        let (status, iterations) = solve_into(&mut self.solver, out);
        let active_rows =
            self.problem
                .active_rows(&self.sol_u, &self.sol_s, lo, hi, ACTIVE_TOLERANCE);
        SolveInfo {
            status,
            iterations,
            active_rows,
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

    fn update_rows(&mut self, _g: &DMatrix<f64>) -> Result<(), QpError> {
        Err(QpError::Shape {
            what: "the sparse form's rows follow from the prediction and cannot be replaced",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::instances::{record, Class, Recording};
    use super::super::osqp_backend::OsqpQp;
    use super::super::timing::exact_solutions;
    use super::*;
    use wmr_mpc::mpc::Formulation;

    /// Replays `rec` through the sparse form and the condensed form (both
    /// OSQP at `1e-8`, warm-started as in the bench; the sparse form with
    /// up to 10^5 iterations, as at OSQP's default 4000 a few of its solves
    /// stop `inaccurate` up to 1e-4 away, which the bench reports) and
    /// checks, on every instance it reports `Solved`, that the sparse form's
    /// inputs are the exact solution (the project's solver, KKT-checked) to
    /// `1e-6`, and its first input that of the condensed form to `1e-6`
    /// where that one is `Solved` too: the same QP. At least 75 % of the
    /// sparse form's solves must be `Solved` (the others, `max_iterations`
    /// or `inaccurate`, are up to about 1e-4 off, as are the condensed
    /// form's unsolved ones; the bench counts them).
    fn same_qp(rec: &Recording, what: &str) {
        let exact = exact_solutions(rec).unwrap();
        let mut sparse: Vec<_> = rec
            .problems
            .iter()
            .zip(&rec.condensed)
            .map(|(p, c)| {
                let s = settings(1e-8).max_iter(100_000);
                OsqpSparse::with_settings(p, c, s).unwrap()
            })
            .collect();
        let mut dense: Vec<_> = rec
            .problems
            .iter()
            .map(|p| OsqpQp::with_tolerance(p, 1e-8).unwrap())
            .collect();
        let (mut active, mut solved) = (0, [0, 0]);
        for (i, inst) in rec.instances.iter().enumerate() {
            let (s, d) = (
                &mut sparse[i % rec.problems.len()],
                &mut dense[i % rec.problems.len()],
            );
            s.set_initial_state(inst.z0.unwrap());
            let a = s.solve(&inst.f, &inst.lo, &inst.hi);
            let b = d.solve(&inst.f, &inst.lo, &inst.hi);
            solved[0] += usize::from(a.status == QpStatus::Solved);
            solved[1] += usize::from(b.status == QpStatus::Solved);
            active += usize::from(exact.active[i]);
            let (u0, v0) = (s.solution()[0], d.solution()[0]);
            assert!(
                a.status != QpStatus::Solved
                    || b.status != QpStatus::Solved
                    || (u0 - v0).abs() < 1e-6,
                "{what} #{i}: sparse {u0} ({:?}), dense {v0}",
                a.status
            );
            let all = if a.status == QpStatus::Solved {
                usize::MAX
            } else {
                0
            };
            for (x, e) in s.solution().iter().zip(&exact.u[i]).take(all) {
                assert!(
                    (x - e).abs() < 1e-6,
                    "{what} #{i}: {x} vs {e} ({:?})",
                    a.status
                );
            }
        }
        assert!(active > 0, "{what}: no instance with an active row");
        let count = rec.instances.len();
        assert!(
            solved[0] * 4 >= count * 3 && solved[1] > 0,
            "{what}: {solved:?} of {count} solved"
        );
    }

    #[test]
    fn sparse_form_is_the_condensed_qp_on_the_recorded_instances() {
        for class in Class::ALL {
            for n in [10, 20, 50] {
                // 4 s of closed loop (160 QPs); 1.5 s (60) at N = 50, where
                // OSQP's 1e-8 solves of class (a) took 35 of the test's 45 s.
                let seconds = if n == 50 { 1.5 } else { 4.0 };
                let rec = record(&class.scenario(n, seconds)).unwrap();
                same_qp(&rec, &format!("{} N={n}", class.id()));
            }
        }
    }

    /// The literal formulation puts the reference into `f`: the sparse
    /// form's `q_u = f - F z_0` is then not zero.
    #[test]
    fn sparse_form_is_the_condensed_qp_in_the_literal_formulation() {
        let mut s = Class::OutputBounds.scenario(10, 4.0);
        s.controller.mpc.formulation = Formulation::Literal;
        let rec = record(&s).unwrap();
        let inst = &rec.instances[10];
        let f0 = rec.condensed[0].cost_gain() * Vector2::from(inst.z0.unwrap());
        assert!((f0[0] - inst.f[0]).abs() > 1e-3, "q_u is zero");
        same_qp(&rec, "literal");
    }

    #[test]
    fn refuses_a_row_that_is_not_of_the_prediction() {
        let rec = record(&Class::Saturation.scenario(10, 0.2)).unwrap();
        let mut p = rec.problems[0].clone();
        p.g[(0, 1)] = 0.5;
        assert!(OsqpSparse::new(&p, &rec.condensed[0], 1e-3).is_err());
    }
}
