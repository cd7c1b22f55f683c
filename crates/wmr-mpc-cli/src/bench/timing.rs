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

/// How often a sequence is replayed.
#[derive(Clone, Copy, Debug)]
pub struct Repeats {
    /// At least this many replays.
    pub min: usize,
    /// At most this many.
    pub max: usize,
    /// Replays go on (up to `max`) until this much time was spent (s).
    pub budget_s: f64,
}

/// A backend as the bench builds it, one per axis and per replay.
pub type Builder = fn(&QpProblem) -> Result<Box<dyn QpSolver>, QpError>;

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

/// Clarabel at its default tolerance `1e-13` (the project's reference).
pub fn clarabel(p: &QpProblem) -> Result<Box<dyn QpSolver>, QpError> {
    Ok(Box::new(ClarabelQp::new(p, ClarabelSettings::default())?))
}

/// What a replay measured.
#[derive(Clone, Debug)]
pub struct Measured {
    /// Per instance, the fastest of the replays (ns).
    pub times_ns: Vec<f64>,
    /// Replays made.
    pub repeats: usize,
    /// Solves (of the first replay) whose status was not `Solved`, by status
    /// (in the order of [`QpStatus::ALL`], statuses that occurred only).
    pub not_solved: Vec<(QpStatus, usize)>,
    /// Largest `|u - u_exact|` over every instance and component (first replay).
    pub max_error: f64,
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

/// Replays `rec` in order through `build` (a fresh backend per problem for
/// every replay, so each replay's warm starts see the recorded sequence).
pub fn measure(
    rec: &Recording,
    build: Builder,
    exact: &[Vec<f64>],
    repeats: Repeats,
) -> Result<Measured, QpError> {
    let count = rec.instances.len();
    let mut times = vec![f64::INFINITY; count];
    let mut counts = [0usize; QpStatus::ALL.len()];
    let mut max_error: f64 = 0.0;
    let start = Instant::now();
    let mut done = 0;
    while done < repeats.min
        || (done < repeats.max && start.elapsed().as_secs_f64() < repeats.budget_s)
    {
        let mut solvers = rec
            .problems
            .iter()
            .map(build)
            .collect::<Result<Vec<_>, _>>()?;
        for (i, inst) in rec.instances.iter().enumerate() {
            let solver = &mut solvers[i % rec.problems.len()];
            let t0 = Instant::now();
            let info = solver.solve(&inst.f, &inst.lo, &inst.hi);
            let ns = t0.elapsed().as_nanos() as f64;
            times[i] = times[i].min(ns);
            if done == 0 {
                if info.status != QpStatus::Solved {
                    let k = QpStatus::ALL.iter().position(|s| *s == info.status);
                    counts[k.unwrap_or(0)] += 1;
                }
                for (u, e) in solver.solution().iter().zip(&exact[i]) {
                    max_error = max_error.max((u - e).abs());
                }
            }
        }
        done += 1;
    }
    Ok(Measured {
        times_ns: times,
        repeats: done,
        not_solved: QpStatus::ALL
            .into_iter()
            .zip(counts)
            .filter(|(_, c)| *c > 0)
            .collect(),
        max_error,
    })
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
    /// numbers are those of the base solver (51135d3) and of today's, from
    /// `crates/wmr-qp/bench-vs-base/run.sh` (column "changes").
    #[test]
    fn working_set_changes_on_the_recorded_instances_are_pinned() {
        for (class, n, pinned) in [
            (Class::OutputBounds, 10, 144),
            (Class::OutputBounds, 20, 154),
            (Class::Saturation, 10, 46),
            (Class::Saturation, 20, 98),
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
}
