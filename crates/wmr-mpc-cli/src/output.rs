//! The run folder: `config.toml`, `log.csv`, `summary.json` and the figures,
//! written to a temporary sibling folder and renamed into place at the end,
//! so that a failed run leaves no half-written folder.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;
use wmr_mpc::metrics::Metrics;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{log, Simulation};

use crate::UserError;

/// The marker file of a run folder (a folder holding it may be replaced).
const MARKER: &str = "summary.json";

/// `summary.json`.
#[derive(Serialize)]
pub struct RunSummary {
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

/// Refuses an output path that exists and is not a previous run folder, or
/// whose parent cannot be created.
pub fn check_target(out: &Path) -> Result<()> {
    if out.exists() && !(out.is_dir() && (out.join(MARKER).exists() || is_empty_dir(out))) {
        return Err(UserError(format!(
            "output folder {} exists and is not a wmr-mpc run folder (no {MARKER}); \
             choose another --out or remove it",
            out.display()
        ))
        .into());
    }
    let parent = parent_of(out);
    // `create_dir_all` would only say "File exists" here.
    if let Some(file) = parent.ancestors().find(|a| a.exists() && !a.is_dir()) {
        return Err(UserError(format!(
            "cannot create output folder {}: {} is not a folder",
            out.display(),
            file.display()
        ))
        .into());
    }
    fs::create_dir_all(&parent).map_err(|e| {
        UserError(format!(
            "cannot create output folder {}: {e}",
            parent.display()
        ))
    })?;
    // The run is written to a staging folder next to `out`: make sure one
    // can be created (and remove it again) before the run starts.
    drop(Staging::new(out)?);
    Ok(())
}

fn is_empty_dir(p: &Path) -> bool {
    fs::read_dir(p)
        .map(|mut d| d.next().is_none())
        .unwrap_or(false)
}

fn parent_of(out: &Path) -> PathBuf {
    match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A temporary folder next to `out`, removed on drop unless kept.
pub struct Staging {
    path: PathBuf,
    keep: bool,
}

impl Staging {
    /// Creates the staging folder for `out`.
    pub fn new(out: &Path) -> Result<Self> {
        let name = out
            .file_name()
            .map_or("run".into(), |n| n.to_string_lossy().into_owned());
        let path = parent_of(out).join(format!(".{name}.tmp-{}", std::process::id()));
        if path.exists() {
            fs::remove_dir_all(&path).ok();
        }
        fs::create_dir_all(&path).map_err(|e| {
            UserError(format!(
                "cannot create the staging folder {} of output folder {}: {e}",
                path.display(),
                out.display()
            ))
        })?;
        Ok(Staging { path, keep: false })
    }

    /// The staging folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Moves the staging folder to `out`, replacing a previous run folder.
    pub fn commit(mut self, out: &Path) -> Result<()> {
        if out.exists() {
            fs::remove_dir_all(out)
                .with_context(|| format!("removing the previous run folder {}", out.display()))?;
        }
        fs::rename(&self.path, out)
            .with_context(|| format!("moving {} to {}", self.path.display(), out.display()))?;
        self.keep = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.keep {
            fs::remove_dir_all(&self.path).ok();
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

/// Writes the whole run folder `out` atomically.
pub fn write_run_folder(
    out: &Path,
    scenario: &Scenario,
    sim: &Simulation,
    summary: &RunSummary,
    png: bool,
) -> Result<()> {
    let staging = Staging::new(out)?;
    let dir = staging.path();
    fs::write(dir.join("config.toml"), scenario.to_toml()).context("writing config.toml")?;
    write_log(dir, sim)?;
    crate::figures::write_run_figures(dir, scenario, sim, png)?;
    let json = serde_json::to_string_pretty(summary)?;
    fs::write(dir.join(MARKER), json + "\n").context("writing summary.json")?;
    staging.commit(out)
}
