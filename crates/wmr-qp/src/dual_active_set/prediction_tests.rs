//! Tests of the per-solve shortcuts of [`DualActiveSet`]: the prediction
//! from the working and fixed rows against the one row by row, and the
//! unconstrained point of an empty prediction against its definition (also
//! for a box QP, where a violated row leads to the cold bounds path).

use nalgebra::{DMatrix, DVector};

use super::{DualActiveSet, DualActiveSetSettings};
use crate::problem::{QpProblem, QpSolver, QpStatus, SoftPenalty};

/// An MPC-like problem: `n` box rows (hard), then `n` prediction rows
/// (lower-triangular, every third soft with `rho2 > 0`, every fifth soft
/// with `rho2 = 0`).
fn mpc_like(n: usize) -> QpProblem {
    let v = |i: usize, j: usize| ((i * 17 + j * 5) as f64 * 0.43).sin();
    let b = DMatrix::from_fn(n, n, v);
    let h = &b * b.transpose() + DMatrix::identity(n, n);
    let g = DMatrix::from_fn(2 * n, n, |i, j| {
        if i < n {
            f64::from(u8::from(i == j))
        } else if j <= i - n {
            0.5 + (i - n - j) as f64 * 0.1
        } else {
            0.0
        }
    });
    let soft = (0..2 * n)
        .map(|i| match i {
            i if i < n => None,
            i if i % 3 == 0 => Some(SoftPenalty {
                linear: 3.0,
                quadratic: 2.0,
            }),
            i if i % 5 == 0 => Some(SoftPenalty {
                linear: 1.5,
                quadratic: 0.0,
            }),
            _ => None,
        })
        .collect();
    QpProblem {
        h: (&h + h.transpose()) * 0.5,
        g,
        soft,
    }
}

/// Step `k` of a sequence of costs and bounds that activates a varying
/// number of rows (none on some steps).
fn step(n: usize, k: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let a = (k as f64 * 0.37).sin() * 1.5;
    let f = (0..n)
        .map(|i| a * (1.0 + 0.2 * i as f64) + (k as f64 * 0.11).cos())
        .collect();
    let width = 0.4 + 8.0 * (k as f64 * 0.23).cos().powi(2);
    let lo = vec![-width; 2 * n];
    let hi = (0..2 * n).map(|i| width + 0.05 * i as f64).collect();
    (f, lo, hi)
}

#[test]
fn the_prediction_from_the_listed_rows_is_the_row_by_row_one() {
    let n = 9;
    let p = mpc_like(n);
    for (stride, block) in [(0, 0), (1, 0), (1, n), (2, n), (1, 4)] {
        let settings = DualActiveSetSettings {
            shift_stride: stride,
            shift_block: block,
            ..Default::default()
        };
        let mut qp = DualActiveSet::new(&p, settings).unwrap();
        let mut compared = 0;
        for k in 0..80 {
            let (f, lo, hi) = step(n, k);
            if !qp.ws.is_empty() || !qp.fixed.is_empty() {
                // The prediction for this step's data, both ways.
                qp.prepare(&f, &lo, &hi).unwrap();
                let block = if block == 0 { 2 * n } else { block };
                let (mut by_rows, mut by_list) = (qp.clone(), qp.clone());
                by_rows.predict_by_rows(stride, block);
                by_list.predict_by_list(stride, block);
                assert_eq!(by_rows.state_prev, by_list.state_prev, "step {k}");
                assert_eq!(by_rows.targets, by_list.targets, "step {k}");
                compared += 1;
            }
            let info = qp.solve(&f, &lo, &hi);
            assert_eq!(info.status, QpStatus::Solved, "step {k}: {info:?}");
        }
        assert!(compared >= 20, "only {compared} warm predictions");
    }
}

