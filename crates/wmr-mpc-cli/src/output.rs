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
use wmr_mpc::sim::Simulation;

/// Columns of `log.csv`, in order.
pub const LOG_COLUMNS: &[&str] = &[
    "t",
    "x_c",
    "y_c",
    "phi",
    "theta_r",
    "theta_l",
    "omega_r",
    "omega_l",
    "tau_r",
    "tau_l",
    "tau_cmd_r",
    "tau_cmd_l",
    "x_p",
    "y_p",
    "x_ref",
    "y_ref",
    "e_x",
    "e_y",
    "error",
    "v_x",
    "v_y",
    "solve_us",
    "qp_status",
    "qp_iterations",
    "active_rows",
    "tau_motor_r",
    "tau_motor_l",
    "omega_cmd_r",
    "omega_cmd_l",
    "v_cmd",
    "w_cmd",
];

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

/// Writes `log.csv` of `sim` into `dir`.
pub fn write_log(dir: &Path, sim: &Simulation) -> Result<()> {
    let path = dir.join("log.csv");
    let mut w =
        csv::Writer::from_path(&path).with_context(|| format!("creating {}", path.display()))?;
    w.write_record(LOG_COLUMNS)?;
    let mut row: Vec<String> = Vec::with_capacity(LOG_COLUMNS.len());
    for r in &sim.records {
        row.clear();
        let e = r.error();
        let q = &r.state.q;
        let nums = [
            r.t,
            q[0],
            q[1],
            q[2],
            q[3],
            q[4],
            r.state.nu[0],
            r.state.nu[1],
            r.tau[0],
            r.tau[1],
            r.tau_cmd[0],
            r.tau_cmd[1],
            r.point[0],
            r.point[1],
            r.reference[0],
            r.reference[1],
            e[0],
            e[1],
            e.norm(),
            r.v[0],
            r.v[1],
        ];
        row.extend(nums.iter().map(|x| format!("{x}")));
        match &r.qp {
            Some(qp) => {
                row.push(format!("{}", qp.solve_us));
                row.push(qp.status.as_str().to_string());
                row.push(qp.iterations.to_string());
                row.push(qp.active_rows.to_string());
            }
            None => row.extend(["0", "none", "0", "0"].map(String::from)),
        }
        let sp = &r.setpoints;
        let tail = [
            r.motor_torque[0],
            r.motor_torque[1],
            sp.wheel_speed[0],
            sp.wheel_speed[1],
            sp.twist[0],
            sp.twist[1],
        ];
        row.extend(tail.iter().map(|x| format!("{x}")));
        w.write_record(&row)?;
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Writes the files of the run folder into `dir` (the staging folder).
pub fn write_run_folder(
    dir: &Path,
    scenario: &Scenario,
    sim: &Simulation,
    summary: &RunSummary,
    png: bool,
) -> Result<()> {
    fs::write(dir.join("config.toml"), scenario.to_toml()).context("writing config.toml")?;
    write_log(dir, sim)?;
    crate::figures::write_run_figures(dir, scenario, sim, png)?;
    let json = serde_json::to_string_pretty(summary)?;
    fs::write(dir.join("summary.json"), json + "\n").context("writing summary.json")
}
