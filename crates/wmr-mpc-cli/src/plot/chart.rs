//! One chart on plotters' `ChartBuilder`: its layout (ranges, ticks, label
//! area sizes from the measured labels, the legend's place, decimated data)
//! and its drawing (mesh, series, legend). Sizes are output pixels times the
//! canvas scale `s`.

use std::sync::OnceLock;

use anyhow::{anyhow, Result};
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::decimate::{decimate, thin_markers, Map, P};
use super::{Figure, LineKind};

/// The chart coordinates.
pub(super) type Coord = Cartesian2d<RangedCoordf64, RangedCoordf64>;

pub(super) const TITLE: f64 = 27.0;
pub(super) const SUBTITLE: f64 = 22.0;
const AXIS_LABEL: f64 = 22.0;
const TICK_LABEL: f64 = 19.0;
const LEGEND: f64 = 19.0;
const LINE: f64 = 2.5;
const FRAME_LINE: f64 = 1.25;
const TICK: f64 = 6.0;
const MARKER: f64 = 3.5;
const DASH: (f64, f64) = (11.0, 7.0);
const MARGIN: f64 = 16.0;
const LEGEND_PAD: f64 = 9.0;
const LEGEND_SAMPLE: f64 = 3.0 * DASH.0 + 2.0 * DASH.1 + 9.0;
const LEGEND_INSET: f64 = 10.0;
/// Longest label drawn (characters); longer ones end in "…".
const MAX_LABEL: usize = 80;

const TEXT: RGBColor = RGBColor(0x1a, 0x1a, 0x1a);
const FRAME: RGBColor = RGBColor(0x26, 0x26, 0x26);
const GRID: RGBColor = RGBColor(0xe3, 0xe3, 0xe3);
/// Okabe–Ito colour-blind-safe palette, yellow last (low contrast on white).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xb2),
    RGBColor(0xd5, 0x5e, 0x00),
    RGBColor(0x00, 0x9e, 0x73),
    RGBColor(0xcc, 0x79, 0xa7),
    RGBColor(0xe6, 0x9f, 0x00),
    RGBColor(0x56, 0xb4, 0xe9),
    RGBColor(0x00, 0x00, 0x00),
    RGBColor(0xf0, 0xe4, 0x42),
];

/// Family name of the embedded font, also written into SVG `font-family`.
const FONT: &str = "DejaVu Sans, sans-serif";

/// Registers DejaVu Sans 2.37 (Bitstream Vera licence,
/// `assets/LICENSE-DejaVu.txt`) with plotters, once per process.
pub(super) fn register_font() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let bytes = include_bytes!("../../assets/DejaVuSans.ttf");
    let ok =
        DONE.get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_ok());
    ok.then_some(())
        .ok_or_else(|| anyhow!("the embedded DejaVu Sans font could not be parsed"))
}

/// Error of a plotters drawing call.
pub(super) fn drawing<E: std::error::Error + Send + Sync>(
    e: DrawingAreaErrorKind<E>,
) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// Text and line sizes for one backend at canvas scale `s`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Pen {
    pub(super) svg: bool,
    pub(super) s: f64,
}

impl Pen {
    /// Canvas pixels of `v` output pixels, at least 1.
    pub(super) fn px(&self, v: f64) -> u32 {
        (v * self.s).round().max(1.0) as u32
    }

