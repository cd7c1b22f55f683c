//! Degenerate problems for the dual active-set solver: duplicate rows,
//! equal bounds, all rows active, linearly dependent active rows, badly
//! scaled rows, infeasible hard rows. Checked by KKT and against Clarabel.

mod common;

use common::{
    clarabel_reference_with, kkt_residual, random_instance, rel_diff, Instance, Rng, INF,
};
use nalgebra::DMatrix;
use wmr_qp::problem::{QpProblem, QpSolver, QpStatus, SoftPenalty};
use wmr_qp::{DualActiveSet, DualActiveSetSettings};

/// Settings variants every degenerate case is solved with.
fn variants() -> [DualActiveSetSettings; 3] {
    let d = DualActiveSetSettings::default();
    [
        d.clone(),
        DualActiveSetSettings {
            seed_simple_bounds: false,
            ..d.clone()
        },
        DualActiveSetSettings {
            warm_start: false,
            ..d
        },
    ]
}

/// Solves with every variant, checks `Solved`, KKT < 1e-9 and the distance
/// to Clarabel < 1e-7 (or < 1e-5 with an objective no worse than
/// Clarabel's). Returns the solution of the default settings.
///
/// Clarabel runs at 1e-14 here: with linearly dependent active rows its
/// iterates converge slowly in `u` (at 1e-12 it is off by ~1e-6).
fn solve_checked(inst: &Instance) -> Vec<f64> {
    let reference = clarabel_reference_with(inst, 1e-14);
    let mut first = None;
    for settings in variants() {
        let mut qp = DualActiveSet::new(&inst.problem, settings).unwrap();
        let info = qp.solve(&inst.f, &inst.lo, &inst.hi);
        assert_eq!(info.status, QpStatus::Solved, "{info:?}");
        let kkt = kkt_residual(inst, qp.solution(), qp.multipliers(), qp.slacks());
        assert!(kkt < 1e-9, "KKT residual {kkt:e}");
        if let Some(r) = &reference {
            // Near Clarabel, or (Clarabel converging slowly) a point that
            // passed the KKT check with an objective no worse than its.
            let d = rel_diff(qp.solution(), r);
            let (ours, theirs) = (objective(inst, qp.solution()), objective(inst, r));
            assert!(
                d < 1e-7 || (d < 1e-5 && ours <= theirs + 1e-12 * (1.0 + theirs.abs())),
                "distance to Clarabel {d:e}, objective {:.15e} vs Clarabel's {:.15e}",
                objective(inst, qp.solution()),
                objective(inst, r)
            );
        }
        first.get_or_insert_with(|| qp.solution().to_vec());
    }
    first.unwrap()
}

/// Cost plus the exact penalty of the soft rows at `u`, and `+inf` if a
/// hard row is violated by more than 1e-9.
fn objective(inst: &Instance, u: &[f64]) -> f64 {
    let p = &inst.problem;
    let n = u.len();
    let mut o = 0.0;
    for i in 0..n {
        o += inst.f[i] * u[i];
        for j in 0..n {
            o += 0.5 * u[i] * p.h[(i, j)] * u[j];
        }
    }
    for r in 0..p.num_rows() {
        let v = row_value(inst, r, u);
        let s = (inst.lo[r] - v).max(v - inst.hi[r]).max(0.0);
        match p.soft[r] {
            None if s > 1e-9 * (1.0 + v.abs()) => return f64::INFINITY,
            None => {}
            Some(pen) => o += pen.linear * s + 0.5 * pen.quadratic * s * s,
        }
    }
    o
}

/// Appends row `r` of the instance again, with bounds shifted by `dlo`, `dhi`.
fn duplicate_row(inst: &mut Instance, r: usize, dlo: f64, dhi: f64) {
    let p = &mut inst.problem;
    let (m, n) = (p.num_rows(), p.num_variables());
    let mut g = DMatrix::zeros(m + 1, n);
    g.rows_mut(0, m).copy_from(&p.g);
    let row = p.g.row(r).clone_owned();
    g.row_mut(m).copy_from(&row);
    p.g = g;
    p.soft.push(p.soft[r]);
    inst.lo.push(inst.lo[r] + dlo);
    inst.hi.push(inst.hi[r] + dhi);
}

