//! `wmr-mpc bench`: solve times and accuracy of the QP backends on the
//! per-axis QPs of `fl-mpc`, recorded from closed-loop runs
//! ([`instances`]) and replayed in order ([`timing`]), and on the coupled
//! QP of its wheel mode ([`coupled`]).
//!
//! Backends: the dual active-set solver warm (as the controller runs it)
//! and cold; OSQP (feature `osqp`) set up once, updated and warm-started
//! per solve, at its default `eps = 1e-3` and tightened to `1e-8`, on the
//! condensed QP (`osqp_backend`) and, for the per-axis QPs, in the
//! sparse state-space form (`osqp_sparse`); Clarabel
//! through its data-update API ([`wmr_mpc::qp::ClarabelSettings::reuse`])
//! at its default tolerance `1e-8` and at `1e-13`. Fairness: every backend
//! gets the same number of replays ([`REPLAYS`], [`QUICK_REPLAYS`]), and the
//! replays interleave the backends instance by instance in a rotating
//! order ([`timing::measure_all`]).
//!
//! For each instance class and `N` in {10, 20, 50} it prints one table row
//! per backend: median and p99 of the per-solve time (each instance timed
//! with `std::time::Instant`, keeping its fastest of the replays, which
//! filters out interference from other processes), the ratio to the dual
//! active-set solver's warm median of the same run, the largest `|u|`
//! difference from the exact solution and the largest KKT residual of the
//! answers. A second table does the same for the coupled QP (N = 20), over
//! all steps and over the steps with active rows, plus the whole QP work
//! of the control step. Quantiles: [`wmr_mpc::metrics::percentile`].

pub mod coupled;
pub mod instances;
#[cfg(feature = "osqp")]
pub mod osqp_backend;
#[cfg(feature = "osqp")]
pub mod osqp_sparse;
pub mod timing;

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::console::{errln, out};
use crate::out_dir::OutFile;
use crate::Finished;
use instances::{record, Class};
use timing::{exact_solutions, machine, Build, Builder, Measured, EXACT_KKT};

/// Horizons of the table.
const HORIZONS: [usize; 3] = [10, 20, 50];

/// Replays per table in the full bench (every backend the same).
const REPLAYS: usize = 4;

/// Replays per table with `--quick`.
const QUICK_REPLAYS: usize = 2;

/// The columns of one table row: a backend, or why it is missing.
struct Backend {
    name: &'static str,
    build: Option<Build>,
}

/// The backends of a table; `warm` is the dual active-set set-up the
/// controller uses (first: the ratios are to it); `sparse`: with OSQP in
/// the sparse state-space form (the per-axis QPs only).
fn backends(warm: Builder, sparse: bool) -> Vec<Backend> {
    let [osqp_default, osqp_tight] = osqp_builders();
    let mut list = vec![
        Backend {
            name: "dual-active-set warm",
            build: Some(Build::Dense(warm)),
        },
        Backend {
            name: "dual-active-set cold",
            build: Some(Build::Dense(timing::dual_active_set_cold)),
        },
        Backend {
            name: "osqp eps 1e-3 (OSQP default)",
            build: osqp_default,
        },
        Backend {
            name: "osqp eps 1e-8",
            build: osqp_tight,
        },
        Backend {
            name: "clarabel updated, tol 1e-8 (Clarabel default)",
            build: Some(Build::Dense(timing::clarabel_updated_default)),
        },
        Backend {
            name: "clarabel updated, tol 1e-13",
            build: Some(Build::Dense(timing::clarabel_updated_tight)),
        },
    ];
    if sparse {
        let [sparse_default, sparse_tight] = osqp_sparse_builders();
        list.insert(
            4,
            Backend {
                name: "osqp-sparse eps 1e-3 (OSQP default)",
                build: sparse_default,
            },
        );
        list.insert(
            5,
            Backend {
                name: "osqp-sparse eps 1e-8",
                build: sparse_tight,
            },
        );
    }
    list
}

/// OSQP on the condensed QP at its default tolerance and tightened.
#[cfg(feature = "osqp")]
fn osqp_builders() -> [Option<Build>; 2] {
    use wmr_mpc::qp::{QpError, QpProblem, QpSolver};
    fn default(p: &QpProblem) -> Result<Box<dyn QpSolver>, QpError> {
        Ok(Box::new(osqp_backend::OsqpQp::with_tolerance(p, 1e-3)?))
    }
    fn tight(p: &QpProblem) -> Result<Box<dyn QpSolver>, QpError> {
        Ok(Box::new(osqp_backend::OsqpQp::with_tolerance(p, 1e-8)?))
    }
    [Some(Build::Dense(default)), Some(Build::Dense(tight))]
}

/// OSQP in the sparse state-space form at its default tolerance and tightened.
#[cfg(feature = "osqp")]
fn osqp_sparse_builders() -> [Option<Build>; 2] {
    use osqp_sparse::OsqpSparse;
    use wmr_mpc::mpc::prediction::Condensed;
    use wmr_mpc::qp::{QpError, QpProblem};
    fn default(p: &QpProblem, c: &Condensed) -> Result<OsqpSparse, QpError> {
        OsqpSparse::new(p, c, 1e-3)
    }
    fn tight(p: &QpProblem, c: &Condensed) -> Result<OsqpSparse, QpError> {
        OsqpSparse::new(p, c, 1e-8)
    }
    [Some(Build::Sparse(default)), Some(Build::Sparse(tight))]
}

#[cfg(not(feature = "osqp"))]
fn osqp_builders() -> [Option<Build>; 2] {
    [None, None]
}

#[cfg(not(feature = "osqp"))]
fn osqp_sparse_builders() -> [Option<Build>; 2] {
    [None, None]
}

