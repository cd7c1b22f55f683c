//! Solve times of `DualActiveSet` on closed-loop sequences of a condensed
//! double-integrator MPC (`cargo bench -p wmr-qp`), without the robot: the
//! problem of `tests/common` (`N` inputs with a hard box, soft velocity and
//! position rows, a square-wave or a sine reference). The loop applies the
//! first input and moves on, so the warm start sees a real sequence; each
//! benchmark iteration is one solve of the next step (cycling through a
//! recorded sequence of 400 steps), warm (shifted by one stage) or cold.
//! The per-axis QPs of `wmr-mpc` itself are benchmarked by `wmr-mpc`'s
//! `qp_solve` and by `bench-vs-base/run.sh`.

#![allow(missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Duration;

use common::{Mpc, Reference};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use wmr_qp::{DualActiveSet, DualActiveSetSettings, QpSolver};

/// The (f, lo, hi) of a 400-step closed loop of `mpc` tracking `reference`.
fn sequence(mpc: &Mpc, reference: Reference) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let n = mpc.horizon;
    let settings = DualActiveSetSettings {
        shift_stride: 1,
        shift_block: n,
        ..DualActiveSetSettings::default()
    };
    let mut qp = DualActiveSet::new(&mpc.problem, settings).unwrap();
    let mut x = [0.0, 0.0];
    (0..400)
        .map(|k| {
            let r = reference.sample(k as f64 * mpc.dt, mpc.dt, n);
            let data = mpc.data(x, &r);
            qp.solve(&data.0, &data.1, &data.2);
            x = mpc.step(x, qp.solution()[0]);
            data
        })
        .collect()
}

fn mpc(c: &mut Criterion) {
    let cases = [
        (
            "square",
            Reference::Square {
                amp: 0.8,
                period: 4.0,
            },
            1.0,
        ),
        (
            "saturated_sine",
            Reference::Sine {
                amp: 0.5,
                period: 2.0,
            },
            2.0,
        ),
    ];
    for (name, reference, u_max) in cases {
        let mut g = c.benchmark_group(format!("mpc/{name}"));
        g.warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(2))
            .sample_size(20);
        for n in [10, 20, 50] {
            let mpc = Mpc::new(n, u_max, 1.0);
            let seq = sequence(&mpc, reference);
            for (label, warm) in [("warm", true), ("cold", false)] {
                let settings = DualActiveSetSettings {
                    warm_start: warm,
                    shift_stride: 1,
                    shift_block: n,
                    ..DualActiveSetSettings::default()
                };
                let mut qp = DualActiveSet::new(&mpc.problem, settings).unwrap();
                let mut next = 0;
                g.bench_function(BenchmarkId::new(label, n), |b| {
                    b.iter(|| {
                        let (f, lo, hi) = &seq[next];
                        next = (next + 1) % seq.len();
                        qp.solve(f, lo, hi)
                    })
                });
            }
        }
        g.finish();
    }
}

criterion_group!(benches, mpc);
criterion_main!(benches);
