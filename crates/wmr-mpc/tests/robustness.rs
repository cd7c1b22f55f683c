//! Each plant-side effect does what it claims, and the sweep's sampling is
//! deterministic. Short runs: this suite runs in debug builds.

use nalgebra::Vector2;
use wmr_mpc::control::Odometry;
use wmr_mpc::metrics::Metrics;
use wmr_mpc::model::{RobotModel, RobotParams, RobotState};
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{
    Disturbances, DriveInput, ForcePulse, Frame, Plant, Sensor, SensorNoise, Simulation, Wheel,
    WheelSlip,
};
use wmr_mpc::uncertainty::Distribution;

fn simulate(s: &Scenario) -> Simulation {
    s.simulate().unwrap()
}

fn short() -> Scenario {
    Scenario {
        duration: 1.5,
        ..Scenario::default()
    }
}

/// Everything but the wall-clock times.
fn same_run(a: &Simulation, b: &Simulation) {
    assert_eq!(a.outcome, b.outcome);
    assert_eq!(a.records.len(), b.records.len());
    for (x, y) in a.records.iter().zip(&b.records) {
        assert_eq!(
            (x.t, x.state, x.measured, x.point, x.reference),
            (y.t, y.state, y.measured, y.point, y.reference)
        );
        assert_eq!(
            (x.tau_cmd, x.tau, x.motor_torque, x.v),
            (y.tau_cmd, y.tau, y.motor_torque, y.v)
        );
    }
}

#[test]
fn zero_effect_settings_reproduce_the_nominal_run_bit_for_bit() {
    let nominal = short();
    let mut zero = short();
    let p = &mut zero.plant;
    p.mismatch.m_c = 1.0;
    p.noise = SensorNoise {
        seed: 77,
        ..SensorNoise::default()
    };
    p.delay = 0;
    p.pulses.push(ForcePulse {
        start: 0.2,
        duration: 0.3,
        ..ForcePulse::default()
    });
    p.slip.push(WheelSlip {
        start: 0.4,
        slip: 0.0,
        ..WheelSlip::default()
    });
    zero.validate().unwrap();
    let (a, b) = (simulate(&nominal), simulate(&zero));
    same_run(&a, &b);
    // Without noise the controller sees the true pose (through base_link
    // and back: to rounding) and the true wheel speeds.
    assert!(a.records.iter().all(|r| {
        (r.measured.q.fixed_rows::<3>(0) - r.state.q.fixed_rows::<3>(0)).amax() < 1e-12
            && r.measured.nu == r.state.nu
    }));
    assert!(a.records.iter().all(|r| r.motor_torque == r.tau));
}

fn model() -> RobotModel {
    RobotModel::new(RobotParams::default()).unwrap()
}

/// Drives `plant` with zero torque from `start` and returns the states at
/// the step times `k h`, `k = 0..=steps`.
fn coast(plant: &Plant, start: RobotState, h: f64, steps: usize) -> Vec<RobotState> {
    let mut x = plant.initial_state(start);
    let mut out = vec![x.robot];
    for k in 0..steps {
        x = plant.step(k as f64 * h, &x, &DriveInput::Torque(Vector2::zeros()), h);
        out.push(x.robot);
    }
    out
}

