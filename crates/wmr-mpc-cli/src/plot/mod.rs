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
//!
//! Files: [`scene`] cleans the input up, [`scale`] computes ranges and ticks,
//! [`layout`] places panels, axes and legends ([`legend`]), [`render`] draws
//! them through the [`painter`] (text, rectangles) and [`draw`] (data
//! series) helpers, and [`backend`] writes the SVG and PNG files with the
//! font registered by [`font`]. Sizes and colours live in [`style`].

mod backend;
mod draw;
mod font;
pub mod histogram;
mod layout;
mod legend;
mod painter;
mod render;
mod scale;
mod scene;
mod style;
#[cfg(test)]
mod tests;

use std::path::Path;

use anyhow::Result;

use backend::write_scene;
use scene::Scene;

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

    fn with_style(label: &'a str, x: &'a [f64], y: &'a [f64], style: LineKind) -> Self {
        Self { label, x, y, style }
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
    write_scene(&Scene::single(fig), dir, stem, png)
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
    write_scene(&Scene::stacked(title, panels), dir, stem, png)
}
