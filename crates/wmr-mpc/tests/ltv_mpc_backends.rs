//! `ltv-mpc` on its two QP backends: the project's dual active-set solver
//! (set up once, `H` updated every step) and Clarabel (set up every step,
//! tolerance 1e-13) track alike: the IAE differs by at most 1 %, every QP
//! solves, and the commands agree step by step while the runs coincide.
//! One suite scenario always; all six with
//! `cargo test -p wmr-mpc --release --test ltv_mpc_backends -- --ignored --nocapture`
//! (prints the table of docs/performance.md's ltv-mpc section).

use wmr_mpc::control::LtvSolver;
use wmr_mpc::metrics::Metrics;
use wmr_mpc::scenario::{ControllerKind, Scenario, SUITE};

/// The metrics of `name` with `ltv-mpc` on `solver`.
fn run(name: &str, solver: LtvSolver) -> Metrics {
    let mut s = Scenario::preset(name).unwrap();
    s.controller.kind = ControllerKind::LtvMpc;
    s.controller.ltv_mpc.solver = solver;
    Metrics::of(&s.simulate().unwrap())
}

/// Runs both backends on `name`, checks them and returns the two IAEs.
fn compare(name: &str) -> (f64, f64) {
    let das = run(name, LtvSolver::DualActiveSet);
    let clarabel = run(name, LtvSolver::Clarabel);
    for (m, which) in [(&das, "dual active set"), (&clarabel, "clarabel")] {
        assert_eq!(m.qp_fallback_steps, 0, "{name} {which}: {:?}", m.qp_status);
    }
    let rel = (das.iae - clarabel.iae).abs() / clarabel.iae;
    assert!(
        rel <= 0.01,
        "{name}: IAE {} (dual active set) vs {} (clarabel): {:.2} %",
        das.iae,
        clarabel.iae,
        100.0 * rel
    );
    (das.iae, clarabel.iae)
}

#[test]
fn both_backends_track_alike_on_the_figure_eight() {
    compare("figure-eight");
}

#[test]
#[ignore = "slow: Clarabel set up every step on six scenarios (release: ~1 min)"]
fn both_backends_track_alike_on_the_whole_suite() {
    println!("| scenario | IAE dual active set | IAE clarabel | difference |");
    println!("|---|---:|---:|---:|");
    for name in SUITE {
        let (a, b) = compare(name);
        println!(
            "| {name} | {a:.4} | {b:.4} | {:.2e} % |",
            100.0 * (a - b).abs() / b
        );
    }
}
