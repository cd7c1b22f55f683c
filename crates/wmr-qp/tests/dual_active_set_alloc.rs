//! `solve` and `update_rows` of the dual active-set solver never allocate:
//! a counting global allocator counts the allocations made by this thread
//! while they run, over warm, shifted, cold, degenerate, infeasible,
//! invalid and iteration-capped solves.

// The counting allocator needs `unsafe impl GlobalAlloc`; the solver does not.

mod common;

use common::{random_instance, Mpc, Reference, Rng, INF};
use nalgebra::DMatrix;
use wmr_qp::problem::{QpSolver, QpStatus};
use wmr_qp::{DualActiveSet, DualActiveSetSettings};

mod alloc_counter;
use alloc_counter::allocations;

#[test]
fn the_counter_sees_allocations() {
    let (v, n) = allocations(|| vec![1.0; 10]);
    assert_eq!((v.len(), n), (10, 1));
}

#[test]
fn mpc_solves_do_not_allocate() {
    for (horizon, u_max, quadratic) in [(20, 1.5, 1.0), (20, 1.5, 0.0), (50, 1.0, 1.0)] {
        let mpc = Mpc::new(horizon, u_max, quadratic);
        let variants = [
            DualActiveSetSettings {
                shift_stride: 1,
                shift_block: horizon,
                ..DualActiveSetSettings::default()
            },
            DualActiveSetSettings::default(),
            DualActiveSetSettings {
                warm_start: false,
                ..DualActiveSetSettings::default()
            },
        ];
        for settings in variants {
            let mut qp = DualActiveSet::new(&mpc.problem, settings).unwrap();
            let reference = Reference::Sine {
                amp: 1.2,
                period: 4.0,
            };
            let mut x = [0.0, 0.0];
            for k in 0..150 {
                let (f, lo, hi) =
                    mpc.data(x, &reference.sample(k as f64 * mpc.dt, mpc.dt, horizon));
                let (info, count) = allocations(|| qp.solve(&f, &lo, &hi));
                assert_eq!(count, 0, "step {k}: {count} allocations ({info:?})");
                assert!(info.status.is_solved());
                x = mpc.step(x, qp.solution()[0]);
            }
            let (_, count) = allocations(|| qp.reset());
            assert_eq!(count, 0);
        }
    }
}

#[test]
fn degenerate_and_failing_solves_do_not_allocate() {
    let mut rng = Rng::new(5);
    let inst = random_instance(&mut rng, 5, 13, 3);
    let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
    let m = inst.lo.len();
    let (info, count) = allocations(|| qp.solve(&inst.f, &inst.lo, &inst.hi));
    assert_eq!(count, 0, "{info:?}");
    // Invalid data.
    let nan_f = vec![f64::NAN; 5];
    let (info, count) = allocations(|| qp.solve(&nan_f, &inst.lo, &inst.hi));
    assert_eq!((info.status, count), (QpStatus::InvalidData, 0));
    let (info, count) = allocations(|| qp.solve(&inst.f, &inst.lo[1..], &inst.hi));
    assert_eq!((info.status, count), (QpStatus::InvalidData, 0));
    // Infeasible: lo > hi on a hard row, and contradicting rows.
    let (lo, hi) = (vec![1.0; m], vec![0.0; m]);
    let (info, count) = allocations(|| qp.solve(&inst.f, &lo, &hi));
    assert_eq!((info.status, count), (QpStatus::Infeasible, 0));
    let g = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    let tri = wmr_qp::problem::QpProblem {
        h: DMatrix::identity(2, 2),
        g,
        soft: vec![None; 3],
    };
    let mut qp_tri = DualActiveSet::new(&tri, DualActiveSetSettings::default()).unwrap();
    let (info, count) =
        allocations(|| qp_tri.solve(&[0.0, 0.0], &[0.0, 0.0, -INF], &[INF, INF, -1.0]));
    assert_eq!((info.status, count), (QpStatus::Infeasible, 0));
    // Iteration cap.
    let capped = DualActiveSetSettings {
        max_iterations: 1,
        seed_simple_bounds: false,
        ..DualActiveSetSettings::default()
    };
    let mut qp_cap = DualActiveSet::new(&inst.problem, capped).unwrap();
    let (info, count) = allocations(|| qp_cap.solve(&inst.f, &inst.lo, &inst.hi));
    assert_eq!((info.status, count), (QpStatus::MaxIterations, 0));
}

#[test]
fn update_rows_does_not_allocate() {
    let mut rng = Rng::new(8);
    let inst = random_instance(&mut rng, 20, 20, 40);
    let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
    qp.solve(&inst.f, &inst.lo, &inst.hi);
    let g = &inst.problem.g * 1.5;
    let (r, count) = allocations(|| qp.update_rows(&g));
    assert!(r.is_ok());
    assert_eq!(count, 0);
    let (info, count) = allocations(|| qp.solve(&inst.f, &inst.lo, &inst.hi));
    assert_eq!(count, 0, "{info:?}");
}
