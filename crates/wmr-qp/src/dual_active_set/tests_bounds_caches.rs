//! The bounds path's caches (`reduced_factor`, `bounds_check`) and its
//! final check on box QPs whose solution is known: `G = I`, `|u_c| <= 1`,
//! and `f = -H u* - y*` for a chosen `u*` at a bound on a saturated set
//! (`y*` of the sign of its side) and inside elsewhere. The free set moves
//! as in an input-saturated MPC (the first or the last stages, one stage
//! per step), through the middle, and through nothing and everything free.

use nalgebra::DMatrix;

use super::reduced_factor::Source;
use super::{DualActiveSet, DualActiveSetSettings, RowState, Side};
use crate::problem::{QpProblem, QpSolver, QpStatus};

/// `H = B'B + t I` with `B` the lower triangle of ones (an integrator's
/// condensed Hessian: dense, all entries nonzero), `G = I`.
fn problem(n: usize, t: f64) -> QpProblem {
    let b = DMatrix::from_fn(n, n, |i, j| if j <= i { 1.0 } else { 0.0 });
    let h = b.transpose() * &b + DMatrix::identity(n, n) * t;
    QpProblem {
        h,
        g: DMatrix::identity(n, n),
        soft: vec![None; n],
    }
}

/// `f` whose solution is `u*` (1 on `saturated`, `0.3 sin` elsewhere),
/// with multiplier `1 + c / n` on the saturated variables.
fn instance(p: &QpProblem, saturated: &[bool], phase: f64) -> (Vec<f64>, Vec<f64>) {
    let n = saturated.len();
    let u: Vec<f64> = (0..n)
        .map(|c| {
            if saturated[c] {
                1.0
            } else {
                0.3 * (c as f64 + phase).sin()
            }
        })
        .collect();
    let hu = &p.h * nalgebra::DVector::from_column_slice(&u);
    let f = (0..n)
        .map(|c| {
            -hu[c]
                - if saturated[c] {
                    1.0 + c as f64 / n as f64
                } else {
                    0.0
                }
        })
        .collect();
    (f, u)
}

/// The saturated sets of the sequence: the last stages free and growing,
/// everything free, the first stages free and shrinking, nothing free, a
/// free block in the middle (twice the same, then moving).
fn sequence(n: usize) -> Vec<Vec<bool>> {
    let mut sets = Vec::new();
    for s in (1..n).rev() {
        sets.push((0..n).map(|c| c < s).collect());
    }
    sets.push(vec![false; n]);
    for k in (1..n).rev() {
        sets.push((0..n).map(|c| c >= k).collect());
    }
    sets.push(vec![true; n]);
    sets.push(vec![true; n]);
    for a in [2, 2, 3, 1] {
        sets.push((0..n).map(|c| c < a || c >= a + 3).collect());
    }
    sets
}

fn settings(n: usize) -> DualActiveSetSettings {
    DualActiveSetSettings {
        shift_stride: 1,
        shift_block: n,
        ..Default::default()
    }
}

#[test]
fn the_cached_factors_and_product_give_bit_for_bit_what_fresh_ones_do() {
    let n = 9;
    let p = problem(n, 0.05);
    let (lo, hi) = (vec![-1.0; n], vec![1.0; n]);
    let mut warm = DualActiveSet::new(&p, settings(n)).unwrap();
    let mut sources = Vec::new();
    let (mut none_free, mut all_free) = (false, false);
    for (step, sat) in sequence(n).iter().enumerate() {
        let (f, want) = instance(&p, sat, step as f64);
        // The same solver state without the bounds path's caches.
        let mut fresh = warm.clone();
        fresh.bounds.invalidate_factor();
        let info = warm.solve(&f, &lo, &hi);
        assert_eq!(info.status, QpStatus::Solved, "step {step}");
        assert_eq!(fresh.solve(&f, &lo, &hi), info, "step {step}");
        for (a, b) in warm.solution().iter().zip(fresh.solution()) {
            assert_eq!(a.to_bits(), b.to_bits(), "step {step}: {a} vs {b}");
        }
        for (a, b) in warm.multipliers().iter().zip(fresh.multipliers()) {
            assert_eq!(a.to_bits(), b.to_bits(), "step {step}");
        }
        for (a, b) in warm.solution().iter().zip(&want) {
            assert!((a - b).abs() <= 1e-9, "step {step}: {a} vs {b}");
        }
        let r = crate::kkt_residual(
            &p,
            &f,
            &lo,
            &hi,
            warm.solution(),
            warm.multipliers(),
            warm.slacks(),
        );
        assert!(r < 1e-12, "step {step}: KKT {r:e}");
        let bp = &warm.bounds;
        match (bp.n_free, bp.n_fixed) {
            (0, _) => none_free = true,
            (_, 0) => all_free = true,
            _ => sources.push(bp.reduced.source()),
        }
    }
    assert!(none_free && all_free);
    for s in [Source::Head, Source::Tail, Source::Cached] {
        assert!(sources.contains(&s), "{s:?} never used: {sources:?}");
    }
}

