//! Rendering: panels to SVG (4× canvas, scaled back by its `viewBox`) and
//! supersampled PNG files, and animation frames over a [`Backdrop`].

use std::path::Path;

use anyhow::{anyhow, Context, Result};
use plotters::backend::RGBPixel;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::chart::{self, plan, Key, Spec};
use super::decimate::{Ink, P};
use super::draw::{self, build, draw, draw_runs};
use super::style::{drawing, register_font, Coord, Pen, PALETTE, SUBTITLE, TITLE};
use super::{Figure, LineKind, Points};

/// Canvas pixels per SVG pixel.
const SVG_SCALE: u32 = 4;
/// Budget of a supersampled PNG canvas (bytes); at most 3× per axis.
const SUPERSAMPLE_BUDGET: u64 = 96 << 20;

/// How panels are arranged.
pub(super) enum Layout<'a> {
    Single(&'a Figure<'a>),
    Stacked(&'a str, &'a [Figure<'a>]),
    Grid(&'a str, &'a [Figure<'a>], usize),
}

impl Layout<'_> {
    fn size(&self) -> (u32, u32) {
        match self {
            Layout::Single(_) => (1000, 750),
            Layout::Stacked(_, p) => {
                let subtitles = p.iter().filter(|f| !f.title.is_empty()).count() as f64;
                let h = 230.0 + 310.0 * p.len().max(1) as f64 + 33.0 * subtitles;
                (1000, h.clamp(750.0, 4000.0) as u32)
            }
            Layout::Grid(_, p, cols) => (1000, 120 + 440 * p.len().div_ceil(*cols).max(1) as u32),
        }
    }

    /// Draws the panels on `area`: stacked ones share the x axis (tick
    /// labels under the last) and align their y axes; a grid's panels all
    /// hold every panel's data.
    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        pen: &Pen,
    ) -> Result<()> {
        area.fill(&WHITE).map_err(drawing)?;
        let (title, panels, cols, stacked) = match self {
            Layout::Single(fig) => {
                let spec = Spec::new(fig, TITLE);
                return draw(area, &spec, &plan(&spec, area.dim_in_pixel(), pen), pen);
            }
            Layout::Stacked(title, panels) => (*title, *panels, 1, true),
            Layout::Grid(title, panels, cols) => (*title, *panels, *cols, false),
        };
        if panels.is_empty() {
            let (x_label, y_label, series) = ("", "", vec![]);
            let head = Figure {
                title,
                x_label,
                y_label,
                series,
                equal_aspect: false,
            };
            return Layout::Single(&head).draw(area, pen);
        }
        let top = if title.is_empty() {
            0
        } else {
            pen.px(TITLE * 1.5 + 8.0)
        };
        let (head, body) = area.split_vertically(top);
        let cells = body.split_evenly((panels.len().div_ceil(cols), cols));
        let mut specs: Vec<Spec> = panels.iter().map(|f| Spec::new(f, SUBTITLE)).collect();
        let all = || specs.iter().flat_map(|s| s.runs.iter().flatten().flatten());
        let (x, y) = (
            chart::extent(all().map(|p| &p.0)),
            chart::extent(all().map(|p| &p.1)),
        );
        let union = specs
            .iter()
            .filter_map(Spec::x_extent)
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)));
        let last = specs.len() - 1;
        for (i, s) in specs.iter_mut().enumerate() {
            match (stacked, x, y) {
                (true, ..) => (s.x_range, s.x_labels) = (Some(chart::padded(union)), i == last),
                (false, Some(x), Some(y)) => s.bounds = vec![vec![(x.0, y.0)], vec![(x.1, y.1)]],
                _ => {}
            }
        }
        let plan_all = |specs: &[Spec]| {
            let cells = specs.iter().zip(&cells);
            cells
                .map(|(s, c)| plan(s, c.dim_in_pixel(), pen))
                .collect::<Vec<_>>()
        };
        let mut lays = plan_all(&specs);
        if stacked {
            let left = lays.iter().map(|l| l.left).max().unwrap_or(0);
            specs.iter_mut().for_each(|s| s.min_left = left);
            lays = plan_all(&specs);
        }
        for ((spec, lay), cell) in specs.iter().zip(&lays).zip(&cells) {
            draw(cell, spec, lay, pen)?;
        }
        // The overall title, centred over the axes of stacked panels.
        let cx = match stacked {
            true => f64::from(pen.px(16.0) + lays[0].left) + 0.5 * lays[0].map.w,
            false => 0.5 * f64::from(area.dim_in_pixel().0),
        };
        let cy = 0.5 * f64::from(top) + 8.0 * pen.s;
        match title.is_empty() {
            true => Ok(()),
            false => draw::title(&head, title, TITLE, (cx, cy), pen),
        }
    }
}