#[test]
fn a_force_pulse_changes_the_energy_by_its_work() {
    let m = model();
    let mut start = RobotState::at_rest(0.0, 0.0, 0.4);
    start.nu = Vector2::new(9.0, 6.0);
    // World frame: the work of a constant force is F . (x_c(t1) - x_c(t0)),
    // that of the yaw torque M_z (phi(t1) - phi(t0)).
    let pulse = ForcePulse {
        start: 0.25,
        duration: 0.5,
        force: [30.0, -20.0],
        frame: Frame::World,
        torque: 4.0,
    };
    let plant = Plant::new(m, None, 10).with_disturbances(Disturbances::new(&[pulse], &[]));
    let xs = coast(&plant, start, 0.05, 20);
    let (a, b) = (&xs[5], &xs[15]);
    let work = pulse.force[0] * (b.q[0] - a.q[0])
        + pulse.force[1] * (b.q[1] - a.q[1])
        + pulse.torque * (b.q[2] - a.q[2]);
    let energy = |x: &RobotState| m.kinetic_energy(&x.nu);
    let gained = energy(xs.last().unwrap()) - energy(&xs[0]);
    assert!(work.abs() > 1.0, "the pulse does work: {work}");
    assert!(
        (gained - work).abs() < 1e-7 * work.abs(),
        "{gained} vs {work}"
    );
    // Outside the pulse the energy is conserved.
    assert!((energy(&xs[5]) - energy(&xs[0])).abs() < 1e-9);
    // Body frame, pushing forward on a robot driving straight: it stays on
    // its line and gains F |dx|.
    let push = ForcePulse {
        frame: Frame::Body,
        force: [25.0, 0.0],
        torque: 0.0,
        ..pulse
    };
    let plant = Plant::new(m, None, 10).with_disturbances(Disturbances::new(&[push], &[]));
    let mut start = RobotState::at_rest(1.0, 2.0, 0.7);
    start.nu = Vector2::new(5.0, 5.0);
    let xs = coast(&plant, start, 0.05, 20);
    let last = xs.last().unwrap();
    assert!((last.phi() - 0.7).abs() < 1e-12);
    let moved = ((xs[15].q[0] - xs[5].q[0]).powi(2) + (xs[15].q[1] - xs[5].q[1]).powi(2)).sqrt();
    let gained = energy(last) - energy(&xs[0]);
    assert!(
        (gained - 25.0 * moved).abs() < 1e-7 * gained,
        "{gained} vs {}",
        25.0 * moved
    );
}

#[test]
fn a_delay_of_k_steps_delivers_the_state_of_k_steps_ago() {
    let mut s = short();
    s.plant.delay = 3;
    let sim = simulate(&s);
    let r = &sim.records;
    let params = RobotParams::default();
    for n in 0..r.len() {
        // The odometry of the state of 3 steps ago, as the controller sees it.
        let expected = Odometry::of_state(&r[n.saturating_sub(3)].state, &params).to_state(&params);
        assert_eq!(r[n].measured, expected, "step {n}");
    }
    assert_ne!(r[10].measured, r[10].state);
}

#[test]
fn noise_has_the_stated_std_and_is_seeded() {
    let noise = SensorNoise {
        x: 0.01,
        y: 0.02,
        phi: 0.03,
        omega: 0.05,
        seed: 42,
    };
    let mut state = RobotState::at_rest(1.0, -2.0, 0.5);
    state.nu = Vector2::new(3.0, 4.0);
    let params = RobotParams::default();
    let mut sensor = Sensor::new(noise, 0, params);
    let n = 20_000;
    let samples: Vec<Odometry> = (0..n).map(|_| sensor.measure(&state)).collect();
    let stats = |f: &dyn Fn(&Odometry) -> f64| {
        let v: Vec<f64> = samples.iter().map(f).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        (mean, var.sqrt())
    };
    // The odometry is of base_link, d behind the centre of mass.
    let (x0, y0) = (
        1.0 - params.d * 0.5f64.cos(),
        -2.0 - params.d * 0.5f64.sin(),
    );
    let wheel = |o: &Odometry, i: usize| o.wheel_speeds(&params)[i];
    type Component<'a> = &'a dyn Fn(&Odometry) -> f64;
    let cases: [(Component, f64, f64); 5] = [
        (&|o| o.pose.x, x0, 0.01),
        (&|o| o.pose.y, y0, 0.02),
        (&|o| o.pose.yaw, 0.5, 0.03),
        (&|o| wheel(o, 0), 3.0, 0.05),
        (&|o| wheel(o, 1), 4.0, 0.05),
    ];
    for (f, mean, std) in cases {
        let (m, s) = stats(f);
        // Standard errors: std / sqrt(n) for the mean, std / sqrt(2n) for the std.
        assert!(
            (m - mean).abs() < 4.0 * std / (n as f64).sqrt(),
            "{m} vs {mean}"
        );
        assert!((s / std - 1.0).abs() < 0.03, "{s} vs {std}");
    }
    // The same seed gives the same numbers; another seed others.
    let mut again = Sensor::new(noise, 0, params);
    assert!(samples
        .iter()
        .take(100)
        .all(|s| *s == again.measure(&state)));
    let mut other = Sensor::new(SensorNoise { seed: 43, ..noise }, 0, params);
    assert_ne!(other.measure(&state), samples[0]);
    // In the loop: the true state is logged, the noisy one given; repeatable.
    let mut s = short();
    s.plant.noise = noise;
    let (a, b) = (simulate(&s), simulate(&s));
    same_run(&a, &b);
    assert!(a.records.iter().all(|r| r.measured != r.state));
}

