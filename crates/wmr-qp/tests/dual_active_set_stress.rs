//! Long randomized runs of the dual active-set solver (ignored by default;
//! run with `cargo test --release -p wmr-qp --test dual_active_set_stress -- --ignored`).
//!
//! * random, partly degenerate instances (duplicated, negated and summed
//!   rows): KKT < 1e-9, the settings variants agree, and an `Infeasible`
//!   verdict is never contradicted by a feasible Clarabel solution;
//! * random drifting sequences with random shift settings: warm equals cold;
//! * closed-loop MPC runs with random horizon, limits, penalties and
//!   references: warm (shifted) equals cold, KKT < 1e-9.

mod common;

use common::{
    clarabel_reference, kkt_residual, random_instance, rel_diff, Instance, Mpc, Reference, Rng, INF,
};
use nalgebra::DMatrix;
use wmr_qp::problem::{QpSolver, QpStatus};
use wmr_qp::{DualActiveSet, DualActiveSetSettings};

fn cold() -> DualActiveSetSettings {
    DualActiveSetSettings {
        warm_start: false,
        ..DualActiveSetSettings::default()
    }
}

/// Appends `extra` rows built from existing ones: copies, negated doubles
/// (same constraint) and sums of two rows with a random upper bound.
fn add_degenerate_rows(inst: &mut Instance, rng: &mut Rng, extra: usize) {
    let (m, n) = (inst.problem.num_rows(), inst.problem.num_variables());
    let mut g = DMatrix::zeros(m + extra, n);
    g.rows_mut(0, m).copy_from(&inst.problem.g);
    for e in 0..extra {
        let (r, r2) = (rng.below(m), rng.below(m));
        let kind = rng.below(3);
        for c in 0..n {
            let a = inst.problem.g[(r, c)];
            g[(m + e, c)] = match kind {
                0 => a,
                1 => -2.0 * a,
                _ => a + inst.problem.g[(r2, c)],
            };
        }
        let (lo, hi) = match kind {
            0 => (inst.lo[r], inst.hi[r]),
            1 => (-2.0 * inst.hi[r], -2.0 * inst.lo[r]),
            _ if rng.unit() < 0.5 => (-INF, rng.range(-1.0, 1.0)),
            _ => (-INF, INF),
        };
        inst.lo.push(lo);
        inst.hi.push(hi);
        let soft = if rng.unit() < 0.3 {
            inst.problem.soft[r]
        } else {
            None
        };
        inst.problem.soft.push(soft);
    }
    inst.problem.g = g;
}

fn hard_violation(inst: &Instance, u: &[f64]) -> f64 {
    let p = &inst.problem;
    (0..p.num_rows())
        .filter(|&r| p.soft[r].is_none())
        .map(|r| {
            let gu: f64 = (0..u.len()).map(|c| p.g[(r, c)] * u[c]).sum();
            (inst.lo[r] - gu).max(gu - inst.hi[r]) / (1.0 + gu.abs())
        })
        .fold(0.0, f64::max)
}

#[test]
#[ignore = "long randomized run"]
fn random_degenerate_instances() {
    let mut worst: f64 = 0.0;
    for seed in 0..20_000u64 {
        let mut rng = Rng::new(seed * 7919 + 13);
        let n = 1 + rng.below(30);
        let (n_box, n_gen) = (rng.below(2 * n + 1), rng.below(3 * n + 1));
        let mut inst = random_instance(&mut rng, n, n_box, n_gen);
        if inst.problem.num_rows() > 0 && rng.unit() < 0.5 {
            let extra = 1 + rng.below(4);
            add_degenerate_rows(&mut inst, &mut rng, extra);
        }
        let variants = [
            DualActiveSetSettings::default(),
            DualActiveSetSettings {
                seed_simple_bounds: false,
                ..DualActiveSetSettings::default()
            },
        ];
        let mut solutions = vec![];
        for settings in variants {
            let mut qp = DualActiveSet::new(&inst.problem, settings).unwrap();
            let info = qp.solve(&inst.f, &inst.lo, &inst.hi);
            match info.status {
                QpStatus::Solved => {
                    let kkt = kkt_residual(&inst, qp.solution(), qp.multipliers(), qp.slacks());
                    assert!(kkt < 1e-9, "seed {seed}: KKT residual {kkt:e}");
                    worst = worst.max(kkt);
                    // Re-solving the same data from its own working set is free.
                    assert_eq!(
                        qp.solve(&inst.f, &inst.lo, &inst.hi).iterations,
                        0,
                        "seed {seed}"
                    );
                    solutions.push(Some(qp.solution().to_vec()));
                }
                QpStatus::Infeasible => solutions.push(None),
                other => panic!("seed {seed}: {other:?}"),
            }
        }
        match (&solutions[0], &solutions[1]) {
            (Some(a), Some(b)) => assert!(rel_diff(a, b) < 1e-9, "seed {seed}"),
            (None, None) => {
                if let Some(r) = clarabel_reference(&inst) {
                    let v = hard_violation(&inst, &r);
                    assert!(
                        v > 1e-7,
                        "seed {seed}: Clarabel found a feasible point ({v:e})"
                    );
                }
            }
            _ => panic!("seed {seed}: the variants disagree on feasibility"),
        }
    }
    println!("worst KKT residual {worst:e}");
}