/// Appends a row with coefficients `row` and bounds `lo`, `hi`.
fn push_row(inst: &mut Instance, row: &[f64], lo: f64, hi: f64, soft: Option<SoftPenalty>) {
    let p = &mut inst.problem;
    let (m, n) = (p.num_rows(), p.num_variables());
    let mut g = DMatrix::zeros(m + 1, n);
    g.rows_mut(0, m).copy_from(&p.g);
    for (c, v) in row.iter().enumerate() {
        g[(m, c)] = *v;
    }
    p.g = g;
    p.soft.push(soft);
    inst.lo.push(lo);
    inst.hi.push(hi);
}

fn row_value(inst: &Instance, r: usize, u: &[f64]) -> f64 {
    (0..u.len()).map(|c| inst.problem.g[(r, c)] * u[c]).sum()
}

#[test]
fn duplicate_rows_with_equal_and_shifted_bounds() {
    for seed in 0..40 {
        let mut rng = Rng::new(seed);
        let mut inst = random_instance(&mut rng, 8, 6, 10);
        let m = inst.problem.num_rows();
        for _ in 0..6 {
            let r = rng.below(m);
            let shift = if rng.unit() < 0.5 {
                0.0
            } else {
                rng.range(-0.05, 0.05)
            };
            duplicate_row(&mut inst, r, -shift.abs(), shift.abs());
        }
        for _ in 0..3 {
            duplicate_row(&mut inst, rng.below(m), 0.0, 0.0);
        }
        solve_checked(&inst);
    }
}

#[test]
fn many_equal_bound_rows() {
    for seed in 0..40 {
        let mut rng = Rng::new(100 + seed);
        let n = 6;
        let mut inst = random_instance(&mut rng, n, 4, 8);
        // n - 1 of the general rows become equalities at the feasible point.
        let u_f: Vec<f64> = (0..n).map(|_| 0.3 * rng.normal()).collect();
        for r in 4..4 + n - 1 {
            let v = row_value(&inst, r, &u_f);
            inst.lo[r] = v;
            inst.hi[r] = v;
            inst.problem.soft[r] = None;
        }
        // Keep every other row feasible at u_f.
        for r in 0..inst.problem.num_rows() {
            let v = row_value(&inst, r, &u_f);
            inst.lo[r] = inst.lo[r].min(v);
            inst.hi[r] = inst.hi[r].max(v);
        }
        solve_checked(&inst);
    }
}

#[test]
fn all_rows_active() {
    for seed in 0..30 {
        let mut rng = Rng::new(200 + seed);
        let n = 5;
        let mut inst = random_instance(&mut rng, n, 0, n);
        // n independent equalities fix u; duplicates and box rows at u* too.
        let u_star: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        for r in 0..n {
            let v = row_value(&inst, r, &u_star);
            inst.lo[r] = v;
            inst.hi[r] = v;
            inst.problem.soft[r] = None;
        }
        for r in 0..n {
            duplicate_row(&mut inst, r, 0.0, 0.0);
        }
        for c in 0..n {
            let mut e = vec![0.0; n];
            e[c] = 1.0;
            push_row(&mut inst, &e, u_star[c], INF, None);
        }
        let u = solve_checked(&inst);
        assert!(rel_diff(&u, &u_star) < 1e-12);
        let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
        let info = qp.solve(&inst.f, &inst.lo, &inst.hi);
        assert_eq!(info.active_rows as usize, inst.problem.num_rows());
    }
}

