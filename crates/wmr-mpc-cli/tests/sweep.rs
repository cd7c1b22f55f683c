//! `wmr-mpc sweep` end to end, and a run that fails loudly.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wmr-mpc"))
        .args(args)
        .output()
        .expect("run wmr-mpc")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The `summary.json` of the folder `dir`.
fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// `wmr-mpc sweep SCENARIO --runs RUNS --no-png --out OUT`, and the
/// stderr line a sweep with failed runs ends with.
fn sweep_into(scenario: &Path, runs: u32, out: &Path) -> Output {
    let runs = runs.to_string();
    let (scenario, out) = (scenario.to_str().unwrap(), out.to_str().unwrap());
    run(&["sweep", scenario, "--runs", &runs, "--no-png", "--out", out])
}

fn failed_runs_line(failed: u32, runs: u32, out: &Path) -> String {
    let summary = out.join("summary.json");
    format!("{failed} of {runs} runs failed (see {})", summary.display())
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmr-mpc-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const SCENARIO: &str = r#"
name = "tiny"
duration = 1.5
[plant]
delay = 1
torque_limit = 20.0
[plant.noise]
x = 0.01
phi = 0.01
omega = 0.05
[uncertainty]
m_c = { uniform = [0.7, 1.3] }
i_c = { normal = [1.0, 0.1] }
[uncertainty.initial]
phi = { uniform = [-0.05, 0.05] }
[uncertainty.success]
tube = 1.0
after = 1.0
"#;

#[test]
fn a_sweep_gives_the_same_runs_whatever_the_thread_count() {
    let dir = temp("jobs");
    let scenario = dir.join("tiny.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let mut csv = Vec::new();
    for jobs in ["1", "2"] {
        let out = dir.join(format!("jobs{jobs}"));
        let o = run(&[
            "sweep",
            scenario.to_str().unwrap(),
            "--runs",
            "5",
            "--seed",
            "3",
            "--jobs",
            jobs,
            "--no-png",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("| success rate |"), "{}", text(&o));
        for f in [
            "runs.csv",
            "summary.json",
            "config.toml",
            "worst.toml",
            "final_error.svg",
            "rmse.svg",
        ] {
            assert!(out.join(f).exists(), "{f} missing");
        }
        csv.push(std::fs::read_to_string(out.join("runs.csv")).unwrap());
        let summary = summary(&out);
        assert_eq!(summary["runs"], 5);
        assert_eq!(summary["success"]["tube"], 1.0);
        assert!(summary["success_rate"].as_f64().is_some());
    }
    assert_eq!(csv[0], csv[1]);
    let lines: Vec<&str> = csv[0].lines().collect();
    assert_eq!(lines.len(), 6, "header and five runs");
    assert!(lines[0].starts_with("run,m_c,i_c,initial.phi,noise_seed,success"));
    // The worst run can be repeated on its own.
    let worst = dir.join("jobs1").join("worst.toml");
    let o = run(&[
        "run",
        worst.to_str().unwrap(),
        "--no-png",
        "--out",
        dir.join("worst").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sweep_refuses_bad_arguments_with_exit_code_2() {
    let dir = temp("bad");
    let scenario = dir.join("tiny.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let s = scenario.to_str().unwrap();
    let out = dir.join("out");
    let o = run(&[
        "sweep",
        s,
        "--controller",
        "nope",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("nope"), "{}", text(&o));
    let long = dir.join("long.toml");
    std::fs::write(&long, SCENARIO.replace("after = 1.0", "after = 2.0")).unwrap();
    let o = run(&[
        "sweep",
        long.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("uncertainty.success.after"),
        "{}",
        text(&o)
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// A push that sends the state to infinity (1 MN for 1000 s, no torque or
/// speed limit): exit code 1, the log up to the failure kept, the summary
/// saying what failed and when.
#[test]
fn a_run_that_blows_up_fails_loudly_and_keeps_its_log() {
    let dir = temp("boom");
    let scenario = dir.join("boom.toml");
    std::fs::write(&scenario, common::BLOW_UP).unwrap();
    let out = dir.join("run");
    let o = run(&[
        "run",
        scenario.to_str().unwrap(),
        "--no-png",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("FAILED: state became NaN or infinite at step 22"));
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    assert_eq!(
        log.lines().count(),
        1 + 22,
        "header and the 22 steps before"
    );
    let summary = summary(&out);
    assert_eq!(summary["status"], "failed");
    assert_eq!(summary["metrics"]["completed"], false);
    let failure = summary["failure"].as_str().unwrap();
    assert!(
        failure.contains("state") && failure.contains("step 22"),
        "{failure}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A controller whose QP fails on every step (Clarabel on a weight of
/// 1e300) runs on its fallback input: a failed run, not a good RMSE.
const ON_FALLBACK: &str = "name = \"fallback\"\nduration = 3.0\n[controller.mpc]\n\
     solver = \"clarabel\"\nq_pos = 1e300\n[uncertainty.success]\nafter = 1.0\ntube = 10.0\n";

#[test]
fn a_run_on_the_fallback_input_fails() {
    let dir = temp("fallback");
    let scenario = dir.join("fallback.toml");
    std::fs::write(&scenario, ON_FALLBACK).unwrap();
    let out = dir.join("run");
    let o = run(&[
        "run",
        scenario.to_str().unwrap(),
        "--no-png",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o)
            .contains("FAILED: the QP failed and the fallback input was applied on 60 of 60 steps"),
        "{}",
        text(&o)
    );
    let summary = summary(&out);
    assert_eq!(summary["status"], "failed");
    assert_eq!(summary["metrics"]["qp_fallback_steps"], 60);
    assert!(summary["failure"]
        .as_str()
        .unwrap()
        .contains("more than the 10 % allowed"));
    std::fs::remove_dir_all(&dir).ok();
}

/// A sweep whose runs all fail: no run settles, so the statistics of the
/// settling time are over an empty set: null in summary.json, "-" printed;
/// the folder is written, and with every run failed the exit code is 1.
#[test]
fn statistics_over_no_runs_are_null_and_printed_as_a_dash() {
    let dir = temp("empty-stats");
    let scenario = dir.join("fallback.toml");
    std::fs::write(&scenario, ON_FALLBACK).unwrap();
    let out = dir.join("sweep");
    let o = sweep_into(&scenario, 2, &out);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&failed_runs_line(2, 2, &out)), "{err}");
    assert!(
        text(&o).contains("| settling_time (s) | 0 | - | - | - |"),
        "{}",
        text(&o)
    );
    let summary = summary(&out);
    assert_eq!(summary["successes"], 0);
    assert_eq!(summary["completed"], 0);
    let settling = summary["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == "settling_time")
        .unwrap();
    assert_eq!(settling["runs"], 0);
    for k in ["p50", "p95", "max"] {
        assert!(settling[k].is_null(), "{k}: {settling}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The push of `common::BLOW_UP` on a platform 1 to 1000 times as heavy:
/// the light draws blow up, the heavy ones complete (3 of 8 with seed 0).
/// Some failed runs are a result of a sweep: exit code 0, the count on
/// stderr naming the summary, and the folder written.
#[test]
fn a_sweep_with_some_failed_runs_counts_them_and_succeeds() {
    let dir = temp("some-fail");
    let scenario = dir.join("heavy.toml");
    let toml = format!(
        "{}[uncertainty]\nm_c = {{ uniform = [1.0, 1e3] }}\n[uncertainty.success]\nafter = 0.5\n",
        common::BLOW_UP
    );
    std::fs::write(&scenario, toml).unwrap();
    let out = dir.join("sweep");
    let o = sweep_into(&scenario, 8, &out);
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&failed_runs_line(3, 8, &out)), "{err}");
    let summary = summary(&out);
    assert_eq!(summary["completed"], 5);
    std::fs::remove_dir_all(&dir).ok();
}
