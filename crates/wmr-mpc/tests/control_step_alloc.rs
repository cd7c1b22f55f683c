//! The control step of `fl-mpc` allocates nothing: a counting global
//! allocator counts the allocations this thread makes inside
//! `Controller::compute`, after one warm-up step, along the measured states
//! of a closed-loop run of the paper circle, with default settings and with
//! soft output bounds that become active.

use wmr_mpc::control::Controller;
use wmr_mpc::model::RobotModel;
use wmr_mpc::mpc::{AxisBounds, FlMpc, MpcSettings};
use wmr_mpc::scenario::Scenario;

mod alloc_counter;
use alloc_counter::allocations;

#[test]
fn the_counter_sees_allocations() {
    let (v, n) = allocations(|| vec![1.0; 10]);
    assert_eq!((v.len(), n), (10, 1));
}

/// Runs `scenario` in closed loop, then replays its measured states through
/// a fresh `FlMpc` and counts the allocations of every step after the
/// first. Returns the number of steps with an active QP row.
fn check(scenario: &Scenario) -> usize {
    let sim = scenario.simulate().unwrap();
    let reference = scenario.build_reference().unwrap();
    assert!(sim.records.len() > 100);
    let model = RobotModel::new(scenario.robot).unwrap();
    let mut mpc = FlMpc::new(
        model,
        scenario.controller.output_point,
        scenario.controller.mpc,
    )
    .unwrap();
    let first = &sim.records[0];
    mpc.compute(first.t, &first.measured, reference.as_ref());
    let mut active = 0;
    for r in &sim.records[1..] {
        let ((command, horizon), count) = allocations(|| {
            let command = mpc.compute(r.t, &r.measured, reference.as_ref());
            (command, mpc.prediction().map(|p| p.outputs.len()))
        });
        assert_eq!(count, 0, "t = {}: {count} allocations", r.t);
        assert_eq!(horizon, Some(scenario.controller.mpc.horizon + 1));
        let qp = command.qp.expect("fl-mpc reports its QPs");
        assert!(qp.status.is_solved(), "t = {}: {qp:?}", r.t);
        active += usize::from(qp.active_rows > 0);
    }
    active
}

#[test]
fn control_step_with_default_settings_does_not_allocate() {
    let scenario = Scenario::default();
    assert_eq!(scenario.controller.mpc, MpcSettings::default());
    check(&scenario);
}

#[test]
fn control_step_with_output_bounds_does_not_allocate() {
    let mut scenario = Scenario::default();
    let mpc = &mut scenario.controller.mpc;
    mpc.position_bounds = Some(AxisBounds {
        x: [-2.3, 2.3],
        y: [-2.3, 2.3],
    });
    mpc.velocity_bounds = Some(AxisBounds {
        x: [-1.9, 1.9],
        y: [-1.9, 1.9],
    });
    let active = check(&scenario);
    assert!(active > 100, "bounds active on {active} steps only");
}

/// The robot-facing step (`Tracker::compute`: odometry conversion,
/// controller, set-points) allocates nothing either, in box mode, wheel
/// mode and with the observer, for the three outputs (the observer only
/// with torques, which is what it supports).
#[test]
fn tracker_step_does_not_allocate_in_any_mode_or_output() {
    use wmr_mpc::control::{Odometry, OutputMode};
    let observer = {
        let mut s = Scenario::preset("paper-circle-robust").unwrap();
        s.duration = 10.0;
        s
    };
    let wheel = Scenario::preset("fast-circle-wheel").unwrap();
    let cases = [
        (Scenario::default(), true),
        (wheel, true),
        (observer, false),
    ];
    for (base, velocity_outputs) in cases {
        assert!(base.controller.mpc.observer.is_some() != velocity_outputs);
        let outputs: &[OutputMode] = if velocity_outputs {
            &[
                OutputMode::Torque,
                OutputMode::WheelSpeed,
                OutputMode::Twist,
            ]
        } else {
            &[OutputMode::Torque]
        };
        for &output in outputs {
            let mut scenario = base.clone();
            scenario.controller.output = output;
            let sim = scenario.simulate().unwrap();
            let mut tracker = scenario.tracker().unwrap();
            let odometry: Vec<Odometry> = sim
                .records
                .iter()
                .map(|r| Odometry::of_state(&r.measured, &scenario.robot))
                .collect();
            tracker.compute(0.0, &odometry[0]).unwrap();
            for (r, o) in sim.records.iter().zip(&odometry).skip(1) {
                let (command, count) = allocations(|| tracker.compute(r.t, o));
                assert_eq!(count, 0, "{} {output:?} t = {}", scenario.name, r.t);
                assert_eq!(command.unwrap().mode(), output);
            }
        }
    }
}

/// `ltv-mpc` on its default backend (the dual active-set solver, `H`
/// updated every step) allocates nothing per step either, along the
/// measured states of its own closed loop on the figure-eight.
#[test]
fn ltv_mpc_step_does_not_allocate() {
    use wmr_mpc::control::{LtvMpc, LtvSolver};
    use wmr_mpc::scenario::ControllerKind;
    let mut scenario = Scenario::preset("figure-eight").unwrap();
    scenario.controller.kind = ControllerKind::LtvMpc;
    scenario.duration = 10.0;
    let settings = scenario.controller.ltv_mpc;
    assert_eq!(settings.solver, LtvSolver::DualActiveSet);
    let sim = scenario.simulate().unwrap();
    let reference = scenario.build_reference().unwrap();
    let model = RobotModel::new(scenario.robot).unwrap();
    let mut c = LtvMpc::new(model, scenario.controller.output_point, settings).unwrap();
    let first = &sim.records[0];
    c.compute(first.t, &first.measured, reference.as_ref());
    let mut active = 0;
    for r in &sim.records[1..] {
        let (command, count) = allocations(|| c.compute(r.t, &r.measured, reference.as_ref()));
        assert_eq!(count, 0, "t = {}: {count} allocations", r.t);
        let qp = command.qp.expect("ltv-mpc reports its QP");
        assert!(qp.status.is_solved(), "t = {}: {qp:?}", r.t);
        active += usize::from(qp.active_rows > 0);
    }
    assert!(active > 0, "no step with an active row");
}
