//! `wmr-mpc tune` end to end (the same folder for any `--jobs`, bad input,
//! a trial that fails), and `tune` and `sweep` killed with SIGKILL midway
//! then resumed: the results of an uninterrupted run (issue 13).

mod common;

use std::path::Path;

use common::*;

/// Two short tuning scenarios (3 s each).
fn setup(tag: &str) -> std::path::PathBuf {
    let dir = temp(&format!("tune-{tag}"));
    std::fs::write(dir.join("a.toml"), "name = \"a\"\nduration = 3.0\n").unwrap();
    std::fs::write(
        dir.join("b.toml"),
        "name = \"b\"\nduration = 3.0\n[reference]\nkind = \"two-circles\"\nradius = 2.0\n\
         rate = 0.5\n[initial]\nx_c = 0.0\ny_c = -1.0\n",
    )
    .unwrap();
    dir
}

fn tune_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "tune",
        "--controller",
        "kanayama",
        "--scenarios",
        "a.toml,b.toml",
        "--budget",
        "14",
        "--no-png",
        "--out",
        out,
    ];
    a.extend(extra);
    a
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

#[test]
fn a_tune_writes_the_same_folder_for_any_thread_count() {
    let dir = setup("jobs");
    for jobs in ["1", "2"] {
        let out = format!("j{jobs}");
        let o = run(&dir, &tune_args(&out, &["--jobs", jobs]));
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("(chosen)"), "{}", text(&o));
        for f in ["best.toml", "trials.csv", "job.toml", "criterion.svg"] {
            assert!(dir.join(&out).join(f).exists(), "{f}");
        }
    }
    for f in ["best.toml", "trials.csv"] {
        assert_eq!(read(&dir.join("j1"), f), read(&dir.join("j2"), f), "{f}");
    }
    let trials = read(&dir.join("j1"), "trials.csv");
    assert_eq!(trials.lines().count(), 1 + 14, "header and 14 trials");
    assert!(trials.starts_with("trial,stage,k_x,k_y,k_theta,wheel_gain,criterion,a.iae"));
    // best.toml is a snippet a scenario takes as it is.
    let best = read(&dir.join("j1"), "best.toml");
    std::fs::write(
        dir.join("c.toml"),
        format!("name = \"c\"\nduration = 1.0\n{best}"),
    )
    .unwrap();
    let o = run(
        &dir,
        &["run", "c.toml", "--no-png", "--no-mcap", "--out", "c"],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(read(&dir.join("c"), "config.toml").contains("kind = \"kanayama\""));
}

