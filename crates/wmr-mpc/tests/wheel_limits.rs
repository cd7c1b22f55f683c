//! Wheel limits inside the MPC (`constraint_mode = "wheel"`): the torque rows
//! of the current step are the linearizing law, the closed loop never
//! commands more than `tau_max`, the QP stays feasible far off the
//! reference, the other limits hold up to the soft rows' slack, the coupled
//! QP is the per-axis QP without limits, it solves to the KKT conditions
//! and its step does not allocate.

mod alloc_counter;

use alloc_counter::allocations;
use nalgebra::{Vector2, Vector5};
use wmr_mpc::control::Controller;
use wmr_mpc::feedback::{FeedbackLinearization, OutputPoint};
use wmr_mpc::metrics::Metrics;
use wmr_mpc::model::{RobotModel, RobotParams, RobotState};
use wmr_mpc::mpc::limits::RowKind;
use wmr_mpc::mpc::{
    ConstraintMode, CoupledQp, FlMpc, Limits, MpcSettings, ObserverSettings, SolverKind,
};
use wmr_mpc::qp::QpStatus;
// The testkit's independent KKT verifier.
use wmr_mpc::reference::{Circle, RefSample, Reference};
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{Plant, Simulation};
use wmr_qp_testkit::verify::residual as kkt_residual;

fn shipped(name: &str) -> Scenario {
    let path = format!("{}/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn law() -> FeedbackLinearization {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    FeedbackLinearization::new(model, OutputPoint::default()).unwrap()
}

/// Every limit set, so that rows of every kind are present.
fn all_limits() -> Limits {
    Limits {
        tau_max: Some(6.0),
        no_load_speed: Some(40.0),
        omega_max: Some(15.0),
        v_max: Some(1.5),
        w_max: Some(1.5),
        acc_max: Some(1.5),
        alpha_max: Some(3.0),
        ..Limits::default()
    }
}

fn wheel_settings(limits: Limits) -> MpcSettings {
    MpcSettings {
        q_pos: 100.0,
        q_vel: 10.0,
        constraint_mode: ConstraintMode::Wheel,
        limits,
        ..MpcSettings::default()
    }
}

fn samples(reference: &dyn Reference, t: f64, settings: &MpcSettings) -> Vec<RefSample> {
    (0..=settings.horizon)
        .map(|j| reference.sample(t + j as f64 * settings.dt))
        .collect()
}

/// Small deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
}

fn circle() -> Circle {
    Circle {
        center: Vector2::zeros(),
        radius: 1.5,
        rate: 1.6,
        phase: 0.0,
    }
}

#[test]
fn torque_rows_reproduce_the_linearizing_law_for_the_current_state() {
    let law = law();
    let settings = wheel_settings(all_limits());
    let reference = circle();
    let mut qp = CoupledQp::new(&settings, law).unwrap();
    let plant = Plant::new(*law.model(), Some(6.0), 10).with_wheel_speed_limit(Some(40.0));
    let n = settings.horizon;
    let kinds = qp.row_kinds().to_vec();
    let mut rng = Rng(7);
    let mut worst: f64 = 0.0;
    for case in 0..200 {
        let t = rng.range(0.0, 20.0);
        let state = RobotState {
            q: Vector5::new(
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
                rng.range(-20.0, 20.0),
                0.0,
                0.0,
            ),
            nu: Vector2::new(rng.range(-30.0, 30.0), rng.range(-30.0, 30.0)),
        };
        qp.update(t, &state, &samples(&reference, t, &settings));
        let (_, lo, hi) = qp.data();
        let g = &qp.problem().g;
        // The torques the plant gives at these wheel speeds: its clamp of
        // very large commands.
        let top = plant.applied_torque(&Vector2::repeat(1e9), &state.nu);
        let bottom = plant.applied_torque(&Vector2::repeat(-1e9), &state.nu);
        for _ in 0..5 {
            let u: Vec<f64> = (0..2 * n).map(|_| rng.range(-10.0, 10.0)).collect();
            let tau = law.torque(&state, &qp.acceleration_of(&u));
            for (p, kind) in kinds.iter().enumerate() {
                let RowKind::Torque { wheel, .. } = *kind else {
                    continue;
                };
                // Row p of step 0: [lo, hi] = [bottom, top] - c, the torque
                // is G u + c.
                let gu: f64 = (0..2 * n).map(|i| g[(p, i)] * u[i]).sum();
                let rows = gu + top[wheel] - hi[p];
                let err = (rows - tau[wheel]).abs() / (1.0 + tau[wheel].abs());
                worst = worst.max(err);
                assert!(err < 1e-12, "case {case}: rows {rows}, law {}", tau[wheel]);
                let width = (top[wheel] - bottom[wheel]) - (hi[p] - lo[p]);
                assert!(
                    width.abs() < 1e-12 * (1.0 + top[wheel].abs()),
                    "case {case}"
                );
            }
        }
        // The solved input respects the hard rows: the plant (6 N m, motor
        // envelope of no-load speed 40 rad/s) passes its torque on unchanged.
        let (v, info) = qp.solve();
        assert_ne!(info.status, QpStatus::InvalidData);
        let tau = law.torque(&state, &v);
        let applied = plant.applied_torque(&tau, &state.nu);
        assert!(
            (applied - tau).amax() <= 1e-9,
            "case {case}: {tau} -> {applied}"
        );
    }
    eprintln!("largest relative difference rows vs law: {worst:.2e}");
}

