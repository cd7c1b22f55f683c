//! Replaying a recorded instance sequence through a backend, timing every
//! solve, and the exact solutions the answers are compared with.

use std::time::Instant;

use wmr_mpc::metrics::percentile;
use wmr_mpc::qp::{
    kkt_residual, ClarabelQp, ClarabelSettings, DualActiveSet, DualActiveSetSettings, QpError,
    QpProblem, QpSolver, QpStatus,
};

use super::instances::Recording;

/// KKT residual below which a dual active-set solution counts as exact.
pub const EXACT_KKT: f64 = 1e-9;

/// A backend as the bench builds it, one per axis and per replay.
pub type Builder = fn(&QpProblem) -> Result<Box<dyn QpSolver>, QpError>;

/// How a replay builds a backend: from the condensed QP alone, or (OSQP's
/// sparse form) from the QP and its condensed prediction, then told each
/// instance's initial state before the solve.
#[derive(Clone, Copy)]
pub enum Build {
    /// A backend of the condensed QP.
    Dense(Builder),
    /// OSQP in the sparse state-space form.
    #[cfg(feature = "osqp")]
    Sparse(
        fn(
            &QpProblem,
            &wmr_mpc::mpc::prediction::Condensed,
        ) -> Result<super::osqp_sparse::OsqpSparse, QpError>,
    ),
}

/// A built backend of a replay.
enum Replayed {
    Dense(Box<dyn QpSolver>),
    #[cfg(feature = "osqp")]
    Sparse(Box<super::osqp_sparse::OsqpSparse>),
}

impl Replayed {
    /// Builds `build` for problem `p` of `rec`.
    fn new(build: Build, rec: &Recording, p: usize) -> Result<Self, QpError> {
        match build {
            Build::Dense(b) => b(&rec.problems[p]).map(Replayed::Dense),
            #[cfg(feature = "osqp")]
            Build::Sparse(b) => {
                let condensed = rec.condensed.get(p).ok_or(QpError::Shape {
                    what: "the sparse form needs the condensed prediction of the QP",
                })?;
                Ok(Replayed::Sparse(Box::new(b(&rec.problems[p], condensed)?)))
            }
        }
    }

    /// Solves `inst` (the sparse form: with its initial state).
    fn solve(&mut self, inst: &super::instances::Instance) -> wmr_mpc::qp::SolveInfo {
        match self {
            Replayed::Dense(s) => s.solve(&inst.f, &inst.lo, &inst.hi),
            #[cfg(feature = "osqp")]
            Replayed::Sparse(s) => {
                if let Some(z0) = inst.z0 {
                    s.set_initial_state(z0);
                }
                s.solve(&inst.f, &inst.lo, &inst.hi)
            }
        }
    }

    /// The backend as a [`QpSolver`].
    fn qp(&self) -> &dyn QpSolver {
        match self {
            Replayed::Dense(s) => s.as_ref(),
            #[cfg(feature = "osqp")]
            Replayed::Sparse(s) => s.as_ref(),
        }
    }
}

/// The dual active-set solver as `fl-mpc` sets it up: warm start shifted
/// by one stage within each block of `N` rows.
pub fn dual_active_set_warm(p: &QpProblem) -> Result<Box<dyn QpSolver>, QpError> {
    let n = p.num_variables();
    let settings = DualActiveSetSettings {
        shift_stride: 1,
        shift_block: n,
        ..DualActiveSetSettings::default()
    };
    Ok(Box::new(DualActiveSet::new(p, settings)?))
}

/// The dual active-set solver started cold on every solve (seeded with
/// the violated simple bounds, the default).
pub fn dual_active_set_cold(p: &QpProblem) -> Result<Box<dyn QpSolver>, QpError> {
    let settings = DualActiveSetSettings {
        warm_start: false,
        ..DualActiveSetSettings::default()
    };
    Ok(Box::new(DualActiveSet::new(p, settings)?))
}

/// The dual active-set solver as wheel mode sets it up: warm start from the
/// previous working set, not shifted (`CoupledQp`).
pub fn dual_active_set_unshifted(p: &QpProblem) -> Result<Box<dyn QpSolver>, QpError> {
    Ok(Box::new(DualActiveSet::new(
        p,
        DualActiveSetSettings::default(),
    )?))
}

