//! What the fuzz targets (`fuzz/fuzz_targets/*.rs`, by `#[path]`) and the
//! property tests (`tests/fuzz_properties.rs`) run on one input. Every
//! function here must never panic for any input; a panic with a message
//! starting `finding:` is a property that failed (a real bug).

#![allow(dead_code)]

use nalgebra::DMatrix;
use wmr_mpc::qp::{
    kkt_residual, ClarabelQp, ClarabelSettings, DualActiveSet, DualActiveSetSettings, QpProblem,
    QpSolver, QpStatus, SoftPenalty,
};
use wmr_mpc::scenario::Scenario;

/// Most control steps a scenario input runs.
pub const MAX_STEPS: f64 = 5.0;

/// Parses `text` as a scenario; if it is valid, builds its reference,
/// controller and closed loop and runs at most [`MAX_STEPS`] control steps
/// (`duration` is cut to `min(duration, 5 dt)`). Returns the steps run, or
/// the error of parsing, validation or set-up.
pub fn run_scenario(text: &str) -> Result<usize, wmr_mpc::Error> {
    let mut scenario = Scenario::from_toml(text)?;
    let dt = scenario.controller.mpc.dt;
    scenario.duration = scenario.duration.min(MAX_STEPS * dt);
    let sim = scenario.simulate()?;
    Ok(sim.records.len())
}

/// Reads fuzz bytes as small choices; past the end every read is 0.
pub struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Bytes<'a> {
    /// A reader of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data, pos: 0 }
    }

    /// The next byte (0 past the end).
    pub fn byte(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }

    /// A number in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        self.byte() as usize % n
    }

    /// One of `items`.
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }

    /// A coefficient: 0 with probability 1/8, else a multiple of 1/16 in
    /// `[-8, 8)`.
    pub fn coef(&mut self) -> f64 {
        let b = self.byte();
        if b < 32 {
            0.0
        } else {
            (b as i8) as f64 / 16.0
        }
    }
}

/// What one QP input did (for statistics).
#[derive(Clone, Copy, Debug, Default)]
pub struct QpOutcome {
    /// Solves with each status: solved, max iterations, infeasible,
    /// numerical error, invalid data.
    pub statuses: [u32; 5],
    /// Largest KKT residual of a `Solved` solve.
    pub worst_residual: f64,
    /// Largest ratio of the KKT residual to its threshold.
    pub worst_ratio: f64,
    /// Condition number of `H`.
    pub condition: f64,
}

fn status_index(s: QpStatus) -> usize {
    match s {
        QpStatus::Solved => 0,
        QpStatus::MaxIterations => 1,
        QpStatus::Infeasible => 2,
        QpStatus::NumericalError => 3,
        _ => 4,
    }
}

/// The KKT threshold of a solve: `max(1e-9, 1e-13 cond(H) A Y)` with the
/// cancellation factor `A = max(1, max_j (1 + |u0_j| + c) / (1 + |u_j|))` and the
/// multiplier factor `Y = max(1, |y|)`, where `u0 = -H^-1 f` is the
/// unconstrained minimiser, `u` the solution, `y` the multipliers,
/// `c = sum_i |y_i| |G_i| / lambda_min(H)` bounds the terms of
/// `H^-1 G' y`, and `|.|` are max norms (`|G_i|` the row's 2-norm).
///
/// [`kkt_residual`] is relative (each entry scaled by `1 +` the size of its
/// terms). A
/// backward-stable solve leaves it at a few `u_r` (`u_r = 1.1e-16`) for
/// stationarity, and at about `u_r cond(H)` for the row values `G u` of
/// the working rows. A dual method forms `u = u0 - H^-1 G' y`: when the
/// solution is much smaller than the terms of that sum (a far unconstrained
/// minimiser, large multipliers), the sum cancels and their rounding is
/// left in `u` as an absolute error, amplified by `A` against the scale
/// the residual is measured in. The complementarity term of the residual,
/// `|G_i u - b_i| |y_i| / (1 + sum_j |G_ij u_j| + |b_i|)`, multiplies that
/// rounding by the
/// multiplier itself: `Y`. `1e-13` is `u_r` with a safety factor of about
/// 1000 for the dimension (n <= 12), the dual steps and the refinement (the
/// worst case seen, an H = 1e-6 problem, needs 160); the floor `1e-9` is what
/// the solver's own tests demand of well-conditioned problems. A wrong
/// active set or a wrong multiplier gives residuals of order one, far above.
pub fn kkt_threshold(problem: &QpProblem, condition: f64, u0: &[f64], u: &[f64], y: &[f64]) -> f64 {
    let max = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let h = &problem.h;
    let lambda_min = nalgebra::SymmetricEigen::new(h.clone()).eigenvalues.min();
    let c: f64 = (0..problem.num_rows())
        .map(|i| y[i].abs() * problem.g.row(i).norm())
        .sum::<f64>()
        / lambda_min;
    let amplification = u0
        .iter()
        .zip(u)
        .map(|(a, b)| (1.0 + a.abs() + c) / (1.0 + b.abs()))
        .fold(1.0, f64::max);
    let multipliers = max(y).max(1.0);
    (1e-13 * condition * amplification * multipliers).max(1e-9)
}

