//! The controller's plan over its horizon (`Controller::prediction`): what
//! it must satisfy.
//!
//! * Its first input is the commanded `v`, its first output the output
//!   point of the measured state.
//! * Box mode: the predicted positions are the condensed prediction
//!   `X = Psi x_0 + Theta V` of the planned inputs `V` (matrix powers of
//!   `A`, a formula independent of the controller's step-by-step roll-out),
//!   with `V` formed from the QP's own variables and the reference.
//! * On the plant: the one-step prediction matches where the output point
//!   really is one period later, to the order of the zero-order-hold error
//!   (the law holds the torque, not `v`, over the period).

use nalgebra::Vector2;
use wmr_mpc::control::Controller;
use wmr_mpc::model::RobotModel;
use wmr_mpc::mpc::{AxisBounds, FlMpc, Formulation};
use wmr_mpc::scenario::Scenario;

fn controller(scenario: &Scenario) -> FlMpc {
    let model = RobotModel::new(scenario.robot).unwrap();
    FlMpc::new(
        model,
        scenario.controller.output_point,
        scenario.controller.mpc,
    )
    .unwrap()
}

#[test]
fn there_is_no_plan_before_the_first_step_or_after_a_reset() {
    let scenario = Scenario::default();
    let reference = scenario.build_reference().unwrap();
    let mut mpc = controller(&scenario);
    assert!(mpc.prediction().is_none());
    mpc.compute(0.0, &scenario.initial.state(), reference.as_ref());
    assert!(mpc.prediction().is_some());
    mpc.reset();
    assert!(mpc.prediction().is_none());
}

/// Checks the plan of `mpc` after a step at `(t, state)` against the
/// condensed prediction of each axis QP.
fn check_against_condensed(scenario: &Scenario, bounds: bool) {
    let sim = scenario.simulate().unwrap();
    let reference = scenario.build_reference().unwrap();
    let mut mpc = controller(scenario);
    let n = scenario.controller.mpc.horizon;
    let h = scenario.controller.mpc.dt;
    let mut active_steps = 0;
    for r in sim.records.iter().step_by(7) {
        let command = mpc.compute(r.t, &r.measured, reference.as_ref());
        let plan = mpc.prediction().expect("fl-mpc predicts");
        assert_eq!((plan.t0, plan.dt), (r.t, h));
        assert_eq!((plan.outputs.len(), plan.inputs.len()), (n + 1, n));
        assert_eq!(plan.inputs[0], command.v);
        let y0 = mpc.law().output(&r.measured);
        assert!((plan.outputs[0] - y0).norm() < 1e-15);
        let y_dot0 = mpc.law().output_velocity(&r.measured);
        let axes = mpc.axes().expect("box mode");
        active_steps += usize::from(command.qp.unwrap().active_rows > 0);
        for (i, axis) in axes.iter().enumerate() {
            let c = axis.condensed();
            let u = axis.solver().solution();
            let sample = |j: usize| reference.sample(r.t + j as f64 * h);
            // The inputs from the QP's own variables: v_k = u_k + y*''_k
            // (error formulation) or u_k; step 0 is the command (clipped
            // to the input bound, as the solution is up to rounding).
            let literal = scenario.controller.mpc.formulation == Formulation::Literal;
            let v: Vec<f64> = (0..n)
                .map(|k| match (k, literal) {
                    (0, _) => command.v[i],
                    (_, true) => u[k],
                    (_, false) => u[k] + sample(k).acceleration[i],
                })
                .collect();
            for j in 0..n {
                let mut x = c.psi[(2 * j, 0)] * y0[i] + c.psi[(2 * j, 1)] * y_dot0[i];
                for k in 0..n {
                    x += c.theta[(2 * j, k)] * v[k];
                }
                let got = plan.outputs[j + 1][i];
                assert!(
                    (got - x).abs() < 1e-12 * (1.0 + x.abs()),
                    "t = {}, axis {i}, step {}: plan {got}, condensed {x}",
                    r.t,
                    j + 1
                );
            }
            assert!((plan.inputs[1][i] - v[1]).abs() < 1e-12 * (1.0 + v[1].abs()));
        }
    }
    if bounds {
        assert!(active_steps > 10, "bounds active on {active_steps} steps");
    }
}

