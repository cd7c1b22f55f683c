//! Per-axis QP solve times of `fl-mpc` (`cargo bench -p wmr-mpc --bench qp_solve`).
//!
//! The instances are those of `wmr-mpc bench`: the QPs of both axes of a
//! 30 s closed loop of the paper circle, class (a) with soft output bounds
//! active on part of the steps, class (b) with the input saturated on most
//! of the horizon, for `N` in {10, 20, 50}. Each benchmark iteration solves
//! the next instance of the recorded sequence (both axes, in the order of
//! the run, one backend per axis), so the warm start sees the real
//! sequence; the time is the mean per solve over the sequence. Backends:
//! the dual active-set solver warm (as `fl-mpc` sets it up) and cold, and
//! Clarabel (no warm start).

#![allow(missing_docs)]

#[allow(dead_code)]
#[path = "../../wmr-mpc-cli/src/bench/instances.rs"]
mod instances;

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use instances::{record, Class, Recording};
use wmr_mpc::qp::{
    ClarabelQp, ClarabelSettings, DualActiveSet, DualActiveSetSettings, QpProblem, QpSolver,
};

type Build = fn(&QpProblem) -> Box<dyn QpSolver>;

fn warm(p: &QpProblem) -> Box<dyn QpSolver> {
    let settings = DualActiveSetSettings {
        shift_stride: 1,
        shift_block: p.num_variables(),
        ..DualActiveSetSettings::default()
    };
    Box::new(DualActiveSet::new(p, settings).unwrap())
}

fn cold(p: &QpProblem) -> Box<dyn QpSolver> {
    let settings = DualActiveSetSettings {
        warm_start: false,
        ..DualActiveSetSettings::default()
    };
    Box::new(DualActiveSet::new(p, settings).unwrap())
}

fn clarabel(p: &QpProblem) -> Box<dyn QpSolver> {
    Box::new(ClarabelQp::new(p, ClarabelSettings::default()).unwrap())
}

/// Solves the instances of `rec` in order, one per iteration, cycling.
fn replay(c: &mut Criterion, group: &str, name: &str, n: usize, rec: &Recording, build: Build) {
    let mut g = c.benchmark_group(group);
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20);
    let mut solvers: Vec<_> = rec.problems.iter().map(build).collect();
    let mut next = 0;
    g.bench_function(BenchmarkId::new(name, n), |b| {
        b.iter(|| {
            let inst = &rec.instances[next];
            let count = solvers.len();
            let info = solvers[next % count].solve(&inst.f, &inst.lo, &inst.hi);
            next = (next + 1) % rec.instances.len();
            info
        })
    });
    g.finish();
}

fn qp_solve(c: &mut Criterion) {
    for class in Class::ALL {
        for n in [10, 20, 50] {
            let rec = record(&class.scenario(n, 30.0)).expect("recording");
            let group = format!("qp_solve/{}", class.id());
            replay(c, &group, "dual_active_set_warm", n, &rec, warm);
            replay(c, &group, "dual_active_set_cold", n, &rec, cold);
            replay(c, &group, "clarabel", n, &rec, clarabel);
        }
    }
}

criterion_group!(benches, qp_solve);
criterion_main!(benches);
