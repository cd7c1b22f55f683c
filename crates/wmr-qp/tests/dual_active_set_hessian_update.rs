//! `DualActiveSet::update_hessian`: a solver set up once and given a new
//! `H` before every solve (same `G`, soft rows) gives the answer of a solver
//! set up afresh with that `H`, KKT-exact by the testkit's verifier; it does
//! not allocate; a refused `H` leaves the solver as it was. On QPs shaped
//! like `ltv-mpc`'s (a unicycle linearized along a turning reference, box
//! and increment rows) it also matches Clarabel.

mod common;

use common::{clarabel_reference, kkt_residual, random_instance, rel_diff, Instance, Rng};
use nalgebra::DMatrix;
use wmr_qp::problem::{QpError, QpSolver, QpStatus};
use wmr_qp::{DualActiveSet, DualActiveSetSettings};

mod alloc_counter;
use alloc_counter::allocations;

#[test]
fn updated_hessian_solves_like_a_fresh_set_up() {
    let mut rng = Rng::new(7);
    for (n, n_box, n_gen) in [(6, 6, 4), (12, 8, 10), (20, 20, 6)] {
        let base = random_instance(&mut rng, n, n_box, n_gen);
        let mut qp = DualActiveSet::new(&base.problem, DualActiveSetSettings::default()).unwrap();
        let mut solved = 0;
        for step in 0..30 {
            // A new H and f every step; G, the soft rows and the bounds
            // (made feasible for this G) stay.
            let mut inst = random_instance(&mut rng, n, n_box, n_gen);
            inst.problem.g.copy_from(&base.problem.g);
            inst.problem.soft.clone_from(&base.problem.soft);
            inst.lo.clone_from(&base.lo);
            inst.hi.clone_from(&base.hi);
            let (_, count) = allocations(|| qp.update_hessian(&inst.problem.h).unwrap());
            assert_eq!(
                count, 0,
                "n={n} step {step}: update_hessian allocated {count}"
            );
            let (a, count) = allocations(|| qp.solve(&inst.f, &inst.lo, &inst.hi));
            assert_eq!(count, 0, "n={n} step {step}: solve allocated {count}");
            let mut fresh =
                DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
            let b = fresh.solve(&inst.f, &inst.lo, &inst.hi);
            assert_eq!(a.status, b.status, "n={n} step {step}");
            if a.status != QpStatus::Solved {
                continue;
            }
            solved += 1;
            let d = rel_diff(qp.solution(), fresh.solution());
            assert!(d < 1e-8, "n={n} step {step}: differs by {d:e}");
            let kkt = kkt_residual(&inst, qp.solution(), qp.multipliers(), qp.slacks());
            assert!(kkt < 1e-8, "n={n} step {step}: KKT residual {kkt:e}");
            assert_eq!(qp.problem().h, inst.problem.h);
        }
        assert!(solved >= 20, "n={n}: only {solved} of 30 solved");
    }
}

/// Whether an error is the one expected.
type Expected = fn(&QpError) -> bool;

#[test]
fn a_refused_hessian_leaves_the_solver_unchanged() {
    let mut rng = Rng::new(11);
    let inst = random_instance(&mut rng, 8, 8, 4);
    let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
    qp.solve(&inst.f, &inst.lo, &inst.hi);
    let before = qp.solution().to_vec();
    let mut indefinite = inst.problem.h.clone();
    indefinite[(3, 3)] = -1.0;
    let mut asymmetric = inst.problem.h.clone();
    asymmetric[(1, 0)] += 1.0;
    let mut nan = inst.problem.h.clone();
    nan[(2, 2)] = f64::NAN;
    let cases: [(DMatrix<f64>, Expected); 4] = [
        (indefinite, |e| {
            matches!(e, QpError::NotPositiveDefinite { row: 3, .. })
        }),
        (asymmetric, |e| matches!(e, QpError::NotSymmetric { .. })),
        (nan, |e| matches!(e, QpError::NotFinite { .. })),
        (DMatrix::identity(7, 7), |e| {
            matches!(e, QpError::Shape { .. })
        }),
    ];
    for (h, expected) in cases {
        let err = qp.update_hessian(&h).unwrap_err();
        assert!(expected(&err), "{err:?}");
        assert!(!err.to_string().is_empty());
        qp.reset();
        assert_eq!(
            qp.solve(&inst.f, &inst.lo, &inst.hi).status,
            QpStatus::Solved
        );
        assert!(rel_diff(qp.solution(), &before) < 1e-12);
        assert_eq!(qp.problem().h, inst.problem.h);
    }
}

