//! The run folder: `config.toml`, `log.csv`, `summary.json` and the
//! figures, written into the staging folder of [`crate::out_dir`], which
//! puts it in place at the end, so that a failed command leaves no
//! half-written folder.

use std::fs;
use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;
use wmr_mpc::metrics::Metrics;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{log, Simulation};

/// How a run ended, as `summary.json` states it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Ran to the end with finite results ([`Metrics::completed`]).
    Completed,
    /// Did not: `failure` says why.
    Failed,
}

/// `summary.json`.
#[derive(Serialize)]
pub struct RunSummary {
    /// Whether the run completed.
    pub status: Status,
    /// Why it failed (absent when it completed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// What the controller sends: `torque`, `wheel-speed` or `twist`.
    pub output: &'static str,
    /// The simulated drive: `torque` or `velocity`.
    pub drive: &'static str,
    /// Version of the tool.
    pub version: &'static str,
    /// Wall-clock time of the closed loop (s), file output excluded.
    pub wall_time_s: f64,
    /// Simulated time over wall-clock time.
    pub realtime_factor: f64,
    /// The metrics.
    pub metrics: Metrics,
}

impl RunSummary {
    /// Collects the summary.
    pub fn new(scenario: &Scenario, controller: &str, metrics: &Metrics, wall: f64) -> Self {
        let simulated = metrics.steps as f64 * scenario.controller.mpc.dt;
        RunSummary {
            status: if metrics.completed {
                Status::Completed
            } else {
                Status::Failed
            },
            failure: metrics.failure.clone(),
            scenario: scenario.name.clone(),
            controller: controller.to_string(),
            output: scenario.controller.output.as_str(),
            drive: scenario.drive_kind().as_str(),
            version: env!("CARGO_PKG_VERSION"),
            wall_time_s: wall,
            realtime_factor: if wall > 0.0 {
                simulated / wall
            } else {
                f64::INFINITY
            },
            metrics: metrics.clone(),
        }
    }
}

/// Writes `log.csv` of `sim` into `dir`: the columns and values of
/// [`wmr_mpc::sim::log`].
pub fn write_log(dir: &Path, sim: &Simulation) -> Result<()> {
    let path = dir.join("log.csv");
    let mut w =
        csv::Writer::from_path(&path).with_context(|| format!("creating {}", path.display()))?;
    w.write_record(log::COLUMNS)?;
    let mut row: Vec<String> = Vec::with_capacity(log::COLUMNS.len());
    for r in &sim.records {
        row.clear();
        row.extend(log::row(r).iter().map(|c| c.to_string()));
        w.write_record(&row)?;
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Writes the files of the run folder into `dir` (the staging folder,
/// which may hold `run.mcap` already).
pub fn write_run_folder(
    dir: &Path,
    scenario: &Scenario,
    sim: &Simulation,
    summary: &RunSummary,
    capture: &crate::figures::Capture,
    png: bool,
) -> Result<()> {
    fs::write(dir.join("config.toml"), scenario.to_toml()).context("writing config.toml")?;
    write_log(dir, sim)?;
    crate::figures::write_run_figures(dir, scenario, sim, capture, png)?;
    let json = serde_json::to_string_pretty(summary)?;
    fs::write(dir.join("summary.json"), json + "\n").context("writing summary.json")
}