#[test]
fn without_active_limits_the_coupled_qp_is_the_per_axis_qp() {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let point = OutputPoint::default();
    let boxed = MpcSettings {
        q_pos: 100.0,
        q_vel: 10.0,
        a_max: 1e9,
        ..MpcSettings::default()
    };
    let wheel = MpcSettings {
        limits: Limits {
            tau_max: Some(1e9),
            ..Limits::default()
        },
        constraint_mode: ConstraintMode::Wheel,
        ..boxed
    };
    let reference = circle();
    let mut a = FlMpc::new(model, point, boxed).unwrap();
    let mut b = FlMpc::new(model, point, wheel).unwrap();
    let mut rng = Rng(3);
    for _ in 0..50 {
        let t = rng.range(0.0, 10.0);
        let state = RobotState {
            q: Vector5::new(
                rng.range(-2.0, 2.0),
                rng.range(-2.0, 2.0),
                rng.range(-7.0, 7.0),
                0.0,
                0.0,
            ),
            nu: Vector2::new(rng.range(-20.0, 20.0), rng.range(-20.0, 20.0)),
        };
        let (va, _) = a.output_acceleration(t, &state, &reference);
        let (vb, _) = b.output_acceleration(t, &state, &reference);
        assert!((va - vb).amax() < 1e-9 * (1.0 + va.amax()), "{va} vs {vb}");
    }
}

fn run(scenario: &Scenario) -> (Simulation, Metrics) {
    let sim = scenario.simulate().unwrap();
    let metrics = Metrics::of(&sim);
    (sim, metrics)
}

fn as_box(scenario: &Scenario) -> Scenario {
    let mut s = scenario.clone();
    s.controller.mpc.constraint_mode = ConstraintMode::Box;
    s.controller.mpc.limits = Limits::default();
    s
}

#[test]
fn wheel_mode_never_commands_more_than_tau_max() {
    for name in ["fast-circle-wheel", "rounded-square-wheel"] {
        let scenario = shipped(name);
        let tau_max = scenario.controller.mpc.limits.tau_max.unwrap();
        let (sim, m) = run(&scenario);
        assert!(m.completed, "{name}");
        let peak = sim
            .records
            .iter()
            .map(|r| r.tau_cmd.amax())
            .fold(0.0, f64::max);
        assert!(
            peak <= tau_max + 1e-9,
            "{name}: commanded {peak} > {tau_max}"
        );
        assert_eq!(m.saturated_steps, 0, "{name}");
        assert_eq!(m.qp_fallback_steps, 0, "{name}");
        let (_, b) = run(&as_box(&scenario));
        eprintln!(
            "{name}: wheel RMSE {:.4} m, peak |tau_cmd| {peak:.6} N m; box RMSE {:.4} m, {} steps clipped",
            m.rmse, b.rmse, b.saturated_steps
        );
        if name == "fast-circle-wheel" {
            // The box mode asks for more than the motors give and tracks worse.
            assert!(b.saturated_steps > 100, "{}", b.saturated_steps);
            assert!(m.rmse < 0.7 * b.rmse, "{} vs {}", m.rmse, b.rmse);
            assert!(m.max_error_last_5s < 1e-3, "{}", m.max_error_last_5s);
        }
    }
}

