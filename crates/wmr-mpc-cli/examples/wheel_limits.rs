//! The comparison of docs/wheel-limits.md: `constraint_mode = "box"` against
//! `"wheel"` on the shipped scenarios `fast-circle-wheel` and
//! `rounded-square-wheel`.
//!
//! ```text
//! cargo run --release -p wmr-mpc-cli --example wheel_limits [-- OUT_DIR]
//! ```
//!
//! For each scenario file it runs three controllers with the file's weights
//! on the file's plant: `wheel` (the file as it is), `box` (the same with
//! `constraint_mode = "box"` and no limits: the plant clips what exceeds its
//! motors) and `box, detuned` (the largest `a_max`, on a grid of 0.25 m/s^2
//! below the file's, at which the plant clips nothing). It prints the
//! markdown table and writes `wheel-limits-<scenario>-paths.svg` (output
//! point paths) and `wheel-limits-<scenario>-error-torque.svg` (tracking
//! error and commanded torque) into `OUT_DIR` (default `docs/`).

// The CLI's figure module, shared by path (the CLI is a binary crate);
// this example uses part of it.
#[allow(dead_code)]
#[path = "../src/plot/mod.rs"]
mod plot;

use std::path::PathBuf;

use anyhow::{Context, Result};
use plot::{write_figure, write_panels, Figure, Series};
use wmr_mpc::metrics::Metrics;
use wmr_mpc::mpc::{ConstraintMode, Limits};
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::Simulation;

const SCENARIOS: [&str; 2] = ["fast-circle-wheel", "rounded-square-wheel"];

/// One controller's run.
struct Run {
    label: String,
    a_max: Option<f64>,
    sim: Simulation,
    metrics: Metrics,
}

fn simulate(scenario: &Scenario) -> Result<(Simulation, Metrics)> {
    let sim = scenario.simulate()?;
    let metrics = Metrics::of(&sim);
    Ok((sim, metrics))
}

fn boxed(scenario: &Scenario, a_max: f64) -> Scenario {
    let mut s = scenario.clone();
    s.controller.mpc.constraint_mode = ConstraintMode::Box;
    s.controller.mpc.limits = Limits::default();
    s.controller.mpc.a_max = a_max;
    s
}

fn runs(scenario: &Scenario) -> Result<Vec<Run>> {
    let (sim, metrics) = simulate(scenario)?;
    let mut out = vec![Run {
        label: "wheel".into(),
        a_max: None,
        sim,
        metrics,
    }];
    let a_max = scenario.controller.mpc.a_max;
    let (sim, metrics) = simulate(&boxed(scenario, a_max))?;
    let clipped = metrics.saturated_steps > 0;
    out.insert(
        0,
        Run {
            label: "box".into(),
            a_max: Some(a_max),
            sim,
            metrics,
        },
    );
    // The largest a_max on the grid at which the plant clips nothing.
    let mut a = a_max;
    while clipped && a > 0.25 {
        a -= 0.25;
        let (sim, metrics) = simulate(&boxed(scenario, a))?;
        if metrics.saturated_steps == 0 {
            out.insert(
                1,
                Run {
                    label: "box, detuned".into(),
                    a_max: Some(a),
                    sim,
                    metrics,
                },
            );
            break;
        }
    }
    Ok(out)
}

fn table(rows: &[(String, Vec<Run>)]) -> String {
    let mut s = String::from(
        "| scenario | mode | a_max (m/s^2) | RMSE (m) | max error, last 5 s (m) | \
         steps over the limit | peak commanded torque (N m) | QP p50 / p99 (us) |\n\
         |---|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for (name, runs) in rows {
        for r in runs {
            let m = &r.metrics;
            let peak = r
                .sim
                .records
                .iter()
                .map(|s| s.tau_cmd.amax())
                .fold(0.0, f64::max);
            s.push_str(&format!(
                "| {name} | {} | {} | {:.4} | {:.2e} | {} | {:.2} | {:.1} / {:.1} |\n",
                r.label,
                r.a_max.map_or("-".into(), |a| format!("{a}")),
                m.rmse,
                m.max_error_last_5s,
                m.saturated_steps,
                peak,
                m.solve_us_p50.unwrap_or(f64::NAN),
                m.solve_us_p99.unwrap_or(f64::NAN),
            ));
        }
    }
    s
}

fn figures(dir: &std::path::Path, name: &str, limit: f64, runs: &[Run]) -> Result<()> {
    let col = |r: &Run, f: &dyn Fn(&wmr_mpc::sim::StepRecord) -> f64| -> Vec<f64> {
        r.sim.records.iter().map(f).collect()
    };
    let reference = (
        col(&runs[0], &|s| s.reference[0]),
        col(&runs[0], &|s| s.reference[1]),
    );
    let paths: Vec<(Vec<f64>, Vec<f64>)> = runs
        .iter()
        .map(|r| (col(r, &|s| s.point[0]), col(r, &|s| s.point[1])))
        .collect();
    let mut series = vec![Series::dashed("reference", &reference.0, &reference.1)];
    for (r, (x, y)) in runs.iter().zip(&paths) {
        series.push(Series::solid(&r.label, x, y));
    }
    let title = format!("{name}: output point paths");
    write_figure(
        &Figure {
            title: &title,
            x_label: "x (m)",
            y_label: "y (m)",
            series,
            equal_aspect: true,
        },
        dir,
        &format!("wheel-limits-{name}-paths"),
        false,
    )?;
    let t: Vec<Vec<f64>> = runs.iter().map(|r| col(r, &|s| s.t)).collect();
    let error: Vec<Vec<f64>> = runs.iter().map(|r| col(r, &|s| s.error().norm())).collect();
    let torque: Vec<Vec<f64>> = runs.iter().map(|r| col(r, &|s| s.tau_cmd.amax())).collect();
    let ends = [0.0, t[0].last().copied().unwrap_or(0.0)];
    let limit_line = [limit, limit];
    // An unlabelled empty series takes the reference's colour, so that each
    // mode has the same colour in both figures.
    let mut error_series = vec![Series::dashed("", &[], &[])];
    let mut torque_series = vec![Series::dashed("", &[], &[])];
    for (i, r) in runs.iter().enumerate() {
        error_series.push(Series::solid(&r.label, &t[i], &error[i]));
        torque_series.push(Series::solid(&r.label, &t[i], &torque[i]));
    }
    torque_series.push(Series::dashed("motor limit", &ends, &limit_line));
    let title = format!("{name}: tracking error and commanded torque");
    write_panels(
        &title,
        &[
            Figure {
                title: "",
                x_label: "t (s)",
                y_label: "|e| (m)",
                series: error_series,
                equal_aspect: false,
            },
            Figure {
                title: "",
                x_label: "t (s)",
                y_label: "max |tau_cmd,i| (N m)",
                series: torque_series,
                equal_aspect: false,
            },
        ],
        dir,
        &format!("wheel-limits-{name}-error-torque"),
        false,
    )
}

fn main() -> Result<()> {
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("docs"));
    let mut rows = Vec::new();
    for name in SCENARIOS {
        let path = root.join("scenarios").join(format!("{name}.toml"));
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let scenario = Scenario::from_toml(&text)?;
        let runs = runs(&scenario)?;
        let limit = scenario.plant.torque_limit.unwrap_or(f64::INFINITY);
        figures(&out, name, limit, &runs)?;
        rows.push((name.to_string(), runs));
    }
    print!("{}", table(&rows));
    println!("figures written to {}", out.display());
    Ok(())
}
