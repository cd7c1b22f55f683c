//! Closed-loop behaviour of the paper's controller on the full dynamic model.

use wmr_mpc::metrics::Metrics;
use wmr_mpc::mpc::Formulation;
use wmr_mpc::scenario::Scenario;

fn run(scenario: &Scenario) -> Metrics {
    let sim = scenario.simulate().unwrap();
    Metrics::of(&sim)
}

/// Measured: settles (tube 2.7 cm) at 12.95 s, 0.16 mm over the last 5 s.
#[test]
fn paper_circle_error_formulation_settles_below_a_millimetre() {
    let m = run(&Scenario::default());
    assert!(m.completed);
    assert_eq!(m.qp_status.get("solved"), Some(&m.steps), "every QP solved");
    let ts = m.settling_time.expect("settles");
    assert!(ts < 20.0, "settling time {ts} s");
    assert!(
        m.max_error_last_5s < 1e-3,
        "last 5 s error {} m",
        m.max_error_last_5s
    );
}

/// Eq. (24) read literally penalizes the centripetal acceleration the
/// circle needs: the point ends on a smaller lagging circle 1.01 m from the
/// reference (measured RMS over the last 5 s: 1.0092 m, constant to 1e-4 m).
#[test]
fn paper_circle_literal_formulation_leaves_a_large_error() {
    let mut s = Scenario::default();
    s.controller.mpc.formulation = Formulation::Literal;
    let m = run(&s);
    assert!(m.completed);
    assert!(
        m.settling_time.is_none(),
        "the literal reading never settles"
    );
    assert!(
        (m.rmse_last_5s - 1.01).abs() < 0.02,
        "steady error {} m, expected 1.01 m",
        m.rmse_last_5s
    );
    assert!(
        m.max_error_last_5s - m.rmse_last_5s < 1e-3,
        "a steady lag, not an oscillation"
    );
}

/// The dedicated solver and the reference solver give the same closed loop.
#[test]
fn paper_circle_is_the_same_with_either_solver() {
    use wmr_mpc::mpc::SolverKind;
    let traj = |solver| {
        let mut s = Scenario::default();
        s.controller.mpc.solver = solver;
        // Output bounds that bite, so the constrained path is compared too.
        s.controller.mpc.position_bounds = Some(wmr_mpc::mpc::AxisBounds {
            x: [-2.3, 2.3],
            y: [-2.05, 2.3],
        });
        s.simulate().unwrap()
    };
    let (a, b) = (traj(SolverKind::DualActiveSet), traj(SolverKind::Clarabel));
    let active = a
        .records
        .iter()
        .filter(|r| r.qp.unwrap().active_rows > 0)
        .count();
    assert!(active > 20, "bounds active on {active} steps");
    let mut worst: f64 = 0.0;
    for (x, y) in a.records.iter().zip(&b.records) {
        worst = worst.max((x.state.q - y.state.q).amax());
        worst = worst.max((x.v - y.v).amax());
    }
    assert!(worst < 1e-9, "trajectories differ by {worst}");
}

/// The default solver is the dual active-set method and it solves every step.
#[test]
fn paper_circle_default_solver_results() {
    let m = run(&Scenario::default());
    assert_eq!(m.qp_status.get("solved"), Some(&m.steps));
    assert!(m.max_error_last_5s < 1e-3);
}
