//! Helpers of the output-folder tests: a fresh folder, the binary, a
//! snapshot of a tree, and what a complete run folder holds.

#![allow(dead_code)] // each test file uses a part

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

/// A run that blows up: a push of 1 MN for 1000 s from t = 1 s on a plant
/// without torque or speed limits sends the state to infinity during step
/// 21 (of 40); the failed-run tests of the log and the MCAP file use it.
pub const BLOW_UP: &str = "name = \"boom\"\nduration = 2.0\n[plant]\ntorque_limit = inf\n\
     wheel_speed_limit = inf\n[[plant.pulses]]\nstart = 1.0\nduration = 1e3\nforce = [1e6, 1e6]\n";

/// A fresh, physical temporary folder for one test.
pub fn temp(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmr-mpc-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::canonicalize(dir).unwrap()
}

/// The binary, run in `cwd`.
pub fn bin(cwd: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_wmr-mpc"));
    c.current_dir(cwd).env("RUST_BACKTRACE", "0");
    c
}

/// Runs `args` in `cwd`.
pub fn run(cwd: &Path, args: &[&str]) -> Output {
    bin(cwd).args(args).output().expect("run wmr-mpc")
}

/// Standard output and error of `o`.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// What a tree holds: a file's bytes, a link's target, or a folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Entry {
    File(Vec<u8>),
    Link(PathBuf),
    Dir,
}

/// Everything below `root` (symbolic links not followed), by path.
pub fn snapshot(root: &Path) -> BTreeMap<PathBuf, Entry> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            let meta = std::fs::symlink_metadata(&p).unwrap();
            let entry = if meta.file_type().is_symlink() {
                Entry::Link(std::fs::read_link(&p).unwrap())
            } else if meta.is_dir() {
                stack.push(p.clone());
                Entry::Dir
            } else {
                Entry::File(std::fs::read(&p).unwrap())
            };
            out.insert(p, entry);
        }
    }
    out
}

/// A scenario of `steps` control steps (0.05 s each) named `name`, which a
/// sweep accepts.
pub fn scenario(name: &str, steps: usize) -> String {
    format!(
        "name = \"{name}\"\nduration = {}\n[uncertainty.success]\nafter = 0.0\n",
        steps as f64 / 20.0
    )
}

/// The files of a run folder written with `--no-png`.
pub const RUN_FILES: &[&str] = &[
    ".wmr-mpc-files",
    ".wmr-mpc.json",
    "config.toml",
    "error.svg",
    "horizon.svg",
    "log.csv",
    "path.svg",
    "run.mcap",
    "summary.json",
    "torques.svg",
];

/// The number of steps of the complete run folder at `dir`, or why it is
/// not one (files missing or extra, a log that does not match the config).
pub fn complete_run(dir: &Path) -> Result<usize, String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    if names != RUN_FILES {
        return Err(format!("{}: files {names:?}", dir.display()));
    }
    let log = std::fs::read_to_string(dir.join("log.csv")).unwrap();
    let steps = log.lines().count() - 1;
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    let duration = format!("duration = {}", steps as f64 / 20.0);
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    if !config.contains(&duration) || !summary.contains(&format!("\"steps\": {steps}")) {
        return Err(format!(
            "{}: {steps} logged steps, config {config}",
            dir.display()
        ));
    }
    Ok(steps)
}

/// The temporary folders of wmr-mpc in `dir` (`.NAME.tmp-PID` and the like).
pub fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && [".tmp-", ".old-", ".del-"].iter().any(|t| n.contains(t)))
        .collect()
}

/// Writes the marker of a wmr-mpc folder into `dir` by hand.
pub fn mark(dir: &Path) {
    std::fs::write(
        dir.join(".wmr-mpc.json"),
        r#"{"tool":"wmr-mpc","format":1,"command":"run","version":"0.0.0"}"#,
    )
    .unwrap();
}

/// A child paused at `phase`, after its pause line on standard error.
pub fn paused(cwd: &Path, args: &[&str], phase: &str, resume: Option<&Path>) -> Child {
    let mut cmd = bin(cwd);
    cmd.args(args)
        .env("WMR_MPC_TEST_PAUSE_AT", phase)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if let Some(r) = resume {
        cmd.env("WMR_MPC_TEST_RESUME", r);
    }
    let mut child = cmd.spawn().unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        if err.read_line(&mut line).unwrap() == 0 {
            panic!("{args:?} ended before pausing at {phase}");
        }
        if line.contains(&format!("paused at {phase}")) {
            break;
        }
    }
    // Keep reading standard error so that the child never blocks on it.
    std::thread::spawn(move || std::io::copy(&mut err, &mut std::io::sink()));
    child
}
