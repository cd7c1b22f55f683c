//! Identities the dynamic model and the linearizing law must satisfy.

use nalgebra::{DMatrix, DVector, Matrix2, Vector2, Vector5};
use proptest::prelude::*;
use wmr_mpc::feedback::{FeedbackLinearization, OutputPoint};
use wmr_mpc::model::{Coupling, RobotModel, RobotParams, RobotState};
use wmr_mpc::sim::rk4_step;
use wmr_mpc::Error;

fn model() -> RobotModel {
    RobotModel::new(RobotParams::default()).unwrap()
}

fn state(q: [f64; 5], nu: [f64; 2]) -> RobotState {
    RobotState {
        q: Vector5::from(q),
        nu: Vector2::from(nu),
    }
}

fn arb_state() -> impl Strategy<Value = RobotState> {
    (
        prop::array::uniform5(-10.0f64..10.0),
        prop::array::uniform2(-20.0f64..20.0),
    )
        .prop_map(|(q, nu)| state(q, nu))
}

fn arb_params() -> impl Strategy<Value = RobotParams> {
    (
        (5.0f64..60.0, 0.2f64..3.0, 1.0f64..30.0, 1e-3f64..0.05),
        (1e-3f64..0.02, 0.1f64..1.0, 0.03f64..0.3, -0.3f64..0.5),
        prop::bool::ANY,
    )
        .prop_map(|((m_c, m_w, i_c, i_w), (i_m, b, r, d), lit)| RobotParams {
            m_c,
            m_w,
            i_c,
            i_w,
            i_m,
            b,
            r,
            d,
            coupling: if lit {
                Coupling::Literature
            } else {
                Coupling::Derived
            },
        })
        .prop_filter("valid", |p| p.validate("robot").is_ok())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn constraints_annihilate_null_space(p in arb_params(), phi in -10.0f64..10.0) {
        let m = RobotModel::new(p).unwrap();
        let a_s = m.constraints(phi) * m.null_space(phi);
        prop_assert!(a_s.amax() < 1e-14, "A S = {a_s}");
        let s_e = m.null_space(phi).transpose() * m.input_matrix();
        prop_assert!((s_e - Matrix2::identity()).amax() == 0.0);
        // S has full column rank, so the constraints leave exactly two freedoms.
        prop_assert!(m.null_space(phi).rank(1e-12) == 2);
    }

    #[test]
    fn inertia_is_symmetric_positive_definite(p in arb_params(), phi in -10.0f64..10.0) {
        let m = RobotModel::new(p).unwrap();
        let mm = m.inertia(phi);
        prop_assert!((mm - mm.transpose()).amax() == 0.0);
        prop_assert!(mm.cholesky().is_some());
        // S'MS does not depend on the pose.
        let s = m.null_space(phi);
        prop_assert!((s.transpose() * mm * s - m.reduced_mass()).amax() < 1e-12 * (1.0 + m.reduced_mass().amax()));
    }

    /// The reduced model gives the same accelerations as the full constrained
    /// Lagrange equations `[M A'; A 0] [q''; lambda] = [E tau - V; -A' q']`.
    #[test]
    fn reduced_model_matches_constrained_lagrange(p in arb_params(), x in arb_state(), tau in prop::array::uniform2(-50.0f64..50.0)) {
        let m = RobotModel::new(p).unwrap();
        let tau = Vector2::from(tau);
        let phi = x.phi();
        let phi_dot = m.heading_rate(&x.nu);
        let q_dot = m.null_space(phi) * x.nu;
        // d/dt (A q') = A q'' + A' q' = 0 with A' = dA/dphi phi'.
        let (s, c) = phi.sin_cos();
        let mut a_dot = DMatrix::<f64>::zeros(3, 5);
        a_dot[(0, 0)] = -c * phi_dot;
        a_dot[(0, 1)] = -s * phi_dot;
        a_dot[(1, 0)] = s * phi_dot;
        a_dot[(1, 1)] = -c * phi_dot;
        a_dot[(2, 0)] = s * phi_dot;
        a_dot[(2, 1)] = -c * phi_dot;
        let mut kkt = DMatrix::<f64>::zeros(8, 8);
        kkt.view_mut((0, 0), (5, 5)).copy_from(&m.inertia(phi));
        let a = m.constraints(phi);
        kkt.view_mut((0, 5), (5, 3)).copy_from(&a.transpose());
        kkt.view_mut((5, 0), (3, 5)).copy_from(&a);
        let mut rhs = DVector::<f64>::zeros(8);
        rhs.rows_mut(0, 5).copy_from(&(m.input_matrix() * tau - m.velocity_terms(phi, phi_dot)));
        rhs.rows_mut(5, 3).copy_from(&(-(a_dot * DVector::from_column_slice(q_dot.as_slice()))));
        let sol = kkt.lu().solve(&rhs).unwrap();
        let nu_dot = m.wheel_acceleration(&x, &tau);
        let q_dd = m.null_space(phi) * nu_dot + m.null_space_dot(phi, phi_dot) * x.nu;
        for i in 0..5 {
            prop_assert!((sol[i] - q_dd[i]).abs() < 1e-9 * (1.0 + sol[i].abs()), "q''[{i}]: {} vs {}", sol[i], q_dd[i]);
        }
    }

    /// The closed form of the reduced velocity terms is `S'(M S' nu + V)`
    /// of the matrices.
    #[test]
    fn reduced_velocity_terms_are_the_matrix_product(p in arb_params(), x in arb_state()) {
        let m = RobotModel::new(p).unwrap();
        let phi = x.phi();
        let phi_dot = m.heading_rate(&x.nu);
        let s = m.null_space(phi);
        let product = s.transpose()
            * (m.inertia(phi) * (m.null_space_dot(phi, phi_dot) * x.nu) + m.velocity_terms(phi, phi_dot));
        let closed = m.reduced_velocity_terms(&x.nu);
        let scale = 1.0 + product.amax();
        prop_assert!((closed - product).amax() < 1e-12 * scale, "{closed} vs {product}");
    }

    /// Power balance `dT/dt = tau' nu`: the velocity terms do no work.
    #[test]
    fn power_balance(p in arb_params(), x in arb_state(), tau in prop::array::uniform2(-50.0f64..50.0)) {
        let m = RobotModel::new(p).unwrap();
        let tau = Vector2::from(tau);
        let nu_dot = m.wheel_acceleration(&x, &tau);
        let power = x.nu.dot(&(m.reduced_mass() * nu_dot));
        let input = tau.dot(&x.nu);
        prop_assert!((power - input).abs() < 1e-9 * (1.0 + input.abs() + m.kinetic_energy(&x.nu)));
    }

    #[test]
    fn decoupling_determinant(p in arb_params(), phi in -10.0f64..10.0, x_r in -1.0f64..1.0, y_r in -1.0f64..1.0) {
        prop_assume!((p.d + x_r).abs() > 1e-2);
        let m = RobotModel::new(p).unwrap();
        let law = FeedbackLinearization::new(m, OutputPoint { x_r, y_r }).unwrap();
        let phi_m = law.decoupling(phi);
        prop_assert!((phi_m - law.output_jacobian(phi) * m.null_space(phi)).amax() < 1e-14);
        let expected = -p.r * p.r * (p.d + x_r) / (2.0 * p.b);
        prop_assert!((phi_m.determinant() - expected).abs() < 1e-12 * (1.0 + expected.abs()));
        prop_assert!((law.decoupling_inv(phi) * phi_m - Matrix2::identity()).amax() < 1e-9);
    }
}

