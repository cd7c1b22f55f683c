//! Path references allocate nothing when sampled, and the control step of
//! `fl-mpc` tracking one allocates nothing (counting global allocator, as
//! in `control_step_alloc.rs`).

use wmr_mpc::control::Controller;
use wmr_mpc::model::RobotModel;
use wmr_mpc::mpc::FlMpc;
use wmr_mpc::reference::{Path, Reference, SpeedLimits};
use wmr_mpc::scenario::Scenario;

mod alloc_counter;
use alloc_counter::allocations;

#[test]
fn sampling_paths_does_not_allocate() {
    let t: Vec<f64> = (0..=320).map(|k| k as f64 * 0.1).collect();
    let (x, y): (Vec<f64>, Vec<f64>) = t.iter().map(|&t| (2.0 * t.cos(), 2.0 * t.sin())).unzip();
    let timed = Path::timed(&t, &x, &y).unwrap();
    let untimed = Path::untimed(&x[..40], &y[..40], None, &SpeedLimits::default()).unwrap();
    for path in [&timed, &untimed] {
        let (sum, count) = allocations(|| {
            let mut sum = 0.0;
            for k in -100..5000 {
                sum += path.sample(k as f64 * 0.01).position[0];
            }
            sum
        });
        assert!(sum.is_finite());
        assert_eq!(count, 0, "{count} allocations");
    }
}

#[test]
fn control_step_on_a_path_does_not_allocate() {
    let scenario = Scenario::preset("path-waypoints").unwrap();
    let reference = scenario.build_reference().unwrap();
    let sim = scenario.simulate().unwrap();
    let model = RobotModel::new(scenario.robot).unwrap();
    let mut mpc = FlMpc::new(
        model,
        scenario.controller.output_point,
        scenario.controller.mpc,
    )
    .unwrap();
    let first = &sim.records[0];
    mpc.compute(first.t, &first.measured, reference.as_ref());
    for r in &sim.records[1..] {
        let (_, count) = allocations(|| mpc.compute(r.t, &r.measured, reference.as_ref()));
        assert_eq!(count, 0, "t = {}: {count} allocations", r.t);
    }
}