/// One QP input: a small problem made from `data` (n in 1..=12 variables,
/// m in 0..=30 rows, `H = L L' + eps I`, rows random, unit, zero, copies,
/// negated or scaled copies and sums of earlier rows, hard or soft), set up
/// with settings from `data`, then solved up to 6 times with new costs and
/// bounds (finite, one-sided, infinite, equal, reversed; now and then a NaN)
/// and now and then new rows. Panics with `finding: ...` when a `Solved`
/// solve has a KKT residual above [`kkt_threshold`], when a problem without
/// hard rows is called infeasible, when an `Infeasible` verdict is
/// contradicted by a Clarabel solution that passes the KKT check (if
/// `check_infeasible`: the solver still fails that on some problems with
/// parallel hard rows, see docs/fuzzing.md), or when a NaN in the data is
/// not reported as invalid.
pub fn run_qp(data: &[u8], check_infeasible: bool) -> QpOutcome {
    let mut r = Bytes::new(data);
    let n = 1 + r.below(12);
    let m = r.below(31);
    // H = L L' + eps I with eps relative to the size of L L'.
    let mut l = DMatrix::zeros(n, n);
    for i in 0..n {
        for j in 0..=i {
            l[(i, j)] = r.coef();
        }
    }
    let llt = &l * l.transpose();
    let scale = 1.0 + (0..n).map(|i| llt[(i, i)]).fold(0.0, f64::max);
    let eps = scale * r.pick(&[1.0, 1e-2, 1e-4, 1e-6]);
    let mut h = llt + DMatrix::identity(n, n) * eps;
    h = (&h + h.transpose()) * 0.5;
    let eig = nalgebra::SymmetricEigen::new(h.clone()).eigenvalues;
    let condition = eig.max() / eig.min();
    let mut g = DMatrix::zeros(m, n);
    let soft: Vec<Option<SoftPenalty>> = (0..m)
        .map(|_| {
            if r.byte() < 160 {
                None
            } else {
                Some(SoftPenalty {
                    linear: r.pick(&[1e-2, 1.0, 1e2, 1e4]),
                    quadratic: r.pick(&[0.0, 0.0, 1.0, 10.0]),
                })
            }
        })
        .collect();
    for i in 0..m {
        fill_row(&mut r, &mut g, i);
    }
    let mut problem = QpProblem { h, g, soft };
    let settings = DualActiveSetSettings {
        warm_start: !r.byte().is_multiple_of(4),
        seed_simple_bounds: r.byte().is_multiple_of(2),
        shift_stride: r.pick(&[0, 0, 1, 2]),
        shift_block: r.pick(&[0, 0, 3, 5]),
        ..DualActiveSetSettings::default()
    };
    let mut solver = match DualActiveSet::new(&problem, settings) {
        Ok(s) => s,
        // H is positive definite by construction; only a failed Cholesky
        // of a badly scaled H may refuse it.
        Err(_) => return QpOutcome::default(),
    };
    let any_hard = problem.soft.iter().any(Option::is_none);
    let chol = nalgebra::Cholesky::new(problem.h.clone());
    let mut out = QpOutcome {
        condition,
        ..QpOutcome::default()
    };
    let solves = 1 + r.below(6);
    let mut f = vec![0.0; n];
    let mut lo = vec![0.0; m];
    let mut hi = vec![0.0; m];
    for k in 1..=solves {
        if m > 0 && r.byte() < 40 {
            // New values of a few rows, the same soft pattern.
            for _ in 0..1 + r.below(3) {
                let i = r.below(m);
                fill_row(&mut r, &mut problem.g, i);
            }
            if solver.update_rows(&problem.g).is_err() {
                panic!("finding: update_rows refused finite rows of the right shape");
            }
        }
        let f_scale = r.pick(&[1.0, 10.0, 100.0, 0.1]);
        for x in f.iter_mut() {
            *x = f_scale * r.coef();
        }
        let mut nan = false;
        for i in 0..m {
            let (a, b) = (4.0 * r.coef(), 4.0 * r.coef());
            let (l_i, h_i) = match r.below(9) {
                0 => (f64::NEG_INFINITY, f64::INFINITY),
                1 => (a, f64::INFINITY),
                2 => (f64::NEG_INFINITY, a),
                3 => (a, a),
                4 | 5 => (a.min(b), a.max(b)),
                6 => (a.max(b), a.min(b)),
                7 => (a, a + 1e-12),
                _ => (a.min(b) - 10.0, a.max(b) + 10.0),
            };
            lo[i] = l_i;
            hi[i] = h_i;
        }
        if m > 0 && r.byte() == 255 {
            lo[r.below(m)] = f64::NAN;
            nan = true;
        }
        let info = solver.solve(&f, &lo, &hi);
        out.statuses[status_index(info.status)] += 1;
        if nan {
            assert_eq!(
                info.status,
                QpStatus::InvalidData,
                "finding: a NaN bound gave {:?}",
                info.status
            );
            continue;
        }
        let (u, y, s) = (solver.solution(), solver.multipliers(), solver.slacks());
        match info.status {
            QpStatus::Solved => {
                let u0: Vec<f64> = match &chol {
                    Some(c) => c
                        .solve(&nalgebra::DVector::from_column_slice(&f))
                        .iter()
                        .map(|x| -x)
                        .collect(),
                    None => vec![0.0; n],
                };
                let tol = kkt_threshold(&problem, condition, &u0, u, y);
                let res = kkt_residual(&problem, &f, &lo, &hi, u, y, s);
                out.worst_residual = out.worst_residual.max(res);
                out.worst_ratio = out.worst_ratio.max(res / tol);
                assert!(
                    res <= tol,
                    "finding: KKT residual {res:e} > {tol:e} (cond(H) = {condition:e}), \
                     solve {k} of {solves}\n{}",
                    describe(&problem, solver.settings(), &f, &lo, &hi, u, y, s)
                );
            }
            QpStatus::Infeasible => {
                assert!(any_hard, "finding: infeasible without hard rows");
                // A Clarabel solution that passes the KKT check proves the
                // problem feasible.
                let reference = ClarabelQp::new(&problem, ClarabelSettings::default());
                if let (true, Ok(mut reference)) = (check_infeasible, reference) {
                    if reference.solve(&f, &lo, &hi).status == QpStatus::Solved {
                        let res = kkt_residual(
                            &problem,
                            &f,
                            &lo,
                            &hi,
                            reference.solution(),
                            reference.multipliers(),
                            reference.slacks(),
                        );
                        assert!(
                            res > 1e-7,
                            "finding: infeasible, but Clarabel solves it (KKT {res:e}), \
                             solve {k} of {solves}\n{}\nClarabel: u = {:?}",
                            describe(&problem, solver.settings(), &f, &lo, &hi, u, y, s),
                            reference.solution()
                        );
                    }
                }
            }
            QpStatus::InvalidData => panic!("finding: invalid data reported for finite data"),
            _ => {}
        }
    }
    out
}

