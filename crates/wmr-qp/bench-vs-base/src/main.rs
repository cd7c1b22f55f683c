//! Today's dual active-set solver against the one of the base commit, on
//! the recorded per-axis QPs of `wmr-mpc bench`, in one process (see
//! `run.sh`).
//!
//! * `bench-vs-base time [--passes P]`: for each class and `N` in
//!   {10, 20, 50}, records the instances (the closed loop of
//!   `crates/wmr-mpc-cli/src/bench/instances.rs`), sets both solvers up as
//!   `fl-mpc` does (warm start shifted by one stage), and replays each
//!   sequence `P` times (default 60), every pass going over all six
//!   recordings in turn (a slow spell of the machine falls on every row
//!   alike). Within a pass every instance is solved
//!   by both solvers back to back, the order alternating between instances
//!   and passes, and each keeps its fastest time per instance (as
//!   `wmr-mpc bench` does). Each pass also replays the whole sequence
//!   through fresh solvers of each kind, timed as one region (the order
//!   alternating between passes), and each keeps its fastest replay: its
//!   mean per solve carries no per-solve timer cost, which the per-instance
//!   times do (the empty timed region's cost, measured in the same run, is
//!   printed above the table). Prints a markdown
//!   table: medians, p99s, replay means, their ratios (base / new),
//!   working-set changes, statuses and the largest difference between the
//!   two solutions.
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
    /// Fastest whole replay of the sequence, per solver.
    base_replay_ns: f64,
    new_replay_ns: f64,
}

/// The cost of an empty region timed as the solves are (`Instant::now`,
/// `elapsed`): the median over 100 000 regions, in ns.
fn timer_cost() -> f64 {
    let mut v: Vec<f64> = (0..100_000)
        .map(|_| {
            let t = Instant::now();
            t.elapsed().as_nanos() as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

impl Row {
    fn new(count: usize, passes: usize) -> Self {
        Row {
            base_ns: vec![f64::INFINITY; count],
            new_ns: vec![f64::INFINITY; count],
            base_iterations: 0,
            new_iterations: 0,
            base_unsolved: 0,
            new_unsolved: 0,
            max_du: 0.0,
            passes,
            base_replay_ns: f64::INFINITY,
            new_replay_ns: f64::INFINITY,
        }
    }
}

/// Times every recording: pass by pass, each pass over all recordings in
/// turn, so that a slow spell of the machine falls on every row alike and
/// the fastest of the passes finds each row's quiet moments.
fn time(recs: &[Recording], passes: usize) -> Vec<Row> {
    let mut rows: Vec<Row> = recs
        .iter()
        .map(|r| Row::new(r.instances.len(), passes))
        .collect();
    for pass in 0..passes {
        for (rec, row) in recs.iter().zip(&mut rows) {
            time_pass(rec, row, pass);
        }
    }
    rows
}

/// `work()` and its time in ns (`Instant` around it, as `wmr-mpc bench`
/// times a solve).
fn timed<R>(work: impl FnOnce() -> R) -> (f64, R) {
    let t = Instant::now();
    let r = work();
    (t.elapsed().as_nanos() as f64, r)
}

/// One pass of one recording: every instance by both solvers, then a
/// whole replay by each.
fn time_pass(rec: &Recording, row: &mut Row, pass: usize) {
    let k = rec.problems.len();
    let mut base: Vec<_> = rec.problems.iter().map(base_solver).collect();
    let mut new: Vec<_> = rec.problems.iter().map(new_solver).collect();
    for (i, inst) in rec.instances.iter().enumerate() {
        let (b, n) = (&mut base[i % k], &mut new[i % k]);
        let mut run_base = || timed(|| b.solve(&inst.f, &inst.lo, &inst.hi));
        let mut run_new = || timed(|| n.solve(&inst.f, &inst.lo, &inst.hi));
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
    let mut base: Vec<_> = rec.problems.iter().map(base_solver).collect();
    let mut new: Vec<_> = rec.problems.iter().map(new_solver).collect();
    let mut time_base = || timed(|| std::hint::black_box(replay_base(rec, &mut base))).0;
    let mut time_new = || timed(|| std::hint::black_box(replay_new(rec, &mut new))).0;
    let (tb, tn) = if pass % 2 == 0 {
        let b = time_base();
        (b, time_new())
    } else {
        let n = time_new();
        (time_base(), n)
    };
    row.base_replay_ns = row.base_replay_ns.min(tb);
    row.new_replay_ns = row.new_replay_ns.min(tn);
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
            let cost = timer_cost();
            println!("Timer: an empty timed region costs {cost:.0} ns (median); it is in every per-instance time (median, p99), not in the replay means.");
            println!();
            println!("| class | N | base median us | new median us | median base/new | base p99 us | new p99 us | p99 base/new | base mean us | new mean us | mean base/new | changes base / new | not solved base / new | max \\|du\\| | passes |");
            println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
            let cases: Vec<(Class, usize)> = Class::ALL
                .into_iter()
                .flat_map(|c| HORIZONS.map(|n| (c, n)))
                .collect();
            let recs: Vec<Recording> = cases
                .iter()
                .map(|(c, n)| record(&c.scenario(*n, 30.0)).expect("recording"))
                .collect();
            let rows = time(&recs, passes);
            for (((class, n), rec), r) in cases.iter().zip(&recs).zip(&rows) {
                let us = |v: &[f64], p| quantile(v, p) * 1e-3;
                let (bm, nm) = (us(&r.base_ns, 0.5), us(&r.new_ns, 0.5));
                let (b99, n99) = (us(&r.base_ns, 0.99), us(&r.new_ns, 0.99));
                let count = rec.instances.len() as f64;
                let (bmean, nmean) = (
                    r.base_replay_ns / count * 1e-3,
                    r.new_replay_ns / count * 1e-3,
                );
                println!(
                    "| {} | {n} | {bm:.3} | {nm:.3} | {:.2}x | {b99:.3} | {n99:.3} | {:.2}x | {bmean:.3} | {nmean:.3} | {:.2}x | {} / {} | {} / {} | {:.1e} | {} |",
                    class.label(),
                    bm / nm,
                    b99 / n99,
                    bmean / nmean,
                    r.base_iterations,
                    r.new_iterations,
                    r.base_unsolved,
                    r.new_unsolved,
                    r.max_du,
                    r.passes
                );
            }
        }
        _ => eprintln!("usage: bench-vs-base time [--passes P] | count CLASS N base|new"),
    }
}
