//! The MPC's QPs: the unconstrained solution is the finite-horizon LQ law,
//! constrained solutions satisfy the KKT conditions, the terminal weight
//! solves the Riccati equation.

use nalgebra::{Matrix2, Vector2};
use wmr_mpc::discrete::double_integrator;
use wmr_mpc::mpc::axis::{AxisQp, AxisRef};
use wmr_mpc::mpc::prediction::{dare, finite_horizon_lq_gain};
use wmr_mpc::mpc::{AxisBounds, MpcSettings, SolverKind};
// The testkit's independent KKT verifier.
use wmr_qp_testkit::verify::residual as kkt_residual;

fn refs(n: usize, h: f64, t0: f64) -> Vec<AxisRef> {
    // The x axis of the paper's circle.
    (0..=n)
        .map(|j| {
            let t = t0 + j as f64 * h;
            AxisRef {
                p: 2.0 * t.cos(),
                v: -2.0 * t.sin(),
                a: -2.0 * t.cos(),
            }
        })
        .collect()
}

#[test]
fn terminal_weight_solves_riccati_equation() {
    let (a, b) = double_integrator(0.05);
    let q = Matrix2::new(0.1, 0.0, 0.0, 0.0);
    let p = dare(&a, &b, &q, 1.0);
    let pb = p * b;
    let residual = q + a.transpose() * p * a
        - (a.transpose() * pb) * (pb.transpose() * a) / (1.0 + b.dot(&pb))
        - p;
    assert!(
        residual.amax() < 1e-10 * p.amax(),
        "Riccati residual {residual}"
    );
    assert!(p.cholesky().is_some(), "P positive definite");
}

#[test]
fn unconstrained_mpc_equals_finite_horizon_lq() {
    for (n, terminal) in [(1, false), (5, true), (20, true), (20, false), (50, true)] {
        let settings = MpcSettings {
            horizon: n,
            a_max: 1e9,
            terminal,
            q_vel: 0.05,
            ..MpcSettings::default()
        };
        let mut axis = AxisQp::new(&settings, 0).unwrap();
        let (a, b) = double_integrator(settings.dt);
        let q = Matrix2::new(settings.q_pos, 0.0, 0.0, settings.q_vel);
        let p_n = if terminal {
            dare(&a, &b, &q, settings.r)
        } else {
            q
        };
        let k = finite_horizon_lq_gain(&a, &b, &q, settings.r, &p_n, n);
        let r = refs(n, settings.dt, 0.4);
        for e0 in [
            Vector2::new(0.5, -0.3),
            Vector2::new(-2.0, 1.0),
            Vector2::new(0.0, 0.1),
        ] {
            let measured = Vector2::new(r[0].p + e0[0], r[0].v + e0[1]);
            axis.update(measured, &r);
            let (v, info) = axis.solve(&r);
            assert!(info.status.is_solved());
            let expected = -(k * e0)[0] + r[0].a;
            assert!(
                (v - expected).abs() < 1e-8 * (1.0 + expected.abs()),
                "N = {n}: MPC {v} vs LQ {expected}"
            );
        }
    }
}

#[test]
fn constrained_solutions_satisfy_kkt() {
    // Both backends, at their default tolerances.
    for (solver, tol) in [
        (SolverKind::DualActiveSet, 1e-8),
        (SolverKind::Clarabel, 1e-8),
    ] {
        constrained_kkt(solver, tol);
    }
}

fn constrained_kkt(solver: SolverKind, tol: f64) {
    let settings = MpcSettings {
        solver,
        horizon: 20,
        a_max: 1.0,
        position_bounds: Some(AxisBounds {
            x: [-1.9, 1.9],
            y: [-1.9, 1.9],
        }),
        velocity_bounds: Some(AxisBounds {
            x: [-1.5, 1.5],
            y: [-1.5, 1.5],
        }),
        ..MpcSettings::default()
    };
    let mut axis = AxisQp::new(&settings, 0).unwrap();
    let mut active_seen = 0;
    for k in 0..40 {
        let t = 0.1 * k as f64;
        let r = refs(settings.horizon, settings.dt, t);
        let measured = Vector2::new(r[0].p + 0.4 * (3.0 * t).sin(), r[0].v - 0.5);
        axis.update(measured, &r);
        let (_, info) = axis.solve(&r);
        assert!(info.status.is_solved());
        active_seen += (info.active_rows > 0) as usize;
        let (f, lo, hi) = axis.data();
        let s = axis.solver();
        let res = kkt_residual(
            axis.problem(),
            f,
            lo,
            hi,
            s.solution(),
            s.multipliers(),
            s.slacks(),
        );
        assert!(res < tol, "{solver:?} step {k}: KKT residual {res}");
    }
    assert!(
        active_seen > 10,
        "bounds were active on {active_seen} of 40 instances"
    );
}