#[test]
fn bad_input_is_refused_with_exit_code_2() {
    let dir = setup("bad");
    std::fs::write(
        dir.join("free.toml"),
        "name = \"free\"\nduration = 1.0\n[plant]\ntorque_limit = inf\n",
    )
    .unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--controller", "nope"], "--controller = nope"),
        (vec!["--param", "k_z=1:2"], "k_z"),
        (vec!["--param", "k_x=3:2"], "inverted"),
        (vec!["--param", "k_x=2:2"], "empty"),
        (vec!["--param", "k_x=0:2:log"], "log scale"),
        (vec!["--param", "k_x"], "NAME=LOW:HIGH"),
        (
            vec!["--param", "k_x=1:2", "--param", "k_x=3:4"],
            "--param k_x=3:4: the parameter is already given a range (--param k_x=1:2)",
        ),
        (vec!["--budget", "0"], "--budget = 0"),
        (vec!["--scenarios", "nope.toml"], "nope.toml"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["tune", "--scenarios", "a.toml", "--out", "o"];
        if !extra.contains(&"--controller") {
            args.extend(["--controller", "kanayama"]);
        }
        args.extend(extra.iter());
        let o = run(&dir, &args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{extra:?}: {}", text(&o));
        assert!(!text(&o).contains("panicked"), "{}", text(&o));
        assert!(!dir.join("o").exists(), "{extra:?}");
    }
    // The wheel controller takes its limits from the plant: none there.
    let o = run(
        &dir,
        &[
            "tune",
            "--controller",
            "fl-mpc-wheel",
            "--scenarios",
            "free.toml",
            "--out",
            "o",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("plant.torque_limit"), "{}", text(&o));
}

/// A scenario that blows up whatever the gains (a 1 MN push): every trial
/// fails on it, so nothing usable was found: the report says which and
/// why, the exit code is 1 (a failed run, not bad input), the folder is
/// written; the other scenario never failed.
#[test]
fn a_scenario_failing_in_every_trial_is_reported() {
    let dir = setup("boom");
    std::fs::write(
        dir.join("boom.toml"),
        "name = \"boom\"\nduration = 2.0\n[plant]\ntorque_limit = inf\nwheel_speed_limit = inf\n\
         [[plant.pulses]]\nstart = 1.0\nduration = 1e3\nforce = [1e6, 1e6]\n",
    )
    .unwrap();
    let o = run(
        &dir,
        &[
            "tune",
            "--controller",
            "fl-pd",
            "--scenarios",
            "a.toml,boom.toml",
            "--budget",
            "6",
            "--no-png",
            "--out",
            "o",
        ],
    );
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(1), "{msg}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("error: no usable setting found in 6 trials: scenario boom"),
        "{err}"
    );
    assert!(msg.contains("boom: 6 of 6 trials failed"), "{msg}");
    assert!(msg.contains("NaN or infinite"), "{msg}");
    assert!(msg.contains("scenario boom"), "{msg}");
    assert!(!msg.contains("a: "), "a never failed: {msg}");
    assert!(read(&dir.join("o"), "trials.csv").contains("NaN or infinite"));
}

/// Kills `args` with SIGKILL after its `record`-th journal record, then
/// resumes it with `--resume out` and two threads.
fn kill_and_resume(dir: &Path, args: &[&str], record: usize, out: &str) {
    let mut child = paused(dir, args, &format!("record-{record}"), None);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!dir.join(out).exists(), "killed before the end");
    let o = run(dir, &[args[0], "--resume", out, "--jobs", "2", "--no-png"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(temporaries(dir).is_empty(), "{:?}", temporaries(dir));
}

#[test]
fn a_killed_tune_resumes_to_the_results_of_an_uninterrupted_one() {
    let dir = setup("kill");
    let o = run(&dir, &tune_args("whole", &["--jobs", "2"]));
    assert!(o.status.success(), "{}", text(&o));
    // Killed in the global stage, and in the local one.
    for (record, out) in [(3, "k3"), (10, "k10")] {
        kill_and_resume(&dir, &tune_args(out, &["--jobs", "1"]), record, out);
        for f in ["best.toml", "trials.csv", "job.toml"] {
            let want = read(&dir.join("whole"), f).replace("\"whole\"", "");
            let got = read(&dir.join(out), f).replace(&format!("\"{out}\""), "");
            assert_eq!(got, want, "{out}: {f}");
        }
    }
    // Resuming a finished tune redoes nothing and changes nothing.
    let before = read(&dir.join("k3"), "trials.csv");
    let o = run(&dir, &["tune", "--resume", "k3", "--no-png"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(read(&dir.join("k3"), "trials.csv"), before);
    // Nothing to resume, or arguments given twice: exit 2.
    let o = run(&dir, &["tune", "--resume", "none"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("no tune to resume"), "{}", text(&o));
    let o = run(&dir, &["tune", "--resume", "k3", "--budget", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn a_killed_sweep_resumes_to_the_results_of_an_uninterrupted_one() {
    let dir = setup("sweep");
    std::fs::write(
        dir.join("s.toml"),
        "name = \"s\"\nduration = 1.0\n[plant.noise]\nx = 0.01\n[uncertainty]\n\
         m_c = { uniform = [0.7, 1.3] }\n[uncertainty.success]\nafter = 0.5\ntube = 1.0\n",
    )
    .unwrap();
    let args = |out: &'static str, jobs: &'static str| {
        vec![
            "sweep", "s.toml", "--runs", "8", "--seed", "5", "--jobs", jobs, "--no-png", "--out",
            out,
        ]
    };
    let o = run(&dir, &args("whole", "2"));
    assert!(o.status.success(), "{}", text(&o));
    kill_and_resume(&dir, &args("killed", "1"), 3, "killed");
    for f in ["runs.csv", "config.toml", "worst.toml", "job.toml"] {
        assert_eq!(
            read(&dir.join("killed"), f),
            read(&dir.join("whole"), f),
            "{f}"
        );
    }
    let json = |d: &str| {
        let mut v: serde_json::Value =
            serde_json::from_str(&read(&dir.join(d), "summary.json")).unwrap();
        v["wall_time_s"] = 0.into();
        v
    };
    assert_eq!(json("killed"), json("whole"));
    // A sweep run with --keep is not resumed.
    let mut keep = args("kept", "1");
    keep.push("--keep");
    let mut child = paused(&dir, &keep, "record-2", None);
    child.kill().unwrap();
    child.wait().unwrap();
    let o = run(&dir, &["sweep", "--resume", "kept"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--keep"), "{}", text(&o));
}

/// A 1 s scenario with one uncertain mass: a sweep of a few runs.
const SMALL_SWEEP: &str = "name = \"s\"\nduration = 1.0\n[uncertainty]\n\
    m_c = { uniform = [0.7, 1.3] }\n[uncertainty.success]\nafter = 0.5\ntube = 1.0\n";

/// A killed job whose journal the resume cannot read (a record cut in
/// the middle, a journal of another version's columns): the resume is
/// refused with exit code 2 and the killed job's folder, the only copy
/// of its records, is left exactly as it was.
#[test]
fn a_resume_that_cannot_read_the_journal_loses_nothing() {
    let dir = setup("unreadable");
    std::fs::write(dir.join("s.toml"), SMALL_SWEEP).unwrap();
    let sweep = [
        "sweep", "s.toml", "--runs", "8", "--jobs", "1", "--no-png", "--out", "sw",
    ];
    let tune = tune_args("tu", &["--jobs", "1"]);
    for (args, out, journal, corrupt) in [
        (&sweep[..], "sw", "runs.csv", "record"),
        (&sweep[..], "sw", "runs.csv", "header"),
        (&tune[..], "tu", "trials.csv", "record"),
        (&tune[..], "tu", "trials.csv", "header"),
    ] {
        let mut child = paused(&dir, args, "record-3", None);
        child.kill().unwrap();
        child.wait().unwrap();
        let left = temporaries(&dir);
        assert_eq!(left.len(), 1, "{left:?}");
        let path = dir.join(&left[0]).join(journal);
        let journal_text = std::fs::read_to_string(&path).unwrap();
        let mut lines: Vec<&str> = journal_text.lines().collect();
        match corrupt {
            "record" => lines[2] = "0,cut",
            _ => lines[0] = "run,a_column_of_another_version",
        }
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        let before = snapshot(&dir);
        let o = run(&dir, &[args[0], "--resume", out, "--no-png"]);
        assert_eq!(o.status.code(), Some(2), "{corrupt}: {}", text(&o));
        let msg = text(&o);
        assert!(
            msg.contains(&format!("{}/{journal}", left[0])),
            "{corrupt}: {msg}"
        );
        assert!(
            !msg.contains("no sweep to resume") && !msg.contains("no tune to resume"),
            "{msg}"
        );
        assert!(!text(&o).contains("panicked"), "{}", text(&o));
        assert_eq!(
            snapshot(&dir),
            before,
            "{journal}, {corrupt}: the killed job changed"
        );
        std::fs::remove_dir_all(dir.join(&left[0])).unwrap();
    }
}

/// An error after the runs finished (here config.toml cannot be written at
/// the end: a folder of that name appeared in the staging folder; a full
/// disk would do the same) loses none of them: exit code 2, the staging
/// folder is kept with every record, and `--resume` finishes the sweep
/// with the results of an uninterrupted one.
#[test]
fn a_sweep_that_fails_at_the_end_keeps_its_runs_for_resume() {
    let dir = setup("fail-at-end");
    std::fs::write(dir.join("s.toml"), SMALL_SWEEP).unwrap();
    let args = |out: &'static str| {
        vec![
            "sweep", "s.toml", "--runs", "6", "--seed", "5", "--jobs", "1", "--no-png", "--out",
            out,
        ]
    };
    let o = run(&dir, &args("whole"));
    assert!(o.status.success(), "{}", text(&o));
    let go = dir.join("go");
    let child = paused(&dir, &args("broken"), "record-6", Some(&go));
    let staging = dir.join(format!(".broken.tmp-{}", child.id()));
    std::fs::create_dir(staging.join("config.toml")).unwrap();
    std::fs::write(&go, "").unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(!dir.join("broken").exists());
    assert_eq!(read(&staging, "runs.csv").lines().count(), 1 + 6);
    std::fs::remove_dir(staging.join("config.toml")).unwrap();
    let o = run(&dir, &["sweep", "--resume", "broken", "--no-png"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        read(&dir.join("broken"), "runs.csv"),
        read(&dir.join("whole"), "runs.csv")
    );
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
}