#[test]
fn the_unconstrained_point_of_an_empty_prediction_is_exact_with_zero_outputs() {
    let n = 9;
    let p = mpc_like(n);
    let chol = p.h.clone().cholesky().unwrap();
    let h_inv = chol.inverse();
    let ptol = DualActiveSetSettings::default().primal_tolerance;
    // Shifted by one stage per block, as an MPC: a working row at the
    // start of a block leaves the prediction, which can then be empty
    // right after a solve with multipliers.
    let settings = DualActiveSetSettings {
        shift_stride: 1,
        shift_block: n,
        ..Default::default()
    };
    let mut qp = DualActiveSet::new(&p, settings).unwrap();
    let (mut after_active, mut accepted) = (0, 0);
    let mut previous_active = false;
    for k in 0..200 {
        let (f, lo, hi) = step(n, k);
        let info = qp.solve(&f, &lo, &hi);
        assert_eq!(info.status, QpStatus::Solved, "step {k}: {info:?}");
        let u0 = chol.solve(&(-DVector::from_column_slice(&f)));
        let gu = &p.g * &u0;
        let feasible = (0..2 * n).all(|i| gu[i] >= lo[i] && gu[i] <= hi[i]);
        if feasible && qp.ws.is_empty() && qp.fixed.is_empty() {
            accepted += 1;
            after_active += usize::from(previous_active);
            for (x, y) in qp.solution().iter().zip(u0.iter()) {
                assert!((x - y).abs() <= 1e-12 * (1.0 + u0.amax()), "step {k}");
            }
            assert!(qp.multipliers().iter().all(|&y| y == 0.0), "step {k}");
            assert!(qp.slacks().iter().all(|&s| s == 0.0), "step {k}");
            // Active rows: within the primal tolerance of a bound, in units
            // of nu_i = sqrt(G_i H^{-1} G_i').
            let active = (0..2 * n)
                .filter(|&i| {
                    let row = p.g.row(i);
                    let nu = (row * &h_inv * row.transpose())[(0, 0)].sqrt();
                    let near = |b: f64| (gu[i] - b).abs() / nu <= ptol * (1.0 + (b / nu).abs());
                    near(lo[i]) || near(hi[i])
                })
                .count();
            assert_eq!(info.active_rows as usize, active, "step {k}");
            assert!(qp.last_residual() <= 1e-9, "step {k}");
        }
        previous_active = !qp.multipliers().iter().all(|&y| y == 0.0);
    }
    assert!(accepted >= 20, "only {accepted} unconstrained solves");
    assert!(
        after_active >= 3,
        "only {after_active} right after active rows"
    );
}

#[test]
fn an_overflowing_unconstrained_point_is_a_numerical_error() {
    let p = QpProblem {
        h: DMatrix::identity(2, 2) * 1e-3,
        g: DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        soft: vec![Some(SoftPenalty {
            linear: 1.0,
            quadratic: 1.0,
        })],
    };
    let mut qp = DualActiveSet::new(&p, Default::default()).unwrap();
    let info = qp.solve(&[1e306, -1e306], &[-1.0], &[1.0]);
    assert_eq!(info.status, QpStatus::NumericalError, "{info:?}");
    // The next solve is a normal one.
    let info = qp.solve(&[1e-3, 2e-3], &[-10.0], &[10.0]);
    assert_eq!(info.status, QpStatus::Solved, "{info:?}");
    assert!((qp.solution()[0] + 1.0).abs() < 1e-12 && (qp.solution()[1] + 2.0).abs() < 1e-12);
}

#[test]
fn an_empty_prediction_after_active_rows_zeroes_the_outputs() {
    // Row 0 (the first box row, at the start of its block) is the only
    // active row of the first solve; shifted by one stage it leaves the
    // prediction, so the second solve (u0 = 0, feasible) starts cold.
    let n = 9;
    let p = mpc_like(n);
    let settings = DualActiveSetSettings {
        shift_stride: 1,
        shift_block: n,
        ..Default::default()
    };
    let mut qp = DualActiveSet::new(&p, settings).unwrap();
    let (mut lo, mut hi) = (vec![-1e3; 2 * n], vec![1e3; 2 * n]);
    (lo[0], hi[0]) = (-1.0, 1.0);
    let f1: Vec<f64> = (0..n).map(|r| -5.0 * p.h[(r, 0)]).collect();
    let info = qp.solve(&f1, &lo, &hi);
    assert_eq!(info.status, QpStatus::Solved, "{info:?}");
    assert!(qp.multipliers()[0] > 0.0, "row 0 is active");
    assert!(qp.predict(), "the shifted prediction is empty");
    let info = qp.solve(&vec![0.0; n], &lo, &hi);
    assert_eq!(info.status, QpStatus::Solved, "{info:?}");
    assert_eq!(info.active_rows, 0);
    assert!(qp.solution().iter().all(|&x| x == 0.0));
    assert!(qp.multipliers().iter().all(|&y| y == 0.0));
    assert!(qp.slacks().iter().all(|&s| s == 0.0));
}