#[test]
fn a_new_hessian_drops_the_cached_factors_and_product() {
    let n = 7;
    let (p1, p2) = (problem(n, 0.05), problem(n, 2.0));
    let (lo, hi) = (vec![-1.0; n], vec![1.0; n]);
    let mut qp = DualActiveSet::new(&p1, settings(n)).unwrap();
    // Head, tail, middle, all saturated: each cache filled with H1.
    let sets = [
        (0..n).map(|c| c >= 3).collect::<Vec<bool>>(),
        (0..n).map(|c| c < 4).collect(),
        (0..n).map(|c| c != 2 && c != 4).collect(),
        vec![true; n],
    ];
    for sat in &sets {
        for p in [&p1, &p2] {
            let (f, _) = instance(&p1, sat, 0.0);
            qp.update_hessian(&p1.h).unwrap();
            assert_eq!(qp.solve(&f, &lo, &hi).status, QpStatus::Solved);
            // The same prediction and the same u_B with the other H.
            qp.update_hessian(&p.h).unwrap();
            let (f, want) = instance(p, sat, 0.0);
            let mut no_shift = settings(n);
            no_shift.shift_stride = 0;
            qp.set_settings(no_shift).unwrap();
            assert_eq!(qp.solve(&f, &lo, &hi).status, QpStatus::Solved);
            qp.set_settings(settings(n)).unwrap();
            for (a, b) in qp.solution().iter().zip(&want) {
                assert!((a - b).abs() <= 1e-9, "{sat:?}: {a} vs {b}");
            }
            for (c, y) in qp.multipliers().iter().enumerate() {
                let want = if sat[c] {
                    1.0 + c as f64 / n as f64
                } else {
                    0.0
                };
                assert!((y - want).abs() <= 1e-9, "{sat:?}: y {y} vs {want}");
            }
            let r = crate::kkt_residual(
                p,
                &f,
                &lo,
                &hi,
                qp.solution(),
                qp.multipliers(),
                qp.slacks(),
            );
            assert!(r < 1e-12, "{sat:?}: KKT {r:e}");
        }
    }
}