#[test]
fn motor_lag_step_response() {
    let m = model();
    let lag = 0.08;
    let plant = Plant::new(m, Some(5.0), 10).with_motor_lag(Some(lag));
    let command = plant.applied_torque(&Vector2::new(7.0, 7.0), &Vector2::zeros());
    assert_eq!(command, Vector2::new(5.0, 5.0), "saturated before the lag");
    let h = 0.02;
    let mut x = plant.initial_state(RobotState::at_rest(0.0, 0.0, 0.0));
    for k in 1..=25 {
        x = plant.step((k - 1) as f64 * h, &x, &DriveInput::Torque(command), h);
        let t = k as f64 * h;
        let tau = 5.0 * (1.0 - (-t / lag).exp());
        assert!((x.motor - Vector2::new(tau, tau)).amax() < 1e-12, "t = {t}");
        // Straight from rest the velocity terms vanish: nu = (S'MS)^-1 int tau.
        let impulse = 5.0 * (t - lag * (1.0 - (-t / lag).exp()));
        let nu = m.reduced_mass_inv() * Vector2::new(impulse, impulse);
        assert!(
            (x.robot.nu - nu).amax() < 1e-9,
            "t = {t}: {} vs {nu}",
            x.robot.nu
        );
    }
}

/// Holds the wheel speeds at `target` with a stiff loop on the nominal
/// model and returns the states at the step times.
fn hold_wheel_speeds(plant: &Plant, target: Vector2<f64>, h: f64, steps: usize) -> Vec<RobotState> {
    let m = model();
    let mut start = RobotState::at_rest(0.0, 0.0, 0.0);
    start.nu = target;
    let mut x = plant.initial_state(start);
    let mut out = vec![x.robot];
    for k in 0..steps {
        let tau = m.torque_for(&x.robot, &((target - x.robot.nu) * 20.0));
        x = plant.step(k as f64 * h, &x, &DriveInput::Torque(tau), h);
        out.push(x.robot);
    }
    out
}

#[test]
fn slip_on_one_wheel_turns_the_robot_towards_it() {
    let m = model();
    let (h, omega, slip, duration) = (0.01, 10.0, 0.4, 1.0);
    let target = Vector2::new(omega, omega);
    let plain = hold_wheel_speeds(&Plant::new(m, None, 4), target, h, 250);
    assert!(
        plain.iter().all(|x| x.phi().abs() < 1e-12),
        "straight without slip"
    );
    let s = WheelSlip {
        wheel: Wheel::Right,
        start: 0.5,
        duration,
        slip,
    };
    let plant = Plant::new(m, None, 4).with_disturbances(Disturbances::new(&[], &[s]));
    let xs = hold_wheel_speeds(&plant, target, h, 250);
    // The right side moves at (1 - s) r omega: yaw rate -s r omega / (2b)
    // while it lasts, to the right (negative phi).
    let p = RobotParams::default();
    let expected = -slip * p.r * omega / (2.0 * p.b) * duration;
    let turned = xs.last().unwrap().phi();
    assert!(
        (turned / expected - 1.0).abs() < 0.03,
        "{turned} vs {expected}"
    );
    // Mid-slip the platform moves at (1 - s/2) r omega.
    let mid = &xs[100];
    let k = Vector2::new(1.0 - slip, 1.0);
    let v = 0.5 * p.r * (k[0] * mid.nu[0] + k[1] * mid.nu[1]);
    let speed = wmr_mpc::sim::effects::slipping_null_space(&m, mid.phi(), &k) * mid.nu;
    let forward = speed[0] * mid.phi().cos() + speed[1] * mid.phi().sin();
    assert!((v - (1.0 - 0.5 * slip) * p.r * omega).abs() < 0.02 * v);
    // The centre of mass is d ahead of the axle: its forward speed is the axle's.
    assert!((forward - v).abs() < 1e-9 * v);
}

