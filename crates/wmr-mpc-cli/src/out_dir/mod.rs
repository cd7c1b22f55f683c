//! Output folders that never lose a user's file: every command that writes
//! a folder (`run`, `compare`, `sweep`, and any new one) goes through here.
//!
//! # Use
//!
//! ```ignore
//! // 1. Before the work: decide on the path (exit 2 if it is refused),
//! //    create its missing parents and the staging folder.
//! let staging = out_dir::prepare(&out, "run")?;
//! // 2. The work; write every file into the staging folder.
//! let sim = closed_loop.run(&mut controller);
//! std::fs::write(staging.path().join("log.csv"), log)?;
//! // 3. Re-check the output folder and put the new one in its place.
//! staging.commit()?;
//! ```
//!
//! Dropping the [`Staging`] without committing (an error, a panic) removes
//! the staging folder and the parents [`prepare`] created. A command writing
//! several folders (one per run of a compare, say) writes them as
//! subfolders of one staging folder.
//!
//! # Rules
//!
//! [`prepare`] decides once, before anything is created:
//! - The path is normalized lexically (`.` and repeated separators
//!   dropped). `..` components are refused: before the folders they follow
//!   exist, nobody can tell where they lead (`new/../victim`). So are names
//!   made only of dots, and names of the form of the temporary folders below.
//! - Never the root, the working directory or a folder holding it, the home
//!   folder or a folder holding it; never below a file.
//! - The path may be missing, an empty folder, or a folder holding the
//!   marker [`MARKER`] that only this tool writes (tool name and format
//!   version, `{"tool":"wmr-mpc","format":1,...}`) and nothing that its
//!   manifest [`marker::MANIFEST`] (the names [`Staging::commit`] found in
//!   it) does not list: any other existing path (a file, a symbolic link, a
//!   folder of the user's, a run folder into which a user put a file) is
//!   refused. A `summary.json` proves nothing.
//! - Then the missing parents are created, the temporary folders of killed
//!   runs next to the output are cleaned up ([`stale`]), and the staging
//!   folder `.NAME.tmp-PID` is created, holding the marker.
//!
//! [`Staging::commit`] checks the output path again right before touching
//! it: if it changed into something that is not this tool's (a user created
//! a folder there during a long run), nothing is replaced and the results
//! are kept as `NAME.kept-PID`, with exit code 2. A missing path or empty
//! folder is replaced by one `rename` (which the kernel refuses if the
//! folder is no longer empty). A marked folder is replaced in three steps,
//! so that a kill at any moment leaves the previous folder or the new one
//! complete, never a mix:
//!
//! 1. `NAME` is renamed to `.NAME.old-PID` (and checked to be marked: what
//!    moved is what was checked);
//! 2. the staging folder is renamed to `NAME`;
//! 3. `.NAME.old-PID` is renamed to `.NAME.del-PID` and removed, its marker
//!    last.
//!
//! Killed between 1 and 2, `NAME` is missing for a moment and the next run
//! moves `.NAME.old-PID` back before it starts ([`stale`]).
//!
//! # Test hook
//!
//! For the tests only (kill -9 at each phase, a folder appearing during a
//! run): with the environment variable `WMR_MPC_TEST_PAUSE_AT` set to a
//! phase, the process prints `wmr-mpc: paused at PHASE` on standard error
//! when it reaches that phase and waits: until the file named by
//! `WMR_MPC_TEST_RESUME` exists (then it goes on), or until it is killed; it
//! aborts after 60 s. The phases, in order: `staged` (end of [`prepare`]),
//! `written` (start of [`Staging::commit`]), `checked` (a marked folder is
//! to be replaced), `aside` (after step 1), `renamed` (after step 2),
//! `deleting` (during step 3, after the first file); and `record-N`, after
//! the N-th record a job appended to its journal ([`crate::journal`]). Not
//! for any other use.
//!
//! # Resuming
//!
//! [`prepare_carrying`] copies files (a killed job's journal) into the new
//! staging folder before the leftovers are cleaned up, and [`left_behind`]
//! lists the staging folders of an output that ended processes left.

mod file;
mod marker;
mod path;
mod stale;

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::Result;

pub use file::OutFile;
pub use marker::MARKER;
use path::Resolved;
use stale::Role;

use crate::console::errln;
use crate::UserError;