#[test]
fn with_the_observer_the_compensated_torque_stays_within_tau_max() {
    // A heavier robot than the controller's model: the observer's
    // compensation is large, and the torque rows must bound law plus
    // compensation, not the law's torque alone.
    let mut scenario = shipped("fast-circle-wheel");
    scenario.controller.mpc.observer = Some(ObserverSettings::default());
    let mut heavy = scenario.robot;
    heavy.m_c *= 1.3;
    heavy.i_c *= 1.3;
    scenario.plant.params = Some(heavy);
    let tau_max = scenario.controller.mpc.limits.tau_max.unwrap();
    let (sim, m) = run(&scenario);
    assert!(m.completed);
    let peak = sim
        .records
        .iter()
        .map(|r| r.tau_cmd.amax())
        .fold(0.0, f64::max);
    let at_limit = sim
        .records
        .iter()
        .filter(|r| r.tau_cmd.amax() > tau_max - 1e-6)
        .count();
    // The plant's motor envelope is evaluated at the true wheel speeds, the
    // torque rows' at the observer's estimate: they differ by a little.
    let clip = sim
        .records
        .iter()
        .map(|r| (r.tau - r.tau_cmd).amax())
        .fold(0.0, f64::max);
    eprintln!(
        "peak {peak} N m, {at_limit} steps at tau_max, {} steps clipped by up to {clip:.2e} N m, RMSE {:.4} m",
        m.saturated_steps, m.rmse
    );
    assert!(
        at_limit > 0,
        "the limit never binds: the test shows nothing"
    );
    assert!(peak <= tau_max + 1e-9, "commanded {peak} > {tau_max}");
    assert!(clip < 1e-2, "clipped by {clip} N m");
}

#[test]
fn qp_stays_feasible_far_off_the_reference() {
    let starts = [
        (6.0, -4.0, 0.0, 0.0, 0.0),
        (0.0, 0.0, std::f64::consts::PI, 0.0, 0.0),
        (1.5, 0.0, -std::f64::consts::FRAC_PI_2, 30.0, 30.0),
        (-3.0, 2.0, 1.0, 40.0, -40.0),
        (10.0, 10.0, 2.0, -25.0, -5.0),
    ];
    for (x_c, y_c, phi, omega_r, omega_l) in starts {
        let mut scenario = shipped("fast-circle-wheel");
        scenario.duration = 8.0;
        scenario.controller.mpc.limits = all_limits();
        scenario.initial.x_c = x_c;
        scenario.initial.y_c = y_c;
        scenario.initial.phi = phi;
        scenario.initial.omega_r = omega_r;
        scenario.initial.omega_l = omega_l;
        let (sim, m) = run(&scenario);
        assert!(m.completed, "start {x_c}, {y_c}: {:?}", m.failure);
        assert_eq!(
            m.qp_status.get("solved"),
            Some(&m.steps),
            "{:?}",
            m.qp_status
        );
        for r in &sim.records {
            assert!(r.tau_cmd.amax() <= 6.0 + 1e-9, "t = {}: {}", r.t, r.tau_cmd);
        }
        eprintln!(
            "start ({x_c}, {y_c}, {phi:.2}, {omega_r}, {omega_l}): all {} QPs solved, error {:.3} -> {:.3} m",
            m.steps,
            sim.records[0].error().norm(),
            sim.records.last().unwrap().error().norm()
        );
    }
}

