//! Publication-quality line figures (SVG and PNG) of plain `f64` data.
//!
//! The module knows nothing about robots or controllers: callers hand it
//! slices of numbers grouped into [`Series`] and [`Figure`]s, and
//! [`write_figure`] / [`write_panels`] write `<stem>.svg` (and optionally
//! `<stem>.png`) into a directory.
//!
//! Design notes:
//!
//! * Text uses DejaVu Sans, embedded in the binary and registered once with
//!   plotters' `ab_glyph` font table, so no system font library or font file
//!   is needed at run time. The family name is also written into the SVG
//!   with a generic `sans-serif` fallback.
//! * Axes, ticks, legend and line styles are drawn here rather than by the
//!   plotters chart builder, which gives full control over the layout: tick
//!   labels are measured so nothing is clipped, a legend is placed in the
//!   corner with the least ink (and head-room is added above the data when
//!   every corner is busy), and equal-aspect figures get the same units per
//!   pixel on both axes.
//! * Non-finite values (NaN, ±inf) break a line into separate pieces and are
//!   ignored when axis ranges are computed. Empty series still get a legend
//!   entry, marked "(no data)"; a panel without any finite point shows a note.
//! * Long series are reduced in pixel space before drawing (for every pixel
//!   column only the first, lowest, highest and last point of a run of
//!   consecutive points is kept), so 10⁵ or more points are cheap and the
//!   picture is unchanged.
//! * PNGs are rendered at a multiple of the output size and box-filtered
//!   down, which anti-aliases lines and markers. SVGs are drawn on a 4×
//!   larger canvas and scaled back with their `viewBox`, because plotters
//!   writes integer coordinates.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, Context, Result};
use plotters::backend::{BitMapBackend, DrawingBackend, RGBPixel, SVGBackend};
use plotters::coord::Shift;
use plotters::drawing::{DrawingArea, DrawingAreaErrorKind, IntoDrawingArea};
use plotters::element::{Circle, PathElement, Rectangle};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{
    register_font, Color, FontDesc, FontFamily, FontStyle, FontTransform, RGBColor, TextStyle,
};

// ---------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------

/// How a [`Series`] is drawn.
// Not every caller uses every variant; the figure module is generic.
#[allow(dead_code)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineKind {
    /// A continuous solid line (the default).
    #[default]
    Solid,
    /// A dashed line, e.g. for a reference trajectory.
    Dashed,
    /// Unconnected circular markers, one per sample.
    Points,
}

/// One data series of a [`Figure`]: `y[i]` plotted against `x[i]`.
///
/// If `x` and `y` differ in length the extra samples of the longer slice are
/// ignored. Samples where `x` or `y` is not finite are skipped, and a line is
/// broken there.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend text; an empty label leaves the series out of the legend.
    pub label: &'a str,
    /// Abscissae.
    pub x: &'a [f64],
    /// Ordinates.
    pub y: &'a [f64],
    /// Line style.
    pub style: LineKind,
}

// Convenience constructors; not every caller needs all of them.
#[allow(dead_code)]
impl<'a> Series<'a> {
    /// A solid-line series.
    pub fn solid(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self {
            label,
            x,
            y,
            style: LineKind::Solid,
        }
    }

    /// A dashed-line series (typically a reference).
    pub fn dashed(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self {
            label,
            x,
            y,
            style: LineKind::Dashed,
        }
    }

    /// A series drawn as unconnected markers.
    pub fn points(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self {
            label,
            x,
            y,
            style: LineKind::Points,
        }
    }
}

/// A single set of axes with any number of series.
///
/// Axis labels should carry units, e.g. `"x [m]"` or `"time [s]"`.
/// Series are coloured in order from the colour-blind-safe Okabe–Ito
/// palette and drawn in order (later ones on top), except that dashed series
/// are drawn after all others so a reference stays visible where the data
/// coincides with it.
#[derive(Debug, Clone)]
pub struct Figure<'a> {
    /// Title drawn above the axes (may be empty).
    pub title: &'a str,
    /// Label of the horizontal axis, with units.
    pub x_label: &'a str,
    /// Label of the vertical axis, with units.
    pub y_label: &'a str,
    /// The data.
    pub series: Vec<Series<'a>>,
    /// Use the same data units per pixel on both axes (for x–y paths, so a
    /// circle looks like a circle). The shorter range is padded.
    pub equal_aspect: bool,
}

/// Writes `fig` to `<dir>/<stem>.svg` and, if `png` is true, also to
/// `<dir>/<stem>.png` (1000 × 750 px). `dir` is created if needed.
///
/// Any input data is accepted (empty, NaN, infinite, mismatched lengths);
/// errors are only returned for I/O or rendering failures and name the file.
pub fn write_figure(fig: &Figure, dir: &Path, stem: &str, png: bool) -> Result<()> {
    let scene = Scene::single(fig);
    write_scene(&scene, dir, stem, png)
}

/// Writes several panels stacked vertically that share the x axis (for
/// example torques on top and wheel speeds below) to `<dir>/<stem>.svg` and,
/// if `png` is true, `<dir>/<stem>.png`. `dir` is created if needed.
///
/// `title` is the overall title. Each panel's own `title` is shown as a
/// sub-title above it (if non-empty) and its `y_label` on its vertical axis;
/// the x range is the union over all panels and the x label is taken from
/// the bottom panel (or the first panel that has one). `equal_aspect` is
/// honoured only when there is exactly one panel, since the x axis is shared.
pub fn write_panels(
    title: &str,
    panels: &[Figure],
    dir: &Path,
    stem: &str,
    png: bool,
) -> Result<()> {
    let scene = Scene::stacked(title, panels);
    write_scene(&scene, dir, stem, png)
}

// ---------------------------------------------------------------------------
// Style constants (in pixels of the 1× output)
// ---------------------------------------------------------------------------

/// Output size of a single figure.
const FIGURE_SIZE: (u32, u32) = (1000, 750);
/// Output width of a panel figure; its height grows with the panel count.
const PANELS_WIDTH: u32 = 1000;
/// Height of one panel's plotting area (before it is squeezed to fit).
const PANEL_PLOT_HEIGHT: f64 = 290.0;
/// Upper bound for the height of a panel figure.
const PANELS_MAX_HEIGHT: f64 = 4000.0;
/// Internal resolution of SVG output relative to its nominal size.
const SVG_SCALE: u32 = 4;
/// Largest PNG supersampling factor (per axis).
const MAX_SUPERSAMPLE: u32 = 3;
/// Budget for the supersampled PNG buffer, in bytes.
const SUPERSAMPLE_BUDGET: u64 = 96 << 20;

const OUTER_MARGIN: f64 = 16.0;
const PANEL_GAP: f64 = 20.0;

const TITLE_SIZE: f64 = 27.0;
const SUBTITLE_SIZE: f64 = 22.0;
const AXIS_LABEL_SIZE: f64 = 22.0;
const TICK_LABEL_SIZE: f64 = 19.0;
const LEGEND_SIZE: f64 = 19.0;
const NOTE_SIZE: f64 = 21.0;

