//! A Monte-Carlo sweep over a scenario's `[uncertainty]`: run `i` of a
//! sweep from `(base scenario, seed, i)` alone, its row, and the summary
//! over the rows. The CLI's `wmr-mpc sweep` (rayon threads) and the Python
//! package's `wmr_mpc.sweep` (threads, processes or a Ray cluster) run the
//! same runs and report the same rows and statistics.
//!
//! Run `i` draws its plant factors, initial-pose offsets and noise seed
//! from `(seed, i)` ([`Uncertainty::sample`]), so a run's row does not
//! depend on which worker runs it or when. A row holds what `runs.csv`
//! reports and nothing more; the run's scenario is drawn again when it is
//! wanted ([`run_scenario`]). A run that panics or whose sample the library
//! refuses is a failed row with the reason; the sweep goes on. The CLI runs
//! the same runs through [`run_with`] when it also writes each run's files.
//!
//! The summary gives, for each metric of [`COLUMNS`], the nearest-rank p50,
//! p95 and maximum ([`percentile`]) over the runs where it is finite; the
//! worst run is the one with the largest error after the success
//! criterion's `after` (a failed run's is infinite).

use std::panic::{catch_unwind, AssertUnwindSafe};

use serde::Serialize;

use crate::metrics::{percentile, Metrics};
use crate::scenario::{ControllerKind, Scenario};
use crate::sim::log::Cell;
use crate::sim::Simulation;
use crate::uncertainty::{SuccessCriterion, Uncertainty, Verdict};

/// Largest number of runs of one sweep. A row holds about 160 bytes (plus
/// 8 per drawn quantity, and the reason of a failed run), so a million
/// rows take about 200 MB; the runs themselves take hours at that count.
pub const MAX_RUNS: u64 = 1_000_000;

/// How many failures the summary lists.
pub const LISTED_FAILURES: usize = 20;

/// The metrics of a run that a sweep reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reported {
    /// [`Metrics::completed`].
    pub completed: bool,
    /// [`Metrics::rmse`] (m).
    pub rmse: f64,
    /// [`Metrics::max_error`] (m).
    pub max_error: f64,
    /// [`Metrics::rmse_last_5s`] (m).
    pub rmse_last_5s: f64,
    /// [`Metrics::settling_time`] (s).
    pub settling_time: Option<f64>,
    /// [`Metrics::peak_torque`] (N m).
    pub peak_torque: f64,
    /// [`Metrics::saturated_steps`].
    pub saturated_steps: usize,
    /// [`Metrics::qp_fallback_steps`].
    pub qp_fallback_steps: usize,
}

impl Reported {
    /// What a sweep reports of `m`.
    pub fn of(m: &Metrics) -> Self {
        Reported {
            completed: m.completed,
            rmse: m.rmse,
            max_error: m.max_error,
            rmse_last_5s: m.rmse_last_5s,
            settling_time: m.settling_time,
            peak_torque: m.peak_torque,
            saturated_steps: m.saturated_steps,
            qp_fallback_steps: m.qp_fallback_steps,
        }
    }
}

/// One run of a sweep: its row of `runs.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Run index `i`.
    pub index: u64,
    /// The drawn values, in the order of [`Uncertainty::names`].
    pub values: Vec<f64>,
    /// Seed of the run's sensor noise.
    pub noise_seed: u64,
    /// Success and the largest error after `after` (infinite for a run
    /// that failed).
    pub verdict: Verdict,
    /// Tracking error at the last step (m; infinite without a simulation).
    pub final_error: f64,
    /// The metrics, if the run simulated at all.
    pub metrics: Option<Reported>,
    /// Why the run failed, if it did.
    pub failure: Option<String>,
}

/// A metric summarized over the runs: its name (a column of `runs.csv`),
/// unit and value in a row.
#[derive(Clone, Copy)]
pub struct Column {
    /// Name.
    pub name: &'static str,
    /// Unit (`""` for counts).
    pub unit: &'static str,
    /// The value in a row, if the row has it.
    pub get: fn(&Row) -> Option<f64>,
}