#[test]
fn a_slip_switch_keeps_the_platform_momentum_and_never_adds_energy() {
    let m = model();
    let mut start = RobotState::at_rest(0.0, 0.0, 0.0);
    start.nu = Vector2::new(8.0, 8.0);
    let s = WheelSlip {
        wheel: Wheel::Left,
        start: 0.1,
        duration: 0.2,
        slip: 0.5,
    };
    let plant = Plant::new(m, None, 10).with_disturbances(Disturbances::new(&[], &[s]));
    let xs = coast(&plant, start, 0.05, 8);
    // Kinetic energy 1/2 q'M q' with q' = S_s nu under the factors `k`.
    let k = Vector2::new(1.0, 0.5);
    let one = Vector2::new(1.0, 1.0);
    let q_dot = |x: &RobotState, k: &Vector2<f64>| {
        wmr_mpc::sim::effects::slipping_null_space(&m, x.phi(), k) * x.nu
    };
    let energy = |x: &RobotState, k: &Vector2<f64>| {
        let v = q_dot(x, k);
        0.5 * v.dot(&(m.inertia(x.phi()) * v))
    };
    // Coasting, the platform keeps nearly its speed while the left wheel
    // spins up to keep rolling at half its radius.
    let before = q_dot(&xs[2], &one);
    let during = &xs[4];
    let speed = q_dot(during, &k).fixed_rows::<2>(0).norm();
    assert!((speed / before.fixed_rows::<2>(0).norm() - 1.0).abs() < 0.03);
    assert!(during.nu[1] > 1.5 * during.nu[0], "{}", during.nu);
    // The switches lose energy (plastic impact); in between it is conserved.
    let (e0, e1, e2) = (energy(&xs[2], &one), energy(&xs[3], &k), energy(&xs[5], &k));
    assert!(e1 < e0, "{e1} vs {e0}");
    assert!((e2 - e1).abs() < 1e-9 * e1, "{e2} vs {e1}");
    assert!(energy(&xs[8], &one) < e2);
}

#[test]
fn sampling_is_deterministic_whatever_the_thread() {
    let mut base = Scenario {
        duration: 1.0,
        ..Scenario::default()
    };
    base.plant.noise.phi = 0.01;
    base.uncertainty.m_c = Some(Distribution::Uniform([0.7, 1.3]));
    base.uncertainty.i_c = Some(Distribution::Normal([1.0, 0.1]));
    base.uncertainty.initial.x_c = Some(Distribution::Uniform([-0.1, 0.1]));
    base.uncertainty.success.after = 0.5;
    base.validate().unwrap();
    let run = |i: u64| {
        let sample = base.uncertainty.sample(&base, 9, i);
        let sim = simulate(&sample.scenario);
        let m = Metrics::of(&sim);
        (sample, sim, m.rmse)
    };
    let serial: Vec<_> = (0..4).map(run).collect();
    // Two threads, in another order.
    let parallel: Vec<_> = std::thread::scope(|scope| {
        let odd = scope.spawn(|| [3, 1].map(run));
        let even = [2, 0].map(run);
        let odd = odd.join().unwrap();
        vec![
            even[1].clone(),
            odd[1].clone(),
            even[0].clone(),
            odd[0].clone(),
        ]
    });
    for (a, b) in serial.iter().zip(&parallel) {
        assert_eq!(a.0, b.0);
        same_run(&a.1, &b.1);
        assert_eq!(a.2, b.2);
    }
    assert_ne!(serial[0].0.values, serial[1].0.values);
    assert_ne!(serial[0].0.noise_seed, serial[1].0.noise_seed);
    assert_eq!(base.uncertainty.names(), ["m_c", "i_c", "initial.x_c"]);
    for s in &serial {
        let [m_c, i_c, x] = s.0.values[..] else {
            panic!("three values")
        };
        assert!((0.7..1.3).contains(&m_c) && (0.7..=1.3).contains(&i_c));
        assert!((-0.1..0.1).contains(&x));
        assert_eq!(s.0.scenario.plant.mismatch.m_c, m_c);
        assert_eq!(s.0.scenario.initial.x_c, base.initial.x_c + x);
    }
}