    /// The font at nominal size `size`. ab_glyph scales DejaVu to an em of
    /// size / 1.164 (ascent + descent = size), the SVG backend writes
    /// size / 1.24: SVG sizes are raised so both have the same em.
    pub(super) fn font(&self, size: f64) -> TextStyle<'static> {
        let k = if self.svg { 1.24 / 1.164 } else { 1.0 };
        FontDesc::new(FontFamily::Name(FONT), size * self.s * k, FontStyle::Normal).color(&TEXT)
    }

    /// Width of `text` in canvas pixels, as plotters estimates it.
    fn width(&self, text: &str, size: f64) -> f64 {
        self.font(size)
            .font
            .box_size(text)
            .map_or(0.0, |(w, _)| f64::from(w))
    }

    /// How far plotters' vertically centred text must move down to centre
    /// its capitals: ab_glyph draws the baseline size / 2 under the top of a
    /// size / 1.24 box, the SVG backend at 0.5 ex under the anchor.
    pub(super) fn centre_dy(&self, size: f64) -> i32 {
        let k = if self.svg { 0.08 } else { 0.216 };
        (k * size * self.s).round() as i32
    }

    /// Draws `text` centred at `at` (canvas pixels).
    pub(super) fn centred<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        text: &str,
        (size, grey): (f64, u8),
        at: (f64, f64),
    ) -> Result<()> {
        let grey = RGBColor(grey, grey, grey);
        let style = self.font(size).color(&grey);
        let style = style.pos(Pos::new(HPos::Center, VPos::Center));
        let at = (at.0 as i32, at.1 as i32 + self.centre_dy(size));
        area.draw_text(text, &style, at).map_err(drawing)
    }
}

/// `text` shortened to [`MAX_LABEL`] characters.
pub(super) fn ellipsize(text: &str) -> String {
    match text.char_indices().nth(MAX_LABEL - 1) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}

/// An axis: range and plotters' key points (at most `n`) as ticks.
#[derive(Debug, Clone)]
pub(super) struct Axis {
    pub(super) range: (f64, f64),
    n: usize,
    step: f64,
    pub(super) ticks: Vec<f64>,
}

impl Axis {
    /// At least two ticks where plotters has them (its key points overflow
    /// on spans far from the values' scale: none there).
    fn new(range: (f64, f64), n: usize) -> Self {
        let (span, big) = (range.1 - range.0, range.0.abs().max(range.1.abs()));
        let n = if span > 1e-12 * big && span.log10().abs() < 250.0 {
            n
        } else {
            0
        };
        let coord = RangedCoordf64::from(range.0..range.1);
        let mut more = (n..=(4 * n).min(40)).map(|n| (n, coord.key_points(n)));
        let (n, ticks) = more.find(|(_, t)| t.len() > 1).unwrap_or((n, vec![]));
        let step = match ticks[..] {
            [a, b, ..] if b > a => b - a,
            _ => span,
        };
        Axis {
            range,
            n,
            step,
            ticks,
        }
    }

    /// The axis with ticks of the given `step`, if plotters has one.
    fn with_step(range: (f64, f64), step: f64) -> Option<Self> {
        (2..=40)
            .map(|n| Axis::new(range, n))
            .find(|a| (a.step - step).abs() <= 1e-9 * step)
    }

    /// A tick label: as many decimals as the step needs, scientific
    /// notation for very large or small values, a typographic minus.
    pub(super) fn label(&self, v: f64) -> String {
        let decimals = |step: f64| {
            (0..12).find(|&d| {
                let x = step * 10f64.powi(d);
                (x - x.round()).abs() <= 1e-6 * x.abs().max(1.0)
            })
        };
        let big = self.ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        let v = if v.abs() < 1e-9 * self.step { 0.0 } else { v };
        let text = if big >= 1e5 || (big > 0.0 && big < 1e-3) {
            let d = decimals(self.step / 10f64.powf(big.log10().floor())).unwrap_or(3);
            format!("{v:.*e}", d.min(6) as usize)
        } else {
            format!("{v:.*}", decimals(self.step).unwrap_or(10) as usize)
        };
        text.replace('-', "\u{2212}")
    }

    /// Width of the widest tick label.
    fn widest(&self, pen: &Pen) -> f64 {
        let widths = self
            .ticks
            .iter()
            .map(|&t| pen.width(&self.label(t), TICK_LABEL));
        widths.fold(0.0, f64::max)
    }
}

