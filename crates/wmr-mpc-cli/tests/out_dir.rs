//! The output-folder guard end to end (issue 15): every way a careless or
//! unlucky user could lose a file, each as a test that the files survive
//! and the exit code is right; a folder appearing during a run; kill -9 at
//! each phase of a replacement; what the next run does with the leftovers.

mod common;

use std::path::Path;

use common::*;

/// A work folder with the user's files: `canary.txt`, `victim/keep.txt`
/// and the scenarios `tiny.toml` (4 steps) and `six.toml` (6 steps).
fn setup(tag: &str) -> std::path::PathBuf {
    let dir = temp(tag);
    std::fs::write(dir.join("canary.txt"), "canary\n").unwrap();
    std::fs::create_dir(dir.join("victim")).unwrap();
    std::fs::write(dir.join("victim/keep.txt"), "keep\n").unwrap();
    std::fs::write(dir.join("tiny.toml"), scenario("tiny", 4)).unwrap();
    std::fs::write(dir.join("six.toml"), scenario("six", 6)).unwrap();
    dir
}

/// Runs `args` in `cwd` and checks exit code `code` and that nothing below
/// `root` changed.
fn refused(root: &Path, cwd: &Path, args: &[&str], code: i32, needle: &str) {
    let before = snapshot(root);
    let o = run(cwd, args);
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {msg}");
    assert!(msg.contains(needle), "{args:?}: {needle:?} not in {msg}");
    assert!(!msg.contains("panicked"), "{msg}");
    assert_eq!(snapshot(root), before, "{args:?} changed files");
}

#[test]
fn a_scenario_named_dot_dot_does_not_empty_the_working_directory() {
    let dir = setup("dotdot");
    std::fs::write(dir.join("dd.toml"), "name = \"..\"\n").unwrap();
    std::fs::create_dir(dir.join("runs")).unwrap();
    refused(&dir, &dir, &["run", "dd.toml"], 2, "name = \"..\"");
    std::fs::write(dir.join("d.toml"), "name = \".\"\n").unwrap();
    refused(
        &dir,
        &dir,
        &["run", "d.toml", "--no-png"],
        2,
        "name = \".\"",
    );
}

#[test]
fn dot_dot_through_missing_folders_is_refused() {
    let root = setup("updots");
    let work = root.join("work");
    std::fs::create_dir(&work).unwrap();
    std::fs::write(work.join("mine.txt"), "mine\n").unwrap();
    let tiny = root.join("tiny.toml");
    let tiny = tiny.to_str().unwrap();
    // `runs/..` is `work` itself, `runs/../..` its parent: no `runs` yet.
    for out in ["runs/../..", "runs/..", "new/../../victim"] {
        refused(
            &root,
            &work,
            &["run", tiny, "--out", out],
            2,
            "`..` is not accepted",
        );
    }
    for cmd in [
        vec!["run", "tiny.toml", "--no-png", "--out", "new/../victim"],
        vec![
            "compare",
            "--scenarios",
            "tiny.toml",
            "--controllers",
            "fl-pd",
            "--out",
            "new/../victim",
        ],
        vec![
            "sweep",
            "tiny.toml",
            "--runs",
            "2",
            "--no-png",
            "--out",
            "new/../victim",
        ],
    ] {
        refused(&root, &root, &cmd, 2, "`..` is not accepted");
    }
}

#[test]
fn any_summary_json_does_not_make_a_run_folder() {
    let dir = setup("fake");
    std::fs::write(dir.join("victim/summary.json"), "{}\n").unwrap();
    // Nor does a hand-made marker of another tool, or a link to a run folder.
    std::fs::write(
        dir.join("victim/.wmr-mpc.json"),
        r#"{"tool":"other","format":1}"#,
    )
    .unwrap();
    refused(
        &dir,
        &dir,
        &["run", "tiny.toml", "--out", "victim"],
        2,
        "not a wmr-mpc output folder",
    );
    let o = run(&dir, &["run", "tiny.toml", "--no-png", "--out", "r"]);
    assert!(o.status.success(), "{}", text(&o));
    std::os::unix::fs::symlink(dir.join("r"), dir.join("link")).unwrap();
    refused(
        &dir,
        &dir,
        &["run", "tiny.toml", "--out", "link"],
        2,
        "symbolic link",
    );
}

