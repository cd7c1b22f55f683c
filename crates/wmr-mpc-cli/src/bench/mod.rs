//! `wmr-mpc bench`: solve times and accuracy of the QP backends on the
//! per-axis QPs of `fl-mpc`, recorded from closed-loop runs
//! ([`instances`]) and replayed in order ([`timing`]), and on the coupled
//! QP of its wheel mode ([`coupled`]).
//!
//! For each instance class and `N` in {10, 20, 50} it prints one table row
//! per backend: median and p99 of the per-solve time (each instance timed
//! with `std::time::Instant`; the sequence is replayed several times and
//! each instance keeps its fastest time, which filters out interference
//! from other processes), the ratio to the dual active-set solver's warm
//! median of the same run, and the largest `|u|` difference from the exact
//! solution. A second table does the same for the coupled QP (N = 20),
//! over all steps and over the steps with active rows, plus the whole QP
//! work of the control step.

pub mod coupled;
pub mod instances;
#[cfg(feature = "osqp")]
pub mod osqp_backend;
pub mod timing;

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::console::{errln, out};
use crate::out_dir::OutFile;
use crate::Finished;
use instances::{record, Class};
use timing::{exact_solutions, machine, measure, Builder, Measured, Repeats, EXACT_KKT};

/// Horizons of the table.
const HORIZONS: [usize; 3] = [10, 20, 50];

/// The columns of one table row: a backend, or why it is missing.
struct Backend {
    name: &'static str,
    build: Option<Builder>,
    repeats: Repeats,
}

/// The backends of a table; `warm` is the dual active-set set-up the
/// controller uses.
fn backends(quick: bool, warm: Builder) -> Vec<Backend> {
    let reps = |min, max, budget_s| {
        if quick {
            Repeats {
                min: 1,
                max: 3,
                budget_s: 0.05,
            }
        } else {
            Repeats { min, max, budget_s }
        }
    };
    vec![
        Backend {
            name: "dual-active-set warm",
            build: Some(warm),
            repeats: reps(20, 200, 0.5),
        },
        Backend {
            name: "dual-active-set cold",
            build: Some(timing::dual_active_set_cold),
            repeats: reps(20, 200, 0.5),
        },
        Backend {
            name: "osqp",
            build: osqp_builder(),
            repeats: reps(2, 100, 1.0),
        },
        Backend {
            name: "clarabel",
            build: Some(timing::clarabel),
            repeats: reps(2, 20, 1.0),
        },
    ]
}

#[cfg(feature = "osqp")]
fn osqp_builder() -> Option<Builder> {
    fn build(
        p: &wmr_mpc::qp::QpProblem,
    ) -> Result<Box<dyn wmr_mpc::qp::QpSolver>, wmr_mpc::qp::QpError> {
        Ok(Box::new(osqp_backend::OsqpQp::new(p)?))
    }
    Some(build)
}

#[cfg(not(feature = "osqp"))]
fn osqp_builder() -> Option<Builder> {
    None
}

