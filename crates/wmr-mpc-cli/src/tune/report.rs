//! What a tune writes: `best.toml`, `trials.csv` in trial order, the
//! printed table, the failure report and the figure of the criterion over
//! the two most influential parameters (largest
//! [`wmr_mpc::tuning::search::influence`]).

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use anyhow::{Context, Result};
use wmr_mpc::tuning::Scale;

use super::job::Job;
use super::trials::{header, Trial};
use crate::plot::{write_figure, Figure, LineKind, Series};

/// A finished search.
pub struct Summary<'a> {
    /// The job.
    pub job: &'a Job,
    /// Every trial, in trial order.
    pub trials: &'a [Trial],
    /// Index of the chosen trial.
    pub chosen: usize,
    /// Influence of each parameter.
    pub influence: &'a [f64],
    /// Wall time (s).
    pub wall: f64,
    /// Worker threads.
    pub threads: usize,
}

/// The command that repeats the job.
pub fn command(job: &Job) -> String {
    let mut c = format!(
        "wmr-mpc tune --controller {} --scenarios {} --budget {}",
        job.kind,
        job.scenarios
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(","),
        job.budget
    );
    for p in &job.params {
        let _ = write!(c, " --param {p}");
    }
    if job.criterion.clip_penalty != wmr_mpc::tuning::criterion::Criterion::default().clip_penalty {
        let _ = write!(c, " --clip-penalty {}", job.criterion.clip_penalty);
    }
    c
}

/// Writes `best.toml`, `trials.csv` and the figure into `dir`.
pub fn write_folder(dir: &Path, s: &Summary, png: bool) -> Result<()> {
    let job = s.job;
    let best = &s.trials[s.chosen];
    let snippet = job
        .space
        .snippet(&job.scenarios[0].controller, &best.values)?;
    let text = format!(
        "# {}\n# trial {} of {}: criterion {} (start: {}); cheapest within {} % of the best.\n{snippet}",
        command(job),
        best.index,
        s.trials.len(),
        best.criterion,
        s.trials[0].criterion,
        100.0 * wmr_mpc::tuning::TIE
    );
    fs::write(dir.join("best.toml"), text).context("writing best.toml")?;
    crate::journal::rewrite(
        dir,
        "trials.csv",
        &header(job),
        s.trials.iter().map(Trial::record),
    )?;
    figure(dir, s, png)
}

/// The two most influential parameters (most influential first).
fn top_two(influence: &[f64]) -> (usize, Option<usize>) {
    let mut order: Vec<usize> = (0..influence.len()).collect();
    order.sort_by(|&a, &b| influence[b].total_cmp(&influence[a]).then(a.cmp(&b)));
    (order[0], order.get(1).copied())
}

fn figure(dir: &Path, s: &Summary, png: bool) -> Result<()> {
    let space = &s.job.space;
    let (a, b) = top_two(s.influence);
    let axis = |i: usize| {
        let p = &space.params[i];
        let log = p.scale == Scale::Log;
        let label = if log {
            format!("log10 {}", p.name)
        } else {
            p.name.clone()
        };
        let x: Vec<f64> = s
            .trials
            .iter()
            .map(|t| {
                let v = t.values[i];
                if log {
                    v.log10()
                } else {
                    v
                }
            })
            .collect();
        (label, x)
    };
    let (x_label, xs) = axis(a);
    // One parameter: the criterion against it.
    let (y_label, ys) = match b {
        Some(b) => axis(b),
        None => (
            "log10 criterion".to_string(),
            s.trials.iter().map(|t| t.criterion.log10()).collect(),
        ),
    };
    let mut sorted: Vec<f64> = s.trials.iter().map(|t| t.criterion).collect();
    sorted.sort_by(f64::total_cmp);
    let q = |p: f64| sorted[((sorted.len() - 1) as f64 * p).round() as usize];
    let (q1, q2) = (q(1.0 / 3.0), q(2.0 / 3.0));
    // Trials in three groups by criterion (thirds), and the chosen one.
    let group = |t: &Trial| match t.criterion {
        c if c <= q1 => 0,
        c if c <= q2 => 1,
        _ => 2,
    };
    let labels = [
        format!("criterion <= {q1:.3}"),
        format!("{q1:.3} to {q2:.3}"),
        format!("> {q2:.3}"),
    ];
    let mut data: Vec<(String, Vec<f64>, Vec<f64>)> = labels
        .iter()
        .enumerate()
        .map(|(g, label)| {
            let mine: Vec<usize> = (0..s.trials.len())
                .filter(|&k| group(&s.trials[k]) == g)
                .collect();
            (
                label.clone(),
                mine.iter().map(|&k| xs[k]).collect(),
                mine.iter().map(|&k| ys[k]).collect(),
            )
        })
        .collect();
    data.push((
        format!("chosen (trial {})", s.trials[s.chosen].index),
        vec![xs[s.chosen]],
        vec![ys[s.chosen]],
    ));
    let series = data
        .iter()
        .map(|(label, x, y)| Series::with_style(label, x, y, LineKind::Points))
        .collect();
    let title = format!(
        "tune {}: {} trials over the two most influential parameters",
        s.job.kind,
        s.trials.len()
    );
    write_figure(
        &Figure {
            title: &title,
            x_label: &x_label,
            y_label: &y_label,
            series,
            equal_aspect: false,
        },
        dir,
        "criterion",
        png,
    )
}

