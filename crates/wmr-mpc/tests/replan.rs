//! Replanning during a run (`[[reference.replan]]`): a second path takes
//! over at a given time and is followed from the current state.
//!
//! The identities checked: before the switch the run is the run without a
//! replan, bit for bit; from the switch on, the reference of every step is
//! the new plan's; the new plan's speed starts at the old reference's speed
//! (no jump in the reference); the command at the switch is exactly what a
//! fresh controller gives on the same measurement and the new plan (the
//! error implies it, nothing of the old plan does); the path that ends
//! makes the robot stop at its last point.

use std::sync::Arc;

use nalgebra::Vector2;
use wmr_mpc::control::Odometry;
use wmr_mpc::reference::ReferenceSpec;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::Outcome;

/// When the plan takes over (s): a multiple of the period, so the step is
/// known exactly.
const AT: f64 = 8.0;

/// The default scenario (the paper circle, 2 m/s), run for `duration` s,
/// and at `AT` a path that leaves the circle along its tangent, turns left
/// and ends about 6 m further on, with the speed limit `speed` (m/s).
fn scenario_with_replan(duration: f64, speed: f64) -> (Scenario, String) {
    let base = Scenario::default();
    let reference = base.build_reference().unwrap();
    let s = reference.sample(AT);
    let p = s.position;
    let d = s.velocity.normalize();
    let n = Vector2::new(-d[1], d[0]);
    let points = [p, p + 3.0 * d, p + 4.0 * d + n, p + 4.0 * d + 3.0 * n];
    let points = points
        .iter()
        .map(|q| format!("[{:?}, {:?}]", q[0], q[1]))
        .collect::<Vec<_>>()
        .join(", ");
    let replan = format!(
        "\n[[reference.replan]]\nat = {AT:?}\nkind = \"path\"\npoints = [{points}]\n\
         [reference.replan.limits]\nspeed = {speed:?}\nacceleration = 1.0\n\
         lateral_acceleration = 2.0\n"
    );
    let base = Scenario { duration, ..base };
    let text = format!("{}{replan}", base.to_toml());
    (Scenario::from_toml(&text).unwrap(), text)
}

#[test]
fn a_replan_round_trips_through_toml() {
    let (s, _) = scenario_with_replan(30.0, 2.5);
    assert_eq!(s.reference.replan.len(), 1);
    assert_eq!(s.reference.replan[0].at, AT);
    assert!(matches!(s.reference.replan[0].spec, ReferenceSpec::Path(_)));
    let again = Scenario::from_toml(&s.to_toml()).unwrap();
    assert_eq!(again, s);
}

#[test]
fn the_new_plan_is_followed_from_the_switch_on() {
    let (s, _) = scenario_with_replan(30.0, 2.5);
    let plain = Scenario {
        reference: s.reference.spec.clone().into(),
        ..s.clone()
    };
    let dt = s.controller.mpc.dt;
    let k = (AT / dt).round() as usize;
    let sim = s.simulate().unwrap();
    let before = plain.simulate().unwrap();
    assert_eq!(sim.outcome, Outcome::Completed);
    for (a, b) in sim.records[..k].iter().zip(&before.records[..k]) {
        // Everything but the wall-clock times.
        let same = (a.state, a.reference, a.setpoints, a.tau)
            == (b.state, b.reference, b.setpoints, b.tau);
        assert!(same, "the same run before the switch, t = {}", a.t);
    }
    assert_ne!(
        sim.records[k + 1].reference,
        before.records[k + 1].reference
    );

    // The new plan as the loop builds it: from the old reference's sample.
    let old = plain.build_reference().unwrap().sample(k as f64 * dt);
    let plan = &s.reference.replan[0];
    let new = plan
        .build(&s.robot, s.controller.output_point, k as f64 * dt, &old)
        .unwrap();
    for r in &sim.records[k..] {
        assert_eq!(r.reference, new.sample(r.t).position, "t = {}", r.t);
    }
    // No jump in the reference: it starts where the old one is, at the
    // old one's speed (2 m/s on the paper circle).
    let first = new.sample(k as f64 * dt);
    assert!((first.position - old.position).norm() < 1e-9);
    assert!((first.speed() - old.speed()).abs() < 1e-6 * old.speed());

    // The command at the switch: what a fresh controller gives on the same
    // measurement with the new plan.
    let r = &sim.records[k];
    let mut fresh = s.tracker().unwrap();
    fresh.set_reference(Arc::from(
        plan.build(&s.robot, s.controller.output_point, r.t, &old)
            .unwrap(),
    ));
    let odometry = Odometry::of_state(&r.state, &s.robot);
    let expected = fresh.compute(r.t, &odometry).unwrap();
    let (a, b) = (r.setpoints.torque, expected.values());
    assert!((a - b).amax() < 1e-9 * (1.0 + b.amax()), "{a} vs {b}");

    // The path ends: the robot stops at its last point.
    let last = sim.records.last().unwrap();
    let end = new.sample(1e6).position;
    assert!(
        (last.point - end).norm() < 0.01,
        "final error {}",
        (last.point - end).norm()
    );
    let speed = 0.5 * s.robot.r * last.state.nu.sum().abs();
    assert!(speed < 0.01, "final speed {speed}");
}

#[test]
fn bad_replans_are_refused_with_the_field_named() {
    let (_, text) = scenario_with_replan(30.0, 2.5);
    let cases: [(&str, &str, &str); 6] = [
        ("at = 8.0", "at = 35.0", "reference.replan[0].at"),
        ("at = 8.0", "at = -1.0", "reference.replan[0].at"),
        ("at = 8.0\n", "", "needs `at`"),
        (
            "speed = 2.5",
            "speed = -2.5",
            "reference.replan[0].limits.speed",
        ),
        ("at = 8.0", "at = 8.0\nradius = 2.0", "radius"),
        ("[reference]\n", "[reference]\nat = 3.0\n", "`at` belongs"),
    ];
    for (from, to, wanted) in cases {
        assert!(text.contains(from), "{from}");
        let bad = text.replacen(from, to, 1);
        let err = Scenario::from_toml(&bad).unwrap_err().to_string();
        assert!(err.contains(wanted), "{to}: {err}");
    }
    // Two replans out of order.
    let second = "\n[[reference.replan]]\nat = 4.0\nkind = \"circle\"\n";
    let err = Scenario::from_toml(&format!("{text}{second}"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("reference.replan[1].at"), "{err}");
}

/// A plan that cannot start at the old reference's speed (2 m/s, its limit
/// 0.6 m/s) starts at the fastest speed it can take: its limit.
#[test]
fn a_slower_plan_starts_at_the_fastest_speed_it_takes() {
    let (s, _) = scenario_with_replan(30.0, 0.6);
    let old = s.build_reference().unwrap().sample(AT);
    let new = s.reference.replan[0]
        .build(&s.robot, s.controller.output_point, AT, &old)
        .unwrap();
    let first = new.sample(AT);
    assert!((old.speed() - 2.0).abs() < 1e-12);
    assert!((first.speed() - 0.6).abs() < 1e-6, "{}", first.speed());
    assert!((first.position - old.position).norm() < 1e-9);
    assert_eq!(s.simulate().unwrap().outcome, Outcome::Completed);
}