/// Min and max of finite values, clamped to ±1e300 so spans stay finite.
pub(super) fn extent<'a>(values: impl Iterator<Item = &'a f64>) -> Option<(f64, f64)> {
    let finite = values
        .filter(|v| v.is_finite())
        .map(|v| v.clamp(-1e300, 1e300));
    finite.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Axis range holding `ext` with a 4 % margin; `(0, 1)` without data.
pub(super) fn padded(ext: Option<(f64, f64)>) -> (f64, f64) {
    let Some((lo, hi)) = ext else {
        return (0.0, 1.0);
    };
    let (span, mid) = (hi - lo, 0.5 * (lo + hi));
    if span <= mid.abs() * 1e-12 || span <= f64::MIN_POSITIVE {
        let pad = if mid == 0.0 { 1.0 } else { mid.abs() * 0.05 };
        return (mid - pad, mid + pad);
    }
    (lo - 0.04 * span, hi + 0.04 * span)
}

/// Pads the shorter range so both axes have the same units per pixel.
pub(super) fn equalize(x: (f64, f64), y: (f64, f64), w: f64, h: f64) -> ((f64, f64), (f64, f64)) {
    let u = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
    if !(u.is_finite() && u > 0.0) {
        return (x, y);
    }
    let grow = |r: (f64, f64), len: f64| (0.5 * (r.0 + r.1 - u * len), 0.5 * (r.0 + r.1 + u * len));
    (grow(x, w), grow(y, h))
}

/// A legend entry: text, line style, palette colour.
#[derive(Debug, Clone)]
pub(super) struct Key(pub(super) String, pub(super) LineKind, pub(super) usize);

/// What a chart shows.
pub(super) struct Spec<'a> {
    pub(super) fig: &'a Figure<'a>,
    pub(super) title_size: f64,
    /// Finite runs of each series of `fig`.
    pub(super) runs: Vec<Vec<Vec<P>>>,
    /// Data the axes must hold and the legend avoids, but not drawn.
    pub(super) bounds: Vec<Vec<P>>,
    /// Legend entries: the series' (a note if empty), then any added.
    pub(super) keys: Vec<Key>,
    /// A fixed x range (a shared axis).
    pub(super) x_range: Option<(f64, f64)>,
    /// Tick labels and x label under the axes.
    pub(super) x_labels: bool,
    /// Least width of the left label area (aligned panels).
    pub(super) min_left: u32,
    /// Largest fraction of the plot height given to head-room for the
    /// legend.
    pub(super) max_headroom: f64,
}

impl<'a> Spec<'a> {
    pub(super) fn new(fig: &'a Figure<'a>, title_size: f64) -> Self {
        let runs: Vec<_> = fig
            .series
            .iter()
            .map(|s| super::decimate::finite_runs(s.x, s.y))
            .collect();
        let keys = fig
            .series
            .iter()
            .zip(&runs)
            .enumerate()
            .filter(|(_, (s, _))| !s.label.is_empty());
        let keys = keys.map(|(i, (s, runs))| {
            let note = if runs.is_empty() { " (no data)" } else { "" };
            Key(format!("{}{note}", ellipsize(s.label)), s.style, i)
        });
        Spec {
            fig,
            title_size,
            keys: keys.collect(),
            runs,
            bounds: Vec::new(),
            x_range: None,
            x_labels: true,
            min_left: 0,
            max_headroom: 0.45,
        }
    }

    pub(super) fn x_extent(&self) -> Option<(f64, f64)> {
        extent(
            self.runs
                .iter()
                .flatten()
                .chain(&self.bounds)
                .flatten()
                .map(|p| &p.0),
        )
    }
}

/// A chart's place and content in its drawing area, in canvas pixels.
pub(super) struct Layout {
    /// Margins (top with the title, right) and label area sizes.
    top: u32,
    right: u32,
    pub(super) left: u32,
    bottom: u32,
    title_h: f64,
    pub(super) x: Axis,
    pub(super) y: Axis,
    pub(super) map: Map,
    /// Top-left corner of the legend in the plotting area.
    pub(super) legend: Option<(i32, i32)>,
    /// Decimated runs of each series.
    pub(super) drawn: Vec<Vec<Vec<P>>>,
}