/// The metric columns of `runs.csv` and of the summary, in order.
pub const COLUMNS: &[Column] = &[
    Column {
        name: "max_error_after",
        unit: "m",
        get: |r| Some(r.verdict.max_error_after),
    },
    Column {
        name: "final_error",
        unit: "m",
        get: |r| Some(r.final_error),
    },
    Column {
        name: "rmse",
        unit: "m",
        get: |r| r.metrics.map(|m| m.rmse),
    },
    Column {
        name: "max_error",
        unit: "m",
        get: |r| r.metrics.map(|m| m.max_error),
    },
    Column {
        name: "rmse_last_5s",
        unit: "m",
        get: |r| r.metrics.map(|m| m.rmse_last_5s),
    },
    Column {
        name: "settling_time",
        unit: "s",
        get: |r| r.metrics.and_then(|m| m.settling_time),
    },
    Column {
        name: "peak_torque",
        unit: "N m",
        get: |r| r.metrics.map(|m| m.peak_torque),
    },
    Column {
        name: "saturated_steps",
        unit: "",
        get: |r| r.metrics.map(|m| m.saturated_steps as f64),
    },
    Column {
        name: "qp_fallback_steps",
        unit: "",
        get: |r| r.metrics.map(|m| m.qp_fallback_steps as f64),
    },
];

/// The header of `runs.csv` for a sweep drawing `uncertainty`: `run`, the
/// drawn quantities, `noise_seed`, `success`, `completed`, the metric
/// [`COLUMNS`], `failure`.
pub fn header(uncertainty: &Uncertainty) -> Vec<&'static str> {
    let mut h = vec!["run"];
    h.extend(uncertainty.names());
    h.extend(["noise_seed", "success", "completed"]);
    h.extend(COLUMNS.iter().map(|c| c.name));
    h.push("failure");
    h
}

impl Row {
    /// The row's cells in the order of [`header`]; a metric the run does
    /// not have, and the failure of a run that did not fail, are missing.
    pub fn cells(&self) -> Vec<Cell<'_>> {
        let mut c = vec![Cell::Int(self.index)];
        c.extend(self.values.iter().map(|&v| Cell::Float(v)));
        c.push(Cell::Int(self.noise_seed));
        c.push(Cell::Bool(self.verdict.success));
        c.push(Cell::Bool(self.metrics.is_some_and(|m| m.completed)));
        c.extend(
            COLUMNS
                .iter()
                .map(|col| (col.get)(self).map_or(Cell::Missing, Cell::Float)),
        );
        c.push(
            self.failure
                .as_deref()
                .map_or(Cell::Missing, |f| Cell::Text(f.into())),
        );
        c
    }
}

/// The message of a caught panic (`panicked: <message>`).
pub fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    let msg = panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown panic".into());
    format!("panicked: {msg}")
}

/// Runs `scenario` with controller `kind`, catching a panic so that one bad
/// sample cannot end a whole sweep. `Err` is the panic
/// ([`panic_message`]), `Ok(Err)` a scenario the library refused (its
/// message).
pub fn simulate_guarded(
    scenario: &Scenario,
    kind: ControllerKind,
) -> Result<Result<Simulation, String>, String> {
    catch_unwind(AssertUnwindSafe(|| {
        scenario.simulate_with(kind).map_err(|e| e.to_string())
    }))
    .map_err(|panic| panic_message(panic.as_ref()))
}

/// Run `index` of the sweep of `base` with `seed`, controller `kind`
/// ([`simulate_guarded`]; a sample the library refuses fails with
/// `invalid sample: <message>`).
pub fn run(base: &Scenario, kind: ControllerKind, seed: u64, index: u64) -> Row {
    run_with(base, seed, index, |scenario| {
        match simulate_guarded(scenario, kind) {
            Ok(Ok(sim)) => Ok(sim),
            Ok(Err(e)) => Err(format!("invalid sample: {e}")),
            Err(panic) => Err(panic),
        }
    })
}

