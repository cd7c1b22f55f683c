//! The job file of a sweep and its rows read back from the journal
//! (`runs.csv`), for `wmr-mpc sweep --resume` ([`crate::journal`]).

use anyhow::Result;
use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::sweep::{Reported, Row};
use wmr_mpc::uncertainty::Verdict;

use crate::UserError;

/// What a sweep's results depend on.
pub struct SweepJob {
    /// The resolved base scenario.
    pub base: Scenario,
    /// The controller.
    pub kind: ControllerKind,
    /// Number of runs.
    pub runs: u64,
    /// Seed.
    pub seed: u64,
    /// Each run's folder is kept (such a sweep is not resumed: its run
    /// folders are not carried over).
    pub keep: bool,
}

impl SweepJob {
    /// The job file's text.
    pub fn to_toml(&self) -> String {
        let mut t = toml::Table::new();
        t.insert("command".into(), "sweep".into());
        t.insert("controller".into(), self.kind.as_str().into());
        // Both at most 2^63 - 1 (checked before).
        t.insert("runs".into(), (self.runs as i64).into());
        t.insert("seed".into(), (self.seed as i64).into());
        t.insert("keep".into(), self.keep.into());
        t.insert("scenario".into(), self.base.to_toml().into());
        toml::to_string(&t).unwrap_or_default()
    }

    /// The job of a job file's table.
    pub fn from_table(t: &toml::Table) -> Result<SweepJob> {
        let bad = |key: &str| -> anyhow::Error {
            UserError(format!("job.toml: {key} is missing or not valid")).into()
        };
        let int = |key: &str| {
            t.get(key)
                .and_then(|v| v.as_integer())
                .and_then(|n| u64::try_from(n).ok())
                .ok_or_else(|| bad(key))
        };
        let kind = t
            .get("controller")
            .and_then(|v| v.as_str())
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| bad("controller"))?;
        let text = t
            .get("scenario")
            .and_then(|v| v.as_str())
            .ok_or_else(|| bad("scenario"))?;
        let base = Scenario::from_toml(text)
            .map_err(|e| UserError(format!("job.toml: the scenario: {e}")))?;
        if t.get("keep").and_then(|v| v.as_bool()) != Some(false) {
            return Err(UserError(
                "the sweep was run with --keep: its run folders are not carried over, so it \
                 cannot be resumed (run it again)"
                    .into(),
            )
            .into());
        }
        // The limits of `--runs` hold for a job file too (it is a file
        // like any other; an edited one must not start 10^8 runs).
        let runs = int("runs")?;
        if runs == 0 || runs > super::MAX_RUNS {
            return Err(UserError(format!(
                "job.toml: runs = {runs}: must be between 1 and {}",
                super::MAX_RUNS
            ))
            .into());
        }
        Ok(SweepJob {
            keep: false,
            base,
            kind,
            runs,
            seed: int("seed")?,
        })
    }
}

/// The strings of a row, in the order of [`wmr_mpc::sweep::header`].
pub fn record(row: &Row) -> Vec<String> {
    row.cells().iter().map(|c| c.to_string()).collect()
}

/// A row from its record in a sweep drawing `drawn` quantities (`None` if
/// malformed). Numbers are in Rust's round-trip form, so the row is the
/// one that was written.
pub fn parse(rec: &csv::StringRecord, drawn: usize) -> Option<Row> {
    let columns = wmr_mpc::sweep::COLUMNS.len();
    if rec.len() != 5 + drawn + columns {
        return None;
    }
    let get = |i: usize| rec.get(i);
    let f = |i: usize| get(i)?.parse::<f64>().ok();
    let opt = |i: usize| match get(i)? {
        "" => Some(None),
        s => s.parse::<f64>().ok().map(Some),
    };
    let b = |i: usize| get(i)?.parse::<bool>().ok();
    let at = 1 + drawn; // noise_seed
    let m = at + 3; // the first metric column
    let metrics = match opt(m + 2)? {
        None => None,
        Some(rmse) => Some(Reported {
            completed: b(at + 2)?,
            rmse,
            max_error: f(m + 3)?,
            rmse_last_5s: f(m + 4)?,
            settling_time: opt(m + 5)?,
            peak_torque: f(m + 6)?,
            saturated_steps: f(m + 7)? as usize,
            qp_fallback_steps: f(m + 8)? as usize,
        }),
    };
    let failure = get(m + columns)?;
    Some(Row {
        index: get(0)?.parse().ok()?,
        values: (1..at).map(f).collect::<Option<Vec<_>>>()?,
        noise_seed: get(at)?.parse().ok()?,
        verdict: Verdict {
            success: b(at + 1)?,
            max_error_after: f(m)?,
        },
        final_error: f(m + 1)?,
        metrics,
        failure: (!failure.is_empty()).then(|| failure.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Scenario {
        let mut s = Scenario::preset("paper-circle-robust").unwrap();
        s.duration = 0.5;
        s.uncertainty.success.after = 0.2;
        s
    }

    /// A job of seven runs of `base()` with `fl-pd`.
    fn job() -> SweepJob {
        SweepJob {
            base: base(),
            kind: ControllerKind::FlPd,
            runs: 7,
            seed: 3,
            keep: false,
        }
    }

    #[test]
    fn rows_survive_the_journal() {
        let base = base();
        let mut rows: Vec<Row> = (0..3)
            .map(|i| wmr_mpc::sweep::run(&base, base.controller.kind, 4, i))
            .collect();
        rows[1].metrics = None;
        rows[1].verdict = Verdict {
            success: false,
            max_error_after: f64::INFINITY,
        };
        rows[1].final_error = f64::INFINITY;
        rows[1].failure = Some("panicked: a, \"quoted\"\nline".into());
        let drawn = base.uncertainty.names().len();
        for row in &rows {
            let rec = csv::StringRecord::from(record(row));
            assert_eq!(parse(&rec, drawn).as_ref(), Some(row));
        }
        let short = csv::StringRecord::from(vec!["1", "2"]);
        assert_eq!(parse(&short, drawn), None);
    }

    #[test]
    fn the_job_round_trips() {
        let job = job();
        let t: toml::Table = job.to_toml().parse().unwrap();
        let back = SweepJob::from_table(&t).unwrap();
        assert_eq!(back.base, job.base);
        assert_eq!((back.kind, back.runs, back.seed), (job.kind, 7, 3));
    }

    #[test]
    fn a_job_file_with_runs_out_of_range_is_refused() {
        let job = job();
        for runs in [0, super::super::MAX_RUNS as i64 + 1] {
            let mut t: toml::Table = job.to_toml().parse().unwrap();
            t.insert("runs".into(), runs.into());
            let e = SweepJob::from_table(&t).err().expect("refused").to_string();
            assert!(
                e.contains(&format!("runs = {runs}: must be between 1 and")),
                "{e}"
            );
        }
    }
}