/// Lays out `spec` in an area of `size` canvas pixels; if the legend hides
/// data everywhere, head-room is made above the data for it.
pub(super) fn plan(spec: &Spec, size: (u32, u32), pen: &Pen) -> Layout {
    let lay = fit(spec, size, pen, 0.0);
    let need =
        legend_box(spec, pen).map_or(1.0, |b| (b.1 + 2.0 * LEGEND_INSET * pen.s) / lay.map.h);
    match lay.legend {
        Some((_, y)) if y < 0 && need < spec.max_headroom => fit(spec, size, pen, need),
        _ => lay,
    }
}

/// [`plan`] with the fraction `headroom` of the plot kept free above the
/// data. A legend hiding data is returned with its y negated.
fn fit(spec: &Spec, (w, h): (u32, u32), pen: &Pen, headroom: f64) -> Layout {
    let (s, fig) = (pen.s, spec.fig);
    let title_h = if fig.title.is_empty() {
        0.0
    } else {
        spec.title_size * 1.5 * s
    };
    let y_desc = if fig.y_label.is_empty() {
        0.0
    } else {
        (AXIS_LABEL + 8.0) * s
    };
    let bottom = 2.0 * TICK * s
        + match (spec.x_labels, fig.x_label.is_empty()) {
            (false, _) => 0.0,
            (true, true) => TICK_LABEL * s,
            (true, false) => (TICK_LABEL + 10.0 + AXIS_LABEL) * s,
        };
    let top = MARGIN * s + title_h;
    let ph = (f64::from(h) - top - MARGIN * s - bottom)
        .max(20.0 * s)
        .floor();
    let xr = spec.x_range.unwrap_or_else(|| padded(spec.x_extent()));
    let all = spec.runs.iter().flatten().chain(&spec.bounds).flatten();
    let yr = padded(extent(all.map(|p| &p.1)));
    let yr = (yr.0, yr.0 + (yr.1 - yr.0) / (1.0 - headroom));
    let mut left =
        f64::from(spec.min_left).max(y_desc + 2.0 * TICK * s + pen.width("0.0", TICK_LABEL));
    let mut right = 2.0 * MARGIN * s;
    let mut round = 0;
    // Label areas grow until the labels fit (the ticks depend on the sizes).
    let (x, y, pw, xr, yr) = loop {
        let pw = (f64::from(w) - MARGIN * s - left - right)
            .max(20.0 * s)
            .floor();
        let (xr, yr) = if fig.equal_aspect {
            equalize(xr, yr, pw, ph)
        } else {
            (xr, yr)
        };
        // As many x ticks as fit with their labels apart.
        let mut n = (pw / (120.0 * s)).clamp(2.0, 10.0) as usize;
        let mut x = Axis::new(xr, n);
        while n > 2 && x.widest(pen) + 14.0 * s > x.step / (xr.1 - xr.0) * pw {
            n -= 1;
            x = Axis::new(xr, n);
        }
        let mut y = Axis::new(yr, (ph / (75.0 * s)).clamp(2.0, 10.0) as usize);
        if fig.equal_aspect && x.step != y.step {
            // Square grid cells.
            let step = x.step.max(y.step);
            x = Axis::with_step(xr, step).unwrap_or(x);
            y = Axis::with_step(yr, step).unwrap_or(y);
        }
        let need_left = y_desc + 2.0 * TICK * s + y.widest(pen) + 2.0 * s;
        let need_right = match (x.ticks.last(), spec.x_labels) {
            (Some(&t), true) => {
                let end =
                    (t - xr.0) / (xr.1 - xr.0) * pw + 0.5 * pen.width(&x.label(t), TICK_LABEL);
                MARGIN * s + (end - pw).max(0.0)
            }
            _ => right,
        };
        round += 1;
        if round == 4 || (need_left <= left + 0.5 && need_right <= right + 0.5) {
            break (x, y, pw, xr, yr);
        }
        (left, right) = (left.max(need_left), right.max(need_right));
    };
    let map = Map {
        x: xr,
        y: yr,
        w: pw,
        h: ph,
    };
    let kinds = fig.series.iter().map(|s| s.style);
    let drawn: Vec<Vec<Vec<P>>> = spec
        .runs
        .iter()
        .zip(kinds)
        .map(|(r, k)| reduce(r, k, &map, s))
        .collect();
    let legend = legend_box(spec, pen).map(|b| {
        let bounds = decimate(&spec.bounds, &map, 2.0 * s);
        place_legend(b, &map, drawn.iter().flatten().chain(&bounds), s)
    });
    let px = |v: f64| v.round() as u32;
    let (top, right, left, bottom) = (px(top), px(right), px(left), px(bottom));
    Layout {
        top,
        right,
        left,
        bottom,
        title_h,
        x,
        y,
        map,
        legend,
        drawn,
    }
}

