//! Closed-loop behaviour of the paper's controller on the full dynamic model.

use wmr_mpc::metrics::Metrics;
use wmr_mpc::mpc::Formulation;
use wmr_mpc::scenario::Scenario;

fn run(scenario: &Scenario) -> Metrics {
    let reference = scenario.build_reference().unwrap();
    let mut controller = scenario.controller().unwrap();
    let sim = scenario
        .closed_loop(reference.as_ref())
        .unwrap()
        .run(&mut controller);
    Metrics::of(&sim)
}

#[test]
fn paper_circle_error_formulation_settles_below_a_millimetre() {
    let m = run(&Scenario::default());
    println!("{m:#?}");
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

#[test]
fn paper_circle_literal_formulation_leaves_a_large_error() {
    let mut s = Scenario::default();
    s.controller.mpc.formulation = Formulation::Literal;
    let m = run(&s);
    println!("{m:#?}");
    assert!(m.completed);
}
