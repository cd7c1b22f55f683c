//! Tests of the figure module: files, odd input, ticks, legend, decimation.

use std::path::{Path, PathBuf};

use super::chart::{equalize, plan, Spec};
use super::decimate::{decimate, finite_runs, Map, P};
use super::style::{Pen, TITLE};
use super::*;

/// A fresh directory under the system temp dir.
fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmr-mpc-plot-{tag}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Width and height from a PNG header.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

fn fig<'a>(series: Vec<Series<'a>>, equal_aspect: bool) -> Figure<'a> {
    Figure {
        title: "a title",
        x_label: "x (m)",
        y_label: "y (m)",
        series,
        equal_aspect,
    }
}

#[test]
fn writes_svg_and_png_with_labels() {
    let dir = temp_dir("basic");
    let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.05).collect();
    let e: Vec<f64> = t.iter().map(|t| 0.5 * (-t).exp()).collect();
    let zero = vec![0.0; t.len()];
    let f = fig(
        vec![
            Series::solid("error", &t, &e),
            Series::dashed("zero", &t, &zero),
        ],
        false,
    );
    write_figure(&f, &dir, "error", true).unwrap();
    let svg = read(&dir.join("error.svg"));
    assert!(svg.starts_with("<svg width=\"1000\" height=\"750\" viewBox=\"0 0 4000 3000\""));
    for label in [
        "a title",
        "x (m)",
        "y (m)",
        "\nerror\n",
        "\nzero\n",
        "DejaVu Sans",
    ] {
        assert!(svg.contains(label), "SVG lacks {label:?}");
    }
    // Text is only drawn with the embedded font (no other is registered),
    // so a written PNG means the font was found.
    assert_eq!(png_size(&dir.join("error.png")), (1000, 750));
    write_figure(&f, &dir, "svg-only", false).unwrap();
    assert!(dir.join("svg-only.svg").exists() && !dir.join("svg-only.png").exists());
    write_grid("grid", &[f.clone(), f.clone(), f], 2, &dir, "grid", true).unwrap();
    assert_eq!(
        read(&dir.join("grid.svg")).matches("\na title\n").count(),
        3
    );
}

#[test]
fn odd_input_does_not_panic() {
    let dir = temp_dir("odd");
    let x = [0.0, 1.0, f64::NAN, 3.0, 4.0, 5.0];
    let y = [1.0, f64::NEG_INFINITY, 2.0, 2.0, f64::MAX, -f64::MAX];
    let (nan, tiny, one) = ([f64::NAN; 3], [1e-300, 2e-300, 3e-300], [7.0]);
    let series = vec![
        Series::solid("huge", &x, &y),
        Series::dashed("constant", &x, &[3.0; 6]),
        Series::solid("tiny", &tiny, &tiny),
        Series::solid("single point", &one, &one),
        Series::points("mismatched", &x, &one),
        Series::solid("all NaN", &x, &nan),
        Series::dashed("empty", &[], &[]),
    ];
    for equal in [false, true] {
        let mut f = fig(series.clone(), equal);
        f.title = "odd <&> \"input\"";
        write_figure(&f, &dir, "odd", true).unwrap();
    }
    let svg = read(&dir.join("odd.svg"));
    assert!(svg.contains("odd &lt;&amp;&gt;") && svg.contains("all NaN (no data)"));
    write_figure(
        &fig(vec![Series::solid("nan", &nan, &nan)], true),
        &dir,
        "none",
        true,
    )
    .unwrap();
    assert!(read(&dir.join("none.svg")).contains("no finite data to plot"));
    write_panels("no panels", &[], &dir, "nopanels", true).unwrap();
    assert!(read(&dir.join("nopanels.svg")).contains("no panels"));
}

#[test]
fn long_series_make_small_files() {
    let dir = temp_dir("long");
    // 10⁶ samples: a noisy signal, and 200 laps of a circle.
    let n = 1_000_000usize;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let noisy: Vec<f64> = (0..n)
        .map(|i| (3e-3 * i as f64).sin() + ((i * 7919) % 1000) as f64 * 3e-4)
        .collect();
    let (cx, cy): (Vec<f64>, Vec<f64>) =
        t.iter().map(|t| ((1.3 * t).cos(), (1.3 * t).sin())).unzip();
    let top = fig(vec![Series::solid("noisy", &t, &noisy)], false);
    write_panels("panels", &[top.clone(), top], &dir, "noisy", true).unwrap();
    write_figure(
        &fig(vec![Series::solid("laps", &cx, &cy)], true),
        &dir,
        "laps",
        true,
    )
    .unwrap();
    let size = |f: &str| std::fs::metadata(dir.join(f)).unwrap().len();
    assert!(size("noisy.svg") < 1_500_000, "{} bytes", size("noisy.svg"));
    assert!(size("laps.svg") < 100_000, "{} bytes", size("laps.svg"));
}

/// Distance from `p` to segment `a`–`b`.
fn distance(p: P, a: P, b: P) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let f = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - a.0 - f * dx).hypot(p.1 - a.1 - f * dy)
}