/// Reduces the runs of a series for drawing (markers: one run of markers).
fn reduce(runs: &[Vec<P>], kind: LineKind, map: &Map, s: f64) -> Vec<Vec<P>> {
    match kind {
        LineKind::Points => vec![thin_markers(runs, map, 0.75 * MARKER * s)],
        _ => decimate(runs, map, s),
    }
}

/// Size of the legend box, as plotters draws it.
fn legend_box(spec: &Spec, pen: &Pen) -> Option<(f64, f64)> {
    let font = pen.font(LEGEND);
    let mut text = MultiLineText::<(i32, i32), &str>::new((0, 0), &font);
    spec.keys.iter().for_each(|k| text.push_line(k.0.as_str()));
    let (w, h) = text.estimate_dimension().unwrap_or((0, 0));
    let pad = 2.0 * f64::from(pen.px(LEGEND_PAD));
    let sample = f64::from(pen.px(LEGEND_SAMPLE));
    (!spec.keys.is_empty()).then(|| (f64::from(w) + sample + pad, f64::from(h) + pad))
}

/// The legend corner (or edge middle) that hides the least line length;
/// its y is negated if it hides any.
fn place_legend<'a>(
    (w, h): (f64, f64),
    map: &Map,
    runs: impl Iterator<Item = &'a Vec<P>>,
    s: f64,
) -> (i32, i32) {
    let inset = LEGEND_INSET * s;
    let (l, r, c) = (inset, map.w - inset - w, 0.5 * (map.w - w));
    let (t, b, m) = (inset, map.h - inset - h, 0.5 * (map.h - h));
    let spots = [
        (r, t),
        (l, t),
        (l, b),
        (r, b),
        (c, t),
        (c, b),
        (r, m),
        (l, m),
    ];
    let e = 0.5 * LINE * s + 2.0 * s;
    let mut ink = [0.0; 8];
    for run in runs {
        let px: Vec<P> = run.iter().map(|&p| map.px(p)).collect();
        for (spot, ink) in spots.iter().zip(&mut ink) {
            let bx = (spot.0 - e, spot.1 - e, spot.0 + w + e, spot.1 + h + e);
            *ink += match px[..] {
                [p] => 2.0 * MARKER * s * f64::from(inside(p, bx)),
                _ => px
                    .windows(2)
                    .map(|seg| clipped_length(seg[0], seg[1], bx))
                    .sum(),
            };
        }
    }
    let best = (0..8).fold(0, |b, i| if ink[i] < ink[b] { i } else { b });
    let (x, y) = (spots[best].0.round() as i32, spots[best].1.round() as i32);
    (x, if ink[best] > 0.0 { -y.max(1) } else { y })
}

fn inside(p: P, (x0, y0, x1, y1): (f64, f64, f64, f64)) -> u8 {
    u8::from((x0..=x1).contains(&p.0) && (y0..=y1).contains(&p.1))
}

