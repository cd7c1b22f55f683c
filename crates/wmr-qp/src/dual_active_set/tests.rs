//! KKT checks of [`DualActiveSet`] on small hand cases and degenerate cases.

use nalgebra::DMatrix;

use super::{DualActiveSet, DualActiveSetSettings};
use crate::problem::{QpError, QpProblem, QpSolver, QpStatus, SoftPenalty};

const INF: f64 = f64::INFINITY;

fn problem(h: &[f64], n: usize, g: &[f64], soft: Vec<Option<SoftPenalty>>) -> QpProblem {
    let m = soft.len();
    QpProblem {
        h: DMatrix::from_row_slice(n, n, h),
        g: DMatrix::from_row_slice(m, n, g),
        soft,
    }
}

fn soft(linear: f64, quadratic: f64) -> Option<SoftPenalty> {
    Some(SoftPenalty { linear, quadratic })
}

/// Largest relative violation of the KKT conditions at the solver's output
/// ([`crate::kkt_residual`]).
fn kkt(p: &QpProblem, f: &[f64], lo: &[f64], hi: &[f64], qp: &DualActiveSet) -> f64 {
    crate::kkt_residual(p, f, lo, hi, qp.solution(), qp.multipliers(), qp.slacks())
}

/// Solves, asserts `Solved` and KKT below 1e-9, returns the solver.
fn solved(p: &QpProblem, f: &[f64], lo: &[f64], hi: &[f64]) -> DualActiveSet {
    let mut qp = DualActiveSet::new(p, DualActiveSetSettings::default()).unwrap();
    let info = qp.solve(f, lo, hi);
    assert_eq!(info.status, QpStatus::Solved, "{info:?}");
    let r = kkt(p, f, lo, hi, &qp);
    assert!(r < 1e-9, "KKT residual {r:e}");
    qp
}

fn close(a: &[f64], b: &[f64]) {
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= 1e-10 * (1.0 + y.abs()), "{a:?} vs {b:?}");
    }
}

#[test]
fn one_dimensional_upper_bound() {
    let p = problem(&[1.0], 1, &[1.0], vec![None]);
    let qp = solved(&p, &[-2.0], &[-INF], &[1.0]);
    close(qp.solution(), &[1.0]);
    close(qp.multipliers(), &[1.0]);
}

#[test]
fn unconstrained_minimiser_is_the_fast_path() {
    let p = problem(
        &[2.0, 0.5, 0.5, 1.0],
        2,
        &[1.0, 0.0, 0.0, 1.0],
        vec![None, None],
    );
    let mut qp = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap();
    let info = qp.solve(&[-1.0, -1.0], &[-10.0, -10.0], &[10.0, 10.0]);
    assert_eq!(
        (info.status, info.iterations, info.active_rows),
        (QpStatus::Solved, 0, 0)
    );
    close(qp.solution(), &[2.0 / 7.0, 6.0 / 7.0]);
}

#[test]
fn coupled_box_and_general_rows() {
    // min 1/2 |u|^2 - (3, 2) u s.t. u1 + u2 <= 2, 0 <= u <= 1.5.
    let g = [1.0, 1.0, 1.0, 0.0, 0.0, 1.0];
    let p = problem(&[1.0, 0.0, 0.0, 1.0], 2, &g, vec![None; 3]);
    let qp = solved(&p, &[-3.0, -2.0], &[-INF, 0.0, 0.0], &[2.0, 1.5, 1.5]);
    // Both u1 <= 1.5 and u1 + u2 <= 2 are active: u = (1.5, 0.5).
    close(qp.solution(), &[1.5, 0.5]);
    // u1 <= 1.5 is active with a zero multiplier (degenerate).
    close(qp.multipliers(), &[1.5, 0.0, 0.0]);
}

#[test]
fn lower_bounds_give_negative_multipliers() {
    let p = problem(
        &[1.0, 0.0, 0.0, 4.0],
        2,
        &[1.0, 0.0, 0.0, 1.0],
        vec![None; 2],
    );
    let qp = solved(&p, &[1.0, 4.0], &[0.0, 0.0], &[INF, INF]);
    close(qp.solution(), &[0.0, 0.0]);
    close(qp.multipliers(), &[-1.0, -4.0]);
}