/// The printed table: the job, the ten best trials, the chosen and the
/// start trial per scenario, and which trials failed and why.
pub fn table(s: &Summary) -> String {
    let job = s.job;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{}\n{} trials, {} threads, {:.1} s\n",
        command(job),
        s.trials.len(),
        s.threads,
        s.wall
    );
    let names = job.space.names();
    let _ = write!(o, "| trial | stage | criterion |");
    for n in &names {
        let _ = write!(o, " {n} |");
    }
    let _ = write!(o, "\n|---:|---|---:|");
    for _ in &names {
        o.push_str("---:|");
    }
    o.push('\n');
    let mut order: Vec<&Trial> = s.trials.iter().collect();
    order.sort_by(|a, b| {
        a.criterion
            .total_cmp(&b.criterion)
            .then(a.index.cmp(&b.index))
    });
    let chosen = &s.trials[s.chosen];
    let start = &s.trials[0];
    let mut shown: Vec<&Trial> = order.into_iter().take(10).collect();
    for t in [chosen, start] {
        if !shown.iter().any(|u| u.index == t.index) {
            shown.push(t);
        }
    }
    for t in shown {
        let mark = match t.index {
            i if i == chosen.index => " (chosen)",
            0 => " (start)",
            _ => "",
        };
        let _ = write!(
            o,
            "| {}{mark} | {} | {:.4} |",
            t.index,
            t.stage.as_str(),
            t.criterion
        );
        for v in &t.values {
            let _ = write!(o, " {v:.4} |");
        }
        o.push('\n');
    }
    let _ = writeln!(
        o,
        "\ninfluence: {}",
        names
            .iter()
            .zip(s.influence)
            .map(|(n, i)| format!("{n} {i:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        o,
        "\n| scenario | chosen IAE | clipped | start IAE | clipped |\n|---|---:|---:|---:|---:|"
    );
    for (k, sc) in job.scenarios.iter().enumerate() {
        let f = |t: &Trial| {
            let r = &t.runs[k];
            match &r.failure {
                Some(_) => "failed | -".to_string(),
                None => format!("{:.4} | {}", r.iae, r.clipped),
            }
        };
        let _ = writeln!(o, "| {} | {} | {} |", sc.name, f(chosen), f(start));
    }
    o.push_str(&failures(s));
    o
}

/// Per scenario: how many trials failed on it and the first reason.
fn failures(s: &Summary) -> String {
    let mut o = String::new();
    for (k, sc) in s.job.scenarios.iter().enumerate() {
        let failed: Vec<&Trial> = s
            .trials
            .iter()
            .filter(|t| t.runs[k].failure.is_some())
            .collect();
        if let Some(first) = failed.first() {
            let _ = writeln!(
                o,
                "{}: {} of {} trials failed (first: trial {}, {})",
                sc.name,
                failed.len(),
                s.trials.len(),
                first.index,
                first.runs[k].failure.as_deref().unwrap_or("")
            );
        }
    }
    o
}

/// The error when no trial is usable (each failed on some scenario):
/// the scenarios that failed in every trial, or else where the chosen
/// trial failed. `None` when a trial completed every scenario.
pub fn nothing_usable(s: &Summary) -> Option<String> {
    if s.trials
        .iter()
        .any(|t| t.runs.iter().all(|r| r.failure.is_none()))
    {
        return None;
    }
    let first_failure = |t: &Trial| {
        s.job
            .scenarios
            .iter()
            .zip(&t.runs)
            .find_map(|(sc, r)| r.failure.as_ref().map(|f| format!("{} ({f})", sc.name)))
            .unwrap_or_default()
    };
    let always: Vec<String> = s
        .job
        .scenarios
        .iter()
        .enumerate()
        .filter(|(k, _)| s.trials.iter().all(|t| t.runs[*k].failure.is_some()))
        .map(|(k, sc)| {
            format!(
                "{} ({})",
                sc.name,
                s.trials[0].runs[k].failure.as_deref().unwrap_or("")
            )
        })
        .collect();
    let why = if always.is_empty() {
        let chosen = &s.trials[s.chosen];
        format!(
            "every trial failed on some scenario (the chosen trial {} on {})",
            chosen.index,
            first_failure(chosen)
        )
    } else {
        format!(
            "scenario {} failed in every trial: nothing was tuned on it",
            always.join(", ")
        )
    };
    Some(format!(
        "no usable setting found in {} trials: {why}; best.toml is not a tuned setting",
        s.trials.len()
    ))
}
