//! Unit tests of the figure module: files written, odd input, scales and
//! dashes.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use super::draw::dash_pieces;
use super::scale::{
    equalize, extent, format_tick, nice_step, padded_range, ticks_with_step, TickFormat,
};
use super::style::FIGURE_SIZE;
use super::*;

/// A fresh directory under the system temp dir.
fn temp_dir(tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let dir = std::env::temp_dir().join(format!(
        "wmr-mpc-plot-{tag}-{}-{nanos}-{n}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn assert_png(path: &Path, size: (u32, u32)) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    let w = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
    let h = u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
    assert_eq!((w, h), size);
}

#[test]
fn writes_svg_and_png_with_labels() {
    let dir = temp_dir("basic");
    let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.05).collect();
    let e: Vec<f64> = t.iter().map(|t| 0.5 * (-t).exp()).collect();
    let r: Vec<f64> = t.iter().map(|_| 0.0).collect();
    let fig = Figure {
        title: "Tracking error",
        x_label: "time [s]",
        y_label: "position error [m]",
        series: vec![
            Series::solid("error", &t, &e),
            Series::dashed("zero", &t, &r),
        ],
        equal_aspect: false,
    };
    write_figure(&fig, &dir, "error", true).unwrap();
    let svg = read(&dir.join("error.svg"));
    assert!(svg.starts_with("<svg"));
    for label in [
        "Tracking error",
        "time [s]",
        "position error [m]",
        "error",
        "zero",
    ] {
        assert!(svg.contains(label), "SVG lacks {label:?}");
    }
    assert!(svg.contains("DejaVu Sans"));
    assert_png(&dir.join("error.png"), FIGURE_SIZE);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn svg_only_when_png_is_false() {
    let dir = temp_dir("svgonly");
    let x = [0.0, 1.0, 2.0];
    let fig = Figure {
        title: "t",
        x_label: "x [m]",
        y_label: "y [m]",
        series: vec![Series::points("samples", &x, &x)],
        equal_aspect: true,
    };
    write_figure(&fig, &dir, "pts", false).unwrap();
    assert!(dir.join("pts.svg").exists());
    assert!(!dir.join("pts.png").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn empty_and_nan_series_do_not_panic() {
    let dir = temp_dir("empty");
    let nan = [f64::NAN, f64::NAN, f64::INFINITY];
    let x = [0.0, 1.0, 2.0];
    let fig = Figure {
        title: "Nothing to see",
        x_label: "x [m]",
        y_label: "y [m]",
        series: vec![
            Series::solid("all NaN", &x, &nan),
            Series::dashed("empty", &[], &[]),
            Series::points("", &nan, &x),
        ],
        equal_aspect: true,
    };
    write_figure(&fig, &dir, "empty", true).unwrap();
    let svg = read(&dir.join("empty.svg"));
    assert!(svg.contains("no finite data"));
    assert!(svg.contains("all NaN (no data)"));
    assert_png(&dir.join("empty.png"), FIGURE_SIZE);

    // No series at all, and no panels at all.
    let bare = Figure {
        title: "",
        x_label: "",
        y_label: "",
        series: vec![],
        equal_aspect: false,
    };
    write_figure(&bare, &dir, "bare", true).unwrap();
    write_panels("no panels", &[], &dir, "nopanels", true).unwrap();
    assert!(read(&dir.join("nopanels.svg")).contains("no panels"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn odd_inputs_do_not_panic() {
    let dir = temp_dir("odd");
    let x = [0.0, 1.0, f64::NAN, 3.0, 4.0, 5.0];
    let y = [1.0, f64::NEG_INFINITY, 2.0, 2.0, f64::MAX, -f64::MAX];
    let c = [3.0; 6];
    let tiny = [1e-300, 2e-300, 3e-300];
    let one = [7.0];
    let fig = Figure {
        title: "odd <&> \"input\"",
        x_label: "x",
        y_label: "y",
        series: vec![
            Series::solid("huge", &x, &y),
            Series::dashed("constant", &x, &c),
            Series::solid("tiny", &tiny, &tiny),
            Series::solid("single point", &one, &one),
            Series::points("mismatched", &x, &one),
        ],
        equal_aspect: true,
    };
    write_figure(&fig, &dir, "odd", true).unwrap();
    let mut f2 = fig.clone();
    f2.equal_aspect = false;
    write_figure(&f2, &dir, "odd2", true).unwrap();
    assert!(read(&dir.join("odd.svg")).contains("odd &lt;&amp;&gt;"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn panels_share_x_and_long_series_are_fine() {
    let dir = temp_dir("panels");
    let n = 100_000;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let noisy: Vec<f64> = t
        .iter()
        .enumerate()
        .map(|(i, t)| (3.0 * t).sin() + 0.3 * ((i * 7919 % 1000) as f64 / 1000.0 - 0.5))
        .collect();
    let smooth: Vec<f64> = t.iter().map(|t| (0.5 * t).cos()).collect();
    let top = Figure {
        title: "wheel torques",
        x_label: "time [s]",
        y_label: "torque [N m]",
        series: vec![
            Series::solid("left", &t, &noisy),
            Series::solid("right", &t, &smooth),
        ],
        equal_aspect: false,
    };
    let bottom = Figure {
        title: "wheel speeds",
        x_label: "time [s]",
        y_label: "speed [rad/s]",
        series: vec![Series::dashed("reference", &t, &smooth)],
        equal_aspect: false,
    };
    let start = std::time::Instant::now();
    write_panels("Actuation", &[top, bottom], &dir, "act", true).unwrap();
    assert!(start.elapsed().as_secs() < 60);
    let svg = read(&dir.join("act.svg"));
    for label in [
        "Actuation",
        "wheel torques",
        "torque [N m]",
        "speed [rad/s]",
        "time [s]",
    ] {
        assert!(svg.contains(label), "SVG lacks {label:?}");
    }
    // The 10⁵-point series are reduced to a few points per pixel column.
    assert!(svg.len() < 2_000_000, "SVG is {} bytes", svg.len());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn equal_aspect_gives_equal_units_per_pixel() {
    let (x, y) = equalize((-1.0, 1.0), (-1.0, 1.0), 800.0, 400.0);
    let ux = (x.1 - x.0) / 800.0;
    let uy = (y.1 - y.0) / 400.0;
    assert!((ux - uy).abs() < 1e-12);
    assert!(x.0 <= -1.0 && x.1 >= 1.0 && y.0 <= -1.0 && y.1 >= 1.0);
}

#[test]
fn ticks_and_ranges() {
    assert_eq!(nice_step(0.3), 0.5);
    assert_eq!(nice_step(0.07), 0.1);
    assert_eq!(nice_step(2.2), 2.5);
    assert_eq!(ticks_with_step(-0.1, 1.05, 0.5), vec![0.0, 0.5, 1.0]);
    assert_eq!(format_tick(-0.5, TickFormat::Fixed(1)), "\u{2212}0.5");
    assert_eq!(format_tick(0.0, TickFormat::Fixed(2)), "0.00");
    assert_eq!(padded_range(None), (0.0, 1.0));
    let (lo, hi) = padded_range(Some((2.0, 2.0)));
    assert!(lo < 2.0 && hi > 2.0);
    let (lo, hi) = padded_range(Some((-1e300, 1e300)));
    assert!(lo.is_finite() && hi.is_finite());
    assert_eq!(
        extent([f64::NAN, 1.0, f64::INFINITY, -2.0].into_iter()),
        Some((-2.0, 1.0))
    );
    assert_eq!(extent([f64::NAN].into_iter()), None);
}

#[test]
fn dashes_follow_the_path() {
    let line = [(0, 0), (100, 0)];
    let pieces = dash_pieces(&line, 10.0, 5.0);
    assert_eq!(pieces.len(), 7);
    assert_eq!(pieces[0], vec![(0, 0), (10, 0)]);
    assert_eq!(pieces[1], vec![(15, 0), (25, 0)]);
    assert!(dash_pieces(&[(3, 3)], 10.0, 5.0).is_empty());
}

#[test]
fn reports_unwritable_directory() {
    let dir = temp_dir("unwritable");
    let file = dir.join("not-a-dir");
    std::fs::write(&file, b"x").unwrap();
    let fig = Figure {
        title: "",
        x_label: "",
        y_label: "",
        series: vec![],
        equal_aspect: false,
    };
    let err = write_figure(&fig, &file, "f", false).unwrap_err();
    assert!(format!("{err:#}").contains("not-a-dir"), "{err:#}");
    std::fs::remove_dir_all(&dir).ok();
}