/// The condensed QP of a unicycle linearized along a reference with speed
/// `v` and headings `phi[k]` (error model of `ltv-mpc`, Euler step `t`),
/// `Q = diag(1, 1, 0.5)`, `R = diag(r, r)`, built by the plain products
/// `Bbar' Qbar Bbar + Rbar` and `Bbar' Qbar Abar x0`; box rows `|u_k| <= b`
/// and increment rows `|u_k - u_{k-1}| <= d` (`u_{-1} = 0`).
fn ltv_instance(phi: &[f64], v: f64, x0: [f64; 3], r: f64, b: f64, d: f64) -> Instance {
    let (n, t) = (phi.len(), 0.05);
    let a = |k: usize| {
        let mut a = DMatrix::identity(3, 3);
        a[(0, 2)] = -v * phi[k].sin() * t;
        a[(1, 2)] = v * phi[k].cos() * t;
        a
    };
    let bm = |k: usize| {
        DMatrix::from_row_slice(
            3,
            2,
            &[phi[k].cos() * t, 0.0, phi[k].sin() * t, 0.0, 0.0, t],
        )
    };
    let mut b_bar = DMatrix::zeros(3 * n, 2 * n);
    let mut a_bar = DMatrix::zeros(3 * n, 3);
    let mut free = DMatrix::identity(3, 3);
    for k in 0..n {
        free = a(k) * free;
        a_bar.view_mut((3 * k, 0), (3, 3)).copy_from(&free);
        for j in 0..=k {
            let mut block = bm(j);
            for i in j + 1..=k {
                block = a(i) * block;
            }
            b_bar.view_mut((3 * k, 2 * j), (3, 2)).copy_from(&block);
        }
    }
    let q_bar = DMatrix::from_fn(3 * n, 3 * n, |i, j| match (i == j, i % 3) {
        (false, _) => 0.0,
        (true, 2) => 0.5,
        (true, _) => 1.0,
    });
    let mut h = b_bar.transpose() * &q_bar * &b_bar;
    for i in 0..2 * n {
        h[(i, i)] += r;
    }
    let h = (&h + h.transpose()) * 0.5;
    let x0 = nalgebra::DVector::from_column_slice(&x0);
    let f = (b_bar.transpose() * &q_bar * &a_bar * x0)
        .as_slice()
        .to_vec();
    let m = 2 * n;
    // Row r < m: u_r; row m + r: u_r - u_{r-2} (the same input one stage earlier).
    let g = DMatrix::from_fn(2 * m, m, |row, c| match (row < m, row % m) {
        (true, r) if r == c => 1.0,
        (false, r) if r == c => 1.0,
        (false, r) if r >= 2 && r - 2 == c => -1.0,
        _ => 0.0,
    });
    Instance {
        problem: wmr_qp::problem::QpProblem {
            h,
            g,
            soft: vec![None; 2 * m],
        },
        f,
        lo: [vec![-b; m], vec![-d; m]].concat(),
        hi: [vec![b; m], vec![d; m]].concat(),
    }
}

#[test]
fn ltv_shaped_qps_match_a_fresh_set_up_and_clarabel() {
    let mut rng = Rng::new(3);
    let horizon = 28;
    let heading = |s: usize, k: usize| 0.4 * s as f64 + 0.07 * k as f64 * (1.0 + 0.1 * s as f64);
    let phi0: Vec<f64> = (0..horizon).map(|k| heading(0, k)).collect();
    let base = ltv_instance(&phi0, 1.0, [0.1, 0.0, 0.0], 0.01, 1.0, 0.2);
    let mut qp = DualActiveSet::new(&base.problem, DualActiveSetSettings::default()).unwrap();
    let mut constrained = 0;
    for step in 1..25 {
        let phi: Vec<f64> = (0..horizon).map(|k| heading(step, k)).collect();
        let x0 = [
            rng.range(-1.5, 1.5),
            rng.range(-1.5, 1.5),
            rng.range(-1.0, 1.0),
        ];
        let inst = ltv_instance(&phi, rng.range(0.5, 2.0), x0, 0.01, 1.0, 0.2);
        let (_, count) = allocations(|| qp.update_hessian(&inst.problem.h).unwrap());
        assert_eq!(count, 0, "step {step}: update_hessian allocated {count}");
        let info = qp.solve(&inst.f, &inst.lo, &inst.hi);
        assert_eq!(info.status, QpStatus::Solved, "step {step}");
        constrained += usize::from(info.active_rows > 0);
        let mut fresh =
            DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
        assert_eq!(
            fresh.solve(&inst.f, &inst.lo, &inst.hi).status,
            QpStatus::Solved
        );
        let d = rel_diff(qp.solution(), fresh.solution());
        assert!(
            d < 1e-9,
            "step {step}: differs from a fresh set-up by {d:e}"
        );
        let reference = clarabel_reference(&inst).expect("Clarabel solves it");
        let d = rel_diff(qp.solution(), &reference);
        assert!(d < 1e-7, "step {step}: differs from Clarabel by {d:e}");
        let kkt = kkt_residual(&inst, qp.solution(), qp.multipliers(), qp.slacks());
        assert!(kkt < 1e-8, "step {step}: KKT residual {kkt:e}");
    }
    assert!(
        constrained >= 20,
        "only {constrained} of 24 steps had an active row"
    );
}