/// Clarabel at the project's tolerance `1e-13`, built anew for every solve
/// (the exact solutions' fallback).
pub fn clarabel(p: &QpProblem) -> Result<Box<dyn QpSolver>, QpError> {
    Ok(Box::new(ClarabelQp::new(p, ClarabelSettings::default())?))
}

/// Clarabel through its data-update API (set up once, `update_q` and
/// `update_b` per solve) at `tolerance`.
fn clarabel_updated(p: &QpProblem, tolerance: f64) -> Result<Box<dyn QpSolver>, QpError> {
    let settings = ClarabelSettings {
        tolerance,
        reuse: true,
        ..ClarabelSettings::default()
    };
    Ok(Box::new(ClarabelQp::new(p, settings)?))
}

/// Clarabel updated per solve at Clarabel's own default tolerance `1e-8`.
pub fn clarabel_updated_default(p: &QpProblem) -> Result<Box<dyn QpSolver>, QpError> {
    clarabel_updated(p, 1e-8)
}

/// Clarabel updated per solve at the tight tolerance `1e-13`.
pub fn clarabel_updated_tight(p: &QpProblem) -> Result<Box<dyn QpSolver>, QpError> {
    clarabel_updated(p, 1e-13)
}

/// What a replay measured.
#[derive(Clone, Debug)]
pub struct Measured {
    /// Per instance, the fastest of the replays (ns).
    pub times_ns: Vec<f64>,
    /// Replays made (the same for every backend of a table).
    pub repeats: usize,
    /// Solves (of the first replay) whose status was not `Solved`, by status
    /// (in the order of [`QpStatus::ALL`], statuses that occurred only).
    pub not_solved: Vec<(QpStatus, usize)>,
    /// Largest `|u - u_exact|` over every instance and component (first replay).
    pub max_error: f64,
    /// Largest KKT residual ([`kkt_residual`], the problem's own units) of
    /// the backend's answers (first replay).
    pub max_kkt: f64,
}

impl Measured {
    /// The unsolved count with its statuses, e.g. `3 (max_iterations 3)`.
    pub fn not_solved_text(&self) -> String {
        let total: usize = self.not_solved.iter().map(|(_, c)| c).sum();
        if total == 0 {
            return "0".into();
        }
        let parts: Vec<String> = self
            .not_solved
            .iter()
            .map(|(s, c)| format!("{} {c}", s.as_str()))
            .collect();
        format!("{total} ({})", parts.join(", "))
    }

    /// The `p`-quantile of the per-instance times ([`percentile`]), in us.
    pub fn quantile_us(&self, p: f64) -> f64 {
        quantile(&self.times_ns, p) * 1e-3
    }
}

/// The `p`-quantile of `values` ([`percentile`]: nearest rank), NaN if empty.
pub fn quantile(values: &[f64], p: f64) -> f64 {
    percentile(values, p).unwrap_or(f64::NAN)
}

