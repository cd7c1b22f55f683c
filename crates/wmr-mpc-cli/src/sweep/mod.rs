//! `wmr-mpc sweep`: Monte Carlo over a scenario's `[uncertainty]`.
//!
//! The runs, their rows and the summary are the library's
//! ([`wmr_mpc::sweep`]): run `i` draws its plant factors, initial-pose
//! offsets and noise seed from `(seed, i)` alone, so the results do not
//! depend on the thread count; the runs go in parallel on a local rayon pool
//! of `--jobs` threads, with a progress bar on stderr. The folder holds
//! `runs.csv` (one row per run: drawn values and metrics, no timings, so
//! it is identical for any `--jobs`), `summary.json`, `config.toml` (the
//! resolved base scenario), `worst.toml` (the worst run's scenario,
//! repeatable with `wmr-mpc run`), `job.toml` and histograms of the
//! errors. It is written to a temporary folder and renamed at the end.
//!
//! Each finished run is appended to `runs.csv` at once (flushed), and
//! `--resume DIR` continues a killed sweep from there ([`crate::journal`],
//! [`resume`]); `runs.csv` is rewritten in run order at the end.
//!
//! Failed runs are results: the folder is written either way, the count
//! of failed runs goes to stderr, and the exit code is 1 only when every
//! run failed.

mod resume;

use std::collections::HashMap;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::sweep::{Row, Summary};

use crate::console::{errln, out, outln};
use crate::journal::{self, Journal};
use crate::plot::histogram::{write_histogram, Histogram, Sample};
use crate::run::load_scenario;
use crate::{Finished, UserError};

/// The arguments of `wmr-mpc sweep`.
pub struct SweepArgs {
    /// Scenario file or built-in name (required unless resuming).
    pub scenario: Option<String>,
    /// Number of runs (default 100).
    pub runs: Option<u64>,
    /// Seed of the sweep (default 0).
    pub seed: Option<u64>,
    /// Worker threads (default: one per core).
    pub jobs: Option<usize>,
    /// Controller name (default: the scenario's).
    pub controller: Option<String>,
    /// Output folder (default `runs/<name>-sweep`).
    pub out: Option<PathBuf>,
    /// Write PNG copies of the figures.
    pub png: bool,
    /// Keep each run's folder (`run-<index>/`: config.toml, run.mcap, log.csv).
    pub keep: bool,
    /// A killed sweep's output folder to continue.
    pub resume: Option<PathBuf>,
}

/// The journal's name.
const RUNS: &str = "runs.csv";

/// The job, its output folder and the files a resume carries over.
fn job_of(args: &SweepArgs) -> Result<(resume::SweepJob, PathBuf, Vec<PathBuf>)> {
    if let Some(dir) = &args.resume {
        let given = args.scenario.is_some()
            || args.runs.is_some()
            || args.seed.is_some()
            || args.controller.is_some()
            || args.out.is_some()
            || args.keep;
        if given {
            return Err(UserError(
                "--resume takes the sweep's arguments from its job.toml: give only --jobs and \
                 --no-png with it"
                    .into(),
            )
            .into());
        }
        let found = journal::find(dir, RUNS, "sweep")?;
        let job = resume::SweepJob::from_table(&journal::parse_job(&found, "sweep")?)?;
        return Ok((job, dir.clone(), found.carry));
    }
    let Some(scenario) = &args.scenario else {
        return Err(UserError("a scenario is required (or --resume DIR)".into()).into());
    };
    let base = load_scenario(Some(scenario))?;
    let kind = match &args.controller {
        Some(name) => crate::compare::parse_controller("--controller", name)?,
        None => base.controller.kind,
    };
    let runs = args.runs.unwrap_or(100);
    if runs == 0 || runs > MAX_RUNS {
        return Err(UserError(format!("--runs = {runs}: must be between 1 and {MAX_RUNS}")).into());
    }
    let seed = args.seed.unwrap_or(0);
    if seed > i64::MAX as u64 {
        return Err(UserError(format!("--seed = {seed}: must be at most 2^63 - 1")).into());
    }
    crate::pool::threads(args.jobs, runs as usize)?;
    base.uncertainty
        .success
        .check_duration("uncertainty.success", base.duration)
        .map_err(|e| UserError(format!("invalid scenario {scenario}: {e}")))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-sweep", base.name)));
    let job = resume::SweepJob {
        base,
        kind,
        runs,
        seed,
        keep: args.keep,
    };
    Ok((job, out, Vec::new()))
}

/// Largest accepted `--runs`: the library's [`wmr_mpc::sweep::MAX_RUNS`].
pub const MAX_RUNS: u64 = wmr_mpc::sweep::MAX_RUNS;