#[test]
fn the_bounds_check_agrees_with_the_general_one_and_rejects_bad_points() {
    let n = 8;
    let p = problem(n, 0.05);
    let (lo, hi) = (vec![-1.0; n], vec![1.0; n]);
    let mut qp = DualActiveSet::new(&p, settings(n)).unwrap();
    let tol = qp.settings().check_tolerance;
    let mut checked = 0;
    for (step, sat) in sequence(n).iter().enumerate() {
        let (f, _) = instance(&p, sat, step as f64);
        assert_eq!(qp.solve(&f, &lo, &hi).status, QpStatus::Solved);
        // Only points of the bounds path (not of the dual path after it
        // declined): its working set is the bounds path's fixed set.
        let bp = &qp.bounds;
        let rows: Vec<usize> = bp.fixed[..bp.n_fixed]
            .iter()
            .map(|&c| bp.var_row[c])
            .collect();
        if bp.n_fixed == 0 || rows != qp.ws {
            continue;
        }
        checked += 1;
        // Every working bound holds exactly in the problem's units (unit
        // coefficients: `G_i u = u_c = b`), as the check reads it.
        for &c in &bp.fixed[..bp.n_fixed] {
            let i = bp.var_row[c];
            let b = if bp.var_side[c] == Side::Upper {
                hi[i]
            } else {
                lo[i]
            };
            assert_eq!(qp.row_value(i), b, "row {i}");
        }
        // The general check, with the gradient formed again.
        let general = qp.final_residual(&f, &lo, &hi, false);
        let own = qp.bounds_residual(&f, &lo, &hi);
        assert!(own <= tol && general <= tol);
        // The same up to the a-priori bound at the fixed variables.
        let floor = super::bounds_check::FIXED_BOUND;
        assert!(own <= general.max(floor) + 1e-15, "{own:e} vs {general:e}");
        assert!(general <= own + 1e-15, "{own:e} vs {general:e}");
        // Below that bound the fixed variables' residuals are formed: the
        // same as the general check's, and a multiplier 1 % off fails.
        let mut strict = qp.clone();
        let mut s = strict.settings().clone();
        s.check_tolerance = floor / 4.0;
        strict.set_settings(s).unwrap();
        let formed = strict.bounds_residual(&f, &lo, &hi);
        assert!(
            (formed - general).abs() <= 1e-15,
            "{formed:e} vs {general:e}"
        );
        let c = strict.bounds.fixed[0];
        strict.y[strict.bounds.var_row[c]] *= 1.01;
        assert!(strict.bounds_residual(&f, &lo, &hi) > tol);
        // A multiplier set to zero is formed: with a gradient, it fails.
        let mut bad = qp.clone();
        let c = bad.bounds.fixed[0];
        bad.y[bad.bounds.var_row[c]] = 0.0;
        bad.bounds.form_fixed = true;
        assert!(bad.bounds_residual(&f, &lo, &hi) > tol);
        // A free variable's gradient off: stationarity there fails.
        if qp.bounds.n_free > 0 {
            let mut bad = qp.clone();
            let c = bad.bounds.free[0];
            bad.bounds.gradient.grad[c] += 1e-3;
            assert!(bad.bounds_residual(&f, &lo, &hi) > tol);
        }
        // A row beyond its bound; below the a-priori bound also a wrong
        // complementarity (the fixed variable's row value off its side).
        for (off, check_tolerance) in [(1.5, tol), (-0.5, floor / 4.0)] {
            let mut bad = qp.clone();
            let mut s = bad.settings().clone();
            s.check_tolerance = check_tolerance;
            bad.set_settings(s).unwrap();
            let c = bad.bounds.fixed[0];
            let i = bad.bounds.var_row[c];
            // The point moved (`G_i u` by `off`): the check reads the rows
            // of simple bounds from `u` itself, not from the normalised row
            // values `w` (left as they were).
            bad.u[c] += off / bad.bounds.coef[i];
            assert!(bad.bounds_residual(&f, &lo, &hi) > tol, "off {off}");
        }
        // A NaN: in a free variable's gradient, or a fixed one's multiplier
        // (which the pass flags).
        if qp.bounds.n_free > 0 {
            let mut bad = qp.clone();
            let c = bad.bounds.free[0];
            bad.bounds.gradient.grad[c] = f64::NAN;
            assert_eq!(bad.bounds_residual(&f, &lo, &hi), f64::INFINITY);
        }
        let mut bad = qp.clone();
        let c = bad.bounds.fixed[0];
        bad.y[bad.bounds.var_row[c]] = f64::NAN;
        bad.bounds.form_fixed = true;
        assert_eq!(bad.bounds_residual(&f, &lo, &hi), f64::INFINITY);
    }
    assert!(checked > 10);
}