#[test]
#[ignore = "long randomized run"]
fn random_drifting_sequences_with_shifts() {
    for seed in 0..2000u64 {
        let mut rng = Rng::new(seed + 77);
        let n = 2 + rng.below(30);
        let (n_box, n_gen) = (rng.below(2 * n + 1), rng.below(3 * n + 1));
        let base = random_instance(&mut rng, n, n_box, n_gen);
        let m = base.lo.len();
        let settings = DualActiveSetSettings {
            shift_stride: rng.below(3),
            shift_block: rng.below(m + 1),
            ..DualActiveSetSettings::default()
        };
        let mut warm = DualActiveSet::new(&base.problem, settings).unwrap();
        let mut reference = DualActiveSet::new(&base.problem, cold()).unwrap();
        let mut inst = base.clone();
        let jump = if rng.unit() < 0.3 { 3.0 } else { 0.3 };
        for k in 0..40 {
            for v in inst.f.iter_mut() {
                *v += jump * rng.normal();
            }
            for r in 0..m {
                let d = 0.05 * rng.normal();
                inst.lo[r] += d;
                inst.hi[r] += d;
            }
            let a = warm.solve(&inst.f, &inst.lo, &inst.hi);
            let b = reference.solve(&inst.f, &inst.lo, &inst.hi);
            assert_eq!(a.status, b.status, "seed {seed} step {k}");
            if a.status.is_solved() {
                let d = rel_diff(warm.solution(), reference.solution());
                let kkt = kkt_residual(&inst, warm.solution(), warm.multipliers(), warm.slacks());
                assert!(
                    d < 1e-9 && kkt < 1e-9,
                    "seed {seed} step {k}: {d:e} {kkt:e}"
                );
            }
        }
    }
}

#[test]
#[ignore = "long randomized run"]
fn random_closed_loop_mpc() {
    for seed in 0..150u64 {
        let mut rng = Rng::new(seed + 4242);
        let horizon = 5 + rng.below(60);
        let quadratic = if rng.unit() < 0.5 {
            0.0
        } else {
            10f64.powf(rng.range(-3.0, 3.0))
        };
        let mut mpc = Mpc::new(horizon, rng.range(0.2, 5.0), quadratic);
        mpc.v_max = rng.range(0.2, 2.0);
        mpc.p_max = rng.range(0.3, 2.0);
        let (amp, period) = (rng.range(0.2, 3.0), rng.range(0.5, 8.0));
        let reference = if rng.unit() < 0.5 {
            Reference::Sine { amp, period }
        } else {
            Reference::Square { amp, period }
        };
        let shifted = DualActiveSetSettings {
            shift_stride: 1,
            shift_block: horizon,
            ..DualActiveSetSettings::default()
        };
        let mut warm = DualActiveSet::new(&mpc.problem, shifted).unwrap();
        let mut cold_qp = DualActiveSet::new(&mpc.problem, cold()).unwrap();
        let mut x = [rng.normal(), rng.normal()];
        for k in 0..200 {
            let (f, lo, hi) = mpc.data(x, &reference.sample(k as f64 * mpc.dt, mpc.dt, horizon));
            let a = warm.solve(&f, &lo, &hi);
            let b = cold_qp.solve(&f, &lo, &hi);
            assert!(
                a.status.is_solved() && b.status.is_solved(),
                "seed {seed} step {k}"
            );
            let d = rel_diff(warm.solution(), cold_qp.solution());
            let inst = Instance {
                problem: mpc.problem.clone(),
                f,
                lo,
                hi,
            };
            let kkt = kkt_residual(&inst, warm.solution(), warm.multipliers(), warm.slacks());
            assert!(
                d < 1e-9 && kkt < 1e-9,
                "seed {seed} step {k}: {d:e} {kkt:e}"
            );
            x = mpc.step(x, warm.solution()[0]);
        }
    }
}
