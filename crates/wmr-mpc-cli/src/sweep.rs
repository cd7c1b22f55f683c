//! `wmr-mpc sweep`: Monte Carlo over a scenario's `[uncertainty]`.
//!
//! Run `i` draws its plant factors, initial-pose offsets and noise seed
//! from `(seed, i)` alone ([`wmr_mpc::uncertainty`]), so the results do not
//! depend on the thread count; the runs go in parallel on a local rayon pool
//! of `--jobs` threads, with a progress bar on stderr. The folder holds
//! `runs.csv` (one row per run: drawn values and metrics, no timings, so
//! it is identical for any `--jobs`), `summary.json`, `config.toml` (the
//! resolved base scenario), `worst.toml` (the worst run's scenario,
//! repeatable with `wmr-mpc run`) and histograms of the errors. It is
//! written to a temporary folder and renamed at the end.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use wmr_mpc::metrics::{percentile, Metrics};
use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::uncertainty::{SuccessCriterion, Verdict};

use crate::console::{errln, out, outln};
use crate::plot::histogram::{write_histogram, Histogram, Sample};
use crate::run::load_scenario;
use crate::{Finished, UserError};

/// The arguments of `wmr-mpc sweep`.
pub struct SweepArgs {
    /// Scenario file or built-in name.
    pub scenario: String,
    /// Number of runs.
    pub runs: u64,
    /// Seed of the sweep.
    pub seed: u64,
    /// Worker threads (default: one per core).
    pub jobs: Option<usize>,
    /// Controller name (default: the scenario's).
    pub controller: Option<String>,
    /// Output folder (default `runs/<name>-sweep`).
    pub out: Option<PathBuf>,
    /// Write PNG copies of the figures.
    pub png: bool,
}

/// Largest accepted `--runs`. A run's row holds 160 bytes (plus 8 per
/// drawn quantity, and the reason of a failed run) until the folder is
/// written, so a million runs take about 200 MB; the runs themselves take
/// hours at that count.
pub const MAX_RUNS: u64 = 1_000_000;

/// One run of the sweep: what its row of `runs.csv` and the summary report,
/// nothing more (the run's scenario is drawn again for `worst.toml`).
struct Row {
    index: u64,
    values: Vec<f64>,
    noise_seed: u64,
    verdict: Verdict,
    final_error: f64,
    metrics: Option<Reported>,
    failure: Option<String>,
}

/// The metrics of a run that the sweep reports.
struct Reported {
    completed: bool,
    rmse: f64,
    max_error: f64,
    rmse_last_5s: f64,
    settling_time: Option<f64>,
    peak_torque: f64,
    saturated_steps: usize,
    qp_fallback_steps: usize,
}

