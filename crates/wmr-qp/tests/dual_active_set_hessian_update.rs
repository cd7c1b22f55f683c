//! `DualActiveSet::update_hessian`: a solver set up once and given a new
//! `H` before every solve (same `G`, soft rows) gives the answer of a solver
//! set up afresh with that `H`, KKT-exact by the testkit's verifier; it does
//! not allocate; a refused `H` leaves the solver as it was.

mod common;

use common::{kkt_residual, random_instance, rel_diff, Rng};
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
