//! One chart's layout for plotters' `ChartBuilder`: ranges, ticks (plotters'
//! key points), label area sizes from the measured labels, the legend's
//! place and the decimated data. Sizes are canvas pixels.

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::decimate::{decimate, thin_markers, Map, P};
use super::style::*;
use super::{Figure, LineKind};

/// An axis: range and plotters' key points (at most `n`) as ticks.
#[derive(Debug, Clone)]
pub(super) struct Axis {
    pub(super) range: (f64, f64),
    pub(super) n: usize,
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

    /// Whether the data have a finite coordinate and every finite one is a
    /// whole number.
    fn whole(&self, coord: impl Fn(&P) -> f64) -> bool {
        let all = self.runs.iter().flatten().chain(&self.bounds).flatten();
        let mut finite = all.map(coord).filter(|v| v.is_finite()).peekable();
        finite.peek().is_some() && finite.all(|v| v.fract() == 0.0)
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
    pub(super) top: u32,
    pub(super) right: u32,
    pub(super) left: u32,
    pub(super) bottom: u32,
    pub(super) title_h: f64,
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
    let whole = (spec.whole(|p| p.0), spec.whole(|p| p.1));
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
        // Whole numbers only (counts, indices): no ticks between them.
        for (a, r, whole) in [(&mut x, xr, whole.0), (&mut y, yr, whole.1)] {
            if whole && a.step < 1.0 {
                *a = Axis::with_step(r, 1.0).unwrap_or(a.clone());
            }
        }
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