#[test]
fn decimation_keeps_the_picture() {
    let map = Map {
        x: (-1.5, 1.5),
        y: (-1.5, 1.5),
        w: 600.0,
        h: 600.0,
    };
    // A spiral converging on the unit circle: 50 laps, 4000 samples each.
    let run: Vec<P> = (0..200_000)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 4000.0;
            let r = 1.0 + 0.3 * (-a / 20.0).exp();
            (r * a.cos(), r * a.sin())
        })
        .collect();
    let kept = decimate(std::slice::from_ref(&run), &map, 1.0);
    // The 30 laps after the 20th are within a pixel of the earlier ones:
    // they add a few samples, not their 30 × 4000.
    let count = |runs: &[Vec<P>]| runs.iter().map(Vec::len).sum::<usize>();
    let first = decimate(&[run[..80_000].to_vec()], &map, 1.0);
    assert!(
        count(&kept) < count(&first) + 1000,
        "{} > {} + 1000",
        count(&kept),
        count(&first)
    );
    let px: Vec<Vec<P>> = kept
        .iter()
        .map(|r| r.iter().map(|&p| map.px(p)).collect())
        .collect();
    // Every sample lies within 1.5 px of a kept segment (or sample).
    for &p in run.iter().step_by(97) {
        let p = map.px(p);
        let near = px.iter().any(|r| match r.as_slice() {
            [q] => distance(p, *q, *q) <= 1.5,
            r => r.windows(2).any(|s| distance(p, s[0], s[1]) <= 1.5),
        });
        assert!(near, "sample at {p:?} px is not drawn");
    }
    // A noisy time series keeps its extremes.
    let x: Vec<f64> = (0..100_000).map(|i| i as f64).collect();
    let y: Vec<f64> = (0..100_000).map(|i| ((i * 7919) % 1013) as f64).collect();
    let runs = finite_runs(&x, &y);
    let map = Map {
        x: (0.0, 1e5),
        y: (0.0, 1013.0),
        w: 900.0,
        h: 600.0,
    };
    let kept = decimate(&runs, &map, 1.0);
    let ys: Vec<f64> = kept.iter().flatten().map(|p| p.1).collect();
    assert!(ys.len() <= 4 * 900 + 4);
    assert_eq!(ys.iter().copied().fold(f64::NAN, f64::max), 1012.0);
    assert_eq!(ys.iter().copied().fold(f64::NAN, f64::min), 0.0);
}

#[test]
fn equal_aspect_has_square_units_and_grid() {
    let (x, y) = equalize((-1.0, 1.0), (-1.0, 1.0), 800.0, 400.0);
    assert!(((x.1 - x.0) / 800.0 - (y.1 - y.0) / 400.0).abs() < 1e-12);
    let (a, b) = ([0.0, 7.0, 3.0], [0.0, 1.0, -2.0]);
    let f = fig(vec![Series::solid("path", &a, &b)], true);
    let spec = Spec::new(&f, TITLE);
    let lay = plan(&spec, (4000, 3000), &Pen { svg: true, s: 4.0 });
    let units = |r: (f64, f64), len: f64| (r.1 - r.0) / len;
    let (ux, uy) = (units(lay.x.range, lay.map.w), units(lay.y.range, lay.map.h));
    assert!((ux - uy).abs() < 1e-9 * ux, "{ux} vs {uy} per pixel");
    assert_eq!(lay.x.label(1.0), lay.y.label(1.0));
    let spacing = |t: &[f64]| t[1] - t[0];
    assert_eq!(spacing(&lay.x.ticks), spacing(&lay.y.ticks));
}

#[test]
fn legend_hides_no_data() {
    // A series filling the top half, and one the bottom-left corner: the
    // legend goes bottom right; with every place busy, head-room is added.
    let x: Vec<f64> = (0..=100).map(f64::from).collect();
    let (high, low) = (
        vec![10.0; 101],
        x.iter()
            .map(|v| if *v < 50.0 { 0.0 } else { 10.0 })
            .collect::<Vec<_>>(),
    );
    let f = fig(
        vec![
            Series::solid("high", &x, &high),
            Series::solid("low", &x, &low),
        ],
        false,
    );
    let lay = plan(
        &Spec::new(&f, TITLE),
        (1000, 750),
        &Pen { svg: false, s: 1.0 },
    );
    let (lx, ly) = lay.legend.unwrap();
    assert!(
        f64::from(lx) > 0.5 * lay.map.w && f64::from(ly) > 0.5 * lay.map.h,
        "{lx}, {ly}"
    );
    let zigzag: Vec<f64> = x
        .iter()
        .map(|v| if (*v as i64) % 2 == 0 { 0.0 } else { 10.0 })
        .collect();
    let f = fig(vec![Series::solid("zigzag", &x, &zigzag)], false);
    let lay = plan(
        &Spec::new(&f, TITLE),
        (1000, 750),
        &Pen { svg: false, s: 1.0 },
    );
    // Head-room: above the range the data alone gets (10 + 4 %).
    assert!(lay.y.range.1 > 10.9, "no head-room: {:?}", lay.y.range);
}