#[test]
fn equal_bounds_act_as_equalities() {
    let p = problem(
        &[1.0, 0.0, 0.0, 1.0],
        2,
        &[1.0, 1.0, 1.0, -1.0],
        vec![None; 2],
    );
    let qp = solved(&p, &[0.0, 0.0], &[1.0, 0.2], &[1.0, 0.2]);
    close(qp.solution(), &[0.6, 0.4]);
    // Same rows with both equalities from the other side of the minimiser.
    let qp = solved(&p, &[-5.0, 1.0], &[1.0, 0.2], &[1.0, 0.2]);
    close(qp.solution(), &[0.6, 0.4]);
}

#[test]
fn duplicate_rows() {
    // The same row three times with the same bound and once with a tighter one.
    let g = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0];
    let p = problem(&[1.0, 0.0, 0.0, 1.0], 2, &g, vec![None; 4]);
    let qp = solved(&p, &[-2.0, -2.0], &[-INF; 4], &[1.0, 1.0, 1.0, 2.0]);
    close(qp.solution(), &[0.5, 0.5]);
    let qp = solved(&p, &[-2.0, -2.0], &[-INF; 4], &[1.0, 1.0, 1.0, 1.6]);
    close(qp.solution(), &[0.4, 0.4]);
    assert_eq!(qp.multipliers()[..3], [0.0; 3]);
}

#[test]
fn dependent_rows_through_the_solution() {
    // u1 + u2 <= 1, u1 <= 0.5, u2 <= 0.5, u1 - u2 = 0: four rows through (0.5, 0.5).
    let g = [1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, -1.0];
    let p = problem(&[1.0, 0.0, 0.0, 1.0], 2, &g, vec![None; 4]);
    let lo = [-INF, -INF, -INF, 0.0];
    let hi = [1.0, 0.5, 0.5, 0.0];
    for f in [[-1.0, -1.0], [-3.0, -1.0], [-1.0, -5.0], [-2.0, 7.0]] {
        let qp = solved(&p, &f, &lo, &hi);
        let u = qp.solution();
        assert!(u[0] + u[1] <= 1.0 + 1e-12 && (u[0] - u[1]).abs() < 1e-12);
    }
}

#[test]
fn all_rows_active_box_with_equal_bounds() {
    let p = problem(
        &[3.0, 1.0, 1.0, 2.0],
        2,
        &[1.0, 0.0, 0.0, 1.0],
        vec![None; 2],
    );
    let mut qp = solved(&p, &[1.0, -1.0], &[0.3, -0.7], &[0.3, -0.7]);
    close(qp.solution(), &[0.3, -0.7]);
    assert_eq!(
        qp.solve(&[1.0, -1.0], &[0.3, -0.7], &[0.3, -0.7])
            .active_rows,
        2
    );
}

#[test]
fn more_rows_than_variables_all_at_their_bounds() {
    // Five lines through (1, 1) in the plane; minimiser far outside.
    let g = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 1.0];
    let p = problem(&[1.0, 0.0, 0.0, 1.0], 2, &g, vec![None; 5]);
    let hi = [1.0, 1.0, 2.0, 3.0, 3.0];
    let qp = solved(&p, &[-10.0, -10.0], &[-INF; 5], &hi);
    close(qp.solution(), &[1.0, 1.0]);
    let mut qp = qp;
    assert_eq!(qp.solve(&[-10.0, -10.0], &[-INF; 5], &hi).active_rows, 5);
}

#[test]
fn infeasible_rows() {
    let p = problem(
        &[1.0, 0.0, 0.0, 1.0],
        2,
        &[1.0, 1.0, 1.0, 1.0],
        vec![None; 2],
    );
    let mut qp = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap();
    let info = qp.solve(&[0.0, 0.0], &[1.0, -INF], &[INF, 0.0]);
    assert_eq!(info.status, QpStatus::Infeasible);
    // lo > hi on a hard row.
    let info = qp.solve(&[0.0, 0.0], &[1.0, -INF], &[0.0, INF]);
    assert_eq!(info.status, QpStatus::Infeasible);
    // Feasible again afterwards.
    let info = qp.solve(&[0.0, 0.0], &[1.0, -INF], &[INF, 2.0]);
    assert_eq!(info.status, QpStatus::Solved);
    close(qp.solution(), &[0.5, 0.5]);
}

#[test]
fn invalid_data_leaves_the_previous_solution() {
    let p = problem(&[1.0], 1, &[1.0], vec![None]);
    let mut qp = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap();
    qp.solve(&[-2.0], &[-INF], &[1.0]);
    for (f, lo, hi) in [
        (vec![f64::NAN], vec![-INF], vec![1.0]),
        (vec![-2.0], vec![f64::NAN], vec![1.0]),
        (vec![-2.0, 0.0], vec![-INF], vec![1.0]),
        (vec![-2.0], vec![], vec![1.0]),
    ] {
        assert_eq!(qp.solve(&f, &lo, &hi).status, QpStatus::InvalidData);
        close(qp.solution(), &[1.0]);
    }
}

