//! Nothing lost when a long job is stopped: `sweep` and `tune` write each
//! finished run or trial to a journal as it completes, and `--resume DIR`
//! continues a job that was killed.
//!
//! # While the job runs
//!
//! The staging folder of the output ([`crate::out_dir`]) holds
//! - `job.toml`: everything the job's results depend on (the resolved
//!   scenarios, the controller, the counts and seeds, the search space),
//!   written before the first run;
//! - the journal (`runs.csv` of a sweep, `trials.csv` of a tune): its CSV
//!   header, then one record per finished run or trial, in the order they
//!   finish, each written and flushed to the kernel at once. A kill (Ctrl-C,
//!   SIGKILL) loses at most the runs that were under way; a record is one
//!   `write` call, so at most the last line can be cut, and such a line is
//!   dropped on resume. A job that ends with an error instead (a full disk
//!   while its figures are written) leaves its staging folder in place too
//!   ([`crate::out_dir::Staging::keep_if_dropped`]), with a note.
//!
//! At the end the journal is rewritten in run order, so the finished folder
//! is the same whichever order the runs finished in.
//!
//! # Resume
//!
//! `--resume DIR` (the `--out` of the killed job) looks for the job's
//! records: in the staging folders `.DIR.tmp-PID` that ended processes left
//! next to `DIR` and in `DIR` itself (a finished job: resuming it redoes
//! nothing). It takes the one with the most records, reads its `job.toml`
//! (the job's other arguments come from there and may not be given again)
//! and copies the two files into the new staging folder *before* the old
//! one is cleaned up, so a kill during the resume loses nothing either.
//! Runs with a record are not run again; every other one is. Since each run
//! depends only on its inputs (a sweep's run `i` on `(scenario, seed, i)`,
//! a tune's trial on its point, and the points on the earlier trials'
//! scores), the resumed job ends with exactly the results of an
//! uninterrupted one (only wall times and thread counts differ).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result};

use crate::UserError;

/// The job file's name.
pub const JOB_FILE: &str = "job.toml";

/// An open journal: appends one record at a time.
pub struct Journal {
    path: PathBuf,
    file: Mutex<(fs::File, usize)>,
}

impl Journal {
    /// Opens the journal `name` in `dir`: appends to it if it exists (a
    /// resumed job's, after its last complete line), else creates it with
    /// `header`.
    pub fn open(dir: &Path, name: &str, header: &[String]) -> Result<Journal> {
        let path = dir.join(name);
        let fresh = !path.exists();
        if !fresh {
            // Drop a line cut by the kill.
            let text = fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
            let keep = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            if keep < text.len() {
                let f = fs::OpenOptions::new().write(true).open(&path)?;
                f.set_len(keep as u64)?;
            }
        }
        let mut file = fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .with_context(|| format!("opening {}", path.display()))?;
        if fresh {
            file.write_all(&line(header)?)?;
        }
        Ok(Journal {
            path,
            file: Mutex::new((file, 0)),
        })
    }

    /// Appends one record and flushes it; returns how many records this
    /// process appended so far (the test hook `record-N` pauses after the
    /// N-th, see [`crate::out_dir`]).
    pub fn append(&self, record: &[String]) -> Result<usize> {
        let bytes = line(record)?;
        let mut guard = self.file.lock().unwrap_or_else(|e| e.into_inner());
        guard
            .0
            .write_all(&bytes)
            .and_then(|()| guard.0.flush())
            .with_context(|| format!("writing {}", self.path.display()))?;
        guard.1 += 1;
        let n = guard.1;
        crate::out_dir::pause_point(&format!("record-{n}"));
        Ok(n)
    }
}

/// Rewrites the journal `name` in `dir` with `header` and `records` (in
/// run order): written next to it and renamed over it, so a kill during
/// the rewrite leaves the journal as it was.
pub fn rewrite(
    dir: &Path,
    name: &str,
    header: &[String],
    records: impl Iterator<Item = Vec<String>>,
) -> Result<()> {
    let path = dir.join(name);
    let temp = dir.join(format!("{name}.tmp"));
    let mut w = csv::Writer::from_path(&temp)?;
    w.write_record(header)?;
    for r in records {
        w.write_record(&r)?;
    }
    w.flush()
        .and_then(|()| fs::rename(&temp, &path))
        .with_context(|| format!("writing {}", path.display()))
}

/// One CSV line.
fn line(record: &[String]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(record)?;
    w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))
}

/// The records of a journal (header checked against `header`), in file
/// order; a last line without its newline is left out.
pub fn read(path: &Path, header: &[String]) -> Result<Vec<csv::StringRecord>> {
    let text = fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let keep = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(&text[..keep]);
    let got: Vec<String> = r.headers()?.iter().map(String::from).collect();
    if got != header {
        return Err(UserError(format!(
            "{} was written for other columns than this job's",
            path.display()
        ))
        .into());
    }
    r.records()
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("reading {}", path.display()))
}

/// A job found for `--resume`.
pub struct Found {
    /// The folder it was found in.
    pub dir: PathBuf,
    /// The text of its `job.toml`.
    pub job: String,
    /// The two files to carry into the new staging folder.
    pub carry: Vec<PathBuf>,
}

/// Finds the records of the job whose output folder is `out` (module
/// docs): the folder with the journal `name` holding the most lines.
pub fn find(out: &Path, name: &str, command: &str) -> Result<Found> {
    let mut candidates = crate::out_dir::left_behind(out)?;
    candidates.push(out.to_path_buf());
    let lines = |d: &Path| {
        fs::read(d.join(name))
            .map(|t| t.iter().filter(|&&b| b == b'\n').count())
            .ok()
    };
    let best = candidates
        .into_iter()
        .filter(|d| d.join(JOB_FILE).is_file())
        .filter_map(|d| lines(&d).map(|n| (n, d)))
        .max_by_key(|(n, _)| *n);
    let Some((_, dir)) = best else {
        return Err(UserError(format!(
            "--resume {}: no {command} to resume there (no {JOB_FILE} with {name} in it or \
             in a folder a killed wmr-mpc left next to it)",
            out.display()
        ))
        .into());
    };
    let job = fs::read_to_string(dir.join(JOB_FILE))
        .with_context(|| format!("reading {}", dir.join(JOB_FILE).display()))?;
    Ok(Found {
        carry: vec![dir.join(JOB_FILE), dir.join(name)],
        dir,
        job,
    })
}

/// The job's settings as a TOML table, refused (exit 2) unless it is a job
/// of `command`.
pub fn parse_job(found: &Found, command: &str) -> Result<toml::Table> {
    let bad = |why: String| -> anyhow::Error {
        UserError(format!("{}: {why}", found.dir.join(JOB_FILE).display())).into()
    };
    let t: toml::Table = found.job.parse().map_err(|e| bad(format!("{e}")))?;
    match t.get("command").and_then(|v| v.as_str()) {
        Some(c) if c == command => Ok(t),
        other => Err(bad(format!(
            "is the job of {:?}, not of {command}",
            other.unwrap_or("?")
        ))),
    }
}

/// Writes `text` to `dir/job.toml` (flushed to disk).
pub fn write_job(dir: &Path, text: &str) -> Result<()> {
    let path = dir.join(JOB_FILE);
    let mut f = fs::File::create(&path).with_context(|| format!("writing {}", path.display()))?;
    f.write_all(text.as_bytes())?;
    f.sync_all()?;
    Ok(())
}