/// Runs the command: records, replays, prints the table and writes it to
/// `out` (markdown) if given.
pub fn bench(quick: bool, out: Option<PathBuf>) -> Result<Finished> {
    // Refuse an unusable --out before the benchmark, not after it.
    let out = out
        .map(|p| OutFile::decide(&p).map(|f| (p, f)))
        .transpose()?;
    let duration = if quick { 3.0 } else { 30.0 };
    let mut text = String::new();
    let command = if quick {
        "wmr-mpc bench --quick"
    } else {
        "wmr-mpc bench"
    };
    let build = if cfg!(debug_assertions) {
        "DEBUG build: times are not representative"
    } else {
        "release build"
    };
    let features = if cfg!(feature = "osqp") {
        "with --features osqp"
    } else {
        "without the osqp feature"
    };
    writeln!(text, "# QP backends on the per-axis QPs of fl-mpc\n")?;
    writeln!(text, "- command: `{command}` ({build}, {features})")?;
    writeln!(text, "- machine: {}", machine())?;
    writeln!(
        text,
        "- instances: the QPs of both axes of a {duration} s closed loop ({} steps) per class and N, replayed in order; time = fastest of the replays (count in `reps`) per instance",
        (duration / 0.05f64).round()
    )?;
    writeln!(
        text,
        "- exact solution: the dual active-set solution of a cold solve accepted when its KKT residual (`qp::kkt_residual`) is < {EXACT_KKT:e}, else Clarabel at tolerance 1e-13; `max |du|` is the largest difference of any input from it\n"
    )?;
    writeln!(text, "| class | N | active | backend | median us | p99 us | median / DAS warm | max \\|du\\| | not solved | reps |")?;
    writeln!(text, "|---|---:|---|---|---:|---:|---:|---:|---:|---:|")?;
    let mut notes = String::new();
    for class in Class::ALL {
        for n in HORIZONS {
            let rec = record(&class.scenario(n, duration))
                .with_context(|| format!("recording {} N={n}", class.label()))?;
            let exact = exact_solutions(&rec)?;
            if exact.by_clarabel > 0 {
                writeln!(
                    notes,
                    "- {} N={n}: {} of {} exact solutions from Clarabel (the dual active-set KKT check failed)",
                    class.label(),
                    exact.by_clarabel,
                    rec.instances.len()
                )?;
            }
            let active = format!(
                "out {:.0}%, in {:.0}% ({:.1} of {n})",
                100.0 * exact.output_active,
                100.0 * exact.input_active,
                exact.mean_input_active
            );
            let mut warm_median = f64::NAN;
            for b in backends(quick, timing::dual_active_set_warm) {
                let lead = format!("| {} | {n} | {active} | {} |", class.label(), b.name);
                let Some(build) = b.build else {
                    writeln!(text, "{lead} not built, use --features osqp | | | | | |")?;
                    continue;
                };
                let m: Measured = measure(&rec, build, &exact.u, b.repeats)?;
                let median = m.quantile_us(0.5);
                if warm_median.is_nan() {
                    warm_median = median;
                }
                writeln!(
                    text,
                    "{lead} {median:.2} | {:.2} | {:.1}x | {:.1e} | {} | {} |",
                    m.quantile_us(0.99),
                    median / warm_median,
                    m.max_error,
                    m.not_solved_text(),
                    m.repeats
                )?;
            }
            errln!("bench: class {} N={n} done", class.id());
        }
    }
    writeln!(
        text,
        "\n`active`: share of instances whose exact solution has an output-bound row (`out`) or an input bound (`in`) active, and the mean number of active input bounds."
    )?;
    if !notes.is_empty() {
        writeln!(text, "\n{notes}")?;
    }
    coupled_table(quick, &mut text)?;
    out!("{text}");
    if let Some((path, file)) = out {
        file.write(text.as_bytes())?;
        errln!("wrote {}", path.display());
    }
    Ok(Finished::Ok)
}

/// The table of the coupled wheel-mode QP ([`coupled`]).
fn coupled_table(quick: bool, text: &mut String) -> Result<()> {
    let duration = if quick { 3.0 } else { 20.0 };
    let rec = coupled::record(duration).context("recording the wheel-mode QPs")?;
    let exact = exact_solutions(&rec.recording)?;
    let active = &exact.active;
    let count = active.iter().filter(|a| **a).count();
    let p = &rec.recording.problems[0];
    writeln!(
        text,
        "\n# The coupled QP of fl-mpc's wheel mode\n\n- instances: the {} control steps of `{}` ({duration} s, N = {}, {} variables, {} rows), {count} of them with rows active at the exact solution; time = fastest of the replays per step",
        rec.recording.instances.len(),
        coupled::SCENARIO,
        p.num_variables() / 2,
        p.num_variables(),
        p.num_rows()
    )?;
    writeln!(
        text,
        "- `control step`: `CoupledQp::update` (prediction along the horizon, bounds) plus `CoupledQp::solve` (dual active set), as fl-mpc runs it; the other rows time the solve of the recorded QPs alone\n"
    )?;
    writeln!(text, "| backend | median us, all steps | median us, active steps | p99 us, active steps | active median / DAS warm | max \\|du\\| | not solved | reps |")?;
    writeln!(text, "|---|---:|---:|---:|---:|---:|---:|---:|")?;
    let quantiles = |times: &[f64]| {
        (
            timing::quantile(times, 0.5) * 1e-3,
            coupled::quantile_us_where(times, active, 0.5),
            coupled::quantile_us_where(times, active, 0.99),
        )
    };
    let mut rows = Vec::new();
    let mut warm_median = f64::NAN;
    for b in backends(quick, timing::dual_active_set_unshifted) {
        let Some(build) = b.build else {
            rows.push(format!(
                "| {} | not built, use --features osqp | | | | | | |",
                b.name
            ));
            continue;
        };
        let m = measure(&rec.recording, build, &exact.u, b.repeats)?;
        let (all, act, p99) = quantiles(&m.times_ns);
        if warm_median.is_nan() {
            warm_median = act;
        }
        rows.push(format!(
            "| {} | {all:.2} | {act:.2} | {p99:.2} | {:.1}x | {:.1e} | {} | {} |",
            b.name,
            act / warm_median,
            m.max_error,
            m.not_solved_text(),
            m.repeats
        ));
    }
    let step_reps = backends(quick, timing::dual_active_set_unshifted)[0].repeats;
    let (times, reps) = rec.step_times(step_reps)?;
    let (all, act, p99) = quantiles(&times);
    writeln!(
        text,
        "| control step (update + solve) | {all:.2} | {act:.2} | {p99:.2} | {:.1}x | | | {reps} |",
        act / warm_median
    )?;
    for row in rows {
        writeln!(text, "{row}")?;
    }
    errln!("bench: coupled QP done");
    Ok(())
}