#[test]
fn wheel_speed_and_body_limits_hold_up_to_the_slack() {
    let limits = all_limits();
    let mut scenario = shipped("fast-circle-wheel");
    scenario.duration = 10.0;
    scenario.controller.mpc.limits = limits;
    let model = RobotModel::new(scenario.robot).unwrap();
    let reference = scenario.build_reference().unwrap();
    let mut mpc = FlMpc::new(
        model,
        scenario.controller.output_point,
        scenario.controller.mpc,
    )
    .unwrap();
    // The closed loop by hand, to read the QP's slacks at every step.
    let closed = scenario.closed_loop().unwrap();
    let h = scenario.controller.mpc.dt;
    let mut state = scenario.initial.state();
    let (mut slack, mut peaks): (f64, [f64; 6]) = (0.0, [0.0; 6]);
    let mut clipped = 0;
    let mut previous: Option<Vector2<f64>> = None;
    for k in 0..scenario.steps() {
        let t = k as f64 * h;
        let command = mpc.compute(t, &state, reference.as_ref());
        let qp = mpc.coupled().unwrap();
        slack = slack.max(qp.max_slack());
        let body = model.body_velocity(&state.nu);
        peaks[0] = peaks[0].max(command.tau.amax());
        peaks[1] = peaks[1].max(state.nu.amax());
        peaks[2] = peaks[2].max(body[0].abs());
        peaks[3] = peaks[3].max(body[1].abs());
        if let Some(before) = previous {
            let rate = (body - before) / h;
            peaks[4] = peaks[4].max(rate[0].abs());
            peaks[5] = peaks[5].max(rate[1].abs());
        }
        previous = Some(body);
        let tau = closed.plant.applied_torque(&command.tau, &state.nu);
        clipped += ((tau - command.tau).amax() > 1e-9) as usize;
        state = closed.plant.advance(&state, &tau, h);
    }
    let max = [6.0, 15.0, 1.5, 1.5, 1.5, 3.0];
    let names = [
        "|tau|",
        "|nu|",
        "|v|",
        "|w|",
        "|v'| (mean over a step)",
        "|w'| (mean over a step)",
    ];
    eprintln!("largest soft-row slack: {slack:.3e}");
    for i in 0..6 {
        eprintln!(
            "{}: peak {:.4}, limit {} ({:+.2} %)",
            names[i],
            peaks[i],
            max[i],
            100.0 * (peaks[i] / max[i] - 1.0)
        );
    }
    assert!(peaks[0] <= 6.0 + 1e-9);
    assert_eq!(clipped, 0, "steps the plant clipped");
    // The predicted rows are approximate (heading along the horizon from the
    // reference): allow 3 % beyond the limit plus the reported slack.
    for i in 1..6 {
        assert!(
            peaks[i] <= 1.03 * max[i] + slack,
            "{}: {} > {}",
            names[i],
            peaks[i],
            max[i]
        );
    }
}

#[test]
fn coupled_qp_solves_to_kkt_and_agrees_with_clarabel() {
    let law = law();
    let reference = circle();
    let das = wheel_settings(all_limits());
    let clarabel = MpcSettings {
        solver: SolverKind::Clarabel,
        ..das
    };
    let mut a = CoupledQp::new(&das, law).unwrap();
    let mut b = CoupledQp::new(&clarabel, law).unwrap();
    let mut active = 0;
    let mut rng = Rng(11);
    for _ in 0..30 {
        let t = rng.range(0.0, 5.0);
        let state = RobotState {
            q: Vector5::new(
                rng.range(0.5, 2.5),
                rng.range(-1.0, 1.0),
                rng.range(0.0, 3.0),
                0.0,
                0.0,
            ),
            nu: Vector2::new(rng.range(-20.0, 20.0), rng.range(-20.0, 20.0)),
        };
        let s = samples(&reference, t, &das);
        a.update(t, &state, &s);
        b.update(t, &state, &s);
        let (_, ia) = a.solve();
        let (_, ib) = b.solve();
        assert_eq!(ia.status, QpStatus::Solved);
        assert_eq!(ib.status, QpStatus::Solved);
        active += (ia.active_rows > 0) as usize;
        let (f, lo, hi) = a.data();
        let sa = a.solver();
        let r = kkt_residual(
            a.problem(),
            f,
            lo,
            hi,
            sa.solution(),
            sa.multipliers(),
            sa.slacks(),
        );
        // Relative residual; these starts violate the speed limits, so slacks
        // (up to tens) and multipliers at the penalty (1e4) are in play.
        assert!(r < 1e-7, "KKT residual {r}");
        let (ua, ub) = (sa.solution(), b.solver().solution());
        let scale = 1.0 + ua.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = ua
            .iter()
            .zip(ub)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(diff < 1e-5 * scale, "DAS and Clarabel differ by {diff}");
    }
    assert!(active >= 20, "only {active} instances with active rows");
}

