//! Warm-started sequences: a closed-loop MPC with a moving reference, rows
//! that change every step (`update_rows`), stage-major and block row layouts
//! for the shifted warm start. Every warm solution must equal the cold one.

mod common;

use common::{kkt_residual, random_instance, rel_diff, Instance, Mpc, Reference, Rng};
use nalgebra::DMatrix;
use wmr_qp::problem::{QpProblem, QpSolver, QpStatus};
use wmr_qp::{DualActiveSet, DualActiveSetSettings};

fn cold_settings() -> DualActiveSetSettings {
    DualActiveSetSettings {
        warm_start: false,
        ..DualActiveSetSettings::default()
    }
}

/// Runs `steps` closed-loop steps of `mpc` with a warm solver (settings
/// `warm`) and a cold one; checks both solved, equal and KKT-exact.
/// Returns the total iterations (warm, cold).
fn closed_loop(
    mpc: &Mpc,
    warm: DualActiveSetSettings,
    reference: Reference,
    steps: usize,
) -> (u64, u64) {
    let mut qp_warm = DualActiveSet::new(&mpc.problem, warm).unwrap();
    let mut qp_cold = DualActiveSet::new(&mpc.problem, cold_settings()).unwrap();
    let mut x = [0.3, 0.0];
    let (mut it_warm, mut it_cold) = (0, 0);
    for k in 0..steps {
        let r = reference.sample(k as f64 * mpc.dt, mpc.dt, mpc.horizon);
        let (f, lo, hi) = mpc.data(x, &r);
        let a = qp_warm.solve(&f, &lo, &hi);
        let b = qp_cold.solve(&f, &lo, &hi);
        assert_eq!(
            (a.status, b.status),
            (QpStatus::Solved, QpStatus::Solved),
            "step {k}"
        );
        let d = rel_diff(qp_warm.solution(), qp_cold.solution());
        assert!(d < 1e-9, "step {k}: warm and cold differ by {d:e}");
        let inst = Instance {
            problem: mpc.problem.clone(),
            f,
            lo,
            hi,
        };
        let kkt = kkt_residual(
            &inst,
            qp_warm.solution(),
            qp_warm.multipliers(),
            qp_warm.slacks(),
        );
        assert!(kkt < 1e-9, "step {k}: KKT residual {kkt:e}");
        it_warm += u64::from(a.iterations);
        it_cold += u64::from(b.iterations);
        x = mpc.step(x, qp_warm.solution()[0]);
    }
    (it_warm, it_cold)
}

#[test]
fn mpc_warm_start_equals_cold_start() {
    let reference = Reference::Sine {
        amp: 1.2,
        period: 4.0,
    };
    for quadratic in [1.0, 0.0] {
        let mpc = Mpc::new(20, 1.5, quadratic);
        let shifted = DualActiveSetSettings {
            shift_stride: 1,
            shift_block: mpc.horizon,
            ..DualActiveSetSettings::default()
        };
        let (warm, cold) = closed_loop(&mpc, shifted, reference, 300);
        assert!(
            4 * warm < cold,
            "shifted warm start: {warm} vs cold {cold} iterations"
        );
        let (warm, cold) = closed_loop(&mpc, DualActiveSetSettings::default(), reference, 300);
        assert!(
            2 * warm < cold,
            "warm start: {warm} vs cold {cold} iterations"
        );
    }
}

#[test]
fn saturated_mpc_warm_start_equals_cold_start() {
    let mpc = Mpc::new(50, 1.0, 1.0);
    let shifted = DualActiveSetSettings {
        shift_stride: 1,
        shift_block: mpc.horizon,
        ..DualActiveSetSettings::default()
    };
    let reference = Reference::Square {
        amp: 1.2,
        period: 4.0,
    };
    let (warm, cold) = closed_loop(&mpc, shifted, reference, 200);
    assert!(4 * warm < cold, "{warm} vs {cold}");
}

/// The MPC with its rows reordered stage by stage (box, velocity, position
/// of stage 0, then of stage 1, ...), shifted with `shift_stride = 3`.
#[test]
fn stage_major_layout_shift() {
    let mut mpc = Mpc::new(20, 1.5, 1.0);
    let n = mpc.horizon;
    let perm: Vec<usize> = (0..3 * n).map(|r| (r % 3) * n + r / 3).collect();
    let block = mpc.problem.clone();
    let g = DMatrix::from_fn(3 * n, n, |r, c| block.g[(perm[r], c)]);
    let soft = perm.iter().map(|&p| block.soft[p]).collect();
    mpc.problem = QpProblem {
        h: block.h.clone(),
        g,
        soft,
    };
    let settings = DualActiveSetSettings {
        shift_stride: 3,
        ..DualActiveSetSettings::default()
    };
    let mut qp = DualActiveSet::new(&mpc.problem, settings).unwrap();
    let mut cold = DualActiveSet::new(&mpc.problem, cold_settings()).unwrap();
    let reference = Reference::Sine {
        amp: 1.2,
        period: 4.0,
    };
    let mut x = [0.0, 0.0];
    let (mut it_warm, mut it_cold) = (0, 0);
    for k in 0..200 {
        // `Mpc::data` returns bounds in block order: permute them.
        let (f, lo_b, hi_b) = mpc.data(x, &reference.sample(k as f64 * mpc.dt, mpc.dt, n));
        let lo: Vec<f64> = perm.iter().map(|&p| lo_b[p]).collect();
        let hi: Vec<f64> = perm.iter().map(|&p| hi_b[p]).collect();
        let a = qp.solve(&f, &lo, &hi);
        let b = cold.solve(&f, &lo, &hi);
        assert!(a.status.is_solved() && b.status.is_solved());
        assert!(rel_diff(qp.solution(), cold.solution()) < 1e-9, "step {k}");
        it_warm += a.iterations;
        it_cold += b.iterations;
        x = mpc.step(x, qp.solution()[0]);
    }
    assert!(4 * it_warm < it_cold, "{it_warm} vs {it_cold}");
}