/// Row `i` of `g` from the bytes: random, unit, zero, or made of earlier rows.
fn fill_row(r: &mut Bytes, g: &mut DMatrix<f64>, i: usize) {
    let n = g.ncols();
    let kind = r.below(8);
    let (a, b) = (r.below(i.max(1)), r.below(i.max(1)));
    for c in 0..n {
        g[(i, c)] = 0.0;
    }
    match kind {
        0..=2 => {
            for c in 0..n {
                g[(i, c)] = r.coef();
            }
        }
        3 => g[(i, r.below(n))] = r.pick(&[1.0, -1.0, 2.0, 0.5]),
        4 => {}
        5 | 6 if i > 0 => {
            let k = r.pick(&[1.0, -1.0, 2.0, -0.5, 3.0]);
            for c in 0..n {
                g[(i, c)] = k * g[(a, c)];
            }
        }
        7 if i > 0 => {
            for c in 0..n {
                g[(i, c)] = g[(a, c)] + g[(b, c)];
            }
        }
        _ => g[(i, r.below(n))] = 1.0,
    }
}

/// The data of a solve, for a reproducer.
#[allow(clippy::too_many_arguments)]
pub fn describe(
    problem: &QpProblem,
    settings: &DualActiveSetSettings,
    f: &[f64],
    lo: &[f64],
    hi: &[f64],
    u: &[f64],
    y: &[f64],
    s: &[f64],
) -> String {
    let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
            .collect()
    };
    format!(
        "settings = {settings:?}\nH = {:?}\nG = {:?}\nsoft = {:?}\nf = {f:?}\nlo = {lo:?}\nhi = {hi:?}\n\
         u = {u:?}\ny = {y:?}\ns = {s:?}",
        rows(&problem.h),
        rows(&problem.g),
        problem.soft
    )
}