#[test]
fn tick_labels() {
    let f = fig(vec![Series::solid("s", &[-0.5, 2.0], &[1e5, 3e5])], false);
    let lay = plan(
        &Spec::new(&f, TITLE),
        (1000, 750),
        &Pen { svg: false, s: 1.0 },
    );
    assert_eq!(lay.x.label(-0.5), "\u{2212}0.5");
    assert_eq!(lay.x.label(1.0), "1.0");
    assert_eq!(lay.y.label(2e5), "2.0e5");
}

#[test]
fn whole_numbers_get_whole_ticks() {
    // Counts 0..2 (a histogram of few runs): ticks 0, 1, 2 only; the same
    // span of measured values keeps plotters' finer ticks.
    let ticks = |x: &[f64], y: &[f64]| {
        let f = fig(vec![Series::solid("s", x, y)], false);
        let lay = plan(
            &Spec::new(&f, TITLE),
            (1000, 750),
            &Pen { svg: false, s: 1.0 },
        );
        (lay.x.ticks, lay.y.ticks)
    };
    let (x, y) = ticks(&[0.25, 0.5, 0.75], &[0.0, 2.0, 1.0]);
    assert_eq!(y, [0.0, 1.0, 2.0]);
    assert!(x.iter().any(|t| t.fract() != 0.0), "{x:?}");
    let (x, y) = ticks(&[3.0, 5.0, 4.0], &[0.0, 2.0, 1.5]);
    assert!(y.iter().any(|t| t.fract() != 0.0), "{y:?}");
    assert_eq!(x, [3.0, 4.0, 5.0]);
}

#[test]
fn downsampling_is_the_rounded_mean_of_each_block() {
    // An image of 7 x 5 pixels whose values use the whole byte range, by
    // k = 1, 2 and 3 (the last column and row of a partial block left out).
    let (w, h) = (7, 5);
    let src: Vec<u8> = (0..3 * w * h).map(|i| (i * 97 % 256) as u8).collect();
    for k in 1..=3 {
        let (sw, sh) = (w / k, h / k);
        let mut want = Vec::new();
        for (y, x, c) in
            (0..sh).flat_map(|y| (0..sw).flat_map(move |x| (0..3).map(move |c| (y, x, c))))
        {
            let block = (0..k).flat_map(|dy| (0..k).map(move |dx| (y * k + dy, x * k + dx)));
            let sum: usize = block
                .map(|(r, q)| usize::from(src[3 * (r * w + q) + c]))
                .sum();
            want.push(((sum as f64 / (k * k) as f64) + 0.5).floor() as u8);
        }
        assert_eq!(super::render::downsample(&src, w, k), want, "k = {k}");
    }
    assert_eq!(super::render::downsample(&[255; 3 * 4], 2, 2), [255; 3]);
}

#[test]
fn reports_unwritable_directory() {
    let dir = temp_dir("unwritable");
    let file = dir.join("not-a-dir");
    std::fs::write(&file, b"x").unwrap();
    let err = write_figure(&fig(vec![], false), &file, "f", false).unwrap_err();
    assert!(format!("{err:#}").contains("not-a-dir"), "{err:#}");
}

#[test]
fn nothing_is_clipped() {
    // Wide tick labels (both signs, many digits, scientific), long labels:
    // the raster drawing, not the layout arithmetic, must leave the outer
    // band of the canvas white.
    let (a, b) = ([-123_456.5, 98_765.25], [-0.000_123, 12_345.678]);
    let (c, d) = ([-1.0e7 + 0.5, 1.0e7], [-3.0e-5, -1.0e-5]);
    let title = "a title long enough to need shrinking to fit the width of the figure";
    super::style::register_font().unwrap();
    for (x, y) in [(&a, &b), (&c, &d), (&b, &a)] {
        let mut f = fig(
            vec![Series::solid("a series, long legend label", x, y)],
            false,
        );
        (f.title, f.x_label, f.y_label) = (title, "wheel speed (rad/s)", "torque (N m)");
        let (w, h) = (1000usize, 750usize);
        let mut px = vec![0xffu8; 3 * w * h];
        let pen = Pen { svg: false, s: 1.0 };
        let layout = super::render::Layout::Single(&f);
        super::render::paint(&mut px, (w as u32, h as u32), |a| layout.draw(a, &pen)).unwrap();
        let white = |i: usize, j: usize| px[3 * (j * w + i)..][..3] == [0xff; 3];
        for band in 0..6 {
            let rows = (0..w).all(|i| white(i, band) && white(i, h - 1 - band));
            let cols = (0..h).all(|j| white(band, j) && white(w - 1 - band, j));
            assert!(rows && cols, "ink {band} px from the edge for {x:?}, {y:?}");
        }
    }
}