#[test]
fn singular_output_point_is_refused() {
    let m = model();
    let d = m.params().d;
    let err = FeedbackLinearization::new(m, OutputPoint { x_r: -d, y_r: 0.1 }).unwrap_err();
    assert!(matches!(err, Error::SingularOutputPoint { .. }), "{err}");
    assert!(err.to_string().contains("singular"));
    // The paper's wrong condition x_r = d is regular.
    assert!(FeedbackLinearization::new(m, OutputPoint { x_r: d, y_r: 0.0 }).is_ok());
}

/// With `tau = 0` the kinetic energy is conserved over 10 s.
#[test]
fn energy_is_conserved_without_torque() {
    let m = model();
    let mut x = state([0.3, -0.2, 0.7, 0.0, 0.0], [6.0, -2.5]);
    let t0 = m.kinetic_energy(&x.nu);
    let dt = 1e-3;
    let mut worst: f64 = 0.0;
    for _ in 0..10_000 {
        x = rk4_step(&m, &x, &Vector2::zeros(), dt);
        worst = worst.max((m.kinetic_energy(&x.nu) - t0).abs() / t0);
    }
    assert!(worst < 1e-8, "relative energy drift {worst}");
}

/// With torques, the energy change equals the work `int tau' nu dt`.
#[test]
fn energy_change_equals_work() {
    let m = model();
    let mut x = state([0.0, 0.0, 0.2, 0.0, 0.0], [1.0, 2.0]);
    let t0 = m.kinetic_energy(&x.nu);
    let dt = 1e-3;
    let mut work = 0.0;
    for k in 0..10_000 {
        let t = k as f64 * dt;
        let tau = Vector2::new(2.0 * t.sin(), -1.5 * (0.7 * t).cos());
        // Torque held over the step: work by Simpson's rule on the step.
        let p0 = tau.dot(&x.nu);
        let mid = rk4_step(&m, &x, &tau, 0.5 * dt);
        let next = rk4_step(&m, &x, &tau, dt);
        work += dt / 6.0 * (p0 + 4.0 * tau.dot(&mid.nu) + tau.dot(&next.nu));
        x = next;
    }
    let gain = m.kinetic_energy(&x.nu) - t0;
    assert!(
        (gain - work).abs() < 1e-8 * (1.0 + work.abs()),
        "dT = {gain}, work = {work}"
    );
}