const LINE_WIDTH: f64 = 2.5;
const FRAME_WIDTH: f64 = 1.25;
const GRID_WIDTH: f64 = 1.0;
const TICK_LENGTH: f64 = 6.0;
const TICK_LABEL_GAP: f64 = 6.0;
const MARKER_RADIUS: f64 = 3.5;
const DASH_ON: f64 = 11.0;
const DASH_OFF: f64 = 7.0;
/// Fraction of the data span added on each side of an axis range.
const RANGE_MARGIN: f64 = 0.04;
/// Longest label drawn (characters); longer labels are ellipsized.
const MAX_LABEL_CHARS: usize = 80;

const LEGEND_PAD: f64 = 9.0;
/// Legend line sample: exactly three dashes of a dashed series.
const LEGEND_SAMPLE: f64 = 3.0 * DASH_ON + 2.0 * DASH_OFF;
const LEGEND_SAMPLE_GAP: f64 = 9.0;
const LEGEND_ROW: f64 = 1.45; // × LEGEND_SIZE
const LEGEND_INSET: f64 = 10.0;

const TEXT: RGBColor = RGBColor(0x1a, 0x1a, 0x1a);
const FRAME: RGBColor = RGBColor(0x26, 0x26, 0x26);
const GRID: RGBColor = RGBColor(0xe3, 0xe3, 0xe3);
const NOTE: RGBColor = RGBColor(0x70, 0x70, 0x70);
const LEGEND_BORDER: RGBColor = RGBColor(0xb0, 0xb0, 0xb0);
const BACKGROUND: RGBColor = RGBColor(0xff, 0xff, 0xff);

/// Okabe–Ito colour-blind-safe palette, yellow last (low contrast on white).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xb2), // blue
    RGBColor(0xd5, 0x5e, 0x00), // vermillion
    RGBColor(0x00, 0x9e, 0x73), // bluish green
    RGBColor(0xcc, 0x79, 0xa7), // reddish purple
    RGBColor(0xe6, 0x9f, 0x00), // orange
    RGBColor(0x56, 0xb4, 0xe9), // sky blue
    RGBColor(0x00, 0x00, 0x00), // black
    RGBColor(0xf0, 0xe4, 0x42), // yellow
];

// ---------------------------------------------------------------------------
// Font
// ---------------------------------------------------------------------------

/// Family name under which the embedded font is registered. The same string
/// is written verbatim into SVG `font-family` attributes, hence the CSS
/// fallback list.
const FONT_FAMILY: &str = "DejaVu Sans, sans-serif";

/// DejaVu Sans 2.37 (Bitstream Vera licence, see `assets/LICENSE-DejaVu.txt`).
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

// DejaVu Sans metrics in font units (hhea ascender/descender, cap height).
const FONT_UNITS_PER_EM: f64 = 2048.0;
const FONT_ASCENT: f64 = 1901.0;
const FONT_DESCENT: f64 = 483.0;
const FONT_CAP_HEIGHT: f64 = 1493.0;

/// Registers the embedded font with plotters (once per process).
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "the embedded DejaVu Sans font could not be parsed".to_string())
        })
        .clone()
        .map_err(|e| anyhow!(e))
}

// ---------------------------------------------------------------------------
// Output
// ---------------------------------------------------------------------------

fn write_scene(scene: &Scene, dir: &Path, stem: &str, png: bool) -> Result<()> {
    ensure_font()?;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating figure directory {}", dir.display()))?;
    let svg_path = dir.join(format!("{stem}.svg"));
    write_svg(scene, &svg_path).with_context(|| format!("writing {}", svg_path.display()))?;
    if png {
        let png_path = dir.join(format!("{stem}.png"));
        write_png(scene, &png_path).with_context(|| format!("writing {}", png_path.display()))?;
    }
    Ok(())
}

fn write_svg(scene: &Scene, path: &Path) -> Result<()> {
    let (w, h) = scene.size;
    let k = SVG_SCALE;
    let mut svg = String::new();
    {
        let area = SVGBackend::with_string(&mut svg, (w * k, h * k)).into_drawing_area();
        render(scene, &area, Output::Svg, f64::from(k))?;
        area.present().map_err(drawing_error)?;
    }
    // plotters writes integer coordinates; the drawing is made on a canvas
    // `SVG_SCALE` times larger and the nominal size set back via the
    // viewBox, which gives sub-pixel precision for smooth curves.
    let big = format!("<svg width=\"{}\" height=\"{}\" viewBox=", w * k, h * k);
    let nominal = format!("<svg width=\"{w}\" height=\"{h}\" viewBox=");
    let svg = match svg.strip_prefix(big.as_str()) {
        Some(rest) => format!("{nominal}{rest}"),
        None => svg,
    };
    std::fs::write(path, svg.as_bytes()).map_err(anyhow::Error::from)
}

fn write_png(scene: &Scene, path: &Path) -> Result<()> {
    let (w, h) = scene.size;
    let k = supersample_factor(w, h);
    let (bw, bh) = (w * k, h * k);
    let mut big = vec![0xffu8; 3 * bw as usize * bh as usize];
    {
        let backend = BitMapBackend::<RGBPixel>::with_buffer_and_format(&mut big, (bw, bh))
            .map_err(|e| anyhow!("creating the raster canvas: {e}"))?;
        let area = backend.into_drawing_area();
        render(scene, &area, Output::Bitmap, f64::from(k))?;
        area.present().map_err(drawing_error)?;
    }
    let small = downsample(&big, bw as usize, bh as usize, k as usize);
    let mut backend = BitMapBackend::new(path, (w, h));
    backend
        .blit_bitmap((0, 0), (w, h), &small)
        .map_err(|e| anyhow!("{e}"))?;
    backend.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

fn supersample_factor(w: u32, h: u32) -> u32 {
    let mut k = MAX_SUPERSAMPLE;
    while k > 1 && 3 * u64::from(w * k) * u64::from(h * k) > SUPERSAMPLE_BUDGET {
        k -= 1;
    }
    k
}

/// Box-filters an RGB image of `w × h` pixels down by `k` in each direction.
fn downsample(src: &[u8], w: usize, h: usize, k: usize) -> Vec<u8> {
    if k <= 1 {
        return src.to_vec();
    }
    let (sw, sh) = (w / k, h / k);
    let mut out = vec![0u8; 3 * sw * sh];
    let n = (k * k) as u32;
    for y in 0..sh {
        for x in 0..sw {
            let mut acc = [0u32; 3];
            for dy in 0..k {
                let row = (y * k + dy) * w;
                for dx in 0..k {
                    let i = 3 * (row + x * k + dx);
                    acc[0] += u32::from(src[i]);
                    acc[1] += u32::from(src[i + 1]);
                    acc[2] += u32::from(src[i + 2]);
                }
            }
            let o = 3 * (y * sw + x);
            for c in 0..3 {
                out[o + c] = ((acc[c] + n / 2) / n) as u8;
            }
        }
    }
    out
}

fn drawing_error<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

// ---------------------------------------------------------------------------
// Scene: the backend-independent, cleaned-up data
// ---------------------------------------------------------------------------

struct Scene<'a> {
    title: &'a str,
    x_label: &'a str,
    panels: Vec<PanelData<'a>>,
    equal_aspect: bool,
    /// Output size in pixels.
    size: (u32, u32),
}

