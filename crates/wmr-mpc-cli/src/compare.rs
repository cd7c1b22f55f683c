//! `wmr-mpc compare`: every controller on every scenario of the suite, the
//! same plant, the same metrics.
//!
//! The grid runs in parallel (rayon, `--jobs` threads) with a progress bar;
//! each cell is independent and deterministic, so the numbers do not depend
//! on the thread count (only the compute times do). A controller that fails
//! (construction error, NaN, divergence, even a panic) is reported as failed
//! with its reason; the grid goes on, its results are written, and each
//! failed cell is named on standard error with its reason; the command then
//! ends with exit code 1 (every cell is a run the user asked for).

use std::fmt::Write as _;
use std::fs;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use wmr_mpc::metrics::Metrics;
use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::sim::Simulation;

use crate::console::{errln, out, outln};
use crate::plot::{write_figure, Figure, LineKind, Series};
use crate::run::load_scenario;
use crate::UserError;

/// One cell of the grid.
#[derive(Serialize)]
pub struct Cell {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// `None` when the controller could not run at all.
    pub metrics: Option<Metrics>,
    /// Why the cell failed, if it did.
    pub failure: Option<String>,
    #[serde(skip)]
    paths: Option<Paths>,
}

impl Cell {
    /// Whether the run did not complete (the controller could not be
    /// built, or the run failed); a completed run with a note did not fail.
    pub fn failed(&self) -> bool {
        !self.metrics.as_ref().is_some_and(|m| m.completed)
    }
}

/// Decimated traces for the overlay figures.
struct Paths {
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    e: Vec<f64>,
    xr: Vec<f64>,
    yr: Vec<f64>,
}

impl Paths {
    fn of(sim: &Simulation) -> Self {
        let stride = (sim.records.len() / 2000).max(1);
        let r: Vec<_> = sim.records.iter().step_by(stride).collect();
        Paths {
            t: r.iter().map(|s| s.t).collect(),
            x: r.iter().map(|s| s.point[0]).collect(),
            y: r.iter().map(|s| s.point[1]).collect(),
            e: r.iter().map(|s| s.error().norm()).collect(),
            xr: r.iter().map(|s| s.reference[0]).collect(),
            yr: r.iter().map(|s| s.reference[1]).collect(),
        }
    }
}

/// Runs one cell, catching every failure; streams it into the MCAP file
/// `mcap` if given.
pub fn run_cell(scenario: &Scenario, kind: ControllerKind, mcap: Option<&Path>) -> Cell {
    let mut cell = Cell {
        scenario: scenario.name.clone(),
        controller: kind.as_str().to_string(),
        metrics: None,
        failure: None,
        paths: None,
    };
    match simulate_guarded(scenario, kind, mcap) {
        Ok(Ok(sim)) => {
            let m = Metrics::of(&sim);
            cell.failure = m.failure.clone();
            if cell.failure.is_none() {
                let bad: Vec<String> = m
                    .qp_status
                    .iter()
                    .filter(|(k, _)| k.as_str() != "solved")
                    .map(|(k, v)| format!("{k}: {v} steps"))
                    .collect();
                if !bad.is_empty() {
                    // Not a failure of the run, but worth a note in the table.
                    cell.failure = Some(format!("completed, QP {}", bad.join(", ")));
                }
            }
            cell.paths = Some(Paths::of(&sim));
            cell.metrics = Some(m);
        }
        Ok(Err(e)) | Err(e) => cell.failure = Some(e),
    }
    cell
}

/// Runs `scenario` in closed loop with controller `kind`, catching a panic
/// so that one bad cell or sample cannot end a whole compare or sweep.
/// `Err` is the panic (`panicked: <message>`), `Ok(Err)` a scenario the
/// library refused or an MCAP file that could not be written (its message).
pub fn simulate_guarded(
    scenario: &Scenario,
    kind: ControllerKind,
    mcap: Option<&Path>,
) -> std::result::Result<std::result::Result<Simulation, String>, String> {
    catch_unwind(AssertUnwindSafe(|| {
        let mut tracker = scenario.tracker_for(kind).map_err(|e| e.to_string())?;
        let closed_loop = scenario.closed_loop().map_err(|e| e.to_string())?;
        crate::mcap::simulate(&closed_loop, &mut tracker, scenario, mcap, |_| {})
            .map(|(sim, _)| sim)
            .map_err(|e| format!("{e:#}"))
    }))
    .map_err(|panic| wmr_mpc::sweep::panic_message(panic.as_ref()))
}

/// Parses the controller `name` given to the command-line option `flag`;
/// the error names the option and the value.
pub fn parse_controller(flag: &str, name: &str) -> Result<ControllerKind> {
    name.parse::<ControllerKind>().map_err(|e| {
        let reason = match e {
            wmr_mpc::Error::InvalidValue { reason, .. } => reason,
            other => other.to_string(),
        };
        UserError(format!("{flag} = {name}: {reason}")).into()
    })
}