#[test]
fn effect_settings_round_trip_and_bad_values_name_field_and_value() {
    let text = r#"
        [plant]
        delay = 2
        motor_lag = 0.02
        [plant.mismatch]
        m_c = 1.3
        [plant.noise]
        x = 0.01
        seed = 5
        [[plant.pulses]]
        start = 10.0
        duration = 0.5
        force = [0.0, 40.0]
        frame = "body"
        [[plant.slip]]
        wheel = "left"
        start = 5.0
        slip = 0.3
        [uncertainty]
        i_c = { normal = [1.0, 0.1] }
        [uncertainty.initial]
        phi = { uniform = [-0.1, 0.1] }
    "#;
    let s = Scenario::from_toml(text).unwrap();
    assert_eq!(s.plant.pulses[0].frame, Frame::Body);
    assert_eq!(s.plant.slip[0].wheel, Wheel::Left);
    assert_eq!(s.plant_params().m_c, 1.3 * RobotParams::default().m_c);
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
    let bad = [
        ("[plant.noise]\nx = -0.1", "plant.noise.x", "-0.1"),
        ("[plant.mismatch]\nr = 0.0", "plant.mismatch.r", "0"),
        ("[plant]\nmotor_lag = -1.0", "plant.motor_lag", "-1"),
        ("[plant]\ndelay = 5000", "plant.delay", "5000"),
        ("[[plant.slip]]\nslip = 1.5", "plant.slip[0].slip", "1.5"),
        (
            "[[plant.pulses]]\nduration = 0.0",
            "plant.pulses[0].duration",
            "0",
        ),
        (
            "[uncertainty]\nm_c = { uniform = [-0.5, 1.0] }",
            "uncertainty.m_c",
            "-0.5",
        ),
        (
            "[uncertainty.success]\ntube = 0.0",
            "uncertainty.success.tube",
            "0",
        ),
        (
            "[[plant.pulses]]\nforce_x = 1.0",
            "unknown field",
            "force_x",
        ),
    ];
    let e = Scenario::default()
        .uncertainty
        .success
        .check_duration("uncertainty.success", 10.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("uncertainty.success.after") && e.contains("15"),
        "{e}"
    );
    for (text, field, value) in bad {
        let e = Scenario::from_toml(text).unwrap_err().to_string();
        assert!(e.contains(field) && e.contains(value), "{text}: {e}");
    }
}

#[test]
fn the_observer_predicts_over_the_delay_and_finds_a_mass_mismatch() {
    use wmr_mpc::mpc::{Observer, ObserverSettings};
    let nominal = RobotParams::default();
    let heavy = RobotParams {
        m_c: 1.3 * nominal.m_c,
        ..nominal
    };
    let (model, truth) = (model(), RobotModel::new(heavy).unwrap());
    let plant = Plant::new(truth, None, 10);
    let (h, delay) = (0.05, 2);
    let settings = ObserverSettings {
        delay,
        ..ObserverSettings::default()
    };
    let mut observer = Observer::new(model, &settings, h);
    let mut sensor = Sensor::new(SensorNoise::default(), delay, *truth.params());
    let measure = |sensor: &mut Sensor, x: &RobotState| sensor.measure(x).to_state(model.params());
    // Driving straight the velocity terms vanish and the disturbance is the
    // difference of the wheel accelerations of the two models under the
    // command; with the compensation the robot accelerates as the nominal
    // model would under `tau`.
    let tau = Vector2::new(2.0, 2.0);
    let mut x = RobotState::at_rest(0.0, 0.0, 0.0);
    let mut estimate = x;
    let mut command = tau;
    for _ in 0..100 {
        estimate = observer.update(&measure(&mut sensor, &x));
        command = tau + observer.compensation();
        observer.commanded(&command);
        x = plant.advance(&x, &command, h);
    }
    let d = (truth.reduced_mass_inv() - model.reduced_mass_inv()) * command;
    let error = (observer.disturbance() - d).amax();
    assert!(error < 1e-5 * d.amax(), "{} vs {d}", observer.disturbance());
    let wanted = model.reduced_mass_inv() * tau;
    let got = truth.reduced_mass_inv() * command;
    assert!(
        (got - wanted).amax() < 1e-5 * wanted.amax(),
        "{got} vs {wanted}"
    );
    // The estimate is of the current state, not of the delayed measurement
    // (the loop ended after advancing: compare with the state before).
    let current = x;
    let next = observer.update(&measure(&mut sensor, &x));
    assert!(
        (next.nu - current.nu).amax() < 1e-6,
        "{} vs {}",
        next.nu,
        current.nu
    );
    // The pose (odometry carries no wheel angles).
    assert!((next.q.fixed_rows::<3>(0) - current.q.fixed_rows::<3>(0)).amax() < 1e-6);
    assert!(
        (estimate.nu - current.nu).amax() > 1e-3,
        "the robot accelerates"
    );
}