/// Run `index` of the sweep of `base` with `seed`, the closed loop of the
/// drawn scenario run by `simulate` (which may also write the run's
/// files): `Err` is the reason the run has no simulation, the row's
/// failure as it is.
pub fn run_with(
    base: &Scenario,
    seed: u64,
    index: u64,
    simulate: impl FnOnce(&Scenario) -> Result<Simulation, String>,
) -> Row {
    let sample = base.uncertainty.sample(base, seed, index);
    let mut row = Row {
        index,
        values: sample.values,
        noise_seed: sample.noise_seed,
        verdict: Verdict {
            success: false,
            max_error_after: f64::INFINITY,
        },
        final_error: f64::INFINITY,
        metrics: None,
        failure: None,
    };
    match simulate(&sample.scenario) {
        Ok(sim) => {
            let metrics = Metrics::of(&sim);
            row.verdict = base.uncertainty.success.judge(&sim, &metrics);
            row.final_error = sim.records.last().map_or(f64::NAN, |r| r.error().norm());
            row.failure = metrics.failure.clone();
            row.metrics = Some(Reported::of(&metrics));
        }
        Err(reason) => row.failure = Some(reason),
    }
    row
}

/// The scenario of run `index` of the sweep of `base` with `seed`, named
/// `<base>-run<index>`: `wmr-mpc run` repeats the run with it.
pub fn run_scenario(base: &Scenario, seed: u64, index: u64) -> Scenario {
    let mut s = base.uncertainty.sample(base, seed, index).scenario;
    s.name = format!("{}-run{index}", base.name);
    s
}

/// p50, p95 and max of one metric over the runs where it is finite
/// (`None` if there are none).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// The column.
    pub name: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Runs where it is finite.
    pub runs: usize,
    /// Median.
    pub p50: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
}

/// A run that failed and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Failure {
    /// Run index.
    pub run: u64,
    /// The reason.
    pub reason: String,
}

/// The summary of a sweep (`summary.json` of `wmr-mpc sweep`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Base scenario's name.
    pub scenario: String,
    /// Controller's name.
    pub controller: &'static str,
    /// Version of the library.
    pub version: &'static str,
    /// Number of runs.
    pub runs: u64,
    /// Seed of the sweep.
    pub seed: u64,
    /// Workers that ran it (threads, processes or tasks).
    pub jobs: usize,
    /// The success criterion.
    pub success: SuccessCriterion,
    /// Runs that succeeded.
    pub successes: usize,
    /// `successes / runs`.
    pub success_rate: f64,
    /// Runs that completed.
    pub completed: usize,
    /// Names of the drawn quantities.
    pub drawn: Vec<&'static str>,
    /// Statistics of each metric of [`COLUMNS`].
    pub metrics: Vec<Stats>,
    /// The run with the largest error after `after`.
    pub worst_run: Option<u64>,
    /// The first [`LISTED_FAILURES`] failed runs, in run order.
    pub failures: Vec<Failure>,
    /// Wall-clock time of the runs (s).
    pub wall_time_s: f64,
}

