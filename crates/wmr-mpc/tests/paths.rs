//! Path references in the closed loop and in scenario files: the paper's
//! circle sampled at 10 Hz and read back from a CSV file gives the same run
//! as the analytic circle; a path that ends makes the robot stop there; a
//! scenario with a `file` resolves it relative to its folder, and the
//! resolved scenario is self-contained.

use wmr_mpc::feedback::FeedbackLinearization;
use wmr_mpc::metrics::Metrics;
use wmr_mpc::model::RobotModel;
use wmr_mpc::reference::{Circle, PathSource, Reference, ReferenceSpec};
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::Simulation;

fn run(s: &Scenario) -> Simulation {
    s.simulate().unwrap()
}

/// A fresh temporary folder for one test.
fn folder(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("wmr-mpc-paths-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The paper's circle sampled every 0.1 s from 0 to 32 s (the horizon
/// reads 1 s past the 30 s run), as the CSV text a logger would write.
fn circle_csv() -> String {
    let c = Circle {
        center: nalgebra::Vector2::zeros(),
        radius: 2.0,
        rate: 1.0,
        phase: 0.0,
    };
    let mut text = String::from("t,x,y\n");
    for k in 0..=320 {
        let t = k as f64 * 0.1;
        let p = c.sample(t).position;
        text.push_str(&format!("{t},{},{}\n", p[0], p[1]));
    }
    text
}

/// The check of issue 10: output point within 1 mm of the analytic run over
/// the whole 30 s, last-5-s error below 1 mm. Measured: 5.7e-7 m apart at
/// most, last-5-s error 1.6e-4 m (the analytic run's).
#[test]
fn sampled_circle_gives_the_analytic_closed_loop() {
    let dir = folder("circle");
    std::fs::write(dir.join("circle.csv"), circle_csv()).unwrap();
    std::fs::write(
        dir.join("circle.toml"),
        "[reference]\nkind = \"path\"\nfile = \"circle.csv\"\n",
    )
    .unwrap();
    let sampled = Scenario::load(dir.join("circle.toml")).unwrap();
    let analytic = run(&Scenario::default());
    let from_path = run(&sampled);
    assert_eq!(analytic.records.len(), from_path.records.len());
    let apart = analytic
        .records
        .iter()
        .zip(&from_path.records)
        .map(|(a, b)| (a.point - b.point).norm())
        .fold(0.0, f64::max);
    let m = Metrics::of(&from_path);
    eprintln!("apart {apart:e} m, last 5 s {:e} m", m.max_error_last_5s);
    assert!(m.completed);
    assert!(apart < 1e-3, "output points {apart} m apart");
    assert!(
        m.max_error_last_5s < 1e-3,
        "last-5-s error {} m",
        m.max_error_last_5s
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The shipped `path-waypoints` (an untimed path, default `fl-mpc` with the
/// paper's weights) ends at 19.2 s; at 30 s the robot stands at the last
/// waypoint: error below 1 cm, output-point speed below 1 cm/s. Measured:
/// 0.23 mm and 0.02 mm/s.
#[test]
fn a_path_that_ends_makes_the_robot_stop_there() {
    let s = Scenario::preset("path-waypoints").unwrap();
    let reference = s.build_reference().unwrap();
    let sim = run(&s);
    let last = sim.records.last().unwrap();
    let end = reference.sample(1e9).position;
    assert_eq!(last.reference, end, "the reference has reached the end");
    let measure = FeedbackLinearization::new(
        RobotModel::new(s.plant_params()).unwrap(),
        s.controller.output_point,
    )
    .unwrap();
    let speed = measure.output_velocity(&last.state).norm();
    let error = (last.point - end).norm();
    eprintln!("final error {error:e} m, speed {speed:e} m/s");
    assert!(Metrics::of(&sim).completed);
    assert!(error < 0.01, "final error {error} m");
    assert!(speed < 0.01, "final speed {speed} m/s");
}

/// `file` is relative to the scenario's folder, not the working directory;
/// the resolved scenario holds the points and loads from anywhere to the
/// same scenario (what `wmr-mpc run config.toml` relies on).
#[test]
fn file_resolves_relative_to_the_scenario_and_inlines() {
    let dir = folder("resolve");
    std::fs::create_dir_all(dir.join("plans")).unwrap();
    std::fs::write(
        dir.join("plans/p.csv"),
        "x,y,speed\n0,0,1\n1,0,0.5\n2,1,1\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("plans/s.toml"),
        "[reference]\nkind = \"path\"\nfile = \"p.csv\"\n[reference.limits]\nspeed = 0.7\n",
    )
    .unwrap();
    let s = Scenario::load(dir.join("plans/s.toml")).unwrap();
    let ReferenceSpec::Path(p) = &s.reference.spec else {
        panic!("a path")
    };
    let PathSource::Points(table) = &p.source else {
        panic!("the file is inlined")
    };
    assert_eq!(
        table.rows,
        vec![
            vec![0.0, 0.0, 1.0],
            vec![1.0, 0.0, 0.5],
            vec![2.0, 1.0, 1.0]
        ]
    );
    assert_eq!(p.limits.unwrap().speed, 0.7);
    assert_eq!(p.limits.unwrap().acceleration, 0.5, "defaults filled in");
    let text = s.to_toml();
    assert!(!text.contains("p.csv"), "{text}");
    std::fs::write(dir.join("config.toml"), &text).unwrap();
    let again = Scenario::load(dir.join("config.toml")).unwrap();
    assert_eq!(again.reference, s.reference);
    assert_eq!(
        again.to_toml(),
        text,
        "the resolved scenario is a fixed point"
    );
    assert_eq!(Scenario::from_toml(&text).unwrap(), again);
    std::fs::remove_dir_all(&dir).ok();
}

/// A path file that cannot be read: the error names the setting and the
/// file, and keeps the I/O error's kind (the Python package raises the
/// `OSError` of it), for the reference's file and for a replan's.
#[test]
fn an_unreadable_path_file_keeps_its_kind() {
    let dir = folder("unreadable");
    std::fs::create_dir_all(dir.join("adir")).unwrap();
    let replan = "duration = 2.0\n[reference]\nkind = \"circle\"\n[[reference.replan]]\n\
                  at = 1.0\nkind = \"path\"\n";
    for (text, field, file, want) in [
        (
            "[reference]\nkind = \"path\"\n".to_string(),
            "reference.file",
            "nope.csv",
            std::io::ErrorKind::NotFound,
        ),
        (
            replan.to_string(),
            "reference.replan[0].file",
            "nope.csv",
            std::io::ErrorKind::NotFound,
        ),
        (
            replan.to_string(),
            "reference.replan[0].file",
            "adir",
            std::io::ErrorKind::IsADirectory,
        ),
    ] {
        std::fs::write(dir.join("s.toml"), format!("{text}file = \"{file}\"\n")).unwrap();
        let e = Scenario::load(dir.join("s.toml")).unwrap_err();
        let wmr_mpc::Error::FileUnreadable {
            field: f,
            value,
            path,
            kind,
            ..
        } = &e
        else {
            panic!("{e:?}")
        };
        assert_eq!(
            (f.as_str(), value.as_str(), *kind),
            (field, format!("{file:?}").as_str(), want)
        );
        assert_eq!(path, &dir.join(file).display().to_string());
        let shown = format!(
            "{field} = \"{file}\": cannot read {}: ",
            dir.join(file).display()
        );
        assert!(e.to_string().starts_with(&shown), "{e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The speed profile a figure draws: the shipped path's, under its limits
/// (speed 1 m/s, wheels 8 rad/s), from rest to rest along the whole path.
#[test]
fn the_profile_of_a_scenario_path() {
    let s = Scenario::preset("path-waypoints").unwrap();
    let path = s.build_path().unwrap().expect("a path reference");
    let p = path.profile().expect("untimed");
    let pts = p.samples(0.05);
    let first = pts[0];
    let last = pts[pts.len() - 1];
    assert_eq!((first.arc_length, first.speed), (0.0, 0.0));
    assert!((last.arc_length - path.length()).abs() < 1e-12 && last.speed == 0.0);
    let top = pts.iter().map(|q| q.speed).fold(0.0, f64::max);
    assert!(top <= 1.0 + 1e-9 && top > 0.99, "top speed {top}");
    assert!(Scenario::default().build_path().unwrap().is_none());
}

/// The shipped preset and its file load alike (the preset reads its CSV
/// from the embedded copy).
#[test]
fn preset_and_file_agree() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/path-waypoints.toml");
    assert_eq!(
        Scenario::load(dir).unwrap(),
        Scenario::preset("path-waypoints").unwrap()
    );
}

/// Inline points: `[x, y]` rows are untimed (with default limits), `[t, x,
/// y]` rows timed; the keys of the errors.
#[test]
fn inline_points_and_their_errors() {
    let s =
        Scenario::from_toml("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0], [1.0, 0.0]]\n")
            .unwrap();
    let ReferenceSpec::Path(p) = &s.reference.spec else {
        panic!()
    };
    assert!(p.limits.is_some());
    let s = Scenario::from_toml(
        "[reference]\nkind = \"path\"\npoints = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]]\n",
    )
    .unwrap();
    let ReferenceSpec::Path(p) = &s.reference.spec else {
        panic!()
    };
    assert!(p.limits.is_none());
    let err = |text: &str| Scenario::from_toml(text).unwrap_err().to_string();
    let e = err("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]]\n[reference.limits]\nspeed = 1.0\n");
    assert!(e.contains("reference.limits, reference.columns"), "{e}");
    let e = err("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0], [0.0, 0.0]]\n");
    assert!(e.contains("reference.points[1] = (0, 0): repeats"), "{e}");
    let e = err("[reference]\nkind = \"path\"\nfile = \"p.csv\"\n");
    assert!(
        e.contains("reference.file = \"p.csv\": is read by Scenario::load"),
        "{e}"
    );
    let e = err("[reference]\nkind = \"path\"\ncolumns = [\"x\", \"z\"]\npoints = []\n");
    assert!(e.contains("unknown variant `z`"), "{e}");
    let e = err("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0, 0.0, 1.0]]\n");
    assert!(e.contains("reference.points[0] has 4 values"), "{e}");
}