#[test]
fn the_working_directory_and_the_folders_holding_it_are_never_replaced() {
    let dir = setup("cwd");
    let o = run(&dir, &["run", "tiny.toml", "--no-png", "--out", "runs/r"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = dir.join("runs/r");
    // `cd runs/r && wmr-mpc run ../../tiny.toml --out .`
    refused(
        &dir,
        &r,
        &["run", "../../tiny.toml", "--out", "."],
        2,
        "working directory",
    );
    // A run folder that holds the working directory, given absolutely.
    std::fs::create_dir(r.join("sub")).unwrap();
    let abs = r.to_str().unwrap();
    refused(
        &dir,
        &r.join("sub"),
        &["run", "../../../tiny.toml", "--out", abs],
        2,
        "holds the working directory",
    );
    // The home folder, even a run folder, and the root.
    let before = snapshot(&dir);
    let o = bin(&dir)
        .args(["run", "tiny.toml", "--out", abs])
        .env("HOME", &r)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("holds the home folder"), "{}", text(&o));
    assert_eq!(snapshot(&dir), before);
    refused(
        &dir,
        &dir,
        &["run", "tiny.toml", "--out", "/"],
        2,
        "root folder",
    );
}

#[test]
fn a_run_folder_is_replaced_and_nothing_is_left_behind() {
    let dir = setup("replace");
    for (file, steps) in [("tiny.toml", 4), ("six.toml", 6), ("tiny.toml", 4)] {
        let o = run(&dir, &["run", file, "--no-png", "--out", "runs/r"]);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(complete_run(&dir.join("runs/r")), Ok(steps));
        assert!(temporaries(&dir.join("runs")).is_empty());
    }
    // Into an empty folder, too; missing parents are created.
    std::fs::create_dir(dir.join("empty")).unwrap();
    for out in ["empty", "a/b/c"] {
        let o = run(&dir, &["run", "tiny.toml", "--no-png", "--out", out]);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(complete_run(&dir.join(out)), Ok(4));
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("canary.txt")).unwrap(),
        "canary\n"
    );
}

/// A user's file put into a run folder (notes, an analysis script) would be
/// deleted with the folder: such a folder is refused like any folder of
/// the user's, for every command, and replaced again once the file is
/// moved out.
#[test]
fn a_run_folder_holding_a_users_file_is_not_replaced() {
    let dir = setup("user-file");
    let tiny = ["run", "tiny.toml", "--no-png", "--out", "r"];
    let o = run(&dir, &tiny);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(dir.join("r/notes.txt"), "mine\n").unwrap();
    refused(
        &dir,
        &dir,
        &tiny,
        2,
        "output folder r holds a file that wmr-mpc did not write (notes.txt)",
    );
    let compare = [
        "compare",
        "--scenarios",
        "tiny.toml",
        "--controllers",
        "fl-pd",
        "--no-png",
        "--out",
        "r",
    ];
    refused(&dir, &dir, &compare, 2, "(notes.txt)");
    std::fs::create_dir(dir.join("r/analysis")).unwrap();
    refused(
        &dir,
        &dir,
        &tiny,
        2,
        "files that wmr-mpc did not write (analysis, notes.txt)",
    );
    std::fs::remove_dir(dir.join("r/analysis")).unwrap();
    std::fs::rename(dir.join("r/notes.txt"), dir.join("notes.txt")).unwrap();
    let o = run(&dir, &tiny);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(complete_run(&dir.join("r")), Ok(4));
}

#[test]
fn parents_made_for_a_command_that_fails_are_removed_again() {
    let dir = setup("parents");
    let before = snapshot(&dir);
    let resume = dir.join("resume");
    let child = paused(
        &dir,
        &["run", "tiny.toml", "--no-png", "--out", "x/y/z"],
        "staged",
        Some(&resume),
    );
    // The staging folder vanishes under the run: writing into it fails.
    let staging = dir.join(format!("x/y/.z.tmp-{}", child.id()));
    std::fs::remove_dir_all(&staging).unwrap();
    std::fs::write(&resume, "").unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_file(&resume).unwrap();
    assert_eq!(snapshot(&dir), before, "x/y left behind");
}

#[test]
fn a_folder_made_at_out_during_the_run_is_left_alone() {
    for before in ["missing", "run folder"] {
        let dir = setup("appear");
        if before == "run folder" {
            let o = run(&dir, &["run", "tiny.toml", "--no-png", "--out", "out"]);
            assert!(o.status.success());
        }
        let resume = dir.join("resume");
        let child = paused(
            &dir,
            &["run", "six.toml", "--no-png", "--out", "out"],
            "written",
            Some(&resume),
        );
        // The user puts a folder of theirs at `out` while the run goes on.
        let _ = std::fs::remove_dir_all(dir.join("out"));
        std::fs::create_dir(dir.join("out")).unwrap();
        std::fs::write(dir.join("out/mine.txt"), "mine\n").unwrap();
        std::fs::write(&resume, "").unwrap();
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{before}");
        assert_eq!(
            std::fs::read_to_string(dir.join("out/mine.txt")).unwrap(),
            "mine\n"
        );
        // The results are kept next to it.
        let kept: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with("out.kept-")
            })
            .collect();
        assert_eq!(kept.len(), 1, "{before}");
        assert_eq!(complete_run(&kept[0]), Ok(6));
        assert!(temporaries(&dir).is_empty(), "{before}");
    }
}