struct PanelData<'a> {
    subtitle: &'a str,
    y_label: &'a str,
    series: Vec<SeriesData<'a>>,
    x_ext: Option<(f64, f64)>,
    y_ext: Option<(f64, f64)>,
}

struct SeriesData<'a> {
    label: &'a str,
    kind: LineKind,
    color: RGBColor,
    /// Maximal runs of consecutive finite samples.
    runs: Vec<Vec<(f64, f64)>>,
}

impl SeriesData<'_> {
    fn has_data(&self) -> bool {
        self.runs.iter().any(|r| !r.is_empty())
    }
}

impl<'a> Scene<'a> {
    fn single(fig: &Figure<'a>) -> Self {
        Scene {
            title: fig.title,
            x_label: fig.x_label,
            panels: vec![PanelData::new("", fig)],
            equal_aspect: fig.equal_aspect,
            size: FIGURE_SIZE,
        }
    }

    fn stacked(title: &'a str, figs: &[Figure<'a>]) -> Self {
        let x_label = figs
            .last()
            .map(|f| f.x_label)
            .filter(|l| !l.is_empty())
            .or_else(|| figs.iter().map(|f| f.x_label).find(|l| !l.is_empty()))
            .unwrap_or("");
        let mut panels: Vec<PanelData<'a>> =
            figs.iter().map(|f| PanelData::new(f.title, f)).collect();
        if panels.is_empty() {
            panels.push(PanelData {
                subtitle: "",
                y_label: "",
                series: Vec::new(),
                x_ext: None,
                y_ext: None,
            });
        }
        let n = panels.len() as f64;
        let subtitles = panels.iter().filter(|p| !p.subtitle.is_empty()).count() as f64;
        let height = 250.0 + n * PANEL_PLOT_HEIGHT + (n - 1.0) * PANEL_GAP + subtitles * 33.0;
        let height = height.clamp(f64::from(FIGURE_SIZE.1), PANELS_MAX_HEIGHT);
        Scene {
            title,
            x_label,
            equal_aspect: figs.len() == 1 && figs[0].equal_aspect,
            panels,
            size: (PANELS_WIDTH, height as u32),
        }
    }
}

impl<'a> PanelData<'a> {
    fn new(subtitle: &'a str, fig: &Figure<'a>) -> Self {
        let series: Vec<SeriesData<'a>> = fig
            .series
            .iter()
            .enumerate()
            .map(|(i, s)| SeriesData {
                label: s.label,
                kind: s.style,
                color: PALETTE[i % PALETTE.len()],
                runs: finite_runs(s.x, s.y),
            })
            .collect();
        let points = || series.iter().flat_map(|s| s.runs.iter().flatten());
        PanelData {
            subtitle,
            y_label: fig.y_label,
            x_ext: extent(points().map(|p| p.0)),
            y_ext: extent(points().map(|p| p.1)),
            series,
        }
    }
}

/// Splits the samples into runs of consecutive finite points.
fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut current = Vec::new();
    for (&xi, &yi) in x.iter().zip(y) {
        if xi.is_finite() && yi.is_finite() {
            current.push((xi, yi));
        } else if !current.is_empty() {
            runs.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}

/// Min and max of finite values, clamped to ±1e300 so spans stay finite.
fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .map(|v| v.clamp(-1e300, 1e300))
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Axis range covering `ext` with a small margin; `(0, 1)` without data.
fn padded_range(ext: Option<(f64, f64)>) -> (f64, f64) {
    let Some((lo, hi)) = ext else {
        return (0.0, 1.0);
    };
    let span = hi - lo;
    let mid = 0.5 * (lo + hi);
    if span <= mid.abs() * 1e-12 || span <= f64::MIN_POSITIVE {
        let pad = if mid == 0.0 { 1.0 } else { mid.abs() * 0.05 };
        return (mid - pad, mid + pad);
    }
    (lo - span * RANGE_MARGIN, hi + span * RANGE_MARGIN)
}

/// Pads the shorter range so both axes have the same units per pixel.
fn equalize(x: (f64, f64), y: (f64, f64), pw: f64, ph: f64) -> ((f64, f64), (f64, f64)) {
    let ux = (x.1 - x.0) / pw;
    let uy = (y.1 - y.0) / ph;
    let u = ux.max(uy);
    if !(u.is_finite() && u > 0.0) {
        return (x, y);
    }
    let grow = |r: (f64, f64), len: f64| {
        let mid = 0.5 * (r.0 + r.1);
        let half = 0.5 * u * len;
        (mid - half, mid + half)
    };
    (grow(x, pw), grow(y, ph))
}

// ---------------------------------------------------------------------------
// Ticks
// ---------------------------------------------------------------------------

/// Smallest "nice" number (1, 2, 2.5 or 5 × 10ⁿ) that is ≥ `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let base = 10f64.powf(raw.log10().floor());
    let m = raw / base;
    let n = if m <= 1.0 + 1e-9 {
        1.0
    } else if m <= 2.0 + 1e-9 {
        2.0
    } else if m <= 2.5 + 1e-9 {
        2.5
    } else if m <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    n * base
}

/// Multiples of `step` inside `[lo, hi]` (empty for degenerate input).
fn ticks_with_step(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if !(step.is_finite() && step > 0.0 && lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let k0 = (lo / step - 1e-9).ceil();
    let k1 = (hi / step + 1e-9).floor();
    if !(k0.is_finite() && k1.is_finite()) || k1 < k0 || k1 - k0 > 100.0 {
        return Vec::new();
    }
    (0..=(k1 - k0) as i64)
        .map(|i| {
            let v = (k0 + i as f64) * step;
            if v.abs() < step * 1e-9 {
                0.0
            } else {
                v
            }
        })
        .collect()
}

/// How tick values are written.
#[derive(Debug, Clone, Copy, PartialEq)]
enum TickFormat {
    /// Fixed point with this many decimals.
    Fixed(usize),
    /// Scientific notation with this many mantissa decimals.
    Sci(usize),
}

/// Number of decimals needed to write multiples of `step` exactly.
fn decimals_for(step: f64) -> usize {
    let mut scaled = step;
    for d in 0..=12 {
        if (scaled - scaled.round()).abs() <= 1e-6 * scaled.abs().max(1.0) {
            return d;
        }
        scaled *= 10.0;
    }
    12
}

fn tick_format(ticks: &[f64], step: f64) -> TickFormat {
    let max_abs = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3) {
        let exp = max_abs.log10().floor();
        TickFormat::Sci(decimals_for(step / 10f64.powf(exp)).min(6))
    } else {
        TickFormat::Fixed(decimals_for(step).min(10))
    }
}