/// Replays `rec` `replays` times through every backend of `builds`,
/// interleaved: each replay builds a fresh backend per problem for every
/// builder (so each backend's warm starts see the recorded sequence), then
/// for every instance in order solves it once on each backend, the order
/// of the backends rotating from instance to instance (round robin), so
/// that load bursts from other processes hit all backends alike. Every
/// backend gets the same replay count; each instance keeps its fastest
/// time. Accuracy and statuses are those of the first replay.
pub fn measure_all(
    rec: &Recording,
    builds: &[Build],
    exact: &[Vec<f64>],
    replays: usize,
) -> Result<Vec<Measured>, QpError> {
    let count = rec.instances.len();
    let k = builds.len();
    let mut out: Vec<Measured> = (0..k)
        .map(|_| Measured {
            times_ns: vec![f64::INFINITY; count],
            repeats: replays,
            not_solved: Vec::new(),
            max_error: 0.0,
            max_kkt: 0.0,
        })
        .collect();
    let mut counts = vec![[0usize; QpStatus::ALL.len()]; k];
    for replay in 0..replays {
        let mut solvers = builds
            .iter()
            .map(|&build| {
                (0..rec.problems.len())
                    .map(|p| Replayed::new(build, rec, p))
                    .collect::<Result<Vec<_>, _>>()
            })
            .collect::<Result<Vec<_>, _>>()?;
        for (i, inst) in rec.instances.iter().enumerate() {
            for turn in 0..k {
                let b = (i + replay + turn) % k;
                let solver = &mut solvers[b][i % rec.problems.len()];
                let t0 = Instant::now();
                let info = solver.solve(inst);
                let ns = t0.elapsed().as_nanos() as f64;
                let solver = solver.qp();
                let m = &mut out[b];
                m.times_ns[i] = m.times_ns[i].min(ns);
                if replay > 0 {
                    continue;
                }
                if info.status != QpStatus::Solved {
                    let s = QpStatus::ALL.iter().position(|s| *s == info.status);
                    counts[b][s.unwrap_or(0)] += 1;
                }
                for (u, e) in solver.solution().iter().zip(&exact[i]) {
                    m.max_error = m.max_error.max((u - e).abs());
                }
                let r = kkt_residual(
                    rec.problem_of(i),
                    &inst.f,
                    &inst.lo,
                    &inst.hi,
                    solver.solution(),
                    solver.multipliers(),
                    solver.slacks(),
                );
                m.max_kkt = m.max_kkt.max(if r.is_nan() { f64::INFINITY } else { r });
            }
        }
    }
    for (m, c) in out.iter_mut().zip(counts) {
        m.not_solved = QpStatus::ALL
            .into_iter()
            .zip(c)
            .filter(|(_, c)| *c > 0)
            .collect();
    }
    Ok(out)
}

/// The exact solutions of a recording and how they were obtained.
pub struct Exact {
    /// `u` of every instance.
    pub u: Vec<Vec<f64>>,
    /// Instances whose dual active-set solution (cold) passed the KKT check.
    pub by_kkt: usize,
    /// Instances that needed Clarabel at `1e-13` instead.
    pub by_clarabel: usize,
    /// Largest KKT residual of the accepted dual active-set solutions.
    pub max_kkt: f64,
    /// Instances (0 to 1) whose exact solution has an output-bound (soft) row
    /// at a bound or a positive slack.
    pub output_active: f64,
    /// Instances (0 to 1) whose exact solution has an input bound active.
    pub input_active: f64,
    /// Mean number of input rows at a bound per instance.
    pub mean_input_active: f64,
    /// Per instance, whether any row is at a bound or has a positive slack.
    pub active: Vec<bool>,
}

/// Solves every instance cold with the dual active-set solver and accepts
/// it when its KKT residual ([`kkt_residual`]) is below [`EXACT_KKT`]; any
/// other instance is solved by Clarabel at tolerance `1e-13`.
pub fn exact_solutions(rec: &Recording) -> Result<Exact, QpError> {
    let solvers = |build: Builder| {
        rec.problems
            .iter()
            .map(build)
            .collect::<Result<Vec<_>, _>>()
    };
    let mut das = solvers(dual_active_set_cold)?;
    let mut reference = solvers(clarabel)?;
    let mut out = Exact {
        u: Vec::with_capacity(rec.instances.len()),
        by_kkt: 0,
        by_clarabel: 0,
        max_kkt: 0.0,
        output_active: 0.0,
        input_active: 0.0,
        mean_input_active: 0.0,
        active: Vec::with_capacity(rec.instances.len()),
    };
    let (mut output_active, mut input_active, mut input_rows) = (0usize, 0usize, 0usize);
    for (i, inst) in rec.instances.iter().enumerate() {
        let p = rec.problem_of(i);
        let s = &mut das[i % rec.problems.len()];
        let info = s.solve(&inst.f, &inst.lo, &inst.hi);
        let r = kkt_residual(
            p,
            &inst.f,
            &inst.lo,
            &inst.hi,
            s.solution(),
            s.multipliers(),
            s.slacks(),
        );
        let (u, slack) = if info.status.is_solved() && r < EXACT_KKT {
            out.by_kkt += 1;
            out.max_kkt = out.max_kkt.max(r);
            (s.solution().to_vec(), s.slacks().to_vec())
        } else {
            out.by_clarabel += 1;
            let c = &mut reference[i % rec.problems.len()];
            c.solve(&inst.f, &inst.lo, &inst.hi);
            (c.solution().to_vec(), c.slacks().to_vec())
        };
        let (inputs, outputs) = active_rows(p, &u, &slack, &inst.lo, &inst.hi);
        output_active += usize::from(outputs > 0);
        input_active += usize::from(inputs > 0);
        input_rows += inputs;
        out.active.push(inputs + outputs > 0);
        out.u.push(u);
    }
    let count = rec.instances.len().max(1) as f64;
    out.output_active = output_active as f64 / count;
    out.input_active = input_active as f64 / count;
    out.mean_input_active = input_rows as f64 / count;
    Ok(out)
}

