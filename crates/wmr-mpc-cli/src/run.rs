//! `wmr-mpc run`: one scenario, one run folder.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use wmr_mpc::metrics::Metrics;
use wmr_mpc::scenario::{Scenario, PRESETS};

use crate::console::{out, outln};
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
    Scenario::load(path).map_err(|e| {
        UserError(match e {
            wmr_mpc::Error::Io { path, reason } => format!(
                "cannot read scenario file {path}: {reason} (built-in scenarios: {})",
                PRESETS.join(", ")
            ),
            e => format!("invalid scenario {}: {e}", path.display()),
        })
        .into()
    })
}

/// Runs the command.
pub fn run(
    scenario: Option<&str>,
    out: Option<PathBuf>,
    png: bool,
    print_config: bool,
) -> Result<Finished> {
    let scenario = load_scenario(scenario)?;
    if print_config {
        out!("{}", scenario.to_toml());
        return Ok(Finished::Ok);
    }
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&scenario.name));
    // Refuse an unusable output folder before spending time on the run.
    crate::output::check_target(&out)?;
    let mut tracker = scenario.tracker().map_err(|e| UserError(e.to_string()))?;
    let closed_loop = scenario
        .closed_loop()
        .map_err(|e| UserError(e.to_string()))?;
    let start = Instant::now();
    let sim = closed_loop.run(&mut tracker);
    let wall = start.elapsed().as_secs_f64();
    let metrics = Metrics::of(&sim);
    let summary = RunSummary::new(&scenario, scenario.controller.kind.as_str(), &metrics, wall);
    write_run_folder(&out, &scenario, &sim, &summary, png)
        .with_context(|| format!("writing the run folder {}", out.display()))?;
    print_table(&scenario, &summary, &out);
    Ok(if metrics.completed {
        Finished::Ok
    } else {
        Finished::RunFailed
    })
}

fn print_table(scenario: &Scenario, s: &RunSummary, out: &Path) {
    let m = &s.metrics;
    let opt =
        |v: Option<f64>, unit: &str| v.map_or("never".to_string(), |x| format!("{x:.3} {unit}"));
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
            m.qp_status
                .iter()
                .map(|(k, v)| format!("{k}: {v}"))
                .collect::<Vec<_>>()
                .join(", "),
        ),
        (
            "solve time p50 / p99 / max",
            format!(
                "{:.1} / {:.1} / {:.1} us",
                m.solve_us_p50, m.solve_us_p99, m.solve_us_max
            ),
        ),
        (
            "simulation",
            format!(
                "{:.3} s wall, {:.0}x real time",
                s.wall_time_s, s.realtime_factor
            ),
        ),
    ];
    for (k, v) in rows {
        outln!("  {k:<28} {v}");
    }
    outln!("wrote {}", out.display());
}