#[test]
fn soft_row_is_exact_when_the_penalty_is_large() {
    for rho2 in [0.0, 1.0] {
        let p = problem(&[1.0], 1, &[1.0], vec![soft(10.0, rho2)]);
        let qp = solved(&p, &[-3.0], &[-INF], &[1.0]);
        close(qp.solution(), &[1.0]);
        close(qp.slacks(), &[0.0]);
        close(qp.multipliers(), &[2.0]);
    }
}

#[test]
fn soft_row_violated_when_the_penalty_is_small() {
    // 1/2 (u - 3)^2 + max(0, u - 1) (+ 1/2 s^2): u = 2 (rho2 = 0), 1.5 (rho2 = 1).
    let p = problem(&[1.0], 1, &[1.0], vec![soft(1.0, 0.0)]);
    let qp = solved(&p, &[-3.0], &[-INF], &[1.0]);
    close(qp.solution(), &[2.0]);
    close(qp.slacks(), &[1.0]);
    close(qp.multipliers(), &[1.0]);
    let p = problem(&[1.0], 1, &[1.0], vec![soft(1.0, 1.0)]);
    let qp = solved(&p, &[-3.0], &[-INF], &[1.0]);
    close(qp.solution(), &[1.5]);
    close(qp.slacks(), &[0.5]);
    close(qp.multipliers(), &[1.5]);
}

#[test]
fn soft_row_against_a_hard_row() {
    // Hard u <= 0 beats soft u >= 1: the slack takes the conflict.
    for rho2 in [0.0, 2.0] {
        let p = problem(&[1.0], 1, &[1.0, 1.0], vec![None, soft(1.0, rho2)]);
        let qp = solved(&p, &[-2.0], &[-INF, 1.0], &[0.0, INF]);
        close(qp.solution(), &[0.0]);
        close(qp.slacks(), &[0.0, 1.0]);
        let ys = -(1.0 + rho2);
        close(qp.multipliers(), &[2.0 - ys, ys]);
    }
}

#[test]
fn soft_row_with_crossed_bounds() {
    // lo = 2 > hi = 1 on a soft row: s >= 0.5 whatever u.
    let p = problem(&[1.0], 1, &[1.0], vec![soft(1.0, 0.0)]);
    let qp = solved(&p, &[0.0], &[2.0], &[1.0]);
    close(qp.solution(), &[1.0]);
    close(qp.slacks(), &[1.0]);
    let p = problem(&[1.0], 1, &[1.0], vec![soft(3.0, 1.0)]);
    let qp = solved(&p, &[0.0], &[2.0], &[1.0]);
    close(qp.solution(), &[1.5]);
    close(qp.slacks(), &[0.5]);
    close(qp.multipliers(), &[-1.5]);
}

#[test]
fn zero_rows() {
    let p = problem(&[1.0], 1, &[0.0, 0.0], vec![None, soft(2.0, 1.0)]);
    let qp = solved(&p, &[-1.0], &[-1.0, 0.5], &[1.0, 1.0]);
    close(qp.solution(), &[1.0]);
    close(qp.slacks(), &[0.0, 0.5]);
    close(qp.multipliers(), &[0.0, -2.5]);
    let mut qp = qp;
    assert_eq!(
        qp.solve(&[-1.0], &[0.5, 0.0], &[1.0, 1.0]).status,
        QpStatus::Infeasible
    );
}

#[test]
fn iteration_cap_returns_the_last_iterate() {
    let p = problem(
        &[1.0, 0.0, 0.0, 1.0],
        2,
        &[1.0, 0.0, 0.0, 1.0],
        vec![None; 2],
    );
    let settings = DualActiveSetSettings {
        max_iterations: 1,
        seed_simple_bounds: false,
        ..DualActiveSetSettings::default()
    };
    let mut qp = DualActiveSet::new(&p, settings).unwrap();
    let info = qp.solve(&[-3.0, -2.0], &[-INF; 2], &[1.0, 1.0]);
    assert_eq!(info.status, QpStatus::MaxIterations);
    // One row entered: that row is at its bound, the other is not yet.
    close(qp.solution(), &[1.0, 2.0]);
    // The kept working set lets the next solve finish within the cap.
    let info = qp.solve(&[-3.0, -2.0], &[-INF; 2], &[1.0, 1.0]);
    assert_eq!(info.status, QpStatus::Solved);
    close(qp.solution(), &[1.0, 1.0]);
}