fn format_tick(v: f64, f: TickFormat) -> String {
    let s = match f {
        TickFormat::Fixed(d) => format!("{:.*}", d, v),
        TickFormat::Sci(_) if v == 0.0 => "0".to_string(),
        TickFormat::Sci(d) => format!("{:.*e}", d, v),
    };
    // Typographic minus sign (also in exponents).
    s.replace('-', "\u{2212}")
}

struct Axis {
    range: (f64, f64),
    ticks: Vec<f64>,
    format: TickFormat,
}

impl Axis {
    fn labels(&self) -> impl Iterator<Item = (f64, String)> + '_ {
        self.ticks.iter().map(|&t| (t, format_tick(t, self.format)))
    }
}

/// Tick step for a range drawn over `len_px` pixels, aiming at one tick
/// per `px_per_tick` pixels.
fn step_for(range: (f64, f64), len_px: f64, px_per_tick: f64) -> f64 {
    let target = (len_px / px_per_tick).clamp(2.0, 10.0);
    let span = range.1 - range.0;
    let up = nice_step(span / target);
    let down = nice_step_below(up);
    let (n_up, n_down) = (span / up, span / down);
    if n_down <= 11.0 && (n_down / target).ln() < (target / n_up).ln() {
        down
    } else {
        up
    }
}

/// The next smaller "nice" number below a nice `step`.
fn nice_step_below(step: f64) -> f64 {
    if !(step.is_finite() && step > 0.0) {
        return 1.0;
    }
    let base = 10f64.powf(step.log10().floor());
    let m = step / base;
    let prev = if m < 1.5 {
        0.5
    } else if m < 2.25 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        2.5
    } else {
        5.0
    };
    prev * base
}

fn make_axis(range: (f64, f64), step: f64) -> Axis {
    let ticks = ticks_with_step(range.0, range.1, step);
    let format = tick_format(&ticks, step);
    Axis {
        range,
        ticks,
        format,
    }
}

// ---------------------------------------------------------------------------
// Painter: thin layer over a plotters drawing area
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Output {
    Svg,
    Bitmap,
}

/// Which part of the text box a vertical coordinate refers to.
#[derive(Debug, Clone, Copy)]
enum VRef {
    /// Top of capital letters / digits.
    CapTop,
    /// Middle of capital letters / digits.
    CapCenter,
}

struct Painter<'a, DB: DrawingBackend> {
    area: &'a DrawingArea<DB, Shift>,
    out: Output,
    /// Pixels per 1× pixel.
    s: f64,
}

type Px = (i32, i32);

impl<DB: DrawingBackend> Painter<'_, DB> {
    /// Font size passed to plotters for a nominal size (in 1× pixels).
    ///
    /// The ab_glyph rasterizer scales the font so that ascent + descent equals
    /// the size, whereas the SVG backend writes `font-size = size / 1.24`; the
    /// SVG size is corrected so both outputs have the same em size.
    fn font_size(&self, size: f64) -> f64 {
        let em = size * self.s * FONT_UNITS_PER_EM / (FONT_ASCENT + FONT_DESCENT);
        match self.out {
            Output::Bitmap => size * self.s,
            Output::Svg => em * 1.24,
        }
    }

    /// Offset from a `VPos::Top` anchor to the requested reference line,
    /// along the text's "down" direction.
    fn v_offset(&self, size: f64, vref: VRef) -> f64 {
        let em = size * self.s * FONT_UNITS_PER_EM / (FONT_ASCENT + FONT_DESCENT);
        let baseline = match self.out {
            // ab_glyph draws the baseline half a font size below the anchor.
            Output::Bitmap => 0.5 * size * self.s,
            // plotters-svg uses dy="0.76em" for top-anchored text.
            Output::Svg => 0.76 * em,
        };
        let cap = FONT_CAP_HEIGHT / FONT_UNITS_PER_EM * em;
        match vref {
            VRef::CapTop => baseline - cap,
            VRef::CapCenter => baseline - 0.5 * cap,
        }
    }

    fn font(&self, size: f64) -> FontDesc<'static> {
        FontDesc::new(
            FontFamily::Name(FONT_FAMILY),
            self.font_size(size),
            FontStyle::Normal,
        )
    }

    /// Width of `text` in output pixels.
    fn text_width(&self, text: &str, size: f64) -> f64 {
        match self.font(size).box_size(text) {
            Ok((w, _)) => f64::from(w),
            Err(_) => 0.6 * self.font_size(size) * text.chars().count() as f64,
        }
    }

    /// Largest size ≤ `size` at which `text` is at most `max_w` wide.
    fn fit_size(&self, text: &str, size: f64, max_w: f64) -> f64 {
        let w = self.text_width(text, size);
        if w <= max_w || w <= 0.0 {
            size
        } else {
            (size * max_w / w).max(size * 0.4)
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn text(
        &self,
        text: &str,
        (x, y): (f64, f64),
        size: f64,
        color: &RGBColor,
        h: HPos,
        vref: VRef,
        rotated: bool,
    ) -> Result<()> {
        if text.is_empty() {
            return Ok(());
        }
        let off = self.v_offset(size, vref);
        let mut style = TextStyle::from(self.font(size))
            .color(color)
            .pos(Pos::new(h, VPos::Top));
        let anchor = if rotated {
            // Rotate270: the text's "down" direction points to +x.
            style = style.transform(FontTransform::Rotate270);
            (x - off, y)
        } else {
            (x, y - off)
        };
        self.area
            .draw_text(text, &style, (to_px(anchor.0), to_px(anchor.1)))
            .map_err(drawing_error)
    }

    /// Line width in output pixels (at least 1).
    fn width(&self, w: f64) -> u32 {
        (w * self.s).round().max(1.0) as u32
    }

    /// Filled axis-aligned rectangle `[x0, x1) × [y0, y1)`.
    fn fill_rect(&self, x0: i32, y0: i32, x1: i32, y1: i32, color: &RGBColor) -> Result<()> {
        self.area
            .draw(&Rectangle::new([(x0, y0), (x1, y1)], color.filled()))
            .map_err(drawing_error)
    }

    /// Horizontal line of thickness `t` (1× px) centred on `y`.
    fn hline(&self, x0: f64, x1: f64, y: f64, t: f64, color: &RGBColor) -> Result<()> {
        let t = f64::from(self.width(t));
        let y0 = (y - 0.5 * t).round();
        self.fill_rect(to_px(x0), to_px(y0), to_px(x1), to_px(y0 + t), color)
    }

    /// Vertical line of thickness `t` (1× px) centred on `x`.
    fn vline(&self, x: f64, y0: f64, y1: f64, t: f64, color: &RGBColor) -> Result<()> {
        let t = f64::from(self.width(t));
        let x0 = (x - 0.5 * t).round();
        self.fill_rect(to_px(x0), to_px(y0), to_px(x0 + t), to_px(y1), color)
    }

    /// Draws a polyline with round-ish joins.
    fn polyline(&self, pts: &[Px], color: &RGBColor, width: u32) -> Result<()> {
        match pts {
            [] => Ok(()),
            // An isolated sample: show it as a marker so it stays visible.
            [p] => self.marker(*p, color),
            _ if self.out == Output::Svg || width <= 1 => self
                .area
                .draw(&PathElement::new(pts.to_vec(), color.stroke_width(width)))
                .map_err(drawing_error),
            _ => {
                // The bitmap rasterizer fills a thick polyline as one even-odd
                // polygon, which leaves holes where a path crosses itself and
                // is slow for long paths; draw each segment as its own quad
                // and fill the joins with discs instead.
                let style = color.stroke_width(width);
                for seg in pts.windows(2) {
                    if seg[0] != seg[1] {
                        self.area
                            .draw(&PathElement::new(vec![seg[0], seg[1]], style))
                            .map_err(drawing_error)?;
                    }
                }
                let r = (width.saturating_sub(1)) / 2;
                if r >= 1 {
                    for &p in &pts[1..pts.len() - 1] {
                        self.area
                            .draw(&Circle::new(p, r, color.filled()))
                            .map_err(drawing_error)?;
                    }
                }
                Ok(())
            }
        }
    }

    fn marker(&self, p: Px, color: &RGBColor) -> Result<()> {
        let r = (MARKER_RADIUS * self.s).round().max(1.0) as u32;
        self.area
            .draw(&Circle::new(p, r, color.filled()))
            .map_err(drawing_error)
    }

    /// Draws a series' projected geometry.
    fn series(&self, geom: &SeriesGeom, kind: LineKind, color: &RGBColor) -> Result<()> {
        let w = self.width(LINE_WIDTH);
        match kind {
            LineKind::Solid => {
                for run in &geom.runs {
                    self.polyline(run, color, w)?;
                }
            }
            LineKind::Dashed => {
                for run in &geom.runs {
                    if let [only] = run.as_slice() {
                        self.marker(*only, color)?;
                    }
                    for piece in dash_pieces(run, DASH_ON * self.s, DASH_OFF * self.s) {
                        self.polyline(&piece, color, w)?;
                    }
                }
            }
            LineKind::Points => {
                for &p in &geom.markers {
                    self.marker(p, color)?;
                }
            }
        }
        Ok(())
    }
}

/// Rounds to a pixel coordinate, saturating far outside the canvas.
fn to_px(v: f64) -> i32 {
    if v.is_nan() {
        0
    } else {
        v.round().clamp(-1.0e6, 1.0e6) as i32
    }
}

/// Splits a polyline into dashes of length `on` separated by gaps of `off`
/// (both in pixels), continuing the pattern across vertices.
fn dash_pieces(pts: &[Px], on: f64, off: f64) -> Vec<Vec<Px>> {
    let on = on.max(1.0);
    let off = off.max(1.0);
    let mut pieces = Vec::new();
    if pts.len() < 2 {
        return pieces;
    }
    let mut current = vec![pts[0]];
    let mut drawing = true;
    let mut left = on;
    let pt = |(x, y): (f64, f64)| (to_px(x), to_px(y));
    for seg in pts.windows(2) {
        let a = (f64::from(seg[0].0), f64::from(seg[0].1));
        let b = (f64::from(seg[1].0), f64::from(seg[1].1));
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let mut t = 0.0;
        while len - t > left {
            t += left;
            let f = t / len;
            let p = pt((a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f));
            if drawing {
                current.push(p);
                pieces.push(std::mem::take(&mut current));
            } else {
                current = vec![p];
            }
            drawing = !drawing;
            left = if drawing { on } else { off };
        }
        left -= len - t;
        if drawing {
            current.push(seg[1]);
        }
    }
    if drawing && current.len() >= 2 {
        pieces.push(current);
    }
    pieces
}

// ---------------------------------------------------------------------------
// Geometry in output pixels
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    fn h(&self) -> f64 {
        self.y1 - self.y0
    }
}