/// Runs sample `index`; with `keep`, into the folder `keep/run-<index>`
/// (`config.toml`, `run.mcap`, `log.csv`).
fn run_one(
    base: &Scenario,
    kind: ControllerKind,
    seed: u64,
    index: u64,
    keep: Option<&Path>,
) -> Row {
    let Some(dir) = keep else {
        return wmr_mpc::sweep::run(base, kind, seed, index);
    };
    wmr_mpc::sweep::run_with(base, seed, index, |scenario| {
        let f = dir.join(format!("run-{index:04}"));
        fs::create_dir_all(&f)
            .and_then(|()| fs::write(f.join("config.toml"), scenario.to_toml()))
            .map_err(|e| format!("writing {}: {e}", f.display()))?;
        let mcap = f.join(crate::mcap::FILE_NAME);
        match crate::compare::simulate_guarded(scenario, kind, Some(&mcap)) {
            Ok(Ok(sim)) => {
                crate::output::write_log(&f, &sim).map_err(|e| format!("{e:#}"))?;
                Ok(sim)
            }
            Ok(Err(e)) => Err(format!("invalid sample or output: {e}")),
            Err(panic) => Err(panic),
        }
    })
}

/// Runs the command.
pub fn sweep(args: SweepArgs) -> Result<Finished> {
    let (job, out, carry) = job_of(&args)?;
    let (base, kind) = (&job.base, job.kind);
    let jobs = crate::pool::threads(args.jobs, job.runs as usize)?;
    if base.uncertainty.is_empty() {
        errln!(
            "note: scenario {} declares no [uncertainty]: every run differs only in its noise seed",
            base.name
        );
    }
    let header: Vec<String> = wmr_mpc::sweep::header(&base.uncertainty)
        .into_iter()
        .map(String::from)
        .collect();
    let drawn = base.uncertainty.names().len();
    let mut done: HashMap<u64, Row> = HashMap::new();
    // The killed sweep's records are read where they are, before
    // `prepare_carrying` cleans up its folder: a journal this sweep cannot
    // read is refused with that folder left as it was.
    if let Some(found) = carry.iter().find(|p| p.file_name() == Some(RUNS.as_ref())) {
        for (i, rec) in journal::read(found, &header)?.iter().enumerate() {
            let row = resume::parse(rec, drawn)
                .filter(|r| r.index < job.runs)
                .ok_or_else(|| {
                    UserError(format!(
                        "{}: record {} is malformed",
                        found.display(),
                        i + 1
                    ))
                })?;
            done.insert(row.index, row);
        }
    }
    let mut staging = crate::out_dir::prepare_carrying(&out, "sweep", &carry)?;
    if !job.keep {
        // An error from here on keeps the finished runs for --resume.
        staging.keep_if_dropped("sweep");
    }
    if carry.is_empty() {
        journal::write_job(staging.path(), &job.to_toml())?;
    }
    let journal = Journal::open(staging.path(), RUNS, &header)?;
    let pool = crate::pool::build(jobs)?;
    let bar = ProgressBar::new(job.runs);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.inc(done.len() as u64);
    let keep = args.keep.then(|| staging.path());
    let start = Instant::now();
    let todo: Vec<u64> = (0..job.runs).filter(|i| !done.contains_key(i)).collect();
    let fresh: Vec<Result<Row>> = pool.install(|| {
        todo.into_par_iter()
            .map(|i| {
                let row = run_one(base, kind, job.seed, i, keep);
                journal.append(&resume::record(&row))?;
                bar.inc(1);
                Ok(row)
            })
            .collect()
    });
    bar.finish_and_clear();
    for row in fresh {
        let row = row?;
        done.insert(row.index, row);
    }
    let mut rows: Vec<Row> = done.into_values().collect();
    rows.sort_by_key(|r| r.index);
    let wall = start.elapsed().as_secs_f64();
    let summary = wmr_mpc::sweep::summarize(base, kind, job.seed, jobs, &rows, wall);
    write_folder(staging.path(), base, &rows, &summary, args.png)?;
    staging.commit()?;
    out!("{}", table(&summary, kind));
    outln!("wrote {}", out.display());
    // A sweep maps where a controller breaks: some failed runs are a
    // result (exit 0, counted on stderr), none completed is a failure.
    let failed = summary.runs - summary.completed as u64;
    if failed == 0 {
        return Ok(Finished::Ok);
    }
    errln!(
        "{failed} of {} runs failed (see {})",
        summary.runs,
        out.join("summary.json").display()
    );
    Ok(if summary.completed == 0 {
        Finished::RunFailed
    } else {
        Finished::Ok
    })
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
        let worst = wmr_mpc::sweep::run_scenario(base, summary.seed, w.index);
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
    let header: Vec<String> = wmr_mpc::sweep::header(&base.uncertainty)
        .into_iter()
        .map(String::from)
        .collect();
    journal::rewrite(dir, RUNS, &header, rows.iter().map(resume::record))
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