#[test]
fn warm_start_reuses_the_working_set() {
    let g = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let p = problem(
        &[2.0, 0.3, 0.3, 1.0],
        2,
        &g,
        vec![None, None, soft(5.0, 1.0)],
    );
    let (lo, hi) = ([-1.0, -1.0, -INF], [1.0, 1.0, 1.2]);
    let mut qp = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap();
    let cold = qp.solve(&[-4.0, -4.0], &lo, &hi);
    let u = qp.solution().to_vec();
    let warm = qp.solve(&[-4.0, -4.0], &lo, &hi);
    assert_eq!(warm.status, QpStatus::Solved);
    assert!(
        warm.iterations == 0 && cold.iterations >= 1,
        "{cold:?} {warm:?}"
    );
    close(qp.solution(), &u);
    qp.reset();
    assert_eq!(
        qp.solve(&[-4.0, -4.0], &lo, &hi).iterations,
        cold.iterations
    );
}

#[test]
fn update_rows_changes_the_constraints() {
    let p = problem(&[1.0, 0.0, 0.0, 1.0], 2, &[1.0, 0.0], vec![None]);
    let mut qp = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap();
    qp.solve(&[-2.0, -2.0], &[-INF], &[1.0]);
    close(qp.solution(), &[1.0, 2.0]);
    qp.update_rows(&DMatrix::from_row_slice(1, 2, &[0.0, 1.0]))
        .unwrap();
    qp.solve(&[-2.0, -2.0], &[-INF], &[1.0]);
    close(qp.solution(), &[2.0, 1.0]);
    let bad = DMatrix::from_row_slice(1, 3, &[0.0, 1.0, 0.0]);
    assert!(matches!(qp.update_rows(&bad), Err(QpError::Shape { .. })));
}