/// Data → pixel mapping of one panel.
struct Mapping {
    rect: Rect,
    x: (f64, f64),
    y: (f64, f64),
}

impl Mapping {
    fn px(&self, x: f64) -> f64 {
        let v = self.rect.x0 + (x - self.x.0) / (self.x.1 - self.x.0) * self.rect.w();
        self.clamp(v)
    }
    fn py(&self, y: f64) -> f64 {
        let v = self.rect.y1 - (y - self.y.0) / (self.y.1 - self.y.0) * self.rect.h();
        self.clamp(v)
    }
    fn clamp(&self, v: f64) -> f64 {
        if v.is_nan() {
            0.0
        } else {
            v.clamp(-1.0e5, 1.0e5)
        }
    }
}

/// A series projected to output pixels.
struct SeriesGeom {
    runs: Vec<Vec<Px>>,
    markers: Vec<Px>,
}

/// Projects a run, keeping for each pixel column only the first, lowest,
/// highest and last of consecutive points in that column, and dropping
/// repeated pixels. The drawn picture is unchanged, the point count bounded.
fn project_run(run: &[(f64, f64)], m: &Mapping) -> Vec<Px> {
    let mut out: Vec<Px> = Vec::new();
    let mut push = |p: (f64, f64)| {
        let q = (to_px(p.0), to_px(p.1));
        if out.last() != Some(&q) {
            out.push(q);
        }
    };
    let proj = |p: &(f64, f64)| (m.px(p.0), m.py(p.1));
    let mut i = 0;
    while i < run.len() {
        let first = proj(&run[i]);
        let col = first.0.floor();
        let (mut lo, mut hi, mut last) = ((i, first), (i, first), (i, first));
        let mut j = i + 1;
        while j < run.len() {
            let p = proj(&run[j]);
            if p.0.floor() != col {
                break;
            }
            if p.1 < lo.1 .1 {
                lo = (j, p);
            }
            if p.1 > hi.1 .1 {
                hi = (j, p);
            }
            last = (j, p);
            j += 1;
        }
        let mut keep = [(i, first), lo, hi, last];
        keep.sort_by_key(|k| k.0);
        let mut prev = usize::MAX;
        for (idx, p) in keep {
            if idx != prev {
                push(p);
                prev = idx;
            }
        }
        i = j;
    }
    out
}

