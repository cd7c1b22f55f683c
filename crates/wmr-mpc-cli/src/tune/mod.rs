//! `wmr-mpc tune`: searches a controller's declared search space
//! ([`wmr_mpc::tuning`]) on the summed criterion over the tuning scenarios,
//! global stage then Nelder-Mead, in parallel, and writes the run folder:
//!
//! - `best.toml`: the chosen setting as a `[controller]` snippet;
//! - `trials.csv`: every trial (appended and flushed as each finishes,
//!   rewritten in trial order at the end; [`trials`]);
//! - `job.toml`: the job, for `--resume` ([`crate::journal`]);
//! - `criterion.svg` (and `.png`): the trials over the two most influential
//!   parameters ([`report`]);
//! - a table on standard output.
//!
//! The trials and their order depend on the scores only, never on the
//! thread count ([`wmr_mpc::tuning::search`]), so the folder is the same
//! for any `--jobs`. A trial whose run fails or panics is a failed trial
//! with its reason. When no trial completed every scenario (a scenario
//! that fails in every trial, or each trial failing somewhere), nothing
//! usable was found: the folder is written, the reason goes to stderr and
//! the command exits with code 1.

pub mod job;
mod report;
pub mod trials;

use std::path::PathBuf;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use wmr_mpc::scenario::Scenario;
use wmr_mpc::tuning::criterion::Criterion;
use wmr_mpc::tuning::search;

use crate::console::{errln, out, outln};
use crate::journal::{self, Journal};
use crate::run::load_scenario;
use crate::{Finished, UserError};
use job::Job;
use trials::{Evaluator, Trial};

/// The journal's name.
const TRIALS: &str = "trials.csv";

/// The arguments of `wmr-mpc tune`.
pub struct TuneArgs {
    /// Controller name (required unless resuming).
    pub controller: Option<String>,
    /// Scenario files or built-in names (default
    /// [`wmr_mpc::tuning::SCENARIOS`]).
    pub scenarios: Vec<String>,
    /// `NAME=LOW:HIGH[:scale]` range overrides.
    pub params: Vec<String>,
    /// Largest number of trials.
    pub budget: Option<usize>,
    /// Criterion penalty per clipped step.
    pub clip_penalty: Option<f64>,
    /// Worker threads.
    pub jobs: Option<usize>,
    /// Output folder.
    pub out: Option<PathBuf>,
    /// A killed job's output folder to continue.
    pub resume: Option<PathBuf>,
    /// Write PNG copies of the figure.
    pub png: bool,
}

/// Default `--budget`.
pub const DEFAULT_BUDGET: usize = 200;

/// The job and where it goes: from the arguments, or from a killed job.
fn job_of(args: &TuneArgs) -> Result<(Job, PathBuf, Vec<PathBuf>)> {
    if let Some(dir) = &args.resume {
        let given = args.controller.is_some()
            || !args.scenarios.is_empty()
            || !args.params.is_empty()
            || args.budget.is_some()
            || args.clip_penalty.is_some()
            || args.out.is_some();
        if given {
            return Err(UserError(
                "--resume takes the job's arguments from its job.toml: give only --jobs and \
                 --no-png with it"
                    .into(),
            )
            .into());
        }
        let found = journal::find(dir, TRIALS, "tune")?;
        let job = Job::from_table(&journal::parse_job(&found, "tune")?)?;
        return Ok((job, dir.clone(), found.carry));
    }
    let Some(name) = &args.controller else {
        return Err(UserError("--controller is required (or --resume DIR)".into()).into());
    };
    let kind = crate::compare::parse_controller("--controller", name)?;
    let names: Vec<String> = if args.scenarios.is_empty() {
        wmr_mpc::tuning::SCENARIOS
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        args.scenarios.clone()
    };
    let scenarios = names
        .iter()
        .map(|n| load_scenario(Some(n)))
        .collect::<Result<Vec<Scenario>>>()?;
    let criterion = Criterion {
        clip_penalty: args
            .clip_penalty
            .unwrap_or(Criterion::default().clip_penalty),
        ..Criterion::default()
    };
    let job = Job::new(
        kind,
        args.params.clone(),
        scenarios,
        args.budget.unwrap_or(DEFAULT_BUDGET),
        criterion,
    )?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("tune-{kind}")));
    Ok((job, out, Vec::new()))
}

/// Runs the command.
pub fn tune(args: TuneArgs) -> Result<Finished> {
    let (job, out, carry) = job_of(&args)?;
    // Settings every trial would refuse (a wheel controller on a plant
    // without a torque limit) are bad input: refused before any work.
    // Trial 0: the centre of the space (so the result does not depend
    // on the current defaults and the same command finds the same).
    let start = vec![0.5; job.space.params.len()];
    let start_values = job.space.values(&start);
    for s in &job.scenarios {
        job.space
            .scenario(s, &start_values)
            .and_then(|s| s.tracker())
            .map_err(|e| UserError(format!("scenario {}: {e}", s.name)))?;
    }
    let threads = crate::pool::threads(args.jobs, job.budget)?;
    let header = trials::header(&job);
    // The killed tune's trials are read where they are, before
    // `prepare_carrying` cleans up its folder: a journal this tune cannot
    // read is refused with that folder left as it was.
    let done = match carry
        .iter()
        .find(|p| p.file_name() == Some(TRIALS.as_ref()))
    {
        Some(found) => trials::from_journal(&job, &journal::read(found, &header)?)
            .with_context(|| format!("resuming from {}", found.display()))?,
        None => Vec::new(),
    };
    let mut staging = crate::out_dir::prepare_carrying(&out, "tune", &carry)?;
    // An error from here on keeps the finished trials for --resume.
    staging.keep_if_dropped("tune");
    let dir = staging.path();
    if carry.is_empty() {
        journal::write_job(dir, &job.to_toml())?;
    }
    let journal = Journal::open(dir, TRIALS, &header)?;
    let pool = crate::pool::build(threads)?;
    let bar = ProgressBar::new(job.budget as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} trials, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let start_time = std::time::Instant::now();
    let mut eval = Evaluator::new(&job, &journal, &bar, done);
    let points = pool.install(|| {
        search::search(job.space.params.len(), job.budget, start, &mut |p| {
            eval.eval(p)
        })
    });
    bar.finish_and_clear();
    if let Some(e) = eval.error.take() {
        return Err(UserError(format!("{}: {e}", dir.join(TRIALS).display())).into());
    }
    let trials: Vec<Trial> = eval.trials;
    let scored: Vec<_> = points.into_iter().collect();
    let chosen = search::choose(&job.space, &scored).context("no trial")?;
    let wall = start_time.elapsed().as_secs_f64();
    let influence = search::influence(job.space.params.len(), &scored);
    let summary = report::Summary {
        job: &job,
        trials: &trials,
        chosen,
        influence: &influence,
        wall,
        threads,
    };
    report::write_folder(dir, &summary, args.png)?;
    staging.commit()?;
    out!("{}", report::table(&summary));
    outln!("wrote {}", out.display());
    // Every trial failed somewhere: the folder shows why, but nothing
    // usable was found (a failed run, exit code 1, not bad input).
    match report::nothing_usable(&summary) {
        Some(why) => {
            errln!("error: {why}");
            Ok(Finished::RunFailed)
        }
        None => Ok(Finished::Ok),
    }
}