#[test]
fn set_up_errors() {
    let p = problem(&[1.0, 2.0, 2.0, 1.0], 2, &[], vec![]);
    // [[1, 2], [2, 1]] is indefinite: the factorization fails at row 1.
    let e = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap_err();
    assert_eq!(
        e,
        QpError::NotPositiveDefinite {
            row: 1,
            relative_pivot: 0.0
        }
    );
    // [[1, 1], [1, 1 + 1e-15]]: positive definite in exact arithmetic, but
    // the pivot of row 1 is 1e-15 of its diagonal (condition number ~4e15).
    let p = problem(&[1.0, 1.0, 1.0, 1.0 + 1e-15], 2, &[], vec![]);
    let e = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap_err();
    let QpError::NotPositiveDefinite {
        row: 1,
        relative_pivot,
    } = e
    else {
        panic!("{e:?}");
    };
    assert!(relative_pivot < 1e-14, "{relative_pivot:e}");
    assert!(e.to_string().contains("row 1"), "{e}");
    let p = problem(&[1.0], 1, &[], vec![]);
    let bad = DualActiveSetSettings {
        primal_tolerance: 0.0,
        ..DualActiveSetSettings::default()
    };
    let e = DualActiveSet::new(&p, bad).unwrap_err();
    assert!(
        matches!(
            e,
            QpError::BadSetting {
                field: "primal_tolerance",
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn set_settings_checks_the_tolerances() {
    let p = problem(&[1.0], 1, &[1.0], vec![None]);
    let mut qp = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap();
    let bad = DualActiveSetSettings {
        dual_tolerance: f64::NAN,
        ..DualActiveSetSettings::default()
    };
    assert!(qp.set_settings(bad).is_err());
    assert_eq!(qp.settings(), &DualActiveSetSettings::default());
    let shifted = DualActiveSetSettings {
        shift_stride: 1,
        ..DualActiveSetSettings::default()
    };
    qp.set_settings(shifted.clone()).unwrap();
    assert_eq!(qp.settings(), &shifted);
}

#[test]
fn shifted_warm_start_predicts_the_next_working_set() {
    // Four box rows (one stage each) and a cost that saturates stages 0, 1;
    // one step later only stage 0: the shifted set is exactly right.
    let h = DMatrix::<f64>::identity(4, 4);
    let p = QpProblem {
        h: h.clone(),
        g: h,
        soft: vec![None; 4],
    };
    let (lo, hi) = ([-1.0; 4], [1.0; 4]);
    let before = [-5.0, -5.0, 0.0, 0.0];
    let after = [-5.0, 0.0, 0.0, 0.0];
    for (stride, expected) in [(1, 0), (0, 1)] {
        let settings = DualActiveSetSettings {
            shift_stride: stride,
            seed_simple_bounds: false,
            ..DualActiveSetSettings::default()
        };
        let mut qp = DualActiveSet::new(&p, settings).unwrap();
        assert_eq!(qp.solve(&before, &lo, &hi).active_rows, 2);
        let info = qp.solve(&after, &lo, &hi);
        assert_eq!(
            (info.iterations, info.active_rows),
            (expected, 1),
            "stride {stride}"
        );
        close(qp.solution(), &[1.0, 0.0, 0.0, 0.0]);
    }
}

/// `plain_row` is its definition (no NaN, `lo < +inf`, `hi > -inf`,
/// `lo <= hi`) on every pair of special and ordinary values: infinities,
/// signed zeros, subnormals, neighbours and the largest floats, whose
/// differences round to zero or overflow.
#[test]
fn a_plain_row_is_exactly_a_valid_uncrossed_one() {
    let tiny = f64::from_bits(1); // the smallest subnormal
    let values = [
        f64::NAN,
        -INF,
        -f64::MAX,
        -1.0 - f64::EPSILON,
        -1.0,
        -f64::MIN_POSITIVE,
        -tiny,
        -0.0,
        0.0,
        tiny,
        2.0 * tiny,
        f64::MIN_POSITIVE,
        1.0,
        1.0 + f64::EPSILON,
        f64::MAX,
        INF,
    ];
    for &lo in &values {
        for &hi in &values {
            let valid = !lo.is_nan() && !hi.is_nan() && lo < INF && hi > -INF && lo <= hi;
            assert_eq!(super::plain_row(lo, hi), valid, "lo = {lo:e}, hi = {hi:e}");
        }
    }
}

/// Every kind of bad bound is still told apart after the one-test scan:
/// NaN and impossible infinities are invalid data, a crossed hard row is
/// infeasible, a crossed soft row is solved (module docs, special rows).
#[test]
fn bad_and_crossed_bounds_are_told_apart() {
    let h = [2.0, 0.0, 0.0, 2.0];
    let g = [1.0, 0.0, 0.0, 1.0];
    let p = problem(&h, 2, &g, vec![None, soft(1.0, 1.0)]);
    let mut qp = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap();
    let f = [0.0, 0.0];
    for (lo, hi) in [
        ([f64::NAN, -1.0], [1.0, 1.0]),
        ([-1.0, -1.0], [1.0, f64::NAN]),
        ([INF, -1.0], [INF, 1.0]),
        ([-1.0, -INF], [1.0, -INF]),
    ] {
        assert_eq!(
            qp.solve(&f, &lo, &hi).status,
            QpStatus::InvalidData,
            "{lo:?} {hi:?}"
        );
    }
    assert_eq!(
        qp.solve(&f, &[1.0, -1.0], &[0.0, 1.0]).status,
        QpStatus::Infeasible
    );
    let crossed_soft = qp.solve(&f, &[-1.0, 1.0], &[1.0, 0.5]);
    assert!(crossed_soft.status.is_solved(), "{crossed_soft:?}");
    // Valid again: the scan forgets the bad rows.
    assert!(qp.solve(&f, &[-1.0, -INF], &[1.0, INF]).status.is_solved());
}

/// An unconstrained minimiser within the primal tolerance of a bound but
/// outside it in the problem's units is accepted, and its row residual is
/// reported (not zero): `(G u - hi) / (1 + |G|_1 max|u| + |hi|)`, formed
/// here from the solution.
#[test]
fn the_unconstrained_point_reports_a_row_it_oversteps_by_rounding() {
    // u0 = 2 (H = 1, f = -2); row u <= 2 - 4e-12, inside the tolerance
    // 1e-10 (1 + |hi|).
    let p = problem(&[1.0], 1, &[1.0], vec![None]);
    let mut qp = DualActiveSet::new(&p, DualActiveSetSettings::default()).unwrap();
    let hi = 2.0 - 4e-12;
    let info = qp.solve(&[-2.0], &[-INF], &[hi]);
    assert_eq!(info.status, QpStatus::Solved);
    assert_eq!((info.iterations, info.active_rows), (0, 1));
    let u = qp.solution()[0];
    assert_eq!(u, 2.0, "the unconstrained minimiser itself");
    let expected = (u - hi) / (1.0 + u.abs() + hi.abs());
    let got = qp.last_residual();
    assert!(
        (got - expected).abs() <= 1e-3 * expected,
        "{got:e} vs {expected:e}"
    );
}