/// Marker positions, skipping markers that would land almost exactly on an
/// already drawn one (bounds the count for very dense scatter data).
fn project_markers(runs: &[Vec<(f64, f64)>], m: &Mapping, cell: f64) -> Vec<Px> {
    let cell = cell.max(1.0);
    let nx = (m.rect.w() / cell).ceil().max(1.0) as usize + 2;
    let ny = (m.rect.h() / cell).ceil().max(1.0) as usize + 2;
    let mut seen = vec![false; nx.saturating_mul(ny).min(1 << 24)];
    let mut out = Vec::new();
    for p in runs.iter().flatten() {
        let (x, y) = (m.px(p.0), m.py(p.1));
        let cx = ((x - m.rect.x0) / cell + 1.0).clamp(0.0, (nx - 1) as f64) as usize;
        let cy = ((y - m.rect.y0) / cell + 1.0).clamp(0.0, (ny - 1) as f64) as usize;
        let idx = cy * nx + cx;
        if idx < seen.len() {
            if seen[idx] {
                continue;
            }
            seen[idx] = true;
        }
        out.push((to_px(x), to_px(y)));
    }
    out
}

/// Coarse occupancy grid of the ink in a plotting area, used to find a
/// legend position that hides as little data as possible.
struct Occupancy {
    rect: Rect,
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<bool>,
}

impl Occupancy {
    fn new(rect: Rect, cell: f64) -> Self {
        let cell = cell.max(1.0);
        let nx = (rect.w() / cell).ceil().clamp(1.0, 4096.0) as usize;
        let ny = (rect.h() / cell).ceil().clamp(1.0, 4096.0) as usize;
        Occupancy {
            rect,
            cell,
            nx,
            ny,
            cells: vec![false; nx * ny],
        }
    }

    fn mark(&mut self, x: f64, y: f64) {
        let cx = ((x - self.rect.x0) / self.cell).floor();
        let cy = ((y - self.rect.y0) / self.cell).floor();
        if cx >= 0.0 && cy >= 0.0 && (cx as usize) < self.nx && (cy as usize) < self.ny {
            self.cells[cy as usize * self.nx + cx as usize] = true;
        }
    }

    fn mark_segment(&mut self, a: Px, b: Px) {
        let (ax, ay) = (f64::from(a.0), f64::from(a.1));
        let (bx, by) = (f64::from(b.0), f64::from(b.1));
        let len = (bx - ax).hypot(by - ay);
        let steps = (len / (0.5 * self.cell)).ceil().clamp(1.0, 1e5) as usize;
        for k in 0..=steps {
            let f = k as f64 / steps as f64;
            self.mark(ax + (bx - ax) * f, ay + (by - ay) * f);
        }
    }

    /// Number of occupied cells overlapping the box.
    fn count(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> usize {
        let c0 = ((x0 - self.rect.x0) / self.cell).floor().max(0.0) as usize;
        let r0 = ((y0 - self.rect.y0) / self.cell).floor().max(0.0) as usize;
        let c1 = (((x1 - self.rect.x0) / self.cell).ceil().max(0.0) as usize).min(self.nx);
        let r1 = (((y1 - self.rect.y0) / self.cell).ceil().max(0.0) as usize).min(self.ny);
        let mut n = 0;
        for r in r0..r1 {
            for c in c0..c1 {
                n += usize::from(self.cells[r * self.nx + c]);
            }
        }
        n
    }
}

// ---------------------------------------------------------------------------
// Legend
// ---------------------------------------------------------------------------

struct LegendEntry {
    series: usize,
    text: String,
}

struct Legend {
    entries: Vec<LegendEntry>,
    w: f64,
    h: f64,
}

fn ellipsize(text: &str) -> String {
    if text.chars().count() <= MAX_LABEL_CHARS {
        text.to_string()
    } else {
        let mut t: String = text.chars().take(MAX_LABEL_CHARS - 1).collect();
        t.push('\u{2026}');
        t
    }
}

fn build_legend<DB: DrawingBackend>(p: &Painter<DB>, panel: &PanelData) -> Option<Legend> {
    let entries: Vec<LegendEntry> = panel
        .series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.label.is_empty())
        .map(|(i, s)| LegendEntry {
            series: i,
            text: if s.has_data() {
                ellipsize(s.label)
            } else {
                format!("{} (no data)", ellipsize(s.label))
            },
        })
        .collect();
    if entries.is_empty() {
        return None;
    }
    let s = p.s;
    let text_w = entries
        .iter()
        .map(|e| p.text_width(&e.text, LEGEND_SIZE))
        .fold(0.0, f64::max);
    let w = 2.0 * LEGEND_PAD * s + (LEGEND_SAMPLE + LEGEND_SAMPLE_GAP) * s + text_w;
    let h = 2.0 * LEGEND_PAD * s + entries.len() as f64 * LEGEND_ROW * LEGEND_SIZE * s;
    Some(Legend { entries, w, h })
}

/// Candidate legend positions (top-left corners) in order of preference,
/// with their ink scores; returns the best one.
fn place_legend(legend: &Legend, rect: Rect, occ: &Occupancy, s: f64) -> ((f64, f64), usize) {
    let inset = LEGEND_INSET * s;
    let (w, h) = (legend.w, legend.h);
    let left = rect.x0 + inset;
    let right = rect.x1 - inset - w;
    let center = 0.5 * (rect.x0 + rect.x1 - w);
    let top = rect.y0 + inset;
    let bottom = rect.y1 - inset - h;
    let middle = 0.5 * (rect.y0 + rect.y1 - h);
    let candidates = [
        (right, top),
        (left, top),
        (left, bottom),
        (right, bottom),
        (center, top),
        (center, bottom),
        (right, middle),
        (left, middle),
    ];
    let margin = 0.5 * LINE_WIDTH * s + 2.0 * s;
    let mut best = (candidates[0], usize::MAX);
    for &(x, y) in &candidates {
        let score = occ.count(x - margin, y - margin, x + w + margin, y + h + margin);
        if score < best.1 {
            best = ((x, y), score);
        }
    }
    best
}

// ---------------------------------------------------------------------------
// Layout
// ---------------------------------------------------------------------------

struct PanelLayout {
    rect: Rect,
    x: Axis,
    y: Axis,
    geoms: Vec<SeriesGeom>,
    legend: Option<(Legend, (f64, f64))>,
}

struct Layout {
    panels: Vec<PanelLayout>,
    /// Left edge of the y-axis label column.
    y_label_x: f64,
    title_y: f64,
    title_size: f64,
    x_label_y: f64,
    x_label_size: f64,
}