/// The linearizing torque applied in the plant gives `y'' = v` (central
/// differences of the output velocity along the true dynamics).
#[test]
fn linearizing_torque_gives_commanded_output_acceleration() {
    for coupling in [Coupling::Derived, Coupling::Literature] {
        let m = RobotModel::new(RobotParams {
            coupling,
            ..RobotParams::default()
        })
        .unwrap();
        let law = FeedbackLinearization::new(m, OutputPoint { x_r: 0.2, y_r: 0.1 }).unwrap();
        for (i, x) in [
            state([1.0, 2.0, 0.3, 0.0, 0.0], [4.0, 3.0]),
            state([-1.0, 0.5, 2.9, 1.0, 2.0], [-3.0, 5.0]),
            state([0.0, 0.0, -1.3, 0.0, 0.0], [0.0, 0.0]),
        ]
        .iter()
        .enumerate()
        {
            let v = Vector2::new(0.7, -1.9);
            let tau = law.torque(x, &v);
            let eps = 1e-4;
            let fwd = rk4_step(&m, x, &tau, eps);
            let bwd = rk4_step(&m, x, &tau, -eps);
            // y' from the law's Jacobian agrees with differences of h(q).
            let y_dot_fd = (law.output(&fwd) - law.output(&bwd)) / (2.0 * eps);
            assert!(
                (y_dot_fd - law.output_velocity(x)).amax() < 1e-6,
                "case {i}: y'"
            );
            let y_dd = (law.output_velocity(&fwd) - law.output_velocity(&bwd)) / (2.0 * eps);
            assert!((y_dd - v).amax() < 1e-6, "case {i}: y'' = {y_dd}, v = {v}");
            let map = law.torque_map(x);
            assert!((map.torque(&v) - tau).amax() < 1e-12);
        }
    }
}