/// Rows that change every step, as in the wheel-limits mode: the warm solver
/// gets `update_rows`, the reference is set up from scratch each step.
#[test]
fn update_rows_every_step() {
    let mut rng = Rng::new(42);
    let base = random_instance(&mut rng, 12, 12, 24);
    let mut qp = DualActiveSet::new(&base.problem, DualActiveSetSettings::default()).unwrap();
    let mut g = base.problem.g.clone();
    for k in 0..150 {
        let t = k as f64 * 0.05;
        for r in 12..36 {
            let s = 1.0 + 0.3 * (t + r as f64).sin();
            for c in 0..12 {
                g[(r, c)] = base.problem.g[(r, c)] * s + 0.05 * (t * (c + 1) as f64).cos();
            }
        }
        let f: Vec<f64> = base
            .f
            .iter()
            .enumerate()
            .map(|(i, v)| v * (1.0 + 0.2 * (t + i as f64).cos()))
            .collect();
        qp.update_rows(&g).unwrap();
        let info = qp.solve(&f, &base.lo, &base.hi);
        let problem = QpProblem {
            g: g.clone(),
            ..base.problem.clone()
        };
        let mut fresh = DualActiveSet::new(&problem, DualActiveSetSettings::default()).unwrap();
        let reference = fresh.solve(&f, &base.lo, &base.hi);
        assert_eq!(info.status, reference.status, "step {k}");
        if info.status.is_solved() {
            assert!(rel_diff(qp.solution(), fresh.solution()) < 1e-9, "step {k}");
            let inst = Instance {
                problem,
                f,
                lo: base.lo.clone(),
                hi: base.hi.clone(),
            };
            let kkt = kkt_residual(&inst, qp.solution(), qp.multipliers(), qp.slacks());
            assert!(kkt < 1e-9, "step {k}: KKT residual {kkt:e}");
        }
    }
}

/// Random problems with a slowly moving cost and bounds.
#[test]
fn random_drifting_sequences() {
    for seed in 0..20 {
        let mut rng = Rng::new(900 + seed);
        let base = random_instance(&mut rng, 15, 10, 30);
        let mut warm = DualActiveSet::new(&base.problem, DualActiveSetSettings::default()).unwrap();
        let mut cold = DualActiveSet::new(&base.problem, cold_settings()).unwrap();
        let mut inst = base.clone();
        for k in 0..40 {
            for v in inst.f.iter_mut() {
                *v += 0.3 * rng.normal();
            }
            for r in 0..inst.lo.len() {
                let d = 0.02 * rng.normal();
                inst.lo[r] += d;
                inst.hi[r] += d;
            }
            let a = warm.solve(&inst.f, &inst.lo, &inst.hi);
            let b = cold.solve(&inst.f, &inst.lo, &inst.hi);
            assert_eq!(a.status, b.status, "seed {seed} step {k}");
            if a.status.is_solved() {
                assert!(
                    rel_diff(warm.solution(), cold.solution()) < 1e-9,
                    "seed {seed} step {k}"
                );
                let kkt = kkt_residual(&inst, warm.solution(), warm.multipliers(), warm.slacks());
                assert!(kkt < 1e-9, "seed {seed} step {k}: KKT residual {kkt:e}");
            }
        }
    }
}

#[test]
fn reset_forgets_the_working_set() {
    let mpc = Mpc::new(20, 1.5, 1.0);
    let (f, lo, hi) = mpc.data(
        [0.0, 0.0],
        &Reference::Square {
            amp: 1.0,
            period: 4.0,
        }
        .sample(0.0, mpc.dt, 20),
    );
    let mut qp = DualActiveSet::new(&mpc.problem, DualActiveSetSettings::default()).unwrap();
    let first = qp.solve(&f, &lo, &hi);
    assert_eq!(qp.solve(&f, &lo, &hi).iterations, 0);
    qp.reset();
    assert_eq!(qp.solve(&f, &lo, &hi).iterations, first.iterations);
}