#[test]
fn the_plan_is_the_condensed_prediction_in_both_formulations() {
    let scenario = Scenario::default();
    check_against_condensed(&scenario, false);
    let mut literal = Scenario::default();
    literal.controller.mpc.formulation = Formulation::Literal;
    check_against_condensed(&literal, false);
}

#[test]
fn the_plan_is_the_condensed_prediction_with_active_bounds() {
    let mut scenario = Scenario::default();
    let mpc = &mut scenario.controller.mpc;
    mpc.a_max = 1.0;
    mpc.velocity_bounds = Some(AxisBounds {
        x: [-1.9, 1.9],
        y: [-1.9, 1.9],
    });
    check_against_condensed(&scenario, true);
}

/// On the plant (no mismatch, no noise), the predicted output one period
/// ahead is where the output point is one period later. The law holds the
/// torque over the period while `v` is what the plan holds: the difference
/// is `h^3 / 6 |v'|` in position to first order, `v' = y*'''` once settled.
/// Measured (paper circle, box mode): 1.2e-4 m at worst (the start-up, when
/// `v` changes fastest), 4.17e-5 m settled against the bound's 4.17e-5 m.
#[test]
fn the_one_step_prediction_matches_the_plant() {
    for mode in ["box", "wheel"] {
        let mut scenario = Scenario::default();
        if mode == "wheel" {
            scenario = Scenario::preset("fast-circle-wheel").unwrap();
        }
        let reference = scenario.build_reference().unwrap();
        let mut tracker = scenario.tracker().unwrap();
        let mut predicted: Vec<Vector2<f64>> = Vec::new();
        let sim = scenario
            .closed_loop()
            .unwrap()
            .run_with(&mut tracker, |view| {
                predicted.push(view.prediction.expect("fl-mpc predicts").outputs[1])
            });
        assert_eq!(predicted.len(), sim.records.len());
        let mut worst: f64 = 0.0;
        let mut worst_late: f64 = 0.0;
        let late = sim.records.len() * 2 / 3;
        for (k, pair) in sim.records.windows(2).enumerate() {
            let e = (predicted[k] - pair[1].point).norm();
            worst = worst.max(e);
            if k >= late {
                worst_late = worst_late.max(e);
            }
        }
        // Settled, the output follows the reference, v = y*'' + small, and
        // the held torque lets y'' drift from v by its rate of change: the
        // position error after one period is h^3 / 6 |y*'''| to first order.
        let h = scenario.controller.mpc.dt;
        let jerk = sim.records[late..]
            .iter()
            .map(|r| {
                let eps = 1e-4;
                let a = |t: f64| reference.sample(t).acceleration;
                ((a(r.t + eps) - a(r.t - eps)) / (2.0 * eps)).norm()
            })
            .fold(0.0, f64::max);
        let bound = h.powi(3) / 6.0 * jerk;
        eprintln!(
            "{mode}: worst {worst:.3e} m, settled {worst_late:.3e} m, h^3/6 |y'''| = {bound:.3e} m"
        );
        assert!(worst < 1e-3, "{mode}: one-step prediction off by {worst} m");
        assert!(
            worst_late < 1.05 * bound,
            "{mode}: settled one-step prediction off by {worst_late} m, bound {bound} m"
        );
    }
}

#[test]
fn other_controllers_report_no_plan_unless_they_have_one() {
    let scenario = Scenario::default();
    let reference = scenario.build_reference().unwrap();
    let mut pd = scenario
        .build_controller(wmr_mpc::scenario::ControllerKind::FlPd)
        .unwrap();
    pd.compute(0.0, &scenario.initial.state(), reference.as_ref());
    assert!(pd.prediction().is_none());
}
