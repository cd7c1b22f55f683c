//! The bounds path's passes (`bounds_path.rs`): box-constrained QPs (every
//! row a hard simple bound, with any nonzero coefficient and any order)
//! solved in sequences whose warm start is slightly wrong, so that bounds
//! must be released and fixed. Every answer must satisfy the optimality
//! conditions by the independent verifier of the testkit and agree with
//! Clarabel.

mod common;

use common::{clarabel_reference, kkt_residual, rel_diff, Instance, Rng, INF};
use nalgebra::DMatrix;
use wmr_qp::problem::{QpProblem, QpSolver, QpStatus};
use wmr_qp::{DualActiveSet, DualActiveSetSettings};

/// A random box QP: `n` variables, one row per variable in a shuffled
/// order with coefficients of either sign (`coef_i u_c` within bounds).
fn box_problem(rng: &mut Rng, n: usize) -> (QpProblem, Vec<(usize, f64)>) {
    let b = DMatrix::from_fn(n, n, |_, _| rng.normal());
    let mut h = &b * b.transpose() / n as f64;
    for i in 0..n {
        h[(i, i)] += 10f64.powf(rng.range(-2.0, 0.0));
    }
    let h = (&h + h.transpose()) * 0.5;
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let rows: Vec<(usize, f64)> = order
        .iter()
        .map(|&c| {
            let sign = if rng.unit() < 0.3 { -1.0 } else { 1.0 };
            (c, sign * rng.range(0.5, 2.0))
        })
        .collect();
    let mut g = DMatrix::zeros(n, n);
    for (i, &(c, coef)) in rows.iter().enumerate() {
        g[(i, c)] = coef;
    }
    let problem = QpProblem {
        h,
        g,
        soft: vec![None; n],
    };
    (problem, rows)
}

#[test]
fn slowly_changing_box_qps_are_solved_exactly() {
    let mut rng = Rng::new(41);
    let mut changed = 0;
    for case in 0..12 {
        let n = 4 + 3 * (case % 6);
        let (problem, rows) = box_problem(&mut rng, n);
        let mut warm = DualActiveSet::new(&problem, DualActiveSetSettings::default()).unwrap();
        let f0: Vec<f64> = (0..n).map(|_| 3.0 * rng.normal()).collect();
        let df: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        for step in 0..40 {
            // The cost drifts, so the saturated set changes by a few bounds
            // from one solve to the next; some rows have one side infinite,
            // some are equalities.
            let t = step as f64 * 0.15;
            let f: Vec<f64> = (0..n)
                .map(|c| f0[c] + df[c] * (t + c as f64).sin() * 2.0)
                .collect();
            let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
            for (i, &(_, coef)) in rows.iter().enumerate() {
                let (a, b) = (-coef.abs(), 0.5 * coef.abs());
                (lo[i], hi[i]) = match i % 7 {
                    3 => (-INF, b),
                    5 => (a, INF),
                    6 if step % 5 == 0 => (0.2, 0.2),
                    _ => (a, b),
                };
            }
            let info = warm.solve(&f, &lo, &hi);
            assert_eq!(info.status, QpStatus::Solved, "case {case} step {step}");
            changed += info.iterations;
            let inst = Instance {
                problem: problem.clone(),
                f,
                lo,
                hi,
            };
            let kkt = kkt_residual(&inst, warm.solution(), warm.multipliers(), warm.slacks());
            assert!(kkt < 1e-9, "case {case} step {step}: KKT residual {kkt:e}");
            let reference = clarabel_reference(&inst).expect("Clarabel solves it");
            let d = rel_diff(warm.solution(), &reference);
            assert!(
                d < 1e-7,
                "case {case} step {step}: differs from Clarabel by {d:e}"
            );
        }
    }
    // The sequences do exercise changes of the working set.
    assert!(changed > 100, "only {changed} working-set changes");
}

#[test]
fn a_tight_iteration_cap_never_gives_a_wrong_solved() {
    // With a cap of 2 changes the passes must give up early (the dual path
    // then keeps the cap itself); whatever is reported `Solved` is the
    // solution of the uncapped solver.
    let mut rng = Rng::new(7);
    let (problem, _) = box_problem(&mut rng, 10);
    let capped = DualActiveSetSettings {
        max_iterations: 2,
        ..DualActiveSetSettings::default()
    };
    let mut qp = DualActiveSet::new(&problem, capped).unwrap();
    let mut free = DualActiveSet::new(&problem, DualActiveSetSettings::default()).unwrap();
    let mut solved = 0;
    for step in 0..40 {
        let f: Vec<f64> = (0..10)
            .map(|c| 2.0 * ((c * 3) as f64 + step as f64 * 0.1).sin())
            .collect();
        let (lo, hi) = ([-0.5; 10], [0.5; 10]);
        let info = qp.solve(&f, &lo, &hi);
        assert_eq!(free.solve(&f, &lo, &hi).status, QpStatus::Solved);
        match info.status {
            QpStatus::Solved => {
                solved += 1;
                let d = rel_diff(qp.solution(), free.solution());
                assert!(d < 1e-9, "step {step}: differs by {d:e}");
            }
            QpStatus::MaxIterations => {}
            other => panic!("step {step}: {other:?}"),
        }
    }
    assert!(solved > 0);
}
