//! Axis scales: data ranges, equal aspect, tick positions and tick labels.

use super::style::RANGE_MARGIN;

/// Min and max of finite values, clamped to ±1e300 so spans stay finite.
pub(super) fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .map(|v| v.clamp(-1e300, 1e300))
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Axis range covering `ext` with a small margin; `(0, 1)` without data.
pub(super) fn padded_range(ext: Option<(f64, f64)>) -> (f64, f64) {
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
pub(super) fn equalize(x: (f64, f64), y: (f64, f64), pw: f64, ph: f64) -> ((f64, f64), (f64, f64)) {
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

/// Splits a positive finite `v` into `(m, 10ⁿ)` with `v = m × 10ⁿ` and
/// `1 ≤ m < 10`; `None` for any other `v`.
fn decade(v: f64) -> Option<(f64, f64)> {
    (v.is_finite() && v > 0.0).then(|| {
        let base = 10f64.powf(v.log10().floor());
        (v / base, base)
    })
}

/// Smallest "nice" number (1, 2, 2.5 or 5 × 10ⁿ) that is ≥ `raw`.
pub(super) fn nice_step(raw: f64) -> f64 {
    let Some((m, base)) = decade(raw) else {
        return 1.0;
    };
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

/// The next smaller "nice" number below a nice `step`.
fn nice_step_below(step: f64) -> f64 {
    let Some((m, base)) = decade(step) else {
        return 1.0;
    };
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

/// Tick step for a range drawn over `len_px` pixels, aiming at one tick
/// per `px_per_tick` pixels.
pub(super) fn step_for(range: (f64, f64), len_px: f64, px_per_tick: f64) -> f64 {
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

/// Multiples of `step` inside `[lo, hi]` (empty for degenerate input).
pub(super) fn ticks_with_step(lo: f64, hi: f64, step: f64) -> Vec<f64> {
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
pub(super) enum TickFormat {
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

pub(super) fn format_tick(v: f64, f: TickFormat) -> String {
    let s = match f {
        TickFormat::Fixed(d) => format!("{:.*}", d, v),
        TickFormat::Sci(_) if v == 0.0 => "0".to_string(),
        TickFormat::Sci(d) => format!("{:.*e}", d, v),
    };
    // Typographic minus sign (also in exponents).
    s.replace('-', "\u{2212}")
}

/// One axis: its data range, tick positions and how ticks are labelled.
pub(super) struct Axis {
    pub(super) range: (f64, f64),
    pub(super) ticks: Vec<f64>,
    format: TickFormat,
}

impl Axis {
    /// Ticks at the multiples of `step` inside `range`.
    pub(super) fn new(range: (f64, f64), step: f64) -> Self {
        let ticks = ticks_with_step(range.0, range.1, step);
        let format = tick_format(&ticks, step);
        Axis {
            range,
            ticks,
            format,
        }
    }

    /// The ticks with their labels.
    pub(super) fn labels(&self) -> impl Iterator<Item = (f64, String)> + '_ {
        self.ticks.iter().map(|&t| (t, format_tick(t, self.format)))
    }
}
