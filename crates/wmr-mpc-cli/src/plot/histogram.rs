//! Histograms drawn as step outlines on an ordinary [`Figure`].

use std::path::Path;

use anyhow::Result;

use super::{write_figure, Figure, Series};

/// One data set of a histogram.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Legend text.
    pub label: &'a str,
    /// The values (non-finite ones are left out).
    pub values: &'a [f64],
}

/// A histogram figure: several data sets over shared bins, and vertical
/// dashed marker lines (thresholds).
#[derive(Debug, Clone)]
pub struct Histogram<'a> {
    /// Title drawn above the axes.
    pub title: &'a str,
    /// Label of the horizontal axis, with units.
    pub x_label: &'a str,
    /// The data sets.
    pub samples: Vec<Sample<'a>>,
    /// Number of bins (at least 1).
    pub bins: usize,
    /// Vertical marker lines `(label, x)`.
    pub markers: Vec<(&'a str, f64)>,
}

/// Counts of `values` in `bins` equal bins over `[lo, hi]` (the last bin
/// closed); values outside are ignored.
pub fn bin_counts(values: &[f64], lo: f64, hi: f64, bins: usize) -> Vec<usize> {
    let bins = bins.max(1);
    let mut counts = vec![0; bins];
    let width = (hi - lo) / bins as f64;
    for &v in values.iter().filter(|v| v.is_finite()) {
        if v < lo || v > hi {
            continue;
        }
        let i = if width > 0.0 {
            (((v - lo) / width) as usize).min(bins - 1)
        } else {
            0
        };
        counts[i] += 1;
    }
    counts
}

/// The step outline `(x, y)` of `counts` over bins from `lo` of `width`.
fn outline(counts: &[usize], lo: f64, width: f64) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![lo];
    let mut y = vec![0.0];
    for (i, &c) in counts.iter().enumerate() {
        let (a, b) = (lo + i as f64 * width, lo + (i + 1) as f64 * width);
        x.extend([a, b]);
        y.extend([c as f64, c as f64]);
    }
    x.push(lo + counts.len() as f64 * width);
    y.push(0.0);
    (x, y)
}

/// Writes `hist` to `<dir>/<stem>.svg` (and `.png` if `png`): the counts
/// per bin against the value, bins spanning every finite value and marker.
pub fn write_histogram(hist: &Histogram, dir: &Path, stem: &str, png: bool) -> Result<()> {
    let finite = hist
        .samples
        .iter()
        .flat_map(|s| s.values.iter().copied())
        .chain(hist.markers.iter().map(|m| m.1))
        .filter(|v| v.is_finite());
    let (mut lo, mut hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if lo > hi {
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo <= 0.0 {
        hi = lo + lo.abs().max(1.0) * 1e-3;
    }
    let bins = hist.bins.max(1);
    let width = (hi - lo) / bins as f64;
    let outlines: Vec<(Vec<f64>, Vec<f64>)> = hist
        .samples
        .iter()
        .map(|s| outline(&bin_counts(s.values, lo, hi, bins), lo, width))
        .collect();
    let top = outlines
        .iter()
        .flat_map(|o| o.1.iter().copied())
        .fold(1.0, f64::max);
    let markers: Vec<([f64; 2], [f64; 2])> = hist
        .markers
        .iter()
        .map(|m| ([m.1, m.1], [0.0, top]))
        .collect();
    let mut series: Vec<Series> = hist
        .samples
        .iter()
        .zip(&outlines)
        .map(|(s, (x, y))| Series::solid(s.label, x, y))
        .collect();
    for ((label, _), (x, y)) in hist.markers.iter().zip(&markers) {
        series.push(Series::dashed(label, x, y));
    }
    write_figure(
        &Figure {
            title: hist.title,
            x_label: hist.x_label,
            y_label: "runs",
            series,
            equal_aspect: false,
        },
        dir,
        stem,
        png,
    )
}
