//! The cost of sampling a reference over one MPC horizon (`N + 1 = 21`
//! samples 0.05 s apart, what `fl-mpc` reads per control step): the
//! analytic circle against a timed path through it (321 samples at 10 Hz)
//! and an untimed path (the shipped `path-waypoints`, 4000 grid cells);
//! and the whole `fl-mpc` step with each kind of reference
//! (`cargo bench -p wmr-mpc --bench path_sample`).

#![allow(missing_docs)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector2;
use wmr_mpc::reference::{Circle, Path, Reference};
use wmr_mpc::scenario::Scenario;

fn horizon(c: &mut Criterion) {
    let circle = Circle {
        center: Vector2::zeros(),
        radius: 2.0,
        rate: 1.0,
        phase: 0.0,
    };
    let t: Vec<f64> = (0..=320).map(|k| k as f64 * 0.1).collect();
    let (x, y): (Vec<f64>, Vec<f64>) = t.iter().map(|&t| (2.0 * t.cos(), 2.0 * t.sin())).unzip();
    let timed = Path::timed(&t, &x, &y).unwrap();
    let waypoints = Scenario::preset("path-waypoints")
        .unwrap()
        .build_reference()
        .unwrap();
    let mut g = c.benchmark_group("reference_horizon_21");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30);
    for (name, r) in [
        ("circle", &circle as &dyn Reference),
        ("timed_path_321", &timed),
        ("untimed_path_waypoints", waypoints.as_ref()),
    ] {
        let mut k = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                let t0 = (k % 600) as f64 * 0.05;
                k += 1;
                let mut acc = Vector2::zeros();
                for j in 0..21 {
                    acc += r.sample(black_box(t0 + j as f64 * 0.05)).acceleration;
                }
                acc
            })
        });
    }
    g.finish();
}

/// The whole `fl-mpc` step (`Controller::compute`) along the measured
/// states of a closed-loop run: the paper circle with its analytic
/// reference against `path-waypoints` with its untimed path.
fn control_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("control_step_by_reference");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30);
    for name in ["paper-circle", "path-waypoints"] {
        let s = Scenario::preset(name).unwrap();
        let states: Vec<_> = s
            .simulate()
            .unwrap()
            .records
            .iter()
            .map(|r| (r.t, r.measured))
            .collect();
        let reference = s.build_reference().unwrap();
        let mut controller = s.controller().unwrap();
        let mut k = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                let (t, state) = &states[k];
                k = (k + 1) % states.len();
                controller.compute(*t, state, reference.as_ref()).tau
            })
        });
    }
    g.finish();
}

criterion_group!(benches, horizon, control_step);
criterion_main!(benches);
