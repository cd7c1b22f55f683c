//! `wmr-mpc run`: one scenario, one run folder.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use wmr_mpc::metrics::Metrics;
use wmr_mpc::scenario::{Scenario, PRESETS};

use crate::console::{errln, out, outln};
use crate::output::{write_run_folder, RunSummary};
use crate::{Finished, UserError};

/// Loads a scenario from a file path (with the path file it names,
/// relative to it) or a preset name.
pub fn load_scenario(arg: Option<&str>) -> Result<Scenario> {
    let Some(arg) = arg else {
        return Ok(Scenario::default());
    };
    let path = Path::new(arg);
    if !path.exists() && PRESETS.contains(&arg) {
        return Ok(Scenario::preset(arg)?);
    }
    let invalid = |e: wmr_mpc::Error| -> anyhow::Error {
        UserError(format!("invalid scenario {}: {e}", path.display())).into()
    };
    let scenario = Scenario::load(path).map_err(|e| match e {
        wmr_mpc::Error::Io { path, reason } => UserError(format!(
            "cannot read scenario file {path}: {reason} (built-in scenarios: {})",
            PRESETS.join(", ")
        ))
        .into(),
        e => invalid(e),
    })?;
    // Points that pass validation can still be points no spline fits (a
    // cusp, an overflow), found only when the path is built: the path and
    // every replan's are built once here, so that every command refuses
    // them as bad input, before any output is written, rather than failing
    // runs (a replan's in the middle of the run). A path file's are found
    // when the library reads it, with the file's rows in the message.
    scenario.check_paths().map_err(invalid)?;
    Ok(scenario)
}

/// Runs the command.
pub fn run(
    scenario: Option<&str>,
    out: Option<PathBuf>,
    png: bool,
    mcap: bool,
    animate: bool,
    print_config: bool,
) -> Result<Finished> {
    let scenario = load_scenario(scenario)?;
    if print_config {
        out!("{}", scenario.to_toml());
        return Ok(Finished::Ok);
    }
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&scenario.name));
    let mut tracker = scenario.tracker().map_err(|e| UserError(e.to_string()))?;
    let closed_loop = scenario
        .closed_loop()
        .map_err(|e| UserError(e.to_string()))?;
    // Refuse an unusable output folder before spending time on the run.
    let staging = crate::out_dir::prepare(&out, "run")?;
    let mcap = mcap.then(|| staging.path().join(crate::mcap::FILE_NAME));
    let dt = scenario.controller.mpc.dt;
    let mut capture = crate::figures::Capture::new(scenario.steps(), dt, animate);
    if let Some(note) = capture.frames.as_ref().and_then(|f| f.note()) {
        errln!("note: {note}");
    }
    let start = Instant::now();
    let mut progress = StepProgress::new(closed_loop.steps);
    let (sim, written) = crate::mcap::simulate(
        &closed_loop,
        &mut tracker,
        &scenario,
        mcap.as_deref(),
        |view| {
            progress.step();
            capture.observe(view.prediction);
        },
    )?;
    progress.finish();
    // The closed loop's time without the time spent writing run.mcap.
    let wall = start.elapsed().as_secs_f64() - written.map_or(0.0, |w| w.record_time_s);
    let metrics = Metrics::of(&sim);
    let summary = RunSummary::new(&scenario, scenario.controller.kind.as_str(), &metrics, wall);
    write_run_folder(staging.path(), &scenario, &sim, &summary, &capture, png)
        .with_context(|| format!("writing the run folder {}", out.display()))?;
    staging.commit()?;
    print_table(&scenario, &summary, &out);
    Ok(if metrics.completed {
        Finished::Ok
    } else {
        Finished::RunFailed
    })
}

/// A progress bar on standard error for a run that takes more than
/// [`SHOW_AFTER`]: hidden until then (most runs take less), and only where
/// standard error is a terminal.
struct StepProgress {
    bar: ProgressBar,
    start: Instant,
    shown: bool,
    steps: u64,
}

/// How long a run goes before its progress bar appears.
const SHOW_AFTER: Duration = Duration::from_secs(2);

impl StepProgress {
    fn new(steps: usize) -> Self {
        let bar = ProgressBar::with_draw_target(Some(steps as u64), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} steps, {elapsed} (eta {eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        StepProgress {
            bar,
            start: Instant::now(),
            shown: false,
            steps: 0,
        }
    }

    /// Called after every control step (a clock reading, tens of
    /// nanoseconds, until the bar is shown; then indicatif's update, which
    /// redraws at most 20 times a second).
    fn step(&mut self) {
        self.steps += 1;
        if !self.shown {
            if self.start.elapsed() <= SHOW_AFTER {
                return;
            }
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        self.bar.set_position(self.steps);
    }

    fn finish(self) {
        self.bar.finish_and_clear();
    }
}

fn print_table(scenario: &Scenario, s: &RunSummary, out: &Path) {
    let m = &s.metrics;
    // A failed run has no settling time ("-"); a completed one may never settle.
    let none = if m.completed { "never" } else { "-" };
    let opt = |v: Option<f64>, unit: &str| v.map_or(none.to_string(), |x| format!("{x:.3} {unit}"));
    outln!(
        "scenario {} ({} steps of {} s, controller {})",
        scenario.name,
        m.steps,
        scenario.controller.mpc.dt,
        s.controller
    );
    let rows: Vec<(&str, String)> = vec![
        (
            "status",
            if m.completed {
                "completed".into()
            } else {
                format!("FAILED: {}", m.failure.clone().unwrap_or_default())
            },
        ),
        ("RMSE", format!("{:.4} m", m.rmse)),
        ("max error", format!("{:.4} m", m.max_error)),
        ("settling time", opt(m.settling_time, "s")),
        (
            "max error after settling",
            opt(m.max_error_after_settling, "m"),
        ),
        (
            "max error, last 5 s",
            format!("{:.3e} m", m.max_error_last_5s),
        ),
        (
            "IAE / ISE / ITAE",
            format!("{:.4} / {:.4} / {:.4}", m.iae, m.ise, m.itae),
        ),
        (
            "int tau^2 dt",
            format!("{:.3} N^2 m^2 s", m.torque_squared_integral),
        ),
        ("peak torque", format!("{:.3} N m", m.peak_torque)),
        (
            "peak wheel speed",
            format!("{:.3} rad/s", m.peak_wheel_speed),
        ),
        (
            "steps with active bound",
            format!("{}", m.steps_with_active_bound),
        ),
        ("saturated steps", format!("{}", m.saturated_steps)),
        (
            "QP status",
            if m.qp_status.is_empty() {
                "-".into()
            } else {
                m.qp_status
                    .iter()
                    .map(|(k, v)| format!("{k}: {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            },
        ),
        (
            "solve time p50 / p99 / max",
            match (m.solve_us_p50, m.solve_us_p99, m.solve_us_max) {
                (Some(p50), Some(p99), Some(max)) => format!("{p50:.1} / {p99:.1} / {max:.1} us"),
                _ => "-".into(),
            },
        ),
        (
            "simulation",
            format!(
                "{:.3} s wall, {:.0}x real time",
                s.wall_time_s, s.realtime_factor
            ),
        ),
    ];
    for (i, (k, v)) in rows.into_iter().enumerate() {
        // Without a single step, every statistic is over an empty set.
        let v = if m.steps == 0 && i > 0 { "-".into() } else { v };
        outln!("  {k:<28} {v}");
    }
    outln!("wrote {}", out.display());
}