/// Parses the controller list (`all` or comma-separated names).
pub fn parse_controllers(list: &[String]) -> Result<Vec<ControllerKind>> {
    if list.is_empty() || list.iter().any(|c| c == "all") {
        return Ok(ControllerKind::ALL.to_vec());
    }
    list.iter()
        .map(|c| parse_controller("--controllers", c))
        .collect()
}

/// Runs the command.
pub fn compare(
    scenarios: &[String],
    controllers: &[String],
    out: Option<PathBuf>,
    jobs: Option<usize>,
    png: bool,
    mcap: bool,
    animate: bool,
) -> Result<crate::Finished> {
    let names: Vec<String> = if scenarios.is_empty() {
        wmr_mpc::scenario::SUITE
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        scenarios.to_vec()
    };
    let scenarios: Vec<Scenario> = names
        .iter()
        .map(|n| load_scenario(Some(n)))
        .collect::<Result<_>>()?;
    // Each scenario's figures and MCAP files are named after its `name`,
    // and each cell's after its controller: a name given twice would
    // overwrite the first one's files (and two threads would write the
    // same MCAP file).
    for (i, s) in scenarios.iter().enumerate() {
        if let Some(j) = scenarios[..i].iter().position(|t| t.name == s.name) {
            return Err(UserError(format!(
                "--scenarios: {} and {} are both named {:?} (the files of a scenario are named \
                 after it): give each a distinct `name`",
                names[j], names[i], s.name
            ))
            .into());
        }
    }
    let kinds = parse_controllers(controllers)?;
    for (i, k) in kinds.iter().enumerate() {
        if kinds[..i].contains(k) {
            return Err(UserError(format!("--controllers: {k} is given twice")).into());
        }
    }
    let grid: Vec<(usize, ControllerKind)> = (0..scenarios.len())
        .flat_map(|s| kinds.iter().map(move |&k| (s, k)))
        .collect();
    let pool = crate::pool::build(crate::pool::threads(jobs, grid.len())?)?;
    let out = out.unwrap_or_else(|| PathBuf::from("runs/compare"));
    let staging = crate::out_dir::prepare(&out, "compare")?;
    let dir = staging.path();
    let bar = ProgressBar::new(grid.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let cells: Vec<Cell> = pool.install(|| {
        grid.par_iter()
            .map(|&(s, k)| {
                let file = dir.join(format!("{}-{k}.mcap", scenarios[s].name));
                let c = run_cell(&scenarios[s], k, mcap.then_some(file.as_path()));
                bar.inc(1);
                c
            })
            .collect()
    });
    bar.finish_and_clear();
    let table = markdown_table(&cells);
    out!("{table}");
    fs::write(dir.join("results.md"), &table).context("writing results.md")?;
    write_csv(&dir.join("results.csv"), &cells)?;
    fs::write(
        dir.join("results.json"),
        serde_json::to_string_pretty(&cells)? + "\n",
    )
    .context("writing results.json")?;
    for s in &scenarios {
        write_overlays(dir, &s.name, &cells, png)?;
        if animate {
            crate::animation::write_compare(dir, s, &cells)?;
        }
    }
    staging.commit()?;
    outln!("wrote {}", out.display());
    let failed: Vec<&Cell> = cells.iter().filter(|c| c.failed()).collect();
    for c in &failed {
        errln!(
            "failed: {} on {}: {}",
            c.controller,
            c.scenario,
            c.failure.as_deref().unwrap_or("")
        );
    }
    if failed.is_empty() {
        return Ok(crate::Finished::Ok);
    }
    errln!(
        "{} of {} runs failed (see {})",
        failed.len(),
        cells.len(),
        out.join("results.md").display()
    );
    Ok(crate::Finished::RunFailed)
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

/// The metric columns of the table: name, unit, value of a cell.
type Column = (&'static str, fn(&Metrics) -> String);

fn columns() -> Vec<Column> {
    vec![
        ("RMSE (m)", |m| format!("{:.4}", m.rmse)),
        ("IAE (m s)", |m| format!("{:.3}", m.iae)),
        ("ISE (m^2 s)", |m| format!("{:.3}", m.ise)),
        ("ITAE (m s^2)", |m| format!("{:.2}", m.itae)),
        ("max err after settling (m)", |m| {
            fmt_opt(m.max_error_after_settling, 4)
        }),
        ("convergence (s)", |m| fmt_opt(m.settling_time, 2)),
        ("RMS err last 5 s (m)", |m| {
            format!("{:.1e}", m.rmse_last_5s)
        }),
        ("int tau^2 (N^2 m^2 s)", |m| {
            format!("{:.1}", m.torque_squared_integral)
        }),
        ("peak tau (N m)", |m| format!("{:.2}", m.peak_torque)),
        ("saturated steps", |m| m.saturated_steps.to_string()),
        ("compute p50 (us)", |m| fmt_opt(m.compute_us_p50, 1)),
        ("compute p99 (us)", |m| fmt_opt(m.compute_us_p99, 1)),
    ]
}

/// The results as one markdown table.
pub fn markdown_table(cells: &[Cell]) -> String {
    let cols = columns();
    let mut s = String::new();
    let _ = write!(s, "| scenario | controller |");
    for (name, _) in &cols {
        let _ = write!(s, " {name} |");
    }
    let _ = write!(s, " note |\n|---|---|");
    for _ in &cols {
        s.push_str("---:|");
    }
    s.push_str("---|\n");
    for c in cells {
        let _ = write!(s, "| {} | {} |", c.scenario, c.controller);
        match (&c.metrics, c.metrics.as_ref().is_some_and(|m| m.completed)) {
            (Some(m), true) => {
                for (_, f) in &cols {
                    let _ = write!(s, " {} |", f(m));
                }
            }
            _ => {
                for _ in &cols {
                    s.push_str(" - |");
                }
            }
        }
        let note = match (&c.failure, c.metrics.as_ref().is_some_and(|m| m.completed)) {
            (Some(f), true) => f.clone(),
            (Some(f), false) => format!("FAILED: {f}"),
            (None, _) => String::new(),
        };
        let _ = writeln!(s, " {} |", note.replace('|', "/"));
    }
    s
}

fn write_csv(path: &Path, cells: &[Cell]) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    let cols = columns();
    let mut header = vec![
        "scenario".to_string(),
        "controller".into(),
        "completed".into(),
    ];
    header.extend(cols.iter().map(|(n, _)| n.to_string()));
    header.push("failure".into());
    w.write_record(&header)?;
    for c in cells {
        let mut row = vec![c.scenario.clone(), c.controller.clone()];
        match &c.metrics {
            Some(m) => {
                row.push(m.completed.to_string());
                row.extend(cols.iter().map(|(_, f)| f(m)));
            }
            None => {
                row.push("false".into());
                row.extend(cols.iter().map(|_| String::new()));
            }
        }
        row.push(c.failure.clone().unwrap_or_default());
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

fn write_overlays(dir: &Path, scenario: &str, cells: &[Cell], png: bool) -> Result<()> {
    let mine: Vec<&Cell> = cells.iter().filter(|c| c.scenario == scenario).collect();
    let Some(reference) = mine.iter().find_map(|c| c.paths.as_ref()) else {
        return Ok(());
    };
    let mut path_series = vec![Series {
        label: "reference",
        x: &reference.xr,
        y: &reference.yr,
        style: LineKind::Dashed,
    }];
    let mut error_series = Vec::new();
    for c in &mine {
        if let Some(p) = &c.paths {
            path_series.push(Series {
                label: &c.controller,
                x: &p.x,
                y: &p.y,
                style: LineKind::Solid,
            });
            error_series.push(Series {
                label: &c.controller,
                x: &p.t,
                y: &p.e,
                style: LineKind::Solid,
            });
        }
    }
    let title = format!("{scenario}: output point paths");
    write_figure(
        &Figure {
            title: &title,
            x_label: "x (m)",
            y_label: "y (m)",
            series: path_series,
            equal_aspect: true,
        },
        dir,
        &format!("{scenario}-paths"),
        png,
    )?;
    let title = format!("{scenario}: tracking error");
    write_figure(
        &Figure {
            title: &title,
            x_label: "t (s)",
            y_label: "|e| (m)",
            series: error_series,
            equal_aspect: false,
        },
        dir,
        &format!("{scenario}-error"),
        png,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short(name: &str) -> Scenario {
        let mut s = Scenario::preset(name).unwrap();
        s.duration = 2.0;
        s
    }

    /// Everything but the wall-clock timings.
    fn numbers(m: &Metrics) -> Metrics {
        Metrics {
            solve_us_p50: None,
            solve_us_p99: None,
            solve_us_max: None,
            compute_us_p50: None,
            compute_us_p99: None,
            ..m.clone()
        }
    }

    #[test]
    fn cells_are_deterministic() {
        for kind in ControllerKind::ALL {
            let a = run_cell(&short("figure-eight"), *kind, None);
            assert!(a.metrics.is_some(), "{kind}: {:?}", a.failure);
            let b = run_cell(&short("figure-eight"), *kind, None);
            assert_eq!(
                numbers(a.metrics.as_ref().unwrap()),
                numbers(b.metrics.as_ref().unwrap()),
                "{kind}"
            );
        }
    }

    #[test]
    fn a_failing_cell_is_reported_not_fatal() {
        let mut s = short("paper-circle");
        s.robot.r = -1.0; // invalid: the controller cannot be built
        let c = run_cell(&s, ControllerKind::FlMpc, None);
        assert!(c.metrics.is_none());
        let why = c.failure.clone().unwrap();
        assert!(why.contains("robot.r"), "{why}");
        let table = markdown_table(&[c]);
        assert!(table.contains("FAILED: robot.r"), "{table}");
    }
}
