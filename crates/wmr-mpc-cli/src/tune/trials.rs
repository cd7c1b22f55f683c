//! The trials of a tune: their rows in `trials.csv`, and the evaluator
//! that scores a batch of points in parallel, appends each finished trial
//! to the journal and takes the trials a resumed job already has from it.
//!
//! `trials.csv` columns: `trial`, `stage`, one per parameter (its value),
//! `criterion`, then per scenario `<name>.iae`, `<name>.itae`,
//! `<name>.clipped` and `<name>.failure`. Numbers are written in Rust's
//! shortest round-trip form, so a resumed job reads back the exact scores.

use std::collections::HashMap;
use std::sync::Mutex;

use anyhow::Result;
use indicatif::ProgressBar;
use rayon::prelude::*;
use wmr_mpc::tuning::criterion::{self, RunScore};
use wmr_mpc::tuning::search::{Point, Stage};

use super::job::Job;
use crate::journal::Journal;
use crate::UserError;

/// One finished trial.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    /// Trial index.
    pub index: usize,
    /// The stage that asked for it.
    pub stage: Stage,
    /// Parameter values.
    pub values: Vec<f64>,
    /// The criterion.
    pub criterion: f64,
    /// One score per scenario.
    pub runs: Vec<RunScore>,
}

/// The header of `trials.csv`.
pub fn header(job: &Job) -> Vec<String> {
    let mut h = vec!["trial".to_string(), "stage".into()];
    h.extend(job.space.params.iter().map(|p| p.name.clone()));
    h.push("criterion".into());
    for s in &job.scenarios {
        for col in ["iae", "itae", "clipped", "failure"] {
            h.push(format!("{}.{col}", s.name));
        }
    }
    h
}

impl Trial {
    /// Its row of `trials.csv`.
    pub fn record(&self) -> Vec<String> {
        let mut r = vec![self.index.to_string(), self.stage.as_str().into()];
        r.extend(self.values.iter().map(|v| v.to_string()));
        r.push(self.criterion.to_string());
        for run in &self.runs {
            r.push(run.iae.to_string());
            r.push(run.itae.to_string());
            r.push(run.clipped.to_string());
            r.push(run.failure.clone().unwrap_or_default());
        }
        r
    }

    /// A trial from its row (`None` if the row is malformed).
    pub fn parse(rec: &csv::StringRecord, dims: usize, scenarios: usize) -> Option<Trial> {
        if rec.len() != 3 + dims + 4 * scenarios {
            return None;
        }
        let f = |i: usize| rec.get(i)?.parse::<f64>().ok();
        let stage = match rec.get(1)? {
            "start" => Stage::Start,
            "global" => Stage::Global,
            "local" => Stage::Local,
            _ => return None,
        };
        let values = (0..dims).map(|i| f(2 + i)).collect::<Option<Vec<_>>>()?;
        let runs = (0..scenarios)
            .map(|s| {
                let at = 3 + dims + 4 * s;
                let failure = rec.get(at + 3)?;
                Some(RunScore {
                    iae: f(at)?,
                    itae: f(at + 1)?,
                    clipped: rec.get(at + 2)?.parse().ok()?,
                    failure: (!failure.is_empty()).then(|| failure.to_string()),
                })
            })
            .collect::<Option<Vec<_>>>()?;
        Some(Trial {
            index: rec.get(0)?.parse().ok()?,
            stage,
            values,
            criterion: f(2 + dims)?,
            runs,
        })
    }
}

/// Scores points: from the journal of a resumed job, from an earlier trial
/// at the same values, or by running the scenarios.
pub struct Evaluator<'a> {
    job: &'a Job,
    journal: &'a Journal,
    bar: &'a ProgressBar,
    /// Trials a resumed job already has, by index.
    done: HashMap<usize, Trial>,
    /// Results by parameter values (bit patterns).
    cache: HashMap<Vec<u64>, (f64, Vec<RunScore>)>,
    /// Every trial so far, in index order.
    pub trials: Vec<Trial>,
    /// The first inconsistency between the journal and this job.
    pub error: Option<String>,
}

