//! The coupled two-axis QP of `constraint_mode = "wheel"` at `N = 20`
//! (`cargo bench -p wmr-mpc --bench coupled_qp`).
//!
//! The instances are the control steps of the closed loops of the shipped
//! scenarios `fast-circle-wheel` (torque rows and motor envelope, active on
//! the 10 s transient, with 38 of the 80 rows active at the median) and
//! `rounded-square-wheel` (active only briefly, rows rebuilt in the
//! corners). Each benchmark iteration is one control step's QP work,
//! [`CoupledQp::update`] (prediction, row rebuilds, bounds) plus
//! [`CoupledQp::solve`], on the next recorded state, in the order of the
//! run, so that the warm start sees the real sequence. Before the criterion
//! runs, the distribution of single steps (median, p90, p99, over all steps
//! and over the steps with active rows) is printed, since criterion reports
//! means over the sequence.

#![allow(missing_docs)]

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use wmr_mpc::feedback::FeedbackLinearization;
use wmr_mpc::model::{RobotModel, RobotState};
use wmr_mpc::mpc::CoupledQp;
use wmr_mpc::qp::SolveInfo;
use wmr_mpc::reference::RefSample;
use wmr_mpc::scenario::Scenario;

/// The recorded control steps of one closed loop.
struct Recording {
    name: &'static str,
    qp: CoupledQp,
    steps: Vec<(f64, RobotState, Vec<RefSample>)>,
}

fn record(name: &'static str) -> Recording {
    let path = format!("{}/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let scenario = Scenario::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap();
    let settings = scenario.controller.mpc;
    let model = RobotModel::new(scenario.robot).unwrap();
    let point = scenario.controller.output_point;
    let reference = scenario.build_reference().unwrap();
    let sim = scenario.simulate().unwrap();
    let steps = sim
        .records
        .iter()
        .map(|r| (r.t, r.measured))
        .map(|(t, s)| {
            let samples = (0..=settings.horizon)
                .map(|j| reference.sample(t + j as f64 * settings.dt))
                .collect();
            (t, s, samples)
        })
        .collect();
    let law = FeedbackLinearization::new(model, point).unwrap();
    Recording {
        name,
        qp: CoupledQp::new(&settings, law).unwrap(),
        steps,
    }
}

/// One control step's QP work on step `k`; returns the solve report.
fn step(rec: &mut Recording, k: usize) -> SolveInfo {
    if k == 0 {
        rec.qp.reset();
    }
    let (t, state, samples) = &rec.steps[k];
    rec.qp.update(*t, state, samples);
    rec.qp.solve().1
}

/// [`step`], timed in its two parts: (update us, solve us, report).
fn timed_step(rec: &mut Recording, k: usize) -> (f64, f64, SolveInfo) {
    if k == 0 {
        rec.qp.reset();
    }
    let (t, state, samples) = &rec.steps[k];
    let start = Instant::now();
    rec.qp.update(*t, state, samples);
    let mid = Instant::now();
    let info = rec.qp.solve().1;
    let end = Instant::now();
    let us = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e6;
    (us(start, mid), us(mid, end), info)
}

/// The library's quantile ([`wmr_mpc::metrics::percentile`]), NaN if empty.
fn percentile(v: &mut [f64], p: f64) -> f64 {
    wmr_mpc::metrics::percentile(v, p).unwrap_or(f64::NAN)
}

/// Times single steps over five passes (after one warm-up pass) and prints
/// the distribution, for the whole step and its parts.
fn distribution(rec: &mut Recording) {
    let mut all = Vec::new();
    let (mut active, mut update, mut solve, mut iters, mut rows) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut rebuilt = 0;
    for pass in 0..6 {
        for k in 0..rec.steps.len() {
            let (u, s, info) = timed_step(rec, k);
            if pass > 0 {
                all.push(u + s);
                if info.active_rows > 0 {
                    active.push(u + s);
                    update.push(u);
                    solve.push(s);
                    iters.push(info.iterations as f64);
                    rows.push(info.active_rows as f64);
                }
                rebuilt += (rec.qp.refreshed_rows() > 0) as usize;
            }
        }
    }
    let line = |v: &mut Vec<f64>| {
        format!(
            "median {:.2} us, p90 {:.2}, p99 {:.2}",
            percentile(v, 0.5),
            percentile(v, 0.9),
            percentile(v, 0.99)
        )
    };
    eprintln!(
        "{}: N = {}, {} rows; all {} steps: {}; {} steps with active rows: {} \
         (update {}; solve {}; {:.0} working-set changes at the median, {:.0} at p90; \
         {:.0} rows active at the median); \
         rows rebuilt on {:.0} % of the steps",
        rec.name,
        rec.qp.horizon(),
        rec.qp.problem().num_rows(),
        all.len() / 5,
        line(&mut all),
        active.len() / 5,
        line(&mut active),
        line(&mut update),
        line(&mut solve),
        percentile(&mut iters, 0.5),
        percentile(&mut iters, 0.9),
        percentile(&mut rows, 0.5),
        100.0 * rebuilt as f64 / all.len() as f64
    );
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("coupled_qp");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for name in ["fast-circle-wheel", "rounded-square-wheel"] {
        let mut rec = record(name);
        distribution(&mut rec);
        let mut k = 0;
        group.bench_function(format!("{name}/step"), |b| {
            b.iter(|| {
                step(&mut rec, k);
                k = (k + 1) % rec.steps.len();
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
