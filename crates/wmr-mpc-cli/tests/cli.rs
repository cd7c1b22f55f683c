//! The command line end to end: the run folder, and clear errors with exit
//! code 2 and no output folder for bad input.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wmr-mpc"))
}

/// A fresh temporary folder for one test.
fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmr-mpc-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run wmr-mpc")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Nothing but the given scenario file is left in `dir`.
fn only_file_left(dir: &Path, file: &Path) {
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p != file)
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn run_writes_every_file_of_the_run_folder() {
    let dir = temp("run");
    let out = dir.join("paper");
    let scenario = dir.join("short.toml");
    std::fs::write(&scenario, "name = \"short\"\nduration = 3.0\n").unwrap();
    let o = run(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--animate",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "horizon.svg",
        "horizon.png",
        "animation.gif",
        "config.toml",
        "log.csv",
        "summary.json",
        "path.svg",
        "path.png",
        "error.svg",
        "error.png",
        "torques.svg",
        "torques.png",
    ] {
        let p = out.join(f);
        assert!(
            p.metadata().map(|m| m.len() > 0).unwrap_or(false),
            "{f} missing or empty"
        );
    }
    assert!(!out.join("speed.svg").exists(), "a circle has no time law");
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    let header = log.lines().next().unwrap();
    for col in [
        "t",
        "x_c",
        "y_c",
        "phi",
        "theta_r",
        "theta_l",
        "omega_r",
        "omega_l",
        "tau_r",
        "tau_l",
        "x_p",
        "y_p",
        "x_ref",
        "y_ref",
        "e_x",
        "e_y",
        "v_x",
        "v_y",
        "solve_us",
        "qp_status",
    ] {
        assert!(header.split(',').any(|c| c == col), "column {col} missing");
    }
    assert_eq!(log.lines().count(), 1 + 60, "header plus 60 steps");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["metrics"]["steps"], 60);
    assert_eq!(summary["metrics"]["completed"], true);
    // The resolved config reproduces the scenario.
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(config.contains("duration = 3.0"), "{config}");
    let again = dir.join("again");
    let o = run(&[
        "run",
        out.join("config.toml").to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(again.join("config.toml")).unwrap(),
        config
    );
    // Running again into the same folder replaces it.
    let o = run(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-png",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!out.join("path.png").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// Bad scenarios: exit code 2, a message naming the field and the value, no
/// panic, no output folder.
#[test]
fn bad_scenarios_fail_cleanly() {
    let cases: &[(&str, &str, &[&str])] = &[
        ("syntax", "[robot\nm_c = 1", &["TOML", "line 1"]),
        (
            "unknown-key",
            "[robot]\nmass = 30.0",
            &["unknown field", "mass"],
        ),
        (
            "negative-mass",
            "[robot]\nm_c = -30.0",
            &["robot.m_c", "-30"],
        ),
        ("zero-radius", "[robot]\nr = 0.0", &["robot.r", "0"]),
        (
            "singular-point",
            "[controller.output_point]\nx_r = -0.3",
            &["x_r", "-0.3", "singular"],
        ),
        (
            "horizon-zero",
            "[controller.mpc]\nhorizon = 0",
            &["controller.mpc.horizon", "0"],
        ),
        (
            "dt-zero",
            "[controller.mpc]\ndt = 0.0",
            &["controller.mpc.dt", "0"],
        ),
        (
            "dt-negative",
            "[controller.mpc]\ndt = -1.0",
            &["controller.mpc.dt", "-1"],
        ),
        (
            "a-max",
            "[controller.mpc]\na_max = 0.0",
            &["controller.mpc.a_max", "0"],
        ),
        ("nan", "[robot]\nd = nan", &["robot.d", "NaN"]),
        ("wrong-type", "[robot]\nm_c = \"heavy\"", &["m_c", "heavy"]),
    ];
    for (name, body, needles) in cases {
        let dir = temp(name);
        let file = dir.join("bad.toml");
        std::fs::write(&file, body).unwrap();
        let out = dir.join("out");
        let o = run(&[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let msg = text(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {msg}");
        assert!(!msg.contains("panicked"), "{name}: {msg}");
        for n in *needles {
            assert!(msg.contains(n), "{name}: message lacks {n:?}: {msg}");
        }
        assert!(!out.exists(), "{name}: output folder left behind");
        only_file_left(&dir, &file);
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn missing_file_fails_cleanly() {
    let dir = temp("missing");
    let out = dir.join("out");
    let o = run(&[
        "run",
        dir.join("nope.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("nope.toml") && msg.contains("cannot read"),
        "{msg}"
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// The compare grid gives the same numbers with one thread and with two
/// (compute-time columns aside).
#[test]
fn compare_is_deterministic_across_thread_counts() {
    let dir = temp("compare");
    let scenario = dir.join("short.toml");
    std::fs::write(&scenario, "name = \"short\"\nduration = 2.0\n").unwrap();
    let mut tables = Vec::new();
    for jobs in ["1", "2"] {
        let out = dir.join(format!("cmp{jobs}"));
        let o = run(&[
            "compare",
            "--scenarios",
            scenario.to_str().unwrap(),
            "--jobs",
            jobs,
            "--no-png",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let keep: Vec<usize> = (0..header.len())
            .filter(|&i| !header[i].starts_with("compute"))
            .collect();
        let rows: Vec<String> = csv
            .lines()
            .map(|l| {
                let cells: Vec<&str> = l.split(',').collect();
                keep.iter().map(|&i| cells[i]).collect::<Vec<_>>().join(",")
            })
            .collect();
        assert!(rows.len() > 5, "one row per controller");
        tables.push(rows);
    }
    assert_eq!(tables[0], tables[1]);
    std::fs::remove_dir_all(&dir).ok();
}

/// A compare whose run fails (one of two: the 1 MN push of
/// `common::BLOW_UP`): the results are written, stderr names the failed
/// run and why, and the exit code is 1 (it used to be 0).
#[test]
fn a_compare_with_a_failed_run_names_it_and_exits_with_code_1() {
    let dir = temp("compare-fail");
    let (short, boom) = (dir.join("short.toml"), dir.join("boom.toml"));
    std::fs::write(&short, "name = \"short\"\nduration = 2.0\n").unwrap();
    std::fs::write(&boom, common::BLOW_UP).unwrap();
    let list = format!("{},{}", short.display(), boom.display());
    let out = dir.join("cmp");
    let o = run(&[
        "compare",
        "--scenarios",
        &list,
        "--controllers",
        "fl-pd",
        "--no-png",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("failed: fl-pd on boom: state became NaN or infinite at step 22"),
        "{err}"
    );
    assert!(!err.contains("on short"), "short completed: {err}");
    assert!(err.contains("1 of 2 runs failed (see "), "{err}");
    for f in [
        "results.md",
        "results.csv",
        "results.json",
        "short-paths.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("FAILED: state became NaN"), "{md}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_closed_pipe_on_standard_output_is_not_a_panic() {
    // `wmr-mpc run | head -0`: the reader is gone before anything is written.
    let dir = temp("pipe");
    let out = dir.join("run");
    let scenario = dir.join("short.toml");
    std::fs::write(&scenario, "name = \"short\"\nduration = 1.0\n").unwrap();
    let mut child = bin()
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-png",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.join("summary.json").is_file());
}

/// A run on an untimed path draws its time law (`speed.svg`); the figure
/// holds the three curves.
#[test]
fn a_path_run_draws_its_speed_profile() {
    let dir = temp("speed");
    let out = dir.join("run");
    let scenario = dir.join("path.toml");
    std::fs::write(
        &scenario,
        "duration = 4.0\n[reference]\nkind = \"path\"\n\
         points = [[2.2, 0.0], [2.2, 1.0], [1.5, 2.0], [0.0, 2.2]]\n",
    )
    .unwrap();
    let o = run(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let svg = std::fs::read_to_string(out.join("speed.svg")).unwrap();
    for label in [
        "limit U(s)",
        "fastest profile",
        "followed (smoothed)",
        "arc length s (m)",
    ] {
        assert!(svg.contains(label), "{label} missing");
    }
    assert!(out.join("speed.png").exists());
}

/// Points that pass validation but that no spline fits (here a cusp) are
/// bad input for every command: exit code 2 naming the scenario file, not
/// a compare table or a sweep of failed runs with exit code 0.
#[test]
fn a_path_no_spline_fits_is_bad_input_for_every_command() {
    let dir = temp("cusp");
    no_spline_fits(
        &dir,
        "[reference]\nkind = \"path\"\npoints = [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]\n",
        "",
        "between points 1 and 2: space the points more evenly\n",
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The same for a replan's path read from a file: refused before any
/// output is written (it used to fail the run at the replan, exit code 1,
/// and compare and sweep reported failed runs), naming the file's rows.
#[test]
fn a_replan_path_no_spline_fits_is_bad_input_for_every_command() {
    let dir = temp("replan-cusp");
    std::fs::write(dir.join("cusp.csv"), "x,y\n0,0\n1,0\n0,0\n").unwrap();
    no_spline_fits(
        &dir,
        "[reference]\nkind = \"circle\"\n[[reference.replan]]\nat = 0.5\nkind = \"path\"\n\
         file = \"cusp.csv\"\n",
        &format!(
            "reference.replan[0]: {}, rows 2 and 3 (lines 3 and 4) = (1, 0) and (0, 0)",
            dir.join("cusp.csv").display()
        ),
        "between these rows: space the points more evenly\n",
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Runs `run`, `compare` and `sweep` on a 1 s scenario with `reference`
/// in `dir`: each exits with code 2 naming the file, the cusp, `field`
/// and `ending` (the path file, if any), and leaves nothing but the
/// scenario (and its path files).
fn no_spline_fits(dir: &Path, reference: &str, field: &str, ending: &str) {
    let scenario = dir.join("cusp.toml");
    std::fs::write(
        &scenario,
        format!("name = \"cusp\"\nduration = 1.0\n{reference}[uncertainty.success]\nafter = 0.5\n"),
    )
    .unwrap();
    let before: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let s = scenario.to_str().unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    for args in [
        vec!["run", s, "--out", o],
        vec![
            "compare",
            "--scenarios",
            s,
            "--controllers",
            "fl-pd",
            "--out",
            o,
        ],
        vec!["sweep", s, "--runs", "2", "--out", o],
    ] {
        let r = run(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", text(&r));
        let msg = text(&r);
        assert!(
            msg.contains(&format!("invalid scenario {s}: {field}")),
            "{msg}"
        );
        assert!(msg.contains("a cusp"), "{msg}");
        assert!(msg.contains(ending), "{msg}");
        let mut left: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        left.sort();
        let mut want = before.clone();
        want.sort();
        assert_eq!(left, want, "{args:?}: left behind");
    }
}