/// Fits one panel into `rect`: axis ranges, ticks, projected data and the
/// legend position.
fn fit_panel<DB: DrawingBackend>(
    p: &Painter<DB>,
    panel: &PanelData,
    x_base: (f64, f64),
    rect: Rect,
    equal: bool,
) -> PanelLayout {
    let s = p.s;
    let y_base = padded_range(panel.y_ext);
    let mut legend = build_legend(p, panel);
    let mut headroom = 0.0;
    loop {
        let y_top = y_base.0 + (y_base.1 - y_base.0) / (1.0 - headroom);
        let (xr, yr) = if equal {
            equalize(x_base, (y_base.0, y_top), rect.w(), rect.h())
        } else {
            (x_base, (y_base.0, y_top))
        };
        let mut x_step = step_for(xr, rect.w(), 120.0 * s);
        let mut y_step = step_for(yr, rect.h(), 75.0 * s);
        if equal {
            // Square grid cells.
            x_step = x_step.max(y_step);
            y_step = x_step;
        }
        let mut x = make_axis(xr, x_step);
        // Make sure x tick labels do not collide.
        for _ in 0..6 {
            let widest = x
                .labels()
                .map(|(_, l)| p.text_width(&l, TICK_LABEL_SIZE))
                .fold(0.0, f64::max);
            let spacing = x_step / (xr.1 - xr.0) * rect.w();
            if widest + 14.0 * s <= spacing {
                break;
            }
            x_step = nice_step(x_step * 1.01);
            x = make_axis(xr, x_step);
        }
        let y = make_axis(yr, y_step);
        let m = Mapping { rect, x: xr, y: yr };
        let geoms: Vec<SeriesGeom> = panel
            .series
            .iter()
            .map(|sd| match sd.kind {
                LineKind::Points => SeriesGeom {
                    runs: Vec::new(),
                    markers: project_markers(&sd.runs, &m, 0.75 * MARKER_RADIUS * s),
                },
                _ => SeriesGeom {
                    runs: sd.runs.iter().map(|r| project_run(r, &m)).collect(),
                    markers: Vec::new(),
                },
            })
            .collect();
        let placed = legend.take().map(|lg| {
            let mut occ = Occupancy::new(rect, 4.0 * s);
            for g in &geoms {
                for run in &g.runs {
                    if let [only] = run.as_slice() {
                        occ.mark(f64::from(only.0), f64::from(only.1));
                    }
                    for seg in run.windows(2) {
                        occ.mark_segment(seg[0], seg[1]);
                    }
                }
                for &q in &g.markers {
                    occ.mark_segment(q, q);
                }
            }
            let (pos, score) = place_legend(&lg, rect, &occ, s);
            (lg, pos, score)
        });
        let retry = match &placed {
            Some((lg, _, score)) if *score > 0 && headroom == 0.0 => {
                let need = (lg.h + 2.0 * LEGEND_INSET * s) / rect.h();
                (need < 0.45).then_some(need)
            }
            _ => None,
        };
        match retry {
            Some(need) => {
                headroom = need;
                legend = placed.map(|(lg, _, _)| lg);
            }
            None => {
                return PanelLayout {
                    rect,
                    x,
                    y,
                    geoms,
                    legend: placed.map(|(lg, pos, _)| (lg, pos)),
                }
            }
        }
    }
}

fn layout<DB: DrawingBackend>(scene: &Scene, p: &Painter<DB>, w: f64, h: f64) -> Layout {
    let s = p.s;
    let outer = OUTER_MARGIN * s;
    let title_block = if scene.title.is_empty() {
        0.0
    } else {
        TITLE_SIZE * 1.55 * s
    };
    let title_size = p.fit_size(scene.title, TITLE_SIZE, w - 2.0 * outer);
    let x_tick_block = (TICK_LENGTH + TICK_LABEL_GAP + TICK_LABEL_SIZE * 0.75) * s;
    let x_label_block = if scene.x_label.is_empty() {
        0.0
    } else {
        (10.0 + AXIS_LABEL_SIZE * 0.95) * s
    };
    let y_label_block = if scene.panels.iter().any(|pd| !pd.y_label.is_empty()) {
        AXIS_LABEL_SIZE * 1.3 * s
    } else {
        0.0
    };
    let subtitle_block = |pd: &PanelData| {
        if pd.subtitle.is_empty() {
            if scene.title.is_empty() {
                0.0
            } else {
                4.0 * s
            }
        } else {
            SUBTITLE_SIZE * 1.5 * s
        }
    };
    let top = outer + title_block;
    let bottom = h - outer - x_label_block - x_tick_block;
    let n = scene.panels.len().max(1) as f64;
    let fixed: f64 =
        scene.panels.iter().map(subtitle_block).sum::<f64>() + (n - 1.0) * PANEL_GAP * s;
    let ph = ((bottom - top - fixed) / n).floor().max(20.0 * s);

    let x_ext = scene
        .panels
        .iter()
        .filter_map(|pd| pd.x_ext)
        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)));
    let x_base = padded_range(x_ext);
    let equal = scene.equal_aspect && scene.panels.len() == 1;

    let tick_space = (TICK_LENGTH + TICK_LABEL_GAP) * s;
    let mut y_tick_w = p.text_width("0.0", TICK_LABEL_SIZE);
    let mut right = 2.0 * outer;
    let mut iteration = 0;
    loop {
        let x0 = (outer + y_label_block + y_tick_w + tick_space).round();
        let x1 = (w - right).round().max(x0 + 20.0 * s);
        let mut y = top;
        let mut panels = Vec::with_capacity(scene.panels.len());
        for pd in &scene.panels {
            y += subtitle_block(pd);
            let rect = Rect {
                x0,
                y0: y.round(),
                x1,
                y1: (y + ph).round(),
            };
            panels.push(fit_panel(p, pd, x_base, rect, equal));
            y += ph + PANEL_GAP * s;
        }
        let need_tick_w = panels
            .iter()
            .flat_map(|pl| {
                pl.y.labels()
                    .map(|(_, l)| p.text_width(&l, TICK_LABEL_SIZE))
            })
            .fold(0.0, f64::max);
        let need_right = panels
            .last()
            .map(|pl| {
                let m = Mapping {
                    rect: pl.rect,
                    x: pl.x.range,
                    y: pl.y.range,
                };
                pl.x.labels()
                    .map(|(t, l)| m.px(t) + 0.5 * p.text_width(&l, TICK_LABEL_SIZE) - x1)
                    .fold(0.0, f64::max)
                    + outer
            })
            .unwrap_or(0.0);
        let grow_ticks = need_tick_w > y_tick_w + 0.5;
        let grow_right = need_right > right + 0.5;
        iteration += 1;
        if (!grow_ticks && !grow_right) || iteration >= 5 {
            let last_bottom = panels.last().map(|pl| pl.rect.y1).unwrap_or(bottom);
            let plot_w = x1 - x0;
            return Layout {
                panels,
                y_label_x: outer,
                title_y: outer + 0.5 * title_block,
                title_size,
                x_label_y: last_bottom + x_tick_block + 10.0 * s,
                x_label_size: p.fit_size(scene.x_label, AXIS_LABEL_SIZE, plot_w),
            };
        }
        y_tick_w = y_tick_w.max(need_tick_w);
        right = right.max(need_right);
    }
}

// ---------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------