#[test]
fn box_rows_all_at_their_bounds() {
    let n = 12;
    let mut rng = Rng::new(7);
    let mut inst = random_instance(&mut rng, n, 0, 0);
    inst.problem.g = DMatrix::identity(n, n);
    inst.problem.soft = vec![None; n];
    // A cost pulling every variable far beyond +-1.
    inst.f = (0..n)
        .map(|i| if i % 2 == 0 { -1e3 } else { 1e3 })
        .collect();
    inst.lo = vec![-1.0; n];
    inst.hi = vec![1.0; n];
    let u = solve_checked(&inst);
    for (i, ui) in u.iter().enumerate() {
        let bound = if i % 2 == 0 { 1.0 } else { -1.0 };
        assert!((ui - bound).abs() < 1e-12, "{ui} vs {bound}");
    }
}

#[test]
fn dependent_rows_active_at_the_solution() {
    for seed in 0..40 {
        let mut rng = Rng::new(300 + seed);
        let n = 7;
        let mut inst = random_instance(&mut rng, n, 5, 10);
        let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
        assert!(qp.solve(&inst.f, &inst.lo, &inst.hi).status.is_solved());
        let u = qp.solution().to_vec();
        let active: Vec<usize> = (0..inst.problem.num_rows())
            .filter(|&r| qp.multipliers()[r] != 0.0)
            .collect();
        if active.len() < 2 {
            continue;
        }
        // Combinations of two active rows, exactly at their value at u.
        for _ in 0..3 {
            let (a, b) = (
                active[rng.below(active.len())],
                active[rng.below(active.len())],
            );
            let (ca, cb) = (rng.range(0.2, 2.0), rng.range(0.2, 2.0));
            let (sa, sb) = (qp.multipliers()[a].signum(), qp.multipliers()[b].signum());
            let row: Vec<f64> = (0..n)
                .map(|c| sa * ca * inst.problem.g[(a, c)] + sb * cb * inst.problem.g[(b, c)])
                .collect();
            let v: f64 = (0..n).map(|c| row[c] * u[c]).sum();
            push_row(&mut inst, &row, -INF, v, None);
        }
        solve_checked(&inst);
    }
}

#[test]
fn badly_scaled_rows_give_the_same_solution() {
    for seed in 0..20 {
        let mut rng = Rng::new(400 + seed);
        let inst = random_instance(&mut rng, 10, 8, 12);
        let u = solve_checked(&inst);
        let mut scaled = inst.clone();
        for r in 0..scaled.problem.num_rows() {
            let s = 10f64.powf(rng.range(-6.0, 6.0));
            for c in 0..10 {
                scaled.problem.g[(r, c)] *= s;
            }
            scaled.lo[r] *= s;
            scaled.hi[r] *= s;
            if let Some(p) = &mut scaled.problem.soft[r] {
                // Same penalty on the unscaled violation.
                p.linear /= s;
                p.quadratic /= s * s;
            }
        }
        let mut qp = DualActiveSet::new(&scaled.problem, DualActiveSetSettings::default()).unwrap();
        assert!(qp
            .solve(&scaled.f, &scaled.lo, &scaled.hi)
            .status
            .is_solved());
        assert!(rel_diff(qp.solution(), &u) < 1e-9);
        let kkt = kkt_residual(&scaled, qp.solution(), qp.multipliers(), qp.slacks());
        assert!(kkt < 1e-9, "KKT residual {kkt:e}");
    }
}

#[test]
fn no_rows() {
    let mut rng = Rng::new(9);
    let inst = random_instance(&mut rng, 6, 0, 0);
    let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
    let info = qp.solve(&inst.f, &[], &[]);
    assert_eq!(
        (info.status, info.iterations, info.active_rows),
        (QpStatus::Solved, 0, 0)
    );
    assert!(kkt_residual(&inst, qp.solution(), &[], &[]) < 1e-12);
}

/// Three half-planes in the plane with an empty intersection.
fn triangle(soft: Option<SoftPenalty>) -> Instance {
    let g = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    Instance {
        problem: QpProblem {
            h: DMatrix::identity(2, 2),
            g,
            soft: vec![soft; 3],
        },
        f: vec![0.3, -0.2],
        lo: vec![0.0, 0.0, -INF],
        hi: vec![INF, INF, -1.0],
    }
}