impl Reported {
    fn of(m: &Metrics) -> Self {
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

/// The metrics summarized over the runs: name, unit, value of a row.
type Column = (&'static str, &'static str, fn(&Row) -> Option<f64>);

const COLUMNS: &[Column] = &[
    ("max_error_after", "m", |r| Some(r.verdict.max_error_after)),
    ("final_error", "m", |r| Some(r.final_error)),
    ("rmse", "m", |r| r.metrics.as_ref().map(|m| m.rmse)),
    ("max_error", "m", |r| {
        r.metrics.as_ref().map(|m| m.max_error)
    }),
    ("rmse_last_5s", "m", |r| {
        r.metrics.as_ref().map(|m| m.rmse_last_5s)
    }),
    ("settling_time", "s", |r| {
        r.metrics.as_ref().and_then(|m| m.settling_time)
    }),
    ("peak_torque", "N m", |r| {
        r.metrics.as_ref().map(|m| m.peak_torque)
    }),
    ("saturated_steps", "", |r| {
        r.metrics.as_ref().map(|m| m.saturated_steps as f64)
    }),
    ("qp_fallback_steps", "", |r| {
        r.metrics.as_ref().map(|m| m.qp_fallback_steps as f64)
    }),
];

/// p50, p95 and max of one metric over the runs that have it.
#[derive(Serialize)]
struct Stats {
    name: &'static str,
    unit: &'static str,
    runs: usize,
    p50: Option<f64>,
    p95: Option<f64>,
    max: Option<f64>,
}

#[derive(Serialize)]
struct Summary<'a> {
    scenario: &'a str,
    controller: &'a str,
    version: &'static str,
    runs: u64,
    seed: u64,
    jobs: usize,
    success: SuccessCriterion,
    successes: usize,
    success_rate: f64,
    completed: usize,
    drawn: Vec<&'static str>,
    metrics: Vec<Stats>,
    worst_run: Option<u64>,
    failures: Vec<Failure>,
    wall_time_s: f64,
}

/// A run that failed and why.
#[derive(Serialize)]
struct Failure {
    run: u64,
    reason: String,
}

fn run_one(base: &Scenario, kind: ControllerKind, seed: u64, index: u64) -> Row {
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
    match crate::compare::simulate_guarded(&sample.scenario, kind) {
        Ok(Ok(sim)) => {
            let metrics = Metrics::of(&sim);
            row.verdict = base.uncertainty.success.judge(&sim, &metrics);
            row.final_error = sim.records.last().map_or(f64::NAN, |r| r.error().norm());
            row.failure = metrics.failure.clone();
            row.metrics = Some(Reported::of(&metrics));
        }
        Ok(Err(e)) => row.failure = Some(format!("invalid sample: {e}")),
        Err(panic) => row.failure = Some(panic),
    }
    row
}

/// Runs the command.
pub fn sweep(args: SweepArgs) -> Result<Finished> {
    let base = load_scenario(Some(&args.scenario))?;
    let kind = match &args.controller {
        Some(name) => crate::compare::parse_controller("--controller", name)?,
        None => base.controller.kind,
    };
    if args.runs == 0 || args.runs > MAX_RUNS {
        return Err(UserError(format!(
            "--runs = {}: must be between 1 and {MAX_RUNS}",
            args.runs
        ))
        .into());
    }
    if args.seed > i64::MAX as u64 {
        return Err(UserError(format!("--seed = {}: must be at most 2^63 - 1", args.seed)).into());
    }
    let jobs = crate::pool::threads(args.jobs, args.runs as usize)?;
    base.uncertainty
        .success
        .check_duration("uncertainty.success", base.duration)
        .map_err(|e| UserError(format!("invalid scenario {}: {e}", args.scenario)))?;
    if base.uncertainty.is_empty() {
        errln!(
            "note: scenario {} declares no [uncertainty]: every run differs only in its noise seed",
            base.name
        );
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-sweep", base.name)));
    let staging = crate::out_dir::prepare(&out, "sweep")?;
    let pool = crate::pool::build(jobs)?;
    let bar = ProgressBar::new(args.runs);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let start = Instant::now();
    let rows: Vec<Row> = pool.install(|| {
        (0..args.runs)
            .into_par_iter()
            .map(|i| {
                let row = run_one(&base, kind, args.seed, i);
                bar.inc(1);
                row
            })
            .collect()
    });
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let summary = summarize(&base, kind, &args, jobs, &rows, wall);
    write_folder(staging.path(), &base, &rows, &summary, args.png)?;
    staging.commit()?;
    out!("{}", table(&summary, kind));
    outln!("wrote {}", out.display());
    Ok(Finished::Ok)
}

fn summarize<'a>(
    base: &'a Scenario,
    kind: ControllerKind,
    args: &SweepArgs,
    jobs: usize,
    rows: &[Row],
    wall: f64,
) -> Summary<'a> {
    let successes = rows.iter().filter(|r| r.verdict.success).count();
    let metrics = COLUMNS
        .iter()
        .map(|&(name, unit, get)| {
            let v: Vec<f64> = rows
                .iter()
                .filter_map(get)
                .filter(|x| x.is_finite())
                .collect();
            Stats {
                name,
                unit,
                runs: v.len(),
                p50: percentile(&v, 0.5),
                p95: percentile(&v, 0.95),
                max: percentile(&v, 1.0),
            }
        })
        .collect();
    let worst = rows
        .iter()
        .max_by(|a, b| {
            a.verdict
                .max_error_after
                .total_cmp(&b.verdict.max_error_after)
        })
        .map(|r| r.index);
    Summary {
        scenario: &base.name,
        controller: kind.as_str(),
        version: env!("CARGO_PKG_VERSION"),
        runs: args.runs,
        seed: args.seed,
        jobs,
        success: base.uncertainty.success,
        successes,
        success_rate: successes as f64 / rows.len().max(1) as f64,
        completed: rows
            .iter()
            .filter(|r| r.metrics.as_ref().is_some_and(|m| m.completed))
            .count(),
        drawn: base.uncertainty.names(),
        metrics,
        worst_run: worst,
        failures: rows
            .iter()
            .filter_map(|r| {
                r.failure.clone().map(|reason| Failure {
                    run: r.index,
                    reason,
                })
            })
            .take(20)
            .collect(),
        wall_time_s: wall,
    }
}

