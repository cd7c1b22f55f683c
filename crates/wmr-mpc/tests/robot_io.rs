//! The robot-facing layer: odometry of `base_link` in, torques, wheel-speed
//! or twist set-points out, and the simulator's velocity drive.

use std::sync::Arc;

use nalgebra::{Vector2, Vector5};
use proptest::prelude::*;
use wmr_mpc::control::odometry::{twist_of_wheel_speeds, wheel_speeds_of_twist};
use wmr_mpc::control::{Controller, DriveCommand, Motion, Odometry, OutputMode, Pose2};
use wmr_mpc::feedback::FeedbackLinearization;
use wmr_mpc::metrics::Metrics;
use wmr_mpc::model::{Coupling, RobotModel, RobotParams, RobotState};
use wmr_mpc::scenario::{ControllerKind, DriveKind, Scenario, SUITE};
use wmr_mpc::sim::{rk4_step, Drive, DriveInput, Plant};

fn arb_params() -> impl Strategy<Value = RobotParams> {
    (0.1f64..1.0, 0.03f64..0.3, -0.3f64..0.5).prop_map(|(b, r, d)| RobotParams {
        b,
        r,
        d,
        ..RobotParams::default()
    })
}

fn arb_state() -> impl Strategy<Value = RobotState> {
    (
        prop::array::uniform3(-50.0f64..50.0),
        prop::array::uniform2(-30.0f64..30.0),
    )
        .prop_map(|([x, y, phi], nu)| RobotState {
            q: Vector5::new(x, y, phi, 0.0, 0.0),
            nu: Vector2::from(nu),
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Model state -> odometry -> model state, and odometry -> state ->
    /// odometry, are the identity (to rounding).
    #[test]
    fn odometry_conversions_are_inverse(p in arb_params(), x in arb_state()) {
        let odom = Odometry::of_state(&x, &p);
        let back = odom.to_state(&p);
        prop_assert!((back.q - x.q).amax() < 1e-12 * (1.0 + x.q.amax()));
        prop_assert_eq!(back.nu, x.nu);
        let again = Odometry::of_state(&back, &p);
        prop_assert!((again.pose.x - odom.pose.x).abs() < 1e-12 * (1.0 + odom.pose.x.abs()));
        prop_assert!((again.pose.y - odom.pose.y).abs() < 1e-12 * (1.0 + odom.pose.y.abs()));
        prop_assert_eq!(again.pose.yaw, odom.pose.yaw);
        // The twist form carries the same motion.
        let twist = odom.with_twist(&p);
        let is_twist = matches!(twist.motion, Motion::Twist { .. });
        prop_assert!(is_twist);
        let nu = twist.wheel_speeds(&p);
        prop_assert!((nu - x.nu).amax() < 1e-12 * (1.0 + x.nu.amax()));
    }

    #[test]
    fn twist_and_wheel_speeds_are_inverse(p in arb_params(), nu in prop::array::uniform2(-30.0f64..30.0)) {
        let nu = Vector2::from(nu);
        let back = wheel_speeds_of_twist(&twist_of_wheel_speeds(&nu, &p), &p);
        prop_assert!((back - nu).amax() < 1e-12 * (1.0 + nu.amax()));
    }

    /// An independent check of the frame and of the twist: along the true
    /// dynamics, the point the odometry reports moves along the heading (no
    /// side slip, the constraint `A(q) q' = 0` holds at the axle midpoint)
    /// with the twist's forward speed, and turns at its yaw rate.
    #[test]
    fn base_link_moves_along_its_heading_with_the_twist(p in arb_params(), x in arb_state()) {
        prop_assume!(p.validate("robot").is_ok());
        let m = RobotModel::new(p).unwrap();
        let eps = 1e-5;
        let tau = Vector2::zeros();
        let pose = |s: &RobotState| Odometry::of_state(s, &p).pose;
        let (a, b) = (pose(&rk4_step(&m, &x, &tau, -eps)), pose(&rk4_step(&m, &x, &tau, eps)));
        let velocity = Vector2::new(b.x - a.x, b.y - a.y) / (2.0 * eps);
        let yaw_rate = (b.yaw - a.yaw) / (2.0 * eps);
        let (s, c) = x.phi().sin_cos();
        let twist = twist_of_wheel_speeds(&x.nu, &p);
        let scale = 1.0 + x.nu.amax();
        prop_assert!((velocity[0] * c + velocity[1] * s - twist[0]).abs() < 1e-6 * scale);
        prop_assert!((velocity[1] * c - velocity[0] * s).abs() < 1e-6 * scale, "side slip");
        prop_assert!((yaw_rate - twist[1]).abs() < 1e-6 * scale);
    }
}

fn odometry_at(scenario: &Scenario) -> Odometry {
    Odometry::of_state(&scenario.initial.state(), &scenario.robot)
}

/// The set-points of `fl-mpc` carry its planned output acceleration: the
/// wheel speeds at the end of the period are `nu + h Phi^-1 (v - Phi' nu)`
/// (the linearizing law's wheel accelerations, from the decoupling matrix
/// rather than the model's forward dynamics).
#[test]
fn set_points_integrate_the_planned_output_acceleration() {
    let mut scenario = Scenario::default();
    scenario.initial.omega_r = 4.0;
    scenario.initial.omega_l = 2.5;
    let h = scenario.controller.mpc.dt;
    for mode in [
        OutputMode::Torque,
        OutputMode::WheelSpeed,
        OutputMode::Twist,
    ] {
        scenario.controller.output = mode;
        scenario.plant.drive = None;
        let mut tracker = scenario.tracker().unwrap();
        let odometry = odometry_at(&scenario);
        let command = tracker.compute(0.0, &odometry).unwrap();
        assert_eq!(command.mode(), mode);
        let step = *tracker.last_step().unwrap();
        let law = FeedbackLinearization::new(
            RobotModel::new(scenario.robot).unwrap(),
            scenario.controller.output_point,
        )
        .unwrap();
        let x = step.state;
        let phi_dot = law.model().heading_rate(&x.nu);
        let nu_dot =
            law.decoupling_inv(x.phi()) * (step.v - law.decoupling_dot(x.phi(), phi_dot) * x.nu);
        let expected = x.nu + nu_dot * h;
        let got = step.setpoints.wheel_speed;
        assert!(
            (got - expected).amax() < 1e-9,
            "{mode:?}: {got} vs {expected}"
        );
        let values = command.values();
        match command {
            DriveCommand::Torque { .. } => assert_eq!(values, step.setpoints.torque),
            DriveCommand::WheelSpeed { .. } => assert_eq!(values, got),
            DriveCommand::Twist { .. } => {
                let twist = twist_of_wheel_speeds(&got, &scenario.robot);
                assert_eq!(values, twist);
            }
        }
    }
}

#[test]
fn odometry_that_is_not_finite_is_refused() {
    let scenario = Scenario::default();
    let mut tracker = scenario.tracker().unwrap();
    let mut odometry = odometry_at(&scenario);
    odometry.pose.yaw = f64::NAN;
    let err = tracker.compute(0.0, &odometry).unwrap_err();
    assert!(err.to_string().contains("odometry"), "{err}");
    assert!(tracker.last_step().is_none());
    let odometry = Odometry {
        motion: Motion::Twist {
            v: f64::INFINITY,
            w: 0.0,
        },
        ..odometry_at(&scenario)
    };
    assert!(tracker.compute(0.0, &odometry).is_err());
    assert!(tracker.compute(f64::NAN, &odometry_at(&scenario)).is_err());
}

/// A new plan between two calls: the next command is what a fresh
/// controller gives on the same measurement and the new plan (no state of
/// the old plan leaks into it beyond the warm start, which does not change
/// the optimum).
#[test]
fn a_new_reference_is_followed_from_the_next_call() {
    let scenario = Scenario::default();
    let mut tracker = scenario.tracker().unwrap();
    let sim = scenario.simulate().unwrap();
    for r in &sim.records[..200] {
        let odometry = Odometry::of_state(&r.state, &scenario.robot);
        tracker.compute(r.t, &odometry).unwrap();
    }
    let mut other = scenario.clone();
    other.reference = wmr_mpc::reference::ReferenceSpec::Circle {
        center: [0.5, -0.5],
        radius: 1.5,
        rate: 0.8,
        phase: 1.0,
    }
    .into();
    let new_plan: Arc<dyn wmr_mpc::reference::Reference> =
        Arc::from(other.build_reference().unwrap());
    tracker.set_reference(new_plan);
    let r = &sim.records[200];
    let odometry = Odometry::of_state(&r.state, &scenario.robot);
    let replanned = tracker.compute(r.t, &odometry).unwrap();
    let mut fresh = other.tracker().unwrap();
    let expected = fresh.compute(r.t, &odometry).unwrap();
    let (a, b) = (replanned.values(), expected.values());
    assert!((a - b).amax() < 1e-9 * (1.0 + b.amax()), "{a} vs {b}");
}

/// The velocity drive on a robot driving straight (equal wheels: the
/// velocity terms vanish) is the second-order system of its PI loop on the
/// reduced inertia: with `k = J_11 / (J_11 + J_12)` the speed error obeys
/// `e'' + 2 k w e' + k w^2 e = 0`, `e(0) = e_0`, `e'(0) = -2 k w e_0`, solved
/// here in closed form. (On one wheel alone, `k = 1`, the loop is critically
/// damped at `-w`; the body couples the wheels.)
#[test]
fn the_velocity_drive_is_its_pi_loop_on_the_reduced_inertia() {
    let model = RobotModel::new(RobotParams {
        coupling: Coupling::Derived,
        ..RobotParams::default()
    })
    .unwrap();
    let w = 40.0;
    let plant = Plant::new(model, None, 10).with_drive(Drive::Velocity { bandwidth: w });
    let j = model.reduced_mass();
    let k = j[(0, 0)] / (j[(0, 0)] + j[(0, 1)]);
    let (e0, h) = (5.0, 0.01);
    let target = Vector2::new(e0, e0);
    let mut x = plant.initial_state(RobotState::at_rest(0.0, 0.0, 0.3));
    // Roots of s^2 + 2 k w s + k w^2: real here (k > 1: the wheels' mass
    // coupling J_12 is negative for these parameters), so the loop is
    // overdamped; e = A e^{r1 t} + B e^{r2 t} with A + B = e_0 and
    // A r1 + B r2 = -2 k w e_0.
    assert!(k > 1.0, "k = {k}");
    let root = w * (k * k - k).sqrt();
    let (r1, r2) = (-k * w + root, -k * w - root);
    let a = e0 * (-2.0 * k * w - r2) / (r1 - r2);
    let b = e0 - a;
    for step in 1..=40 {
        x = plant.step(
            (step - 1) as f64 * h,
            &x,
            &DriveInput::WheelSpeed(target),
            h,
        );
        let t = step as f64 * h;
        let e = a * (r1 * t).exp() + b * (r2 * t).exp();
        let got = target - x.robot.nu;
        assert!(
            (got - Vector2::new(e, e)).amax() < 1e-6 * e0,
            "t = {t}: {got} vs {e}"
        );
    }
}

/// While the torque saturates in the direction of the error, the drive's
/// integrators hold (anti-windup), and the speed settles without the
/// overshoot a wound-up integrator would give.
#[test]
fn the_velocity_drive_does_not_wind_up() {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let plant = Plant::new(model, Some(2.0), 10).with_drive(Drive::Velocity { bandwidth: 40.0 });
    let target = Vector2::new(20.0, 20.0);
    let h = 0.05;
    let mut x = plant.initial_state(RobotState::at_rest(0.0, 0.0, 0.0));
    let mut peak: f64 = 0.0;
    let mut saturated_steps = 0;
    for step in 0..200 {
        let (raw, tau) = plant.drive_torque(&x, &target);
        let before = x.drive_integral;
        x = plant.step(step as f64 * h, &x, &DriveInput::WheelSpeed(target), h);
        if raw != tau && plant.drive_torque(&x, &target).0 != plant.drive_torque(&x, &target).1 {
            // Saturated over the whole step: the integral did not move.
            assert_eq!(x.drive_integral, before, "step {step}");
            saturated_steps += 1;
        }
        peak = peak.max(x.robot.nu[0]);
    }
    assert!(saturated_steps > 10, "{saturated_steps}");
    assert!((x.robot.nu - target).amax() < 1e-3, "{}", x.robot.nu);
    assert!(peak < 1.01 * target[0], "overshoot to {peak}");
}

/// `fl-mpc-tuned` through twist set-points on the velocity drive tracks
/// the six scenarios of the suite within 1.5 times its IAE in torque mode.
/// Measured: at most 1.31 (rounded-square); on two it is lower
/// (figure-eight 0.89, line-offset 0.99).
#[test]
fn twist_output_on_the_velocity_drive_tracks_the_suite() {
    for name in SUITE {
        let torque = Scenario::preset(name).unwrap();
        let mut twist = torque.clone();
        twist.controller.output = OutputMode::Twist;
        assert_eq!(twist.drive_kind(), DriveKind::Velocity);
        let iae = |s: &Scenario| {
            let m = Metrics::of(&s.simulate_with(ControllerKind::FlMpcTuned).unwrap());
            assert!(m.completed, "{name}: {:?}", m.failure);
            m.iae
        };
        let (a, b) = (iae(&torque), iae(&twist));
        eprintln!("{name}: IAE torque {a:.4}, twist {b:.4} ({:.2}x)", b / a);
        assert!(b <= 1.5 * a, "{name}: twist IAE {b} vs torque {a}");
    }
}

#[test]
fn drive_and_output_must_fit_together() {
    let check = |text: &str, needles: &[&str]| {
        let err = Scenario::from_toml(text).unwrap_err().to_string();
        for n in needles {
            assert!(err.contains(n), "{err} lacks {n}");
        }
    };
    check(
        "[controller]\noutput = \"twist\"\n[plant]\ndrive = \"torque\"\n",
        &["controller.output, plant.drive", "twist", "velocity"],
    );
    check(
        "[plant]\ndrive = \"velocity\"\n",
        &["controller.output, plant.drive", "torque"],
    );
    check(
        "[controller]\noutput = \"wheel-speed\"\n[plant]\nmotor_lag = 0.02\n",
        &["plant.motor_lag"],
    );
    check(
        "[controller]\noutput = \"twist\"\n[controller.mpc.observer]\nbandwidth = 10.0\n",
        &["controller.mpc.observer"],
    );
    check(
        "[controller]\noutput = \"twist\"\n[plant]\ndrive_bandwidth = 400.0\n",
        &["plant.drive_bandwidth", "raise plant.substeps"],
    );
    // The default drive follows the output, and the resolved file states it.
    let s = Scenario::from_toml("[controller]\noutput = \"wheel-speed\"\n").unwrap();
    assert_eq!(s.drive_kind(), DriveKind::Velocity);
    assert!(s.to_toml().contains("drive = \"velocity\""));
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
}

/// The tracker is the model-level controller plus conversions: in torque
/// mode on exact odometry it commands what the controller commands.
#[test]
fn in_torque_mode_the_tracker_is_the_controller() {
    let scenario = Scenario::default();
    let sim = scenario.simulate().unwrap();
    let mut controller = scenario.controller().unwrap();
    let reference = scenario.build_reference().unwrap();
    let mut tracker = scenario.tracker().unwrap();
    for r in sim.records.iter().take(100) {
        let odometry = Odometry {
            pose: Pose2 {
                x: r.state.q[0] - scenario.robot.d * r.state.phi().cos(),
                y: r.state.q[1] - scenario.robot.d * r.state.phi().sin(),
                yaw: r.state.phi(),
            },
            motion: Motion::WheelSpeeds {
                right: r.state.nu[0],
                left: r.state.nu[1],
            },
        };
        let a = tracker.compute(r.t, &odometry).unwrap().values();
        let b = controller.compute(r.t, &r.state, reference.as_ref()).tau;
        assert!((a - b).amax() < 1e-9 * (1.0 + b.amax()), "t = {}", r.t);
    }
}