#[test]
fn infeasible_hard_rows() {
    let inst = triangle(None);
    for settings in variants() {
        let mut qp = DualActiveSet::new(&inst.problem, settings).unwrap();
        assert_eq!(
            qp.solve(&inst.f, &inst.lo, &inst.hi).status,
            QpStatus::Infeasible
        );
        // The next solve starts cold and works.
        let hi = [INF, INF, 1.0];
        assert_eq!(qp.solve(&inst.f, &inst.lo, &hi).status, QpStatus::Solved);
    }
    // Random hard rows plus a row contradicting one of them.
    for seed in 0..20 {
        let mut rng = Rng::new(500 + seed);
        let mut inst = random_instance(&mut rng, 6, 3, 6);
        for s in &mut inst.problem.soft {
            *s = None;
        }
        let r = 3 + rng.below(6);
        let row: Vec<f64> = (0..6).map(|c| -2.0 * inst.problem.g[(r, c)]).collect();
        let (lo, hi) = (inst.lo[r], inst.hi[r]);
        if hi.is_finite() {
            // -2 g u >= -2 hi + 1  <=>  g u <= hi - 1/2 ... contradicts g u >= lo only if
            // lo > hi - 1/2; use an explicit contradiction with the upper bound instead.
            push_row(&mut inst, &row, -INF, -2.0 * hi - 1.0, None);
        } else {
            push_row(&mut inst, &row, -2.0 * lo + 1.0, INF, None);
        }
        let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
        assert_eq!(
            qp.solve(&inst.f, &inst.lo, &inst.hi).status,
            QpStatus::Infeasible
        );
    }
}

#[test]
fn soft_rows_absorb_the_same_conflict() {
    for quadratic in [0.0, 0.5] {
        let pen = Some(SoftPenalty {
            linear: 2.0,
            quadratic,
        });
        let inst = triangle(pen);
        let u = solve_checked(&inst);
        assert!(u.iter().all(|x| x.is_finite()));
    }
    // Soft rows with crossed bounds (lo > hi).
    let mut inst = triangle(Some(SoftPenalty {
        linear: 1.0,
        quadratic: 1.0,
    }));
    inst.lo = vec![0.5, -INF, 0.3];
    inst.hi = vec![0.2, 1.0, -0.1];
    solve_checked(&inst);
}

/// Found by proptest: five box rows fill the factor (k = n) and a general row
/// must enter through the null-space step.
#[test]
fn full_working_set_null_space_step() {
    let inst = random_instance(&mut Rng::new(12063099748892911132), 5, 13, 3);
    solve_checked(&inst);
}

/// The first finding of the `qp` fuzz target (docs/fuzzing.md), once a
/// false `Infeasible`. One variable, `H = 0.001`, `f = 0`, three rows
/// `3u = 1` (hard), `9u = 1` (soft, `rho1 = 1e4`), `3u = 1` (hard, a copy
/// of the first); `u = 1/3` is feasible. The primal point `u0 - H^-1 G' y`
/// cancels terms of size 1e8 against a solution of 1/3, which left
/// `3u - 1 = -1.49e-8` (= -2^-26), outside the primal tolerance; the copy
/// then looked violated, entered as a dependent row, and its null-space
/// step found no breakpoint. Now the refinement moves `u` by its exact
/// correction and runs before a row enters, and a copy of a working row
/// whose target lies within the copy's bounds never enters.
#[test]
fn a_duplicated_hard_row_with_large_multipliers_is_solved() {
    let soft = SoftPenalty {
        linear: 1e4,
        quadratic: 0.0,
    };
    let problem = QpProblem {
        h: DMatrix::from_element(1, 1, 0.001),
        g: DMatrix::from_column_slice(3, 1, &[3.0, 9.0, 3.0]),
        soft: vec![None, Some(soft), None],
    };
    let mut solver = DualActiveSet::new(&problem, DualActiveSetSettings::default()).unwrap();
    let info = solver.solve(&[0.0], &[1.0; 3], &[1.0; 3]);
    assert_eq!(info.status, QpStatus::Solved);
    assert!((3.0 * solver.solution()[0] - 1.0).abs() < 1e-10);
}