fn write_folder(
    dir: &Path,
    base: &Scenario,
    rows: &[Row],
    summary: &Summary,
    png: bool,
) -> Result<()> {
    fs::write(dir.join("config.toml"), base.to_toml()).context("writing config.toml")?;
    write_csv(dir, base, rows)?;
    if let Some(w) = summary.worst_run.and_then(|i| rows.get(i as usize)) {
        let mut worst = base
            .uncertainty
            .sample(base, summary.seed, w.index)
            .scenario;
        worst.name = format!("{}-run{}", base.name, w.index);
        let text = format!(
            "# Run {} of the sweep of {} (seed {}): the largest error after {} s.\n{}",
            w.index,
            base.name,
            summary.seed,
            base.uncertainty.success.after,
            worst.to_toml()
        );
        fs::write(dir.join("worst.toml"), text).context("writing worst.toml")?;
    }
    let after: Vec<f64> = rows.iter().map(|r| r.verdict.max_error_after).collect();
    let last: Vec<f64> = rows.iter().map(|r| r.final_error).collect();
    let rmse: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.metrics.as_ref().map(|m| m.rmse))
        .collect();
    let label = format!("max |e| from {} s on", base.uncertainty.success.after);
    let title = format!("{}: tracking error over {} runs", base.name, rows.len());
    write_histogram(
        &Histogram {
            title: &title,
            x_label: "error (m)",
            samples: vec![
                Sample {
                    label: &label,
                    values: &after,
                },
                Sample {
                    label: "final |e|",
                    values: &last,
                },
            ],
            bins: 40,
            markers: vec![("success tube", base.uncertainty.success.tube)],
        },
        dir,
        "final_error",
        png,
    )?;
    let title = format!("{}: RMSE over {} runs", base.name, rows.len());
    write_histogram(
        &Histogram {
            title: &title,
            x_label: "RMSE (m)",
            samples: vec![Sample {
                label: "RMSE",
                values: &rmse,
            }],
            bins: 40,
            markers: vec![],
        },
        dir,
        "rmse",
        png,
    )?;
    let json = serde_json::to_string_pretty(summary)?;
    fs::write(dir.join("summary.json"), json + "\n").context("writing summary.json")
}

fn write_csv(dir: &Path, base: &Scenario, rows: &[Row]) -> Result<()> {
    let path = dir.join("runs.csv");
    let mut w = csv::Writer::from_path(&path)?;
    let mut header: Vec<&str> = vec!["run"];
    header.extend(base.uncertainty.names());
    header.extend(["noise_seed", "success", "completed"]);
    header.extend(COLUMNS.iter().map(|c| c.0));
    header.push("failure");
    w.write_record(&header)?;
    for r in rows {
        let mut rec: Vec<String> = vec![r.index.to_string()];
        rec.extend(r.values.iter().map(|v| v.to_string()));
        rec.push(r.noise_seed.to_string());
        rec.push(r.verdict.success.to_string());
        rec.push(r.metrics.as_ref().is_some_and(|m| m.completed).to_string());
        for (_, _, get) in COLUMNS {
            rec.push(get(r).map_or(String::new(), |v| v.to_string()));
        }
        rec.push(r.failure.clone().unwrap_or_default());
        w.write_record(&rec)?;
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))
}

/// The printed summary: a Markdown table.
fn table(s: &Summary, kind: ControllerKind) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "sweep {}: {} runs, seed {}, controller {kind}, {} threads, {:.1} s",
        s.scenario, s.runs, s.seed, s.jobs, s.wall_time_s
    );
    let _ = writeln!(
        o,
        "success: completed and |e| <= {} m for all t >= {} s\n",
        s.success.tube, s.success.after
    );
    let _ = writeln!(
        o,
        "| success rate | {:.1} % ({} of {}; {} completed) |\n|---|---|\n",
        100.0 * s.success_rate,
        s.successes,
        s.runs,
        s.completed
    );
    let _ = writeln!(
        o,
        "| metric | runs | p50 | p95 | max |\n|---|---|---|---|---|"
    );
    for st in &s.metrics {
        let unit = if st.unit.is_empty() {
            String::new()
        } else {
            format!(" ({})", st.unit)
        };
        let f = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.4}"));
        let _ = writeln!(
            o,
            "| {}{unit} | {} | {} | {} | {} |",
            st.name,
            st.runs,
            f(st.p50),
            f(st.p95),
            f(st.max)
        );
    }
    for f in &s.failures {
        let _ = writeln!(o, "run {} failed: {}", f.run, f.reason);
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The memory per run that `MAX_RUNS` and the docs state: a row is
    /// at most 256 bytes besides its drawn values and failure text.
    #[test]
    fn a_row_is_small() {
        let size = std::mem::size_of::<Row>();
        assert!(size <= 256, "{size}");
    }
}