/// The test hook (module docs): pauses at `phase` if asked to.
pub fn pause_point(phase: &str) {
    if !matches!(std::env::var_os("WMR_MPC_TEST_PAUSE_AT"), Some(v) if v == phase) {
        return;
    }
    errln!("wmr-mpc: paused at {phase}");
    let resume = std::env::var_os("WMR_MPC_TEST_RESUME").map(PathBuf::from);
    let start = std::time::Instant::now();
    while start.elapsed().as_secs() < 60 {
        if resume.as_ref().is_some_and(|f| f.exists()) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::process::abort();
}

/// What is at the output path now.
enum State {
    /// Nothing, or an empty folder: replaced by one rename.
    Free,
    /// A folder holding the marker.
    Ours,
    /// Anything else: never touched.
    Foreign(String),
}

fn state(path: &Path) -> State {
    let Ok(meta) = fs::symlink_metadata(path) else {
        return State::Free;
    };
    if meta.file_type().is_symlink() {
        return State::Foreign("is a symbolic link".into());
    }
    if !meta.is_dir() {
        return State::Foreign("exists and is not a folder".into());
    }
    if marker::is_marked(path) {
        return match marker::unlisted(path) {
            Ok(extra) if extra.is_empty() => State::Ours,
            Ok(extra) => State::Foreign(format!(
                "holds {} that wmr-mpc did not write ({}), which replacing it would delete",
                if extra.len() == 1 { "a file" } else { "files" },
                shorten(&extra)
            )),
            Err(e) => State::Foreign(format!("cannot be read: {e}")),
        };
    }
    match fs::read_dir(path).map(|mut d| d.next().is_none()) {
        Ok(true) => State::Free,
        Ok(false) => State::Foreign(format!(
            "exists and is not a wmr-mpc output folder (it has no {MARKER} written by wmr-mpc)"
        )),
        Err(e) => State::Foreign(format!("cannot be read: {e}")),
    }
}

/// The first few of `names`, joined.
fn shorten(names: &[String]) -> String {
    let mut text = names.iter().take(5).cloned().collect::<Vec<_>>().join(", ");
    if names.len() > 5 {
        text.push_str(&format!(" and {} more", names.len() - 5));
    }
    text
}

/// The working directory and the home folder, physical.
fn places() -> Result<(PathBuf, Option<PathBuf>)> {
    let cwd = std::env::current_dir()
        .and_then(fs::canonicalize)
        .map_err(|e| UserError(format!("cannot read the working directory: {e}")))?;
    let home = std::env::var_os("HOME").and_then(|h| fs::canonicalize(h).ok());
    Ok((cwd, home))
}

/// Decides on the output folder `out` of `command` and prepares its
/// staging folder (module docs). Errors are [`UserError`]s naming `out`.
pub fn prepare(out: &Path, command: &'static str) -> Result<Staging> {
    prepare_carrying(out, command, &[])
}

/// [`prepare`], copying the files `carry` into the staging folder (same
/// names) before the temporary folders of killed runs are cleaned up.
pub fn prepare_carrying(out: &Path, command: &'static str, carry: &[PathBuf]) -> Result<Staging> {
    let (cwd, home) = places()?;
    let resolved = path::resolve(out, &cwd, home.as_deref())?;
    if let State::Foreign(why) = state(&resolved.path()) {
        return Err(UserError(format!(
            "output folder {} {why}; choose another --out or remove it",
            out.display()
        ))
        .into());
    }
    let mut staging = Staging {
        shown: out.to_path_buf(),
        dir: resolved.parent.join(stale::name(
            &resolved.name,
            Role::Staging,
            std::process::id(),
        )),
        resolved,
        created: Vec::new(),
        done: false,
        resumable: None,
    };
    staging.create(command, carry)?;
    pause_point("staged");
    Ok(staging)
}

/// The staging folders of output folder `out` that ended processes left
/// (marked by this tool), for a resume to read.
pub fn left_behind(out: &Path) -> Result<Vec<PathBuf>> {
    let (cwd, home) = places()?;
    let resolved = path::resolve(out, &cwd, home.as_deref())?;
    Ok(stale::left_staging(&resolved.parent, &resolved.name))
}

/// The staging folder of an output folder: write into [`path`](Self::path),
/// then [`commit`](Self::commit). Dropped uncommitted, it removes itself and
/// the parents [`prepare`] created.
pub struct Staging {
    /// The output path as the user gave it (for messages).
    shown: PathBuf,
    resolved: Resolved,
    /// The staging folder.
    dir: PathBuf,
    /// Parents created by [`prepare`], outermost first.
    created: Vec<PathBuf>,
    /// Committed or kept: not to be removed on drop.
    done: bool,
    /// The command of a job with a journal ([`keep_if_dropped`](Self::keep_if_dropped)).
    resumable: Option<&'static str>,
}

impl Staging {
    /// For a job with a journal (`sweep`, `tune`): dropped uncommitted (an
    /// error after runs finished, such as a full disk while the figures are
    /// written), the staging folder is left in place as a killed job's is,
    /// so that `wmr-mpc COMMAND --resume OUT` continues it; a note says so.
    pub fn keep_if_dropped(&mut self, command: &'static str) {
        self.resumable = Some(command);
    }

    /// The staging folder: write the output's files here.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    fn create(&mut self, command: &str, carry: &[PathBuf]) -> Result<()> {
        for dir in self.resolved.missing.clone() {
            match fs::create_dir(&dir) {
                Ok(()) => self.created.push(dir),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && dir.is_dir() => {}
                Err(e) => {
                    return Err(UserError(format!(
                        "cannot create output folder {}: {}: {e}",
                        self.shown.display(),
                        dir.display()
                    ))
                    .into())
                }
            }
        }
        fs::create_dir(&self.dir)
            .and_then(|()| marker::write(&self.dir, command))
            .map_err(|e| {
                UserError(format!(
                    "cannot create the staging folder {} of output folder {}: {e}",
                    self.dir.display(),
                    self.shown.display()
                ))
            })?;
        for file in carry {
            let Some(name) = file.file_name() else {
                continue;
            };
            fs::copy(file, self.dir.join(name)).map_err(|e| {
                UserError(format!(
                    "cannot copy {} into {}: {e}",
                    file.display(),
                    self.dir.display()
                ))
            })?;
        }
        stale::clean(&self.resolved.parent);
        Ok(())
    }

    /// Puts the staging folder in place of the output folder (module docs).
    pub fn commit(mut self) -> Result<()> {
        pause_point("written");
        if let Err(e) = marker::write_manifest(&self.dir) {
            return Err(self.keep(&format!("cannot be completed (its file list): {e}")));
        }
        let out = self.resolved.path();
        let parent = &self.resolved.parent;
        if fs::canonicalize(parent).ok().as_ref() != Some(parent) {
            return Err(self.keep(&format!(
                "its folder {} was moved or replaced during the run",
                parent.display()
            )));
        }
        match state(&out) {
            State::Free => {
                if let Err(e) = fs::rename(&self.dir, &out) {
                    return Err(self.keep(&format!("cannot be written: {e}")));
                }
                self.done = true;
                Ok(())
            }
            State::Ours => self.replace(&out),
            State::Foreign(why) => Err(self.keep(&format!("changed during the run and {why}"))),
        }
    }

    /// Replaces the marked folder `out` (module docs, steps 1 to 3).
    fn replace(&mut self, out: &Path) -> Result<()> {
        pause_point("checked");
        let pid = std::process::id();
        let name = &self.resolved.name;
        let aside = self
            .resolved
            .parent
            .join(stale::name(name, Role::Aside, pid));
        if let Err(e) = fs::rename(out, &aside) {
            return Err(self.keep(&format!("cannot be moved aside: {e}")));
        }
        if !marker::is_marked(&aside) {
            // Swapped between the check and the rename: put it back.
            let back = fs::rename(&aside, out);
            let why = match back {
                Ok(()) => "changed while being replaced; it was left as it was".to_string(),
                Err(e) => format!(
                    "changed while being replaced; it is now {} (cannot move it back: {e})",
                    aside.display()
                ),
            };
            return Err(self.keep(&why));
        }
        pause_point("aside");
        if let Err(e) = fs::rename(&self.dir, out) {
            let why = match fs::rename(&aside, out) {
                Ok(()) => format!("cannot be replaced: {e}"),
                Err(_) => format!(
                    "cannot be replaced: {e}; the previous folder is {}",
                    aside.display()
                ),
            };
            return Err(self.keep(&why));
        }
        self.done = true;
        pause_point("renamed");
        let del = self
            .resolved
            .parent
            .join(stale::name(name, Role::Deleting, pid));
        if let Err(e) = fs::rename(&aside, &del).and_then(|()| marker::remove_marked(&del)) {
            errln!(
                "warning: cannot remove the previous output folder (now {}): {e}",
                del.display()
            );
        }
        Ok(())
    }

    /// Keeps the results when the output folder cannot be written: the
    /// staging folder becomes `NAME.kept-PID` (or stays, unmarked, where it
    /// is). The error says why and where the results are.
    fn keep(&mut self, why: &str) -> anyhow::Error {
        self.done = true;
        let kept = self.resolved.parent.join(format!(
            "{}.kept-{}",
            self.resolved.name,
            std::process::id()
        ));
        let place = if fs::symlink_metadata(&kept).is_err() && fs::rename(&self.dir, &kept).is_ok()
        {
            kept
        } else {
            // Unmarked, so that no later run removes it as left behind.
            let _ = fs::remove_file(self.dir.join(MARKER));
            self.dir.clone()
        };
        UserError(format!(
            "output folder {} {why}: nothing was replaced; the results are in {}",
            self.shown.display(),
            place.display()
        ))
        .into()
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if self.done {
            return;
        }
        if let Some(command) = self.resumable {
            if self.dir.join(crate::journal::JOB_FILE).is_file() {
                errln!(
                    "note: what was finished is kept in {}; `wmr-mpc {command} --resume {}` \
                     continues the job",
                    self.dir.display(),
                    self.shown.display()
                );
                return;
            }
        }
        // Only what this process created: its staging folder, then the
        // parents it made, if they are still empty.
        let _ = fs::remove_dir_all(&self.dir);
        for dir in self.created.iter().rev() {
            let _ = fs::remove_dir(dir);
        }
    }
}
