//! Where the time of the closed loop goes, for the 30 s paper circle (the
//! default scenario, 600 steps of 50 ms): `cargo bench -p wmr-mpc --bench
//! closed_loop`.
//!
//! - `closed_loop/run`: `ClosedLoop::run` as `wmr-mpc run` times it (the
//!   tracker and the loop are built outside the timed part). 30 s over its
//!   time is the real-time factor.
//! - `closed_loop/controller`: the 600 `Tracker::compute` calls of that run
//!   alone, on the odometry the run gave it, in order (a fresh tracker per
//!   iteration, so the warm starts see the run's sequence).
//! - `closed_loop/plant`: the 600 `Plant::step` calls of the run alone, each
//!   from the run's state with the run's saturated torques.
//! - `plant/step_one_period`: one of them (10 RK4 substeps).
//!
//! `run - controller - plant` is the loop's own work (sensor, reference,
//! records, checks, clock readings).
//!
//! Instruction counts (noise-free) of the same parts: with
//! `WMR_CLOSED_LOOP_ONCE=1` the binary runs the loop once and exits, for
//! `valgrind --tool=callgrind --toggle-collect='*ClosedLoop::run_with*'`
//! (docs/performance.md gives the commands).

#![allow(missing_docs)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{BatchSize, Criterion};
use wmr_mpc::control::Odometry;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{DriveInput, Sensor, StepRecord};

/// The run's records and the odometry its controller was given per step.
fn recorded(scenario: &Scenario) -> (Vec<StepRecord>, Vec<Odometry>) {
    let closed_loop = scenario.closed_loop().unwrap();
    let sim = closed_loop.run(&mut scenario.tracker().unwrap());
    assert_eq!(sim.records.len(), 600, "{:?}", sim.outcome);
    let params = *closed_loop.plant.model().params();
    let mut sensor = Sensor::new(closed_loop.noise, closed_loop.delay, params);
    let odometry = sim
        .records
        .iter()
        .map(|r| sensor.measure(&r.state))
        .collect();
    (sim.records, odometry)
}

fn benches(c: &mut Criterion) {
    let scenario = Scenario::default();
    let closed_loop = scenario.closed_loop().unwrap();
    let (records, odometry) = recorded(&scenario);
    let plant = &closed_loop.plant;
    let h = closed_loop.dt;
    let start = |r: &StepRecord| plant.initial_state(r.state);

    let mut g = c.benchmark_group("closed_loop");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    g.bench_function("run", |b| {
        b.iter_batched(
            || scenario.tracker().unwrap(),
            |mut tracker| closed_loop.run(&mut tracker).records.len(),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("controller", |b| {
        b.iter_batched(
            || scenario.tracker().unwrap(),
            |mut tracker| {
                for (r, o) in records.iter().zip(&odometry) {
                    black_box(tracker.compute(r.t, o).unwrap());
                }
            },
            BatchSize::SmallInput,
        )
    });
    g.bench_function("plant", |b| {
        b.iter(|| {
            for r in &records {
                let input = DriveInput::Torque(r.tau);
                black_box(plant.step(r.t, &start(black_box(r)), &input, h));
            }
        })
    });
    g.finish();

    let mut g = c.benchmark_group("plant");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30);
    let r = &records[300];
    let (state, input) = (start(r), DriveInput::Torque(r.tau));
    g.bench_function("step_one_period", |b| {
        b.iter(|| plant.step(r.t, black_box(&state), black_box(&input), h))
    });
    g.finish();
}

fn main() {
    if std::env::var_os("WMR_CLOSED_LOOP_ONCE").is_some() {
        let scenario = Scenario::default();
        let closed_loop = scenario.closed_loop().unwrap();
        let mut tracker = scenario.tracker().unwrap();
        black_box(closed_loop.run(&mut tracker).records.len());
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    benches(&mut c);
    c.final_summary();
}