/// Length of the part of segment `a`–`b` inside a box (Liang–Barsky).
fn clipped_length(a: P, b: P, (x0, y0, x1, y1): (f64, f64, f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 && q < 0.0 {
            return 0.0;
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else if p > 0.0 {
            t1 = t1.min(q / p);
        }
    }
    (t1 - t0).max(0.0) * dx.hypot(dy)
}

/// The chart of a layout on `area` (draws nothing).
pub(super) fn build<'b, DB: DrawingBackend>(
    area: &'b DrawingArea<DB, Shift>,
    lay: &Layout,
    pen: &Pen,
) -> Result<ChartContext<'b, DB, Coord>> {
    let m = pen.px(MARGIN);
    let (x, y) = (lay.x.range, lay.y.range);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin_top(lay.top)
        .margin_right(lay.right)
        .margin_bottom(m)
        .margin_left(m);
    builder.set_label_area_size(LabelAreaPosition::Left, lay.left);
    builder.set_label_area_size(LabelAreaPosition::Bottom, lay.bottom);
    builder
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(drawing)
}

/// Draws the runs of one series.
pub(super) fn draw_runs<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Coord>,
    runs: &[Vec<P>],
    (kind, colour): (LineKind, RGBColor),
    pen: &Pen,
) -> Result<()> {
    let style = colour.stroke_width(pen.px(LINE));
    let dot = |p: &P| Circle::new(*p, pen.px(MARKER), colour.filled());
    // plotters' pixel mapping overflows far outside the axes: clamp there
    // (and leave out non-finite samples of overlays).
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let band = |v: f64, r: &std::ops::Range<f64>| {
        v.clamp(11.0 * r.start - 10.0 * r.end, 11.0 * r.end - 10.0 * r.start)
    };
    let clamped = |r: &Vec<P>| {
        let finite = r.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
        finite
            .map(|p| (band(p.0, &xr), band(p.1, &yr)))
            .collect::<Vec<P>>()
    };
    for run in runs.iter().map(clamped) {
        let pts = run.iter().copied();
        match (kind, &run[..]) {
            (LineKind::Points, _) | (_, [_]) => chart.draw_series(run.iter().map(dot)),
            (LineKind::Dashed, _) => chart.draw_series(DashedLineSeries::new(
                pts,
                DASH.0 * pen.s,
                DASH.1 * pen.s,
                style,
            )),
            (LineKind::Solid, _) if pen.svg => chart.draw_series(LineSeries::new(pts, style)),
            // plotters fills a thick polyline as one even-odd polygon, with
            // holes where a path crosses itself: segments, discs at joints.
            (LineKind::Solid, _) => {
                let segments = run.windows(2).map(|s| PathElement::new(s.to_vec(), style));
                chart.draw_series(segments).map_err(drawing)?;
                let joint = (pen.px(LINE) / 2).max(1);
                chart.draw_series(pts.map(|p| Circle::new(p, joint, colour.filled())))
            }
        }
        .map_err(drawing)?;
    }
    Ok(())
}

/// Draws `text` centred at `(cx, cy)` (kept inside the area), shrunk to fit.
pub(super) fn title<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
    (cx, cy): (f64, f64),
    pen: &Pen,
) -> Result<()> {
    let (text, margin) = (ellipsize(text), MARGIN * pen.s);
    let (full, room) = (
        pen.width(&text, size),
        f64::from(area.dim_in_pixel().0) - 2.0 * margin,
    );
    let half = 0.5 * full.min(room);
    let cx = cx.clamp(margin + half, (margin + room - half).max(margin + half));
    pen.centred(
        area,
        &text,
        (size * (room / full).clamp(0.4, 1.0), 0x1a),
        (cx, cy),
    )
}

