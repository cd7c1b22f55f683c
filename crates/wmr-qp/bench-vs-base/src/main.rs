//! Today's dual active-set solver against the one of the base commit, on
//! the recorded per-axis QPs of `wmr-mpc bench`, in one process (see
//! `run.sh`).
//!
//! * `bench-vs-base time [--passes P]`: for each class and `N` in
//!   {10, 20, 50}, records the instances (the closed loop of
//!   `crates/wmr-mpc-cli/src/bench/instances.rs`), sets both solvers up as
//!   `fl-mpc` does (warm start shifted by one stage), and replays the
//!   sequence `P` times (default 60). Within a pass every instance is solved
//!   by both solvers back to back, the order alternating between instances
//!   and passes, and each keeps its fastest time per instance (as
//!   `wmr-mpc bench` does). Prints a markdown table: medians, p99s, their
//!   ratios (base / new), working-set changes, statuses and the largest
//!   difference between the two solutions.
//! * `bench-vs-base count CLASS N base|new`: one replay of one class through
//!   one solver inside `replay_base` / `replay_new`, for
//!   `valgrind --tool=callgrind --toggle-collect=...` (instruction counts).

#![allow(missing_docs)]

#[allow(dead_code)]
#[path = "../../../wmr-mpc-cli/src/bench/instances.rs"]
mod instances;

use std::time::Instant;

use instances::{record, Class, Recording};
use qp_base::dual_active_set as base_das;
use qp_base::problem as base_problem;
use qp_base::problem::QpSolver as _;
use wmr_qp::{DualActiveSet, DualActiveSetSettings, QpProblem, QpSolver};

const HORIZONS: [usize; 3] = [10, 20, 50];

/// The base solver as `fl-mpc` set it up at the base commit.
fn base_solver(p: &QpProblem) -> base_das::DualActiveSet {
    let problem = base_problem::QpProblem {
        h: p.h.clone(),
        g: p.g.clone(),
        soft: p
            .soft
            .iter()
            .map(|s| {
                s.map(|s| base_problem::SoftPenalty {
                    linear: s.linear,
                    quadratic: s.quadratic,
                })
            })
            .collect(),
    };
    let settings = base_das::DualActiveSetSettings {
        shift_stride: 1,
        shift_block: p.num_variables(),
        ..base_das::DualActiveSetSettings::default()
    };
    base_das::DualActiveSet::new(&problem, settings).expect("base set-up")
}

/// Today's solver as `fl-mpc` sets it up.
fn new_solver(p: &QpProblem) -> DualActiveSet {
    let settings = DualActiveSetSettings {
        shift_stride: 1,
        shift_block: p.num_variables(),
        ..DualActiveSetSettings::default()
    };
    DualActiveSet::new(p, settings).expect("set-up")
}

/// The project's quantile (`wmr_mpc::metrics::percentile`, nearest rank).
fn quantile(values: &[f64], p: f64) -> f64 {
    wmr_mpc::metrics::percentile(values, p).unwrap_or(f64::NAN)
}

struct Row {
    base_ns: Vec<f64>,
    new_ns: Vec<f64>,
    base_iterations: u64,
    new_iterations: u64,
    base_unsolved: usize,
    new_unsolved: usize,
    max_du: f64,
    passes: usize,
}