/// Active hard rows (the inputs) and active soft rows (the output bounds)
/// at `u`: within `1e-9` (relative) of a bound or with a positive slack.
fn active_rows(p: &QpProblem, u: &[f64], s: &[f64], lo: &[f64], hi: &[f64]) -> (usize, usize) {
    let (mut hard, mut soft) = (0, 0);
    for i in 0..p.num_rows() {
        if p.row_is_active(i, u, s, lo, hi, 1e-9) {
            if p.soft[i].is_some() {
                soft += 1;
            } else {
                hard += 1;
            }
        }
    }
    (hard, soft)
}

/// The machine: `nproc` and the CPU model of `/proc/cpuinfo`.
pub fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{cores} cores (nproc), {model}")
}

#[cfg(test)]
mod tests {
    use super::super::instances::{record, Class};
    use super::*;

    /// The working-set changes of the warm dual active-set solver over the
    /// recorded instances of `wmr-mpc bench` (30 s, both axes), pinned: the
    /// iteration counts are deterministic, so a change of the method that
    /// makes them grow shows here, where timing cannot (DAQP's habit). The
    /// numbers are today's, from `crates/wmr-qp/bench-vs-base/run.sh`
    /// (column "changes"); class (b) counts the bounds path's passes (each
    /// release or fix of a bound), which the base solver (51135d3: 46, 98)
    /// did in its dual iteration with fewer but dearer changes.
    #[test]
    fn working_set_changes_on_the_recorded_instances_are_pinned() {
        for (class, n, pinned) in [
            (Class::OutputBounds, 10, 144),
            (Class::OutputBounds, 20, 154),
            (Class::Saturation, 10, 79),
            (Class::Saturation, 20, 139),
        ] {
            let rec = record(&class.scenario(n, 30.0)).unwrap();
            let mut solvers: Vec<_> = rec
                .problems
                .iter()
                .map(|p| dual_active_set_warm(p).unwrap())
                .collect();
            let mut changes = 0u32;
            for (i, inst) in rec.instances.iter().enumerate() {
                let info = solvers[i % rec.problems.len()].solve(&inst.f, &inst.lo, &inst.hi);
                assert_eq!(info.status, QpStatus::Solved, "{} N={n} #{i}", class.id());
                changes += info.iterations;
            }
            assert!(
                changes.abs_diff(pinned) <= pinned / 20,
                "{} N={n}: {changes} working-set changes, pinned {pinned}",
                class.id()
            );
        }
    }

    /// Every backend of an interleaved replay gets the same replay count,
    /// a time for every instance, and its accuracy; the dual active-set
    /// answers, warm and cold, are the exact ones.
    #[test]
    fn interleaved_replays_are_the_same_for_every_backend() {
        let rec = record(&Class::Saturation.scenario(10, 2.0)).unwrap();
        let exact = exact_solutions(&rec).unwrap();
        let builds = [
            Build::Dense(dual_active_set_warm),
            Build::Dense(dual_active_set_cold),
            Build::Dense(clarabel_updated_tight),
        ];
        let all = measure_all(&rec, &builds, &exact.u, 3).unwrap();
        assert_eq!(all.len(), 3);
        for m in &all {
            assert_eq!(m.repeats, 3);
            assert_eq!(m.times_ns.len(), rec.instances.len());
            assert!(m.times_ns.iter().all(|t| t.is_finite() && *t > 0.0));
            assert!(m.not_solved.is_empty(), "{:?}", m.not_solved);
            assert!(m.max_error < 1e-6, "{}", m.max_error);
            assert!(m.max_kkt < 1e-7, "{}", m.max_kkt);
        }
        assert!(all[0].max_error < 1e-9 && all[1].max_error < 1e-9);
    }
}