/// A box QP (`G = I`, every row a hard simple bound, `|u_c| <= 1`) with
/// an empty working set goes to the unconstrained point first, then (a
/// row violated) to the cold bounds path: both give the known solution
/// `u*` (1 on a saturated set, inside elsewhere) and multipliers `y*`.
#[test]
fn a_box_qp_with_an_empty_working_set_tries_the_unconstrained_point_first() {
    let n = 8;
    let b = DMatrix::from_fn(n, n, |i, j| if j <= i { 1.0 } else { 0.0 });
    let h = b.transpose() * &b + DMatrix::identity(n, n) * 0.05;
    let p = QpProblem {
        h: h.clone(),
        g: DMatrix::identity(n, n),
        soft: vec![None; n],
    };
    let settings = DualActiveSetSettings {
        shift_stride: 1,
        shift_block: n,
        ..Default::default()
    };
    let mut qp = DualActiveSet::new(&p, settings).unwrap();
    assert!(qp.bounds.all_simple());
    let (lo, hi) = (vec![-1.0; n], vec![1.0; n]);
    // Saturated sets: none, then the last stages, the first ones, one in
    // the middle, each after two steps with nothing saturated.
    let sets: Vec<Vec<usize>> = vec![
        vec![],
        vec![],
        vec![n - 1],
        vec![n - 2, n - 1],
        vec![],
        vec![],
        vec![0, 1, 2],
        vec![],
        vec![],
        vec![3],
        vec![],
        vec![],
    ];
    let (mut unconstrained, mut cold_bounds) = (0, 0);
    for (k, set) in sets.iter().enumerate() {
        let u_star: Vec<f64> = (0..n)
            .map(|c| {
                if set.contains(&c) {
                    1.0
                } else {
                    0.4 * (c as f64 + k as f64).sin()
                }
            })
            .collect();
        let y_star: Vec<f64> = (0..n)
            .map(|c| {
                if set.contains(&c) {
                    0.5 + 0.1 * c as f64
                } else {
                    0.0
                }
            })
            .collect();
        let hu = &h * DVector::from_column_slice(&u_star);
        let f: Vec<f64> = (0..n).map(|c| -hu[c] - y_star[c]).collect();
        let empty_before = qp.ws.is_empty() && qp.fixed.is_empty();
        let info = qp.solve(&f, &lo, &hi);
        assert_eq!(info.status, QpStatus::Solved, "step {k}: {info:?}");
        for (a, b) in qp.solution().iter().zip(&u_star) {
            assert!((a - b).abs() <= 1e-9, "step {k}: {a} vs {b}");
        }
        for (a, b) in qp.multipliers().iter().zip(&y_star) {
            assert!((a - b).abs() <= 1e-9, "step {k}: {a} vs {b}");
        }
        assert!(qp.slacks().iter().all(|&s| s == 0.0), "step {k}");
        assert_eq!(info.active_rows as usize, set.len(), "step {k}");
        let r = crate::kkt_residual(
            &p,
            &f,
            &lo,
            &hi,
            qp.solution(),
            qp.multipliers(),
            qp.slacks(),
        );
        assert!(r < 1e-12, "step {k}: KKT {r:e}");
        assert!(qp.last_residual() <= 1e-9, "step {k}");
        // The working set is the saturated set (the next warm start).
        let mut ws = qp.ws.clone();
        ws.sort_unstable();
        assert_eq!(&ws, set, "step {k}");
        if empty_before {
            if set.is_empty() {
                unconstrained += 1;
                assert!(qp.multipliers().iter().all(|&y| y == 0.0), "step {k}");
            } else {
                cold_bounds += 1;
            }
        }
    }
    assert!(
        unconstrained >= 4,
        "only {unconstrained} unconstrained solves"
    );
    assert!(
        cold_bounds >= 3,
        "only {cold_bounds} cold bounds-path solves"
    );
}