/// The summary of `rows` (in run order) of the sweep of `base` with
/// controller `kind` and `seed`, run by `jobs` workers in `wall_time_s`.
pub fn summarize(
    base: &Scenario,
    kind: ControllerKind,
    seed: u64,
    jobs: usize,
    rows: &[Row],
    wall_time_s: f64,
) -> Summary {
    let successes = rows.iter().filter(|r| r.verdict.success).count();
    let metrics = COLUMNS
        .iter()
        .map(|col| {
            let v: Vec<f64> = rows
                .iter()
                .filter_map(col.get)
                .filter(|x| x.is_finite())
                .collect();
            Stats {
                name: col.name,
                unit: col.unit,
                runs: v.len(),
                p50: percentile(&v, 0.5),
                p95: percentile(&v, 0.95),
                max: percentile(&v, 1.0),
            }
        })
        .collect();
    let worst_run = rows
        .iter()
        .max_by(|a, b| {
            a.verdict
                .max_error_after
                .total_cmp(&b.verdict.max_error_after)
        })
        .map(|r| r.index);
    Summary {
        scenario: base.name.clone(),
        controller: kind.as_str(),
        version: env!("CARGO_PKG_VERSION"),
        runs: rows.len() as u64,
        seed,
        jobs,
        success: base.uncertainty.success,
        successes,
        success_rate: successes as f64 / rows.len().max(1) as f64,
        completed: rows
            .iter()
            .filter(|r| r.metrics.is_some_and(|m| m.completed))
            .count(),
        drawn: base.uncertainty.names(),
        metrics,
        worst_run,
        failures: rows
            .iter()
            .filter_map(|r| {
                r.failure.clone().map(|reason| Failure {
                    run: r.index,
                    reason,
                })
            })
            .take(LISTED_FAILURES)
            .collect(),
        wall_time_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The memory per run that [`MAX_RUNS`] states: a row is at most 256
    /// bytes besides its drawn values and failure text.
    #[test]
    fn a_row_is_small() {
        let size = std::mem::size_of::<Row>();
        assert!(size <= 256, "{size}");
    }

    fn base() -> Scenario {
        let mut s = Scenario::preset("paper-circle-robust").unwrap();
        s.duration = 1.0;
        s.uncertainty.success.after = 0.5;
        s
    }

    #[test]
    fn a_run_depends_on_seed_and_index_only() {
        let base = base();
        let kind = base.controller.kind;
        let a = run(&base, kind, 7, 3);
        // Other runs in between change nothing.
        let _ = run(&base, kind, 7, 2);
        assert_eq!(run(&base, kind, 7, 3), a);
        assert_ne!(run(&base, kind, 7, 4).values, a.values);
        assert_eq!(a.values.len(), base.uncertainty.names().len());
        // The row is the run of the drawn scenario, judged by the criterion.
        let scenario = run_scenario(&base, 7, 3);
        assert_eq!(scenario.name, format!("{}-run3", base.name));
        let sim = scenario.simulate().unwrap();
        let m = Metrics::of(&sim);
        assert_eq!(a.metrics, Some(Reported::of(&m)));
        assert_eq!(a.verdict, base.uncertainty.success.judge(&sim, &m));
        assert_eq!(a.final_error, sim.records.last().unwrap().error().norm());
    }

    #[test]
    fn cells_follow_the_header() {
        let base = base();
        let row = run(&base, base.controller.kind, 1, 0);
        let header = header(&base.uncertainty);
        let cells = row.cells();
        assert_eq!(header.len(), cells.len());
        let at = |name: &str| cells[header.iter().position(|h| *h == name).unwrap()].clone();
        assert_eq!(at("run"), Cell::Int(0));
        assert_eq!(at("noise_seed"), Cell::Int(row.noise_seed));
        assert_eq!(at("rmse"), Cell::Float(row.metrics.unwrap().rmse));
        assert_eq!(at("failure"), Cell::Missing);
        assert_eq!(at(header[1]), Cell::Float(row.values[0]));
    }

    #[test]
    fn the_summary_counts_and_ranks_the_rows() {
        let base = base();
        let kind = base.controller.kind;
        let mut rows: Vec<Row> = (0..5).map(|i| run(&base, kind, 2, i)).collect();
        rows[2].verdict = Verdict {
            success: false,
            max_error_after: f64::INFINITY,
        };
        rows[2].metrics = None;
        rows[2].failure = Some("test".into());
        let s = summarize(&base, kind, 2, 3, &rows, 1.5);
        assert_eq!(s.runs, 5);
        assert_eq!(s.worst_run, Some(2));
        assert_eq!(
            s.failures,
            vec![Failure {
                run: 2,
                reason: "test".into()
            }]
        );
        assert_eq!(
            s.successes,
            rows.iter().filter(|r| r.verdict.success).count()
        );
        let rmse = s.metrics.iter().find(|m| m.name == "rmse").unwrap();
        assert_eq!(rmse.runs, 4);
        let mut v: Vec<f64> = rows
            .iter()
            .filter_map(|r| r.metrics.map(|m| m.rmse))
            .collect();
        v.sort_by(f64::total_cmp);
        // Nearest rank of 4 values: p50 the 2nd, p95 and max the 4th.
        assert_eq!(rmse.p50, Some(v[1]));
        assert_eq!(rmse.p95, Some(v[3]));
        assert_eq!(rmse.max, Some(v[3]));
        let after = s
            .metrics
            .iter()
            .find(|m| m.name == "max_error_after")
            .unwrap();
        assert_eq!(
            after.runs, 4,
            "the infinite error of the failed run is left out"
        );
    }
}
