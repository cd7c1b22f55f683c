//! Line figures (SVG and PNG) of plain `f64` data, on plotters' charts.
//!
//! The module knows nothing about robots: callers group slices of numbers
//! into [`Series`] and [`Figure`]s, and [`write_figure`], [`write_panels`]
//! (stacked, shared x) and [`write_grid`] write `<stem>.svg` (and
//! `<stem>.png`); a [`Backdrop`] renders animation frames over fixed axes.
//!
//! plotters does the charts: `ChartBuilder` and its label areas
//! (`set_label_area_size`), the mesh (grid, ticks, tick labels, axis
//! labels), the series (`LineSeries`, `DashedLineSeries`, circles), the
//! legend (`series_label`/`legend`, `configure_series_labels` at a
//! `SeriesLabelPosition`), text measurement (`estimate_dimension`,
//! `box_size`) and both backends. What it lacks is here:
//!
//! * Ticks are plotters' key points, made equal on both axes of an
//!   equal-aspect figure (square grid), written with the decimals the step
//!   needs and a typographic minus; label areas are sized from the measured
//!   labels, so nothing is clipped.
//! * The legend goes to the corner (or edge middle) where it hides the least
//!   drawn line length; when every place hides data, head-room is added
//!   above the data.
//! * Long series are decimated ([`decimate`]): per pixel column only the
//!   first, lowest, highest and last of consecutive points stay, and a
//!   stretch that retraces pixels the series inked before (a converged lap)
//!   is dropped, so a 10⁶-step run draws about as fast and small as a short
//!   one. Non-finite samples break a line; an empty series is marked
//!   "(no data)" in the legend, a chart without data says so.
//! * SVGs are drawn on a 4× canvas and scaled back with their `viewBox`
//!   (plotters writes integer pixels); PNGs are drawn at up to 3× and box
//!   filtered down (plotters' raster lines are aliased). Text is DejaVu
//!   Sans, embedded in the binary and registered with plotters' `ab_glyph`
//!   font table (no system fonts), its size corrected so SVG and PNG match.
//!
//! Files: [`chart`] lays out one chart and [`draw`] draws it, [`style`]
//! holds sizes, colours and the font, [`decimate`] reduces the data,
//! [`render`] arranges panels and writes files and frames, [`histogram`]
//! builds histograms on a [`Figure`].

mod chart;
mod decimate;
mod draw;
pub mod histogram;
mod render;
mod style;
#[cfg(test)]
mod tests;

use std::path::Path;

use anyhow::Result;

// The wheel_limits example includes this module and uses part of it.
#[allow(unused_imports)]
pub use render::{Backdrop, Overlay};
#[allow(unused_imports)]
pub use style::PALETTE;

/// Samples `(x, y)` of a line or the corners of a shape, in data units.
pub type Points = Vec<(f64, f64)>;

/// How a [`Series`] is drawn.
#[allow(dead_code)] // Not every caller uses every variant.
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
/// Extra samples of the longer of `x` and `y` are ignored. Samples where
/// `x` or `y` is not finite are skipped, and a line is broken there.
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

#[allow(dead_code)] // Convenience constructors; not every caller needs all.
impl<'a> Series<'a> {
    /// A solid-line series.
    pub fn solid(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self::with_style(label, x, y, LineKind::Solid)
    }

    /// A dashed-line series (typically a reference).
    pub fn dashed(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self::with_style(label, x, y, LineKind::Dashed)
    }

    /// A series drawn as unconnected markers.
    pub fn points(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self::with_style(label, x, y, LineKind::Points)
    }

    /// A series of the given style.
    pub fn with_style(label: &'a str, x: &'a [f64], y: &'a [f64], style: LineKind) -> Self {
        Self { label, x, y, style }
    }
}

/// A single set of axes with any number of series.
///
/// Axis labels should carry units, e.g. `"x (m)"`. Series take the colours
/// of the colour-blind-safe Okabe–Ito palette in order and are drawn in
/// order (later ones on top), dashed series last so that a reference stays
/// visible where the data coincides with it.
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

/// Writes `fig` to `<dir>/<stem>.svg` and, if `png`, `<dir>/<stem>.png`
/// (1000 × 750 px). `dir` is created if needed.
///
/// Any data is accepted (empty, NaN, infinite, mismatched lengths); errors
/// are I/O or rendering failures and name the file.
pub fn write_figure(fig: &Figure, dir: &Path, stem: &str, png: bool) -> Result<()> {
    render::write_files(&render::Layout::Single(fig), dir, stem, png)
}

/// Writes panels stacked vertically on a shared x axis (the union of their
/// x ranges; tick labels and x label under the bottom panel) to
/// `<dir>/<stem>.svg` (and `.png`). `title` is the overall title; each
/// panel's own `title` is its sub-title. `equal_aspect` is ignored.
pub fn write_panels(
    title: &str,
    panels: &[Figure],
    dir: &Path,
    stem: &str,
    png: bool,
) -> Result<()> {
    render::write_files(&render::Layout::Stacked(title, panels), dir, stem, png)
}

/// Writes panels on a grid of `cols` columns, on common axes (each holds
/// every panel's data), to `<dir>/<stem>.svg` (and `.png`); `title` is the
/// overall title, each panel's `title` its sub-title.
pub fn write_grid(
    title: &str,
    panels: &[Figure],
    cols: usize,
    dir: &Path,
    stem: &str,
    png: bool,
) -> Result<()> {
    let layout = render::Layout::Grid(title, panels, cols.max(1));
    render::write_files(&layout, dir, stem, png)
}