#[test]
fn settings_are_read_and_checked() {
    let text = r#"
        [plant]
        torque_limit = 6.0
        [controller.mpc]
        constraint_mode = "wheel"
        [controller.mpc.limits]
        tau_max = 6.0
        omega_max = 20.0
        v_max = 2.0
        w_max = 2.0
        acc_max = 1.0
        alpha_max = 3.0
        heading_tolerance = 0.02
    "#;
    let s = Scenario::from_toml(text).unwrap();
    let l = s.controller.mpc.limits;
    assert_eq!(s.controller.mpc.constraint_mode, ConstraintMode::Wheel);
    assert_eq!(
        (l.tau_max, l.omega_max, l.acc_max),
        (Some(6.0), Some(20.0), Some(1.0))
    );
    assert_eq!(l.heading_tolerance, 0.02);
    // The resolved scenario reads back the same.
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
    let err = |text: &str| Scenario::from_toml(text).unwrap_err().to_string();
    let e = err(
        "[controller.mpc]\nconstraint_mode = \"wheel\"\n[controller.mpc.limits]\ntau_max = -2.0\n",
    );
    assert!(e.contains("controller.mpc.limits.tau_max = -2"), "{e}");
    let e = err("[controller.mpc.limits]\ntau_max = 2.0\n");
    assert!(
        e.contains("controller.mpc.constraint_mode") && e.contains("box"),
        "{e}"
    );
    let e = err("[controller.mpc]\nconstraint_mode = \"wheel\"\n");
    assert!(e.contains("needs at least one"), "{e}");
    let e = err("[controller.mpc.limits]\ntorque_max = 2.0\n");
    assert!(e.contains("torque_max"), "{e}");
    let e = err("[controller.mpc]\nconstraint_mode = \"wheels\"\n");
    assert!(e.contains("wheels"), "{e}");
    let e = err(concat!(
        "[controller.mpc]\nconstraint_mode = \"wheel\"\nformulation = \"literal\"\n",
        "[controller.mpc.limits]\ntau_max = 2.0\n"
    ));
    assert!(e.contains("controller.mpc.formulation"), "{e}");
    let e = err(concat!(
        "[controller.mpc]\nconstraint_mode = \"wheel\"\n",
        "position_bounds = { x = [-1.0, 1.0], y = [-1.0, 1.0] }\n",
        "[controller.mpc.limits]\ntau_max = 2.0\n"
    ));
    assert!(e.contains("controller.mpc.position_bounds"), "{e}");
    let e = err("[controller.mpc]\nconstraint_mode = \"wheel\"\n[controller.mpc.limits]\nno_load_speed = 40.0\n");
    assert!(
        e.contains("controller.mpc.limits.no_load_speed") && e.contains("tau_max"),
        "{e}"
    );
    // The defaults are the paper's box mode.
    let d = MpcSettings::default();
    assert_eq!(d.constraint_mode, ConstraintMode::Box);
    assert!(d.limits.is_empty());
}

// --- The control step does not allocate. ---

#[test]
fn the_wheel_mode_step_does_not_allocate() {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let reference = circle();
    let mut mpc = FlMpc::new(model, OutputPoint::default(), wheel_settings(all_limits())).unwrap();
    let mut state = RobotState::at_rest(2.0, 0.0, std::f64::consts::FRAC_PI_2);
    let plant = Plant::new(model, Some(6.0), 10).with_wheel_speed_limit(Some(40.0));
    let mut refreshed = 0;
    for k in 0..200 {
        let t = k as f64 * 0.05;
        let (command, count) = allocations(|| mpc.compute(t, &state, &reference));
        assert_eq!(count, 0, "step {k} allocated");
        refreshed += mpc.coupled().unwrap().refreshed_rows();
        state = plant.advance(&state, &plant.applied_torque(&command.tau, &state.nu), 0.05);
    }
    assert!(refreshed > 0, "no step rebuilt rows");
}