/// Times every built backend of `list` on `rec`, interleaved
/// ([`timing::measure_all`]); `None` for the backends not built.
fn measure_list(
    rec: &instances::Recording,
    list: &[Backend],
    exact: &[Vec<f64>],
    replays: usize,
) -> Result<Vec<Option<Measured>>> {
    let built: Vec<Build> = list.iter().filter_map(|b| b.build).collect();
    let mut measured = timing::measure_all(rec, &built, exact, replays)?.into_iter();
    Ok(list
        .iter()
        .map(|b| b.build.and_then(|_| measured.next()))
        .collect())
}

/// Runs the command: records, replays, prints the table and writes it to
/// `out` (markdown) if given.
pub fn bench(quick: bool, out: Option<PathBuf>) -> Result<Finished> {
    // Refuse an unusable --out before the benchmark, not after it.
    let out = out
        .map(|p| OutFile::decide(&p).map(|f| (p, f)))
        .transpose()?;
    let duration = if quick { 3.0 } else { 30.0 };
    let replays = if quick { QUICK_REPLAYS } else { REPLAYS };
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
        "- instances: the QPs of both axes of a {duration} s closed loop ({} steps) per class and N, replayed in order {replays} times through every backend, interleaved (each instance is solved by every backend in turn, the order rotating from instance to instance, so load bursts hit all backends alike); time = fastest of the {replays} replays per instance",
        (duration / 0.05f64).round()
    )?;
    writeln!(
        text,
        "- exact solution: the dual active-set solution of a cold solve accepted when its KKT residual (`qp::kkt_residual`) is < {EXACT_KKT:e}, else Clarabel at tolerance 1e-13; `max |du|` is the largest difference of any input from it\n"
    )?;
    writeln!(text, "- accuracy: `max |du|` against the exact solution, and the largest KKT residual of the backend's answers (`qp::kkt_residual`, relative, the problem's own units)\n")?;
    writeln!(text, "| class | N | active | backend | median us | p99 us | median / DAS warm | max \\|du\\| | max KKT | not solved | reps |")?;
    writeln!(
        text,
        "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|"
    )?;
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
            let list = backends(timing::dual_active_set_warm, true);
            let measured = measure_list(&rec, &list, &exact.u, replays)?;
            let mut warm_median = f64::NAN;
            for (b, m) in list.iter().zip(measured) {
                let lead = format!("| {} | {n} | {active} | {} |", class.label(), b.name);
                let Some(m) = m else {
                    writeln!(text, "{lead} not built, use --features osqp | | | | | | |")?;
                    continue;
                };
                let median = m.quantile_us(0.5);
                if warm_median.is_nan() {
                    warm_median = median;
                }
                writeln!(
                    text,
                    "{lead} {median:.2} | {:.2} | {:.1}x | {:.1e} | {:.1e} | {} | {} |",
                    m.quantile_us(0.99),
                    median / warm_median,
                    m.max_error,
                    m.max_kkt,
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
    coupled_table(quick, replays, &mut text)?;
    out!("{text}");
    if let Some((path, file)) = out {
        file.write(text.as_bytes())?;
        errln!("wrote {}", path.display());
    }
    Ok(Finished::Ok)
}

/// The table of the coupled wheel-mode QP ([`coupled`]).
fn coupled_table(quick: bool, replays: usize, text: &mut String) -> Result<()> {
    let duration = if quick { 3.0 } else { 20.0 };
    let rec = coupled::record(duration).context("recording the wheel-mode QPs")?;
    let exact = exact_solutions(&rec.recording)?;
    let active = &exact.active;
    let count = active.iter().filter(|a| **a).count();
    let p = &rec.recording.problems[0];
    writeln!(
        text,
        "\n# The coupled QP of fl-mpc's wheel mode\n\n- instances: the {} control steps of `{}` ({duration} s, N = {}, {} variables, {} rows), {count} of them with rows active at the exact solution; time = fastest of the {replays} interleaved replays per step (the control-step row: as many replays of its own)",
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
    writeln!(text, "| backend | median us, all steps | median us, active steps | p99 us, active steps | active median / DAS warm | max \\|du\\| | max KKT | not solved | reps |")?;
    writeln!(text, "|---|---:|---:|---:|---:|---:|---:|---:|---:|")?;
    let quantiles = |times: &[f64]| {
        (
            timing::quantile(times, 0.5) * 1e-3,
            coupled::quantile_us_where(times, active, 0.5),
            coupled::quantile_us_where(times, active, 0.99),
        )
    };
    let list = backends(timing::dual_active_set_unshifted, false);
    let measured = measure_list(&rec.recording, &list, &exact.u, replays)?;
    let mut rows = Vec::new();
    let mut warm_median = f64::NAN;
    for (b, m) in list.iter().zip(measured) {
        let Some(m) = m else {
            rows.push(format!(
                "| {} | not built, use --features osqp | | | | | | | |",
                b.name
            ));
            continue;
        };
        let (all, act, p99) = quantiles(&m.times_ns);
        if warm_median.is_nan() {
            warm_median = act;
        }
        rows.push(format!(
            "| {} | {all:.2} | {act:.2} | {p99:.2} | {:.1}x | {:.1e} | {:.1e} | {} | {} |",
            b.name,
            act / warm_median,
            m.max_error,
            m.max_kkt,
            m.not_solved_text(),
            m.repeats
        ));
    }
    let (times, reps) = rec.step_times(replays)?;
    let (all, act, p99) = quantiles(&times);
    writeln!(
        text,
        "| control step (update + solve) | {all:.2} | {act:.2} | {p99:.2} | {:.1}x | | | | {reps} |",
        act / warm_median
    )?;
    for row in rows {
        writeln!(text, "{row}")?;
    }
    errln!("bench: coupled QP done");
    Ok(())
}