#[test]
fn the_fixed_variables_residuals_are_within_the_a_priori_bound() {
    // Every variable at a bound, rows `a_c u_c` with coefficients of both
    // signs and sizes and bounds of all sizes: formed (a tolerance below
    // the bound), the residuals of the fixed variables, which are all the
    // check sees here, stay within half of FIXED_BOUND (the worst case).
    let n = 12;
    let floor = super::bounds_check::FIXED_BOUND;
    let (mut worst, mut checked): (f64, u32) = (0.0, 0);
    for seed in 0..40u32 {
        let v = |k: u32| ((seed * 31 + k * 17) as f64 * 0.713).sin();
        let mut p = problem(n, 0.05 + v(1).abs());
        let coef: Vec<f64> = (0..n as u32)
            .map(|c| v(c + 2).signum() * 10f64.powf(3.0 * v(c + 40)))
            .collect();
        p.g = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&coef));
        let scale = 10f64.powf(4.0 * v(99));
        let lo: Vec<f64> = (0..n as u32)
            .map(|c| -scale * (1.0 + v(c + 60).abs()))
            .collect();
        let hi: Vec<f64> = (0..n as u32)
            .map(|c| scale * (1.0 + v(c + 80).abs()))
            .collect();
        // A cost far outside the box on every variable.
        let f: Vec<f64> = (0..n as u32)
            .map(|c| 1e3 * scale * v(c + 120).signum() * 50.0)
            .collect();
        let mut qp = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap();
        for _ in 0..2 {
            // The second solve is warm: the bounds path with every
            // variable fixed.
            assert_eq!(qp.solve(&f, &lo, &hi).status, QpStatus::Solved);
        }
        if qp.bounds.n_free != 0 || qp.bounds.form_fixed {
            continue;
        }
        let mut s = qp.settings().clone();
        s.check_tolerance = floor / 4.0;
        qp.set_settings(s).unwrap();
        checked += 1;
        worst = worst.max(qp.bounds_residual(&f, &lo, &hi));
        assert!(worst <= floor / 2.0, "seed {seed}: {worst:e}");
    }
    assert!(
        checked >= 30 && worst > 0.0,
        "{checked} cases, worst {worst:e}"
    );
}

#[test]
fn the_shifted_prediction_is_the_one_predict_gives() {
    // Box QPs in the sequence above, solved with several shifts; before
    // every solve the prediction taken straight from the working set must
    // fix the variables that `predict` and the bounds path's reading of
    // its `state_prev` fix, at the same rows and sides.
    use super::bounds_path::NONE;
    let n = 8;
    let p = problem(n, 0.05);
    let (lo, hi) = (vec![-1.0; n], vec![1.0; n]);
    for (stride, block) in [(0, 0), (1, n), (1, 0), (2, 0), (3, 5)] {
        let s = DualActiveSetSettings {
            shift_stride: stride,
            shift_block: block,
            ..Default::default()
        };
        let mut qp = DualActiveSet::new(&p, s).unwrap();
        let mut compared = 0;
        for (step, sat) in sequence(n).iter().enumerate() {
            let (f, _) = instance(&p, sat, step as f64);
            // The data of this solve (scaled bounds), then both predictions.
            qp.prepare(&f, &lo, &hi).unwrap();
            let mut shifted = qp.clone();
            if shifted.shifted_prediction() {
                let mut want = qp.clone();
                // A cold start leaves `state_prev` unwritten: all inactive.
                let cold = want.predict();
                let mut var_row = vec![NONE; n];
                for (i, state) in want.state_prev.iter().enumerate() {
                    if cold {
                        break;
                    }
                    match *state {
                        RowState::Inactive => {}
                        RowState::Working { side, quad: false } => {
                            let c = want.bounds.col[i];
                            var_row[c] = i;
                            assert_eq!(shifted.bounds.var_side[c], side, "step {step}");
                        }
                        other => panic!("step {step}: {other:?}"),
                    }
                }
                assert_eq!(
                    shifted.bounds.var_row, var_row,
                    "({stride}, {block}) step {step}"
                );
                compared += 1;
            }
            assert_eq!(qp.solve(&f, &lo, &hi).status, QpStatus::Solved);
        }
        assert!(compared > 20, "({stride}, {block}): {compared}");
    }
}
