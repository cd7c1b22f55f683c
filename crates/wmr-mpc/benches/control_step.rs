//! The whole control step of `fl-mpc` and one step of the plant
//! (`cargo bench -p wmr-mpc --bench control_step`).
//!
//! `control_step`: `Controller::compute` of `FlMpc` with `N = 20` (both
//! axes' QP update and solve plus the linearizing torque), on the measured
//! states of a 30 s closed loop of the paper circle, one state per
//! iteration in the order of the run (so the warm start sees the real
//! sequence): default settings, and with the output bounds of the bench's
//! class (a). `plant_advance`: one control period (10 RK4 substeps) of
//! `Plant::advance` on the default plant. `closed_loop`: the whole 30 s
//! paper circle (600 steps: sensor, `Tracker::compute`, plant, records),
//! set-up included; its time over 30 s is the inverse of the real-time
//! factor `wmr-mpc run` prints.

#![allow(missing_docs)]

#[allow(dead_code)]
#[path = "../../wmr-mpc-cli/src/bench/instances.rs"]
mod instances;

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector2;
use wmr_mpc::control::Controller;
use wmr_mpc::feedback::OutputPoint;
use wmr_mpc::model::{RobotModel, RobotState};
use wmr_mpc::mpc::FlMpc;
use wmr_mpc::scenario::Scenario;

/// The measured states and times of a closed-loop run of `scenario`.
fn trajectory(scenario: &Scenario) -> Vec<(f64, RobotState)> {
    let sim = scenario.simulate().unwrap();
    sim.records.iter().map(|r| (r.t, r.measured)).collect()
}

fn control_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("control_step");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    let bounded = instances::Class::OutputBounds.scenario(20, 30.0);
    for (name, scenario) in [
        ("default_n20", Scenario::default()),
        ("bounds_n20", bounded),
    ] {
        let states = trajectory(&scenario);
        let reference = scenario.build_reference().unwrap();
        let model = RobotModel::new(scenario.robot).unwrap();
        let point: OutputPoint = scenario.controller.output_point;
        let mut mpc = FlMpc::new(model, point, scenario.controller.mpc).unwrap();
        let mut k = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                let (t, state) = &states[k];
                k = (k + 1) % states.len();
                mpc.compute(*t, state, reference.as_ref())
            })
        });
    }
    g.finish();
}

fn plant_advance(c: &mut Criterion) {
    let scenario = Scenario::default();
    let closed_loop = scenario.closed_loop().unwrap();
    let plant = closed_loop.plant;
    let state = RobotState {
        nu: Vector2::new(14.0, 12.0),
        ..scenario.initial.state()
    };
    let tau = Vector2::new(1.5, -0.5);
    let h = scenario.controller.mpc.dt;
    let mut g = c.benchmark_group("plant");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30);
    g.bench_function("advance_one_period", |b| {
        b.iter(|| plant.advance(black_box(&state), black_box(&tau), h))
    });
    g.finish();
}

fn closed_loop(c: &mut Criterion) {
    let scenario = Scenario::default();
    let mut g = c.benchmark_group("closed_loop");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);
    g.bench_function("paper_circle_30s", |b| {
        b.iter(|| scenario.simulate().unwrap().records.len())
    });
    g.finish();
}

criterion_group!(benches, control_step, plant_advance, closed_loop);
criterion_main!(benches);