/// Kill -9 at each phase of replacing a 4-step run folder by a 6-step one:
/// the old or the new run is complete at `out` (killed between moving the
/// old one aside and the new one in: the old one is complete aside, and the
/// next run moves it back), never a mix; the next run cleans up.
#[test]
fn a_kill_at_any_phase_leaves_the_old_or_the_new_run_complete() {
    let phases = [
        ("staged", Some(4)),
        ("written", Some(4)),
        ("checked", Some(4)),
        ("aside", None),
        ("renamed", Some(6)),
        ("deleting", Some(6)),
    ];
    for (phase, at_out) in phases {
        let dir = setup(&format!("kill-{phase}"));
        let out = dir.join("runs/r");
        let o = run(&dir, &["run", "tiny.toml", "--no-png", "--out", "runs/r"]);
        assert!(o.status.success());
        let mut child = paused(
            &dir,
            &["run", "six.toml", "--no-png", "--out", "runs/r"],
            phase,
            None,
        );
        let pid = child.id();
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        match at_out {
            Some(steps) => assert_eq!(complete_run(&out), Ok(steps), "{phase}"),
            None => {
                assert!(!out.exists(), "{phase}");
                let aside = dir.join(format!("runs/.r.old-{pid}"));
                assert_eq!(complete_run(&aside), Ok(4), "{phase}");
                // The next run puts it back first (seen by killing it
                // right after), then replaces it.
                let mut next = paused(
                    &dir,
                    &["run", "six.toml", "--no-png", "--out", "runs/r"],
                    "staged",
                    None,
                );
                next.kill().unwrap();
                next.wait().unwrap();
                assert_eq!(complete_run(&out), Ok(4), "{phase}: restored");
            }
        }
        assert_eq!(
            std::fs::read_to_string(dir.join("canary.txt")).unwrap(),
            "canary\n"
        );
        let o = run(&dir, &["run", "six.toml", "--no-png", "--out", "runs/r"]);
        assert!(o.status.success(), "{phase}: {}", text(&o));
        assert_eq!(complete_run(&out), Ok(6), "{phase}");
        assert!(
            temporaries(&dir.join("runs")).is_empty(),
            "{phase}: {:?}",
            temporaries(&dir.join("runs"))
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn leftovers_of_running_processes_and_unmarked_folders_are_not_touched() {
    let dir = setup("live");
    std::fs::create_dir(dir.join("runs")).unwrap();
    // Our own (live) process id, with the marker: another run at work.
    let live = dir.join(format!("runs/.r.tmp-{}", std::process::id()));
    std::fs::create_dir(&live).unwrap();
    mark(&live);
    // A dead process's id, without the marker: not this tool's.
    let mut gone = std::process::Command::new("true").spawn().unwrap();
    let dead = gone.id();
    gone.wait().unwrap();
    let unmarked = dir.join(format!("runs/.r.tmp-{dead}"));
    std::fs::create_dir(&unmarked).unwrap();
    std::fs::write(unmarked.join("data.txt"), "data\n").unwrap();
    let before = snapshot(&dir.join("runs"));
    let o = run(&dir, &["run", "tiny.toml", "--no-png", "--out", "runs/r"]);
    assert!(o.status.success(), "{}", text(&o));
    let after = snapshot(&dir.join("runs"));
    for (path, entry) in &before {
        assert_eq!(after.get(path), Some(entry), "{}", path.display());
    }
}

#[test]
fn bench_out_replaces_the_file_atomically_without_following_a_link() {
    let dir = setup("bench");
    std::fs::write(dir.join("target.md"), "the user's file\n").unwrap();
    std::os::unix::fs::symlink(dir.join("target.md"), dir.join("bench.md")).unwrap();
    let o = run(&dir, &["bench", "--quick", "--out", "bench.md"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(dir.join("target.md")).unwrap(),
        "the user's file\n"
    );
    let meta = std::fs::symlink_metadata(dir.join("bench.md")).unwrap();
    assert!(meta.is_file(), "the link itself is replaced by the table");
    let table = std::fs::read_to_string(dir.join("bench.md")).unwrap();
    assert!(table.starts_with("# QP backends"), "{table}");
    // No temporary file left.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_full_or_closed_standard_error_is_not_a_panic() {
    let dir = setup("stderr");
    // `wmr-mpc ARGS` with the shell's redirections `redirect`, in `dir`.
    let sh = |args: &str, redirect: &str| {
        let line = format!("exec {} {args} {redirect}", env!("CARGO_BIN_EXE_wmr-mpc"));
        let o = std::process::Command::new("sh")
            .arg("-c")
            .arg(&line)
            .current_dir(&dir)
            .output()
            .unwrap();
        (line, o)
    };
    for (args, code) in [
        ("run tiny.toml --no-png --out ok", 0),
        ("run nope.toml --out bad", 2),
        ("run tiny.toml --out victim", 2),
    ] {
        for redirect in ["2>/dev/full", "2>&-"] {
            let (line, o) = sh(args, redirect);
            assert_eq!(o.status.code(), Some(code), "{line}: {}", text(&o));
        }
    }
    // And a full standard output with it.
    let (line, o) = sh("run tiny.toml --no-png --out ok", ">/dev/full 2>/dev/full");
    assert_eq!(o.status.code(), Some(0), "{line}");
    assert_eq!(complete_run(&dir.join("ok")), Ok(4));
    // A full standard output alone: the failure is reported once, not once
    // per line of the table.
    let (line, o) = sh("run tiny.toml --no-png --out ok", ">/dev/full");
    assert_eq!(o.status.code(), Some(0), "{line}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        err.matches("cannot write to standard output").count(),
        1,
        "{err}"
    );
}
