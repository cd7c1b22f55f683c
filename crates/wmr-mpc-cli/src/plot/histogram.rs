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

/// The step outline `(x, y)` of the counts of `values` in `bins` equal bins
/// of `width` from `lo` (the last bin closed; values outside ignored).
fn outline(values: &[f64], lo: f64, width: f64, bins: usize) -> (Vec<f64>, Vec<f64>) {
    let mut counts = vec![0.0; bins];
    let hi = lo + width * bins as f64;
    for &v in values.iter().filter(|v| (lo..=hi).contains(*v)) {
        counts[(((v - lo) / width) as usize).min(bins - 1)] += 1.0;
    }
    let edge = |i: usize| lo + i as f64 * width;
    let x = (0..=bins).flat_map(|i| [edge(i), edge(i)]).collect();
    let y = std::iter::once(0.0)
        .chain(counts.iter().flat_map(|&c| [c, c]))
        .chain([0.0]);
    (x, y.collect())
}

/// Writes `hist` to `<dir>/<stem>.svg` (and `.png` if `png`): the counts
/// per bin against the value, bins spanning every finite value and marker.
pub fn write_histogram(hist: &Histogram, dir: &Path, stem: &str, png: bool) -> Result<()> {
    let values = hist.samples.iter().flat_map(|s| s.values.iter().copied());
    let finite = values
        .chain(hist.markers.iter().map(|m| m.1))
        .filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (lo, hi) = if lo > hi { (0.0, 1.0) } else { (lo, hi) };
    let hi = if hi > lo {
        hi
    } else {
        lo + lo.abs().max(1.0) * 1e-3
    };
    let bins = hist.bins.max(1);
    let width = (hi - lo) / bins as f64;
    let outlines: Vec<_> = hist
        .samples
        .iter()
        .map(|s| outline(s.values, lo, width, bins))
        .collect();
    let top = outlines
        .iter()
        .flat_map(|o| o.1.iter().copied())
        .fold(1.0, f64::max);
    let markers: Vec<_> = hist
        .markers
        .iter()
        .map(|m| ([m.1, m.1], [0.0, top]))
        .collect();
    let samples = hist.samples.iter().zip(&outlines);
    let mut series: Vec<Series> = samples
        .map(|(s, (x, y))| Series::solid(s.label, x, y))
        .collect();
    let lines = hist.markers.iter().zip(&markers);
    series.extend(lines.map(|((label, _), (x, y))| Series::dashed(label, x, y)));
    let (title, x_label) = (hist.title, hist.x_label);
    let fig = Figure {
        title,
        x_label,
        y_label: "runs",
        series,
        equal_aspect: false,
    };
    write_figure(&fig, dir, stem, png)
}