fn render<DB: DrawingBackend>(
    scene: &Scene,
    area: &DrawingArea<DB, Shift>,
    out: Output,
    scale: f64,
) -> Result<()> {
    let p = Painter {
        area,
        out,
        s: scale,
    };
    area.fill(&BACKGROUND).map_err(drawing_error)?;
    let (w, h) = area.dim_in_pixel();
    let lay = layout(scene, &p, f64::from(w), f64::from(h));
    let s = p.s;
    let n_panels = lay.panels.len();

    for (i, (pd, pl)) in scene.panels.iter().zip(&lay.panels).enumerate() {
        let r = pl.rect;
        let m = Mapping {
            rect: r,
            x: pl.x.range,
            y: pl.y.range,
        };
        // Grid.
        for &t in &pl.x.ticks {
            p.vline(m.px(t), r.y0, r.y1, GRID_WIDTH, &GRID)?;
        }
        for &t in &pl.y.ticks {
            p.hline(r.x0, r.x1, m.py(t), GRID_WIDTH, &GRID)?;
        }
        // Data. Dashed series (references, limits) go on top: their gaps
        // keep the data underneath visible where the two coincide.
        for dashed_pass in [false, true] {
            for (sd, g) in pd.series.iter().zip(&pl.geoms) {
                if (sd.kind == LineKind::Dashed) == dashed_pass {
                    p.series(g, sd.kind, &sd.color)?;
                }
            }
        }
        // Frame, drawn over the data so lines end cleanly at the axes.
        let fw = f64::from(p.width(FRAME_WIDTH));
        let (fx0, fy0, fx1, fy1) = (r.x0, r.y0, r.x1, r.y1);
        p.fill_rect(
            to_px(fx0 - fw),
            to_px(fy0 - fw),
            to_px(fx1 + fw),
            to_px(fy0),
            &FRAME,
        )?;
        p.fill_rect(
            to_px(fx0 - fw),
            to_px(fy1),
            to_px(fx1 + fw),
            to_px(fy1 + fw),
            &FRAME,
        )?;
        p.fill_rect(to_px(fx0 - fw), to_px(fy0), to_px(fx0), to_px(fy1), &FRAME)?;
        p.fill_rect(to_px(fx1), to_px(fy0), to_px(fx1 + fw), to_px(fy1), &FRAME)?;
        // Ticks and tick labels.
        let tick = TICK_LENGTH * s;
        for (t, label) in pl.y.labels() {
            let y = m.py(t);
            p.hline(fx0 - fw - tick, fx0 - fw, y, FRAME_WIDTH, &FRAME)?;
            p.text(
                &label,
                (fx0 - fw - tick - TICK_LABEL_GAP * s, y),
                TICK_LABEL_SIZE,
                &TEXT,
                HPos::Right,
                VRef::CapCenter,
                false,
            )?;
        }
        let last = i + 1 == n_panels;
        for (t, label) in pl.x.labels() {
            let x = m.px(t);
            p.vline(x, fy1 + fw, fy1 + fw + tick, FRAME_WIDTH, &FRAME)?;
            if last {
                p.text(
                    &label,
                    (x, fy1 + fw + tick + TICK_LABEL_GAP * s),
                    TICK_LABEL_SIZE,
                    &TEXT,
                    HPos::Center,
                    VRef::CapTop,
                    false,
                )?;
            }
        }
        // Axis label and sub-title.
        let y_label = ellipsize(pd.y_label);
        let y_size = p.fit_size(&y_label, AXIS_LABEL_SIZE, r.h());
        p.text(
            &y_label,
            (
                lay.y_label_x + 0.5 * AXIS_LABEL_SIZE * s,
                0.5 * (r.y0 + r.y1),
            ),
            y_size,
            &TEXT,
            HPos::Center,
            VRef::CapCenter,
            true,
        )?;
        if !pd.subtitle.is_empty() {
            let sub = ellipsize(pd.subtitle);
            let size = p.fit_size(&sub, SUBTITLE_SIZE, r.w());
            p.text(
                &sub,
                (0.5 * (r.x0 + r.x1), r.y0 - 0.7 * SUBTITLE_SIZE * s),
                size,
                &TEXT,
                HPos::Center,
                VRef::CapCenter,
                false,
            )?;
        }
        // Note for panels without data.
        if pd.x_ext.is_none() {
            p.text(
                "no finite data to plot",
                (0.5 * (r.x0 + r.x1), 0.5 * (r.y0 + r.y1)),
                NOTE_SIZE,
                &NOTE,
                HPos::Center,
                VRef::CapCenter,
                false,
            )?;
        }
        // Legend.
        if let Some((lg, (lx, ly))) = &pl.legend {
            draw_legend(&p, pd, lg, (*lx, *ly))?;
        }
    }

    if let Some(first) = lay.panels.first() {
        let cx = 0.5 * (first.rect.x0 + first.rect.x1);
        let title = ellipsize(scene.title);
        let tw = p.text_width(&title, lay.title_size);
        // Centre over the axes unless that would push the title off the page.
        let half = 0.5 * tw;
        let margin = OUTER_MARGIN * s;
        let tx = cx.clamp(
            margin + half,
            (f64::from(w) - margin - half).max(margin + half),
        );
        p.text(
            &title,
            (tx, lay.title_y),
            lay.title_size,
            &TEXT,
            HPos::Center,
            VRef::CapCenter,
            false,
        )?;
        p.text(
            &ellipsize(scene.x_label),
            (cx, lay.x_label_y),
            lay.x_label_size,
            &TEXT,
            HPos::Center,
            VRef::CapTop,
            false,
        )?;
    }
    Ok(())
}

fn draw_legend<DB: DrawingBackend>(
    p: &Painter<DB>,
    pd: &PanelData,
    lg: &Legend,
    (x, y): (f64, f64),
) -> Result<()> {
    let s = p.s;
    let bw = f64::from(p.width(1.0));
    let (x0, y0, x1, y1) = (to_px(x), to_px(y), to_px(x + lg.w), to_px(y + lg.h));
    let b = bw as i32;
    p.fill_rect(x0, y0, x1, y1, &LEGEND_BORDER)?;
    p.fill_rect(x0 + b, y0 + b, x1 - b, y1 - b, &BACKGROUND)?;
    let row = LEGEND_ROW * LEGEND_SIZE * s;
    for (k, e) in lg.entries.iter().enumerate() {
        let Some(sd) = pd.series.get(e.series) else {
            continue;
        };
        let cy = y + LEGEND_PAD * s + (k as f64 + 0.5) * row;
        let sx0 = x + LEGEND_PAD * s;
        let sx1 = sx0 + LEGEND_SAMPLE * s;
        let sample = vec![(to_px(sx0), to_px(cy)), (to_px(sx1), to_px(cy))];
        let geom = match sd.kind {
            LineKind::Points => SeriesGeom {
                runs: Vec::new(),
                markers: vec![(to_px(0.5 * (sx0 + sx1)), to_px(cy))],
            },
            _ => SeriesGeom {
                runs: vec![sample],
                markers: Vec::new(),
            },
        };
        p.series(&geom, sd.kind, &sd.color)?;
        p.text(
            &e.text,
            (sx1 + LEGEND_SAMPLE_GAP * s, cy),
            LEGEND_SIZE,
            &TEXT,
            HPos::Left,
            VRef::CapCenter,
            false,
        )?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicUsize, Ordering};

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
}
