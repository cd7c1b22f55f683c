//! `wmr-mpc`: run tracking-control scenarios of a differential-drive robot
//! and write logs, figures and metrics.
//!
//! Exit codes: 0 success, 1 a run that failed (NaN or divergence, too many
//! QP fallbacks; its log is kept; for `compare` any run, for `sweep` every
//! run, for `tune` no usable trial), 2 bad input (scenario, arguments,
//! output folder).

mod animation;
mod bench;
mod compare;
mod console;
mod figures;
mod journal;
mod mcap;
mod out_dir;
mod output;
mod plot;
mod pool;
mod run;
mod sweep;
mod tune;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Model predictive tracking control of wheeled mobile robots.
#[derive(Parser, Debug)]
#[command(name = "wmr-mpc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one scenario in closed loop and write its run folder.
    Run {
        /// Scenario file (TOML) or the name of a built-in scenario; default
        /// the built-in `paper-circle`.
        scenario: Option<String>,
        /// Output folder; default `runs/<scenario name>`. A folder written by
        /// wmr-mpc there is replaced; any other existing path is refused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Do not write PNG copies of the figures (SVG only).
        #[arg(long)]
        no_png: bool,
        /// Do not write run.mcap (ROS 2 messages for Foxglove and Rerun).
        #[arg(long)]
        no_mcap: bool,
        /// Also write animation.gif (the robot, its trail and prediction).
        #[arg(long)]
        animate: bool,
        /// Print the fully resolved scenario and exit.
        #[arg(long)]
        print_config: bool,
    },
    /// Run every controller on every scenario and tabulate the metrics.
    Compare {
        /// Scenario files or built-in names; default the whole built-in suite.
        #[arg(long, num_args = 1.., value_delimiter = ',')]
        scenarios: Vec<String>,
        /// Controller names, or `all` (default).
        #[arg(long, num_args = 1.., value_delimiter = ',')]
        controllers: Vec<String>,
        /// Output folder; default `runs/compare` (replaced if wmr-mpc wrote it).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (at most 256, and no more than the cells are
        /// used); default one per core.
        #[arg(long)]
        jobs: Option<usize>,
        /// Do not write PNG copies of the figures (SVG only).
        #[arg(long)]
        no_png: bool,
        /// Also write one MCAP file per run, `<scenario>-<controller>.mcap`.
        #[arg(long)]
        mcap: bool,
        /// Also write `<scenario>-animation.gif`: every controller's robot.
        #[arg(long)]
        animate: bool,
    },
    /// Monte Carlo over the scenario's `[uncertainty]`: runs.csv, summary.json,
    /// histograms.
    Sweep {
        /// Scenario file (TOML) or the name of a built-in scenario.
        #[arg(required_unless_present = "resume")]
        scenario: Option<String>,
        /// Number of runs (1 to 1000000); default 100.
        #[arg(long)]
        runs: Option<u64>,
        /// Seed: run i draws from (seed, i) only; default 0.
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads (at most 256, and no more than the runs are
        /// used); default one per core.
        #[arg(long)]
        jobs: Option<usize>,
        /// Controller name; default the scenario's.
        #[arg(long)]
        controller: Option<String>,
        /// Output folder; default `runs/<scenario name>-sweep` (replaced if
        /// wmr-mpc wrote it).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Do not write PNG copies of the figures (SVG only).
        #[arg(long)]
        no_png: bool,
        /// Keep each run's folder `run-<index>/` (config.toml, run.mcap, log.csv).
        /// Such a sweep cannot be resumed.
        #[arg(long)]
        keep: bool,
        /// Continue the killed sweep whose output folder is DIR (its
        /// arguments come from DIR's job.toml).
        #[arg(long, value_name = "DIR")]
        resume: Option<PathBuf>,
    },
    /// Tune a controller's declared parameters on closed-loop runs:
    /// best.toml, trials.csv, a table and a figure (docs/tuning.md).
    Tune {
        /// Controller name (e.g. kanayama, fl-mpc-wheel).
        #[arg(long)]
        controller: Option<String>,
        /// Tuning scenarios (files or built-in names); default
        /// paper-circle,figure-eight,line-offset,lemniscate,rounded-square.
        #[arg(long, num_args = 1.., value_delimiter = ',')]
        scenarios: Vec<String>,
        /// Range of a parameter, NAME=LOW:HIGH[:linear|log] (repeatable).
        #[arg(long = "param")]
        params: Vec<String>,
        /// Largest number of trials (1 to 100000); default 200.
        #[arg(long)]
        budget: Option<usize>,
        /// Criterion penalty per clipped-torque step (m s); default 0.01.
        #[arg(long)]
        clip_penalty: Option<f64>,
        /// Worker threads (at most 256); default one per core.
        #[arg(long)]
        jobs: Option<usize>,
        /// Output folder; default `runs/tune-<controller>`.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue the killed tune whose output folder is DIR.
        #[arg(long, value_name = "DIR")]
        resume: Option<PathBuf>,
        /// Do not write a PNG copy of the figure (SVG only).
        #[arg(long)]
        no_png: bool,
    },
    /// Time the QP backends on recorded per-axis QPs of fl-mpc and print
    /// one table (median, p99, ratio to the dual active-set solver, error).
    Bench {
        /// Fewer instances and replays (a smoke test, e.g. for CI).
        #[arg(long)]
        quick: bool,
        /// Also write the table to this file (markdown), replacing the file
        /// if it exists (checked before the benchmark starts).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// An error caused by the user's input: exit code 2.
#[derive(Debug)]
pub struct UserError(pub String);

impl std::fmt::Display for UserError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UserError {}

/// Outcome of a command that ran.
pub enum Finished {
    /// Everything worked.
    Ok,
    /// The command ran but the run failed (reported, output kept).
    RunFailed,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Run {
            scenario,
            out,
            no_png,
            no_mcap,
            animate,
            print_config,
        } => run::run(
            scenario.as_deref(),
            out,
            !no_png,
            !no_mcap,
            animate,
            print_config,
        ),
        Command::Compare {
            scenarios,
            controllers,
            out,
            jobs,
            no_png,
            mcap,
            animate,
        } => compare::compare(&scenarios, &controllers, out, jobs, !no_png, mcap, animate),
        Command::Sweep {
            scenario,
            runs,
            seed,
            jobs,
            controller,
            out,
            no_png,
            keep,
            resume,
        } => sweep::sweep(sweep::SweepArgs {
            scenario,
            runs,
            seed,
            jobs,
            controller,
            out,
            png: !no_png,
            keep,
            resume,
        }),
        Command::Tune {
            controller,
            scenarios,
            params,
            budget,
            clip_penalty,
            jobs,
            out,
            resume,
            no_png,
        } => tune::tune(tune::TuneArgs {
            controller,
            scenarios,
            params,
            budget,
            clip_penalty,
            jobs,
            out,
            resume,
            png: !no_png,
        }),
        Command::Bench { quick, out } => bench::bench(quick, out),
    };
    match result {
        Ok(Finished::Ok) => ExitCode::SUCCESS,
        Ok(Finished::RunFailed) => ExitCode::from(1),
        Err(e) => {
            console::errln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