impl<'a> Evaluator<'a> {
    /// An evaluator for `job` appending to `journal`, with the trials
    /// `done` of a resumed job.
    pub fn new(job: &'a Job, journal: &'a Journal, bar: &'a ProgressBar, done: Vec<Trial>) -> Self {
        Evaluator {
            job,
            journal,
            bar,
            done: done.into_iter().map(|t| (t.index, t)).collect(),
            cache: HashMap::new(),
            trials: Vec::new(),
            error: None,
        }
    }

    /// Scores `points` (in order); trials run in parallel on the current
    /// rayon pool, each trial's scenarios too.
    pub fn eval(&mut self, points: &[Point]) -> Vec<f64> {
        let job = self.job;
        let key = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
        let mut out: Vec<Option<Trial>> = vec![None; points.len()];
        let mut todo = Vec::new();
        for (k, p) in points.iter().enumerate() {
            let values = job.space.values(&p.unit);
            if self.error.is_some() {
                out[k] = Some(self.failed(p, values, "stopped: the journal did not match"));
            } else if let Some(t) = self.done.remove(&p.index) {
                if t.values != values || t.stage != p.stage {
                    self.error = Some(format!(
                        "trial {} of the journal has values {:?}, this job asks for {:?}",
                        p.index, t.values, values
                    ));
                }
                self.bar.inc(1);
                out[k] = Some(t);
            } else if let Some((criterion, runs)) = self.cache.get(&key(&values)).cloned() {
                out[k] = Some(self.finish(Trial {
                    index: p.index,
                    stage: p.stage,
                    values,
                    criterion,
                    runs,
                }));
            } else {
                todo.push((k, values));
            }
        }
        let journal = self.journal;
        let bar = self.bar;
        let failed_write: Mutex<Option<String>> = Mutex::new(None);
        let computed: Vec<(usize, Trial)> = todo
            .into_par_iter()
            .map(|(k, values)| {
                let runs: Vec<RunScore> = job
                    .scenarios
                    .par_iter()
                    .map(|s| criterion::run(&job.space, s, &values))
                    .collect();
                let t = Trial {
                    index: points[k].index,
                    stage: points[k].stage,
                    criterion: job.criterion.total(&runs),
                    values,
                    runs,
                };
                if let Err(e) = journal.append(&t.record()) {
                    *failed_write.lock().unwrap_or_else(|e| e.into_inner()) =
                        Some(format!("{e:#}"));
                }
                bar.inc(1);
                (k, t)
            })
            .collect();
        if let Some(e) = failed_write.into_inner().unwrap_or_else(|e| e.into_inner()) {
            self.error.get_or_insert(e);
        }
        for (k, t) in computed {
            self.cache
                .insert(key(&t.values), (t.criterion, t.runs.clone()));
            out[k] = Some(t);
        }
        let trials: Vec<Trial> = out.into_iter().flatten().collect();
        let scores = trials.iter().map(|t| t.criterion).collect();
        self.trials.extend(trials);
        scores
    }

    /// Records a trial found without running (a repeat of earlier values).
    fn finish(&mut self, t: Trial) -> Trial {
        if let Err(e) = self.journal.append(&t.record()) {
            self.error.get_or_insert(format!("{e:#}"));
        }
        self.bar.inc(1);
        t
    }

    fn failed(&self, p: &Point, values: Vec<f64>, why: &str) -> Trial {
        let runs = self
            .job
            .scenarios
            .iter()
            .map(|_| RunScore::failed(why.into()))
            .collect::<Vec<_>>();
        Trial {
            index: p.index,
            stage: p.stage,
            values,
            criterion: self.job.criterion.total(&runs),
            runs,
        }
    }
}

/// The trials of a resumed job's journal.
pub fn from_journal(job: &Job, records: &[csv::StringRecord]) -> Result<Vec<Trial>> {
    records
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Trial::parse(r, job.space.params.len(), job.scenarios.len()).ok_or_else(|| {
                UserError(format!("trials.csv: record {} is malformed", i + 1)).into()
            })
        })
        .collect()
}