/// Draws a planned chart: title, mesh, data, frame, legend.
pub(super) fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    spec: &Spec,
    lay: &Layout,
    pen: &Pen,
) -> Result<()> {
    let (fig, s) = (spec.fig, pen.s);
    if !fig.title.is_empty() {
        let cx = f64::from(pen.px(MARGIN) + lay.left) + 0.5 * lay.map.w;
        title(
            area,
            fig.title,
            spec.title_size,
            (cx, MARGIN * s + 0.5 * lay.title_h),
            pen,
        )?;
    }
    let mut chart = build(area, lay, pen)?;
    let (x, y) = (&lay.x, &lay.y);
    let x_fmt = |v: &f64| {
        if spec.x_labels {
            x.label(*v)
        } else {
            String::new()
        }
    };
    let (x_desc, y_desc) = (ellipsize(fig.x_label), ellipsize(fig.y_label));
    chart
        .configure_mesh()
        .bold_line_style(GRID.stroke_width(pen.px(1.0)))
        .max_light_lines(0)
        .axis_style(FRAME.stroke_width(pen.px(FRAME_LINE)))
        .set_all_tick_mark_size(pen.px(TICK))
        .label_style(pen.font(TICK_LABEL))
        .axis_desc_style(pen.font(AXIS_LABEL))
        .x_desc(if spec.x_labels { x_desc.as_str() } else { "" })
        .y_desc(y_desc.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&|v| y.label(*v))
        .y_label_offset(pen.centre_dy(TICK_LABEL))
        .x_labels(x.n)
        .y_labels(y.n)
        .draw()
        .map_err(drawing)?;
    let (len, dy, r) = (
        pen.px(LEGEND_SAMPLE - 9.0) as i32,
        pen.centre_dy(LEGEND),
        pen.px(MARKER),
    );
    for Key(label, kind, colour) in &spec.keys {
        let colour = PALETTE[colour % PALETTE.len()];
        let style = colour.stroke_width(pen.px(LINE));
        let (on, off) = (DASH.0 * s, DASH.1 * s);
        let anno = chart
            .draw_series(std::iter::empty::<Circle<P, u32>>())
            .map_err(drawing)?;
        let line = move |(x, y): (i32, i32)| vec![(x, y - dy), (x + len, y - dy)];
        match kind {
            LineKind::Solid => anno.legend(move |p| PathElement::new(line(p), style)),
            LineKind::Dashed => {
                anno.legend(move |p| DashedPathElement::new(line(p), on, off, style))
            }
            LineKind::Points => {
                anno.legend(move |(x, y)| Circle::new((x + len / 2, y - dy), r, colour.filled()))
            }
        }
        .label(label.as_str());
    }
    // Dashed series (references, limits) last: their gaps show what is under.
    for dashed in [false, true] {
        for (i, (ser, runs)) in fig.series.iter().zip(&lay.drawn).enumerate() {
            if (ser.style == LineKind::Dashed) == dashed {
                draw_runs(
                    &mut chart,
                    runs,
                    (ser.style, PALETTE[i % PALETTE.len()]),
                    pen,
                )?;
            }
        }
    }
    let plot = chart.plotting_area().strip_coord_spec();
    let (pw, ph) = plot.dim_in_pixel();
    let frame = Rectangle::new(
        [(0, 0), (pw as i32 - 1, ph as i32 - 1)],
        FRAME.stroke_width(pen.px(FRAME_LINE)),
    );
    plot.draw(&frame).map_err(drawing)?;
    if spec.runs.iter().all(|r| r.is_empty()) && spec.bounds.is_empty() {
        let at = (f64::from(pw / 2), f64::from(ph / 2));
        pen.centred(&plot, "no finite data to plot", (21.0, 0x70), at)?;
    }
    if let (Some(at), false) = (lay.legend, spec.keys.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::Coordinate(at.0, at.1.abs()))
            .margin(pen.px(LEGEND_PAD))
            .legend_area_size(pen.px(LEGEND_SAMPLE))
            .border_style(RGBColor(0xb0, 0xb0, 0xb0).stroke_width(pen.px(1.0)))
            .background_style(WHITE.filled())
            .label_font(pen.font(LEGEND))
            .draw()
            .map_err(drawing)?;
    }
    Ok(())
}