/// Writes `<stem>.svg` and, if `png`, `<stem>.png` of `layout` into `dir`.
pub(super) fn write_files(layout: &Layout, dir: &Path, stem: &str, png: bool) -> Result<()> {
    register_font()?;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating figure directory {}", dir.display()))?;
    let path = dir.join(format!("{stem}.svg"));
    let svg = svg(layout).with_context(|| format!("drawing {}", path.display()))?;
    std::fs::write(&path, svg).with_context(|| format!("writing {}", path.display()))?;
    if png {
        let path = dir.join(format!("{stem}.png"));
        write_png(layout, &path).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn svg(layout: &Layout) -> Result<String> {
    let ((w, h), k) = (layout.size(), SVG_SCALE);
    let mut svg = String::new();
    {
        let area = SVGBackend::with_string(&mut svg, (w * k, h * k)).into_drawing_area();
        layout.draw(
            &area,
            &Pen {
                svg: true,
                s: f64::from(k),
            },
        )?;
        area.present().map_err(drawing)?;
    }
    // plotters writes integer coordinates: the canvas is `SVG_SCALE` times
    // the nominal size, which the viewBox brings back.
    let big = format!("<svg width=\"{}\" height=\"{}\" viewBox=", w * k, h * k);
    Ok(match svg.strip_prefix(&big) {
        Some(rest) => format!("<svg width=\"{w}\" height=\"{h}\" viewBox={rest}"),
        None => svg,
    })
}

/// Runs `paint` on the RGB pixels `buffer` of `size`.
pub(super) fn paint<F>(buffer: &mut [u8], size: (u32, u32), paint: F) -> Result<()>
where
    F: FnOnce(&DrawingArea<BitMapBackend<RGBPixel>, Shift>) -> Result<()>,
{
    let backend = BitMapBackend::<RGBPixel>::with_buffer_and_format(buffer, size);
    let area = backend
        .map_err(|e| anyhow!("creating the raster canvas: {e}"))?
        .into_drawing_area();
    paint(&area)?;
    area.present().map_err(drawing)
}

/// Draws at up to 3× and box-filters down (plotters' raster lines are not
/// anti-aliased).
fn write_png(layout: &Layout, path: &Path) -> Result<()> {
    let (w, h) = layout.size();
    let fits = |k: &u32| 3 * u64::from(w * k) * u64::from(h * k) <= SUPERSAMPLE_BUDGET;
    let k = (1..=3).rev().find(fits).unwrap_or(1);
    let mut big = vec![0xffu8; 3 * (w * k * h * k) as usize];
    let pen = Pen {
        svg: false,
        s: f64::from(k),
    };
    paint(&mut big, (w * k, h * k), |area| layout.draw(area, &pen))?;
    let mut file = BitMapBackend::new(path, (w, h));
    let small = downsample(&big, (w * k) as usize, k as usize);
    file.blit_bitmap((0, 0), (w, h), &small)
        .map_err(|e| anyhow!("{e}"))?;
    file.present().map_err(|e| anyhow!("{e}"))
}

/// Box-filters an RGB image `w` pixels wide down by `k` in each direction
/// (`k` up to 257: the column sums are `u16`): each output value the
/// rounded mean of its `k × k` inputs; a partial band or column at the end
/// is left out. The rows of a band are summed first (a loop the compiler
/// vectorizes), then the columns, and the mean is read from a table: with
/// a division per value this was half of `--animate`'s time.
pub(super) fn downsample(src: &[u8], w: usize, k: usize) -> Vec<u8> {
    let (n, sw) = (k * k, w / k);
    let mean: Vec<u8> = (0..=255 * n + n / 2).map(|v| (v / n) as u8).collect();
    let mut out = vec![0u8; 3 * sw * (src.len() / (3 * w * k))];
    let mut columns = vec![0u16; 3 * w];
    for (band, line) in src
        .chunks_exact(3 * w * k)
        .zip(out.chunks_exact_mut(3 * sw))
    {
        columns.fill(0);
        for row in band.chunks_exact(3 * w) {
            let sums = columns.iter_mut().zip(row);
            sums.for_each(|(sum, &v)| *sum += u16::from(v));
        }
        for (px, rgb) in columns.chunks_exact(3 * k).zip(line.chunks_exact_mut(3)) {
            let mut sum = [n / 2; 3];
            for p in px.chunks_exact(3) {
                (0..3).for_each(|c| sum[c] += usize::from(p[c]));
            }
            (0..3).for_each(|c| rgb[c] = mean[sum[c]]);
        }
    }
    out
}

/// What changes from frame to frame over a [`Backdrop`].
#[derive(Debug, Default)]
pub struct Overlay {
    /// Lines `(palette colour, style, samples)`.
    pub lines: Vec<(usize, LineKind, Points)>,
    /// Closed outlines `(palette colour, fill tint 0..=1, corners)`; the
    /// fill is the colour mixed with white (0: white). Drawn over the lines
    /// and the dashed series of the backdrop, under the markers.
    pub shapes: Vec<(usize, f64, Points)>,
    /// Text at the right end of the title row (a time stamp).
    pub stamp: String,
}

/// Fixed axes with what does not move drawn once (title, mesh, static
/// series, legend), for drawing animation frames on, at 2× (box-filtered).
pub struct Backdrop {
    lay: chart::Layout,
    /// The dashed series (colour, runs), drawn again over the frames' lines.
    dashed: Vec<(usize, Vec<Vec<P>>)>,
    pen: Pen,
    size: (u32, u32),
    canvas: Vec<u8>,
}

impl Backdrop {
    /// `fig`'s series are drawn (colours 0, 1, ...); `keys` are legend
    /// entries `(label, style, palette colour)` of what the frames draw;
    /// the axes hold `bounds` too, and the legend avoids them.
    pub fn new(
        fig: &Figure,
        keys: &[(&str, LineKind, usize)],
        bounds: Vec<Vec<P>>,
        size: (u32, u32),
    ) -> Result<Self> {
        register_font()?;
        let pen = Pen { svg: false, s: 2.0 };
        let mut spec = Spec::new(fig, TITLE);
        (spec.bounds, spec.max_headroom) = (bounds, 0.25);
        spec.keys.extend(
            keys.iter()
                .map(|&(l, kind, colour)| Key(l.to_string(), kind, colour)),
        );
        let big = (size.0 * 2, size.1 * 2);
        let lay = plan(&spec, big, &pen);
        let mut canvas = vec![0xffu8; 3 * (big.0 * big.1) as usize];
        paint(&mut canvas, big, |area| draw(area, &spec, &lay, &pen))?;
        let dashed = fig.series.iter().zip(&lay.drawn).enumerate();
        let dashed = dashed.filter(|(_, (s, _))| s.style == LineKind::Dashed);
        let dashed = dashed.map(|(i, (_, runs))| (i, runs.clone())).collect();
        Ok(Backdrop {
            dashed,
            lay,
            pen,
            size,
            canvas,
        })
    }

    /// The samples of a line to draw: runs of indices into `run` (a prefix
    /// of `run` keeps a prefix of them, up to its last pixel column).
    pub fn keep(&self, run: &[(f64, f64)]) -> Vec<Vec<usize>> {
        Ink::new(&self.lay.map, self.pen.s).keep(run)
    }

    /// One frame: RGB pixels, row by row.
    pub fn frame(&self, overlay: &Overlay) -> Result<Vec<u8>> {
        let (w, h) = (self.size.0 * 2, self.size.1 * 2);
        let (mut big, pen) = (self.canvas.clone(), &self.pen);
        let colour = |i: &usize| PALETTE[i % PALETTE.len()];
        paint(&mut big, (w, h), |area| {
            let mut chart = build(area, &self.lay, pen)?;
            let lines = |chart: &mut ChartContext<'_, _, Coord>, markers: bool| {
                let lines = overlay
                    .lines
                    .iter()
                    .filter(|l| (l.1 == LineKind::Points) == markers);
                let mut each =
                    lines.map(|(c, kind, pts)| (std::slice::from_ref(pts), (*kind, colour(c))));
                each.try_for_each(|(pts, style)| draw_runs(chart, pts, style, pen))
            };
            // Lines, then the dashed series (a reference stays visible), the
            // shapes, and markers on top.
            lines(&mut chart, false)?;
            for (c, runs) in &self.dashed {
                draw_runs(&mut chart, runs, (LineKind::Dashed, colour(c)), pen)?;
            }
            for (c, tint, corners) in &overlay.shapes {
                let mix = |v: u8| (255.0 - tint * (255.0 - f64::from(v))).round() as u8;
                let c = colour(c);
                let closed: Vec<P> = corners.iter().chain(corners.first()).copied().collect();
                let shape = [
                    Polygon::new(
                        corners.clone(),
                        RGBColor(mix(c.0), mix(c.1), mix(c.2)).filled(),
                    )
                    .into_dyn(),
                    PathElement::new(closed, c.stroke_width(pen.px(1.5))).into_dyn(),
                ];
                chart.draw_series(shape).map_err(drawing)?;
            }
            lines(&mut chart, true)?;
            let style = pen
                .font(TITLE * 0.8)
                .pos(Pos::new(HPos::Right, VPos::Center));
            let at = (
                (f64::from(w) - 16.0 * pen.s) as i32,
                (16.0 + 0.75 * TITLE) as i32 * 2 + pen.centre_dy(TITLE * 0.8),
            );
            area.draw_text(&overlay.stamp, &style, at).map_err(drawing)
        })?;
        Ok(downsample(&big, w as usize, 2))
    }
}