fn time(rec: &Recording, passes: usize) -> Row {
    let count = rec.instances.len();
    let k = rec.problems.len();
    let mut row = Row {
        base_ns: vec![f64::INFINITY; count],
        new_ns: vec![f64::INFINITY; count],
        base_iterations: 0,
        new_iterations: 0,
        base_unsolved: 0,
        new_unsolved: 0,
        max_du: 0.0,
        passes,
    };
    for pass in 0..passes {
        let mut base: Vec<_> = rec.problems.iter().map(base_solver).collect();
        let mut new: Vec<_> = rec.problems.iter().map(new_solver).collect();
        for (i, inst) in rec.instances.iter().enumerate() {
            let (b, n) = (&mut base[i % k], &mut new[i % k]);
            let mut run_base = || {
                let t = Instant::now();
                let info = b.solve(&inst.f, &inst.lo, &inst.hi);
                (t.elapsed().as_nanos() as f64, info)
            };
            let mut run_new = || {
                let t = Instant::now();
                let info = n.solve(&inst.f, &inst.lo, &inst.hi);
                (t.elapsed().as_nanos() as f64, info)
            };
            let ((tb, ib), (tn, inew)) = if (pass + i) % 2 == 0 {
                let b = run_base();
                (b, run_new())
            } else {
                let n = run_new();
                (run_base(), n)
            };
            row.base_ns[i] = row.base_ns[i].min(tb);
            row.new_ns[i] = row.new_ns[i].min(tn);
            if pass == 0 {
                row.base_iterations += u64::from(ib.iterations);
                row.new_iterations += u64::from(inew.iterations);
                row.base_unsolved += usize::from(!ib.status.is_solved());
                row.new_unsolved += usize::from(!inew.status.is_solved());
                for (x, y) in b.solution().iter().zip(n.solution()) {
                    row.max_du = row.max_du.max((x - y).abs());
                }
            }
        }
    }
    row
}

#[inline(never)]
fn replay_base(rec: &Recording, solvers: &mut [base_das::DualActiveSet]) -> u64 {
    let mut iterations = 0;
    for (i, inst) in rec.instances.iter().enumerate() {
        let s = &mut solvers[i % rec.problems.len()];
        iterations += u64::from(s.solve(&inst.f, &inst.lo, &inst.hi).iterations);
    }
    iterations
}

#[inline(never)]
fn replay_new(rec: &Recording, solvers: &mut [DualActiveSet]) -> u64 {
    let mut iterations = 0;
    for (i, inst) in rec.instances.iter().enumerate() {
        let s = &mut solvers[i % rec.problems.len()];
        iterations += u64::from(s.solve(&inst.f, &inst.lo, &inst.hi).iterations);
    }
    iterations
}

fn class_of(id: &str) -> Class {
    Class::ALL
        .into_iter()
        .find(|c| c.id() == id)
        .unwrap_or_else(|| panic!("unknown class {id}: bounds or saturation"))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("count") => {
            let class = class_of(&args[1]);
            let n: usize = args[2].parse().expect("N");
            let rec = record(&class.scenario(n, 30.0)).expect("recording");
            let iterations = if args[3] == "base" {
                let mut s: Vec<_> = rec.problems.iter().map(base_solver).collect();
                replay_base(&rec, &mut s)
            } else {
                let mut s: Vec<_> = rec.problems.iter().map(new_solver).collect();
                replay_new(&rec, &mut s)
            };
            println!(
                "{} solves, {iterations} working-set changes",
                rec.instances.len()
            );
        }
        Some("time") => {
            let passes = match args.get(1).map(String::as_str) {
                Some("--passes") => args[2].parse().expect("passes"),
                _ => 60,
            };
            println!("| class | N | base median us | new median us | median base/new | base p99 us | new p99 us | p99 base/new | changes base / new | not solved base / new | max \\|du\\| | passes |");
            println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
            for class in Class::ALL {
                for n in HORIZONS {
                    let rec = record(&class.scenario(n, 30.0)).expect("recording");
                    let r = time(&rec, passes);
                    let us = |v: &[f64], p| quantile(v, p) * 1e-3;
                    let (bm, nm) = (us(&r.base_ns, 0.5), us(&r.new_ns, 0.5));
                    let (b99, n99) = (us(&r.base_ns, 0.99), us(&r.new_ns, 0.99));
                    println!(
                        "| {} | {n} | {bm:.3} | {nm:.3} | {:.2}x | {b99:.3} | {n99:.3} | {:.2}x | {} / {} | {} / {} | {:.1e} | {} |",
                        class.label(),
                        bm / nm,
                        b99 / n99,
                        r.base_iterations,
                        r.new_iterations,
                        r.base_unsolved,
                        r.new_unsolved,
                        r.max_du,
                        r.passes
                    );
                }
            }
        }
        _ => eprintln!("usage: bench-vs-base time [--passes P] | count CLASS N base|new"),
    }
}
