//! Data series in output pixels: the data → pixel mapping, decimation of
//! long series, dash patterns and the drawing of lines and markers.

use anyhow::Result;
use plotters::backend::DrawingBackend;
use plotters::element::{Circle, PathElement};
use plotters::style::{Color, RGBColor};

use super::backend::{drawing_error, Output};
use super::painter::{to_px, Painter, Px};
use super::scene::SeriesData;
use super::style::{DASH_OFF, DASH_ON, LINE_WIDTH, MARKER_RADIUS};
use super::LineKind;

/// An axis-aligned rectangle in output pixels.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rect {
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) x1: f64,
    pub(super) y1: f64,
}

impl Rect {
    pub(super) fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    pub(super) fn h(&self) -> f64 {
        self.y1 - self.y0
    }
}

/// Data → pixel mapping of one panel.
pub(super) struct Mapping {
    pub(super) rect: Rect,
    pub(super) x: (f64, f64),
    pub(super) y: (f64, f64),
}

impl Mapping {
    pub(super) fn px(&self, x: f64) -> f64 {
        let v = self.rect.x0 + (x - self.x.0) / (self.x.1 - self.x.0) * self.rect.w();
        self.clamp(v)
    }
    pub(super) fn py(&self, y: f64) -> f64 {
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
pub(super) struct SeriesGeom {
    pub(super) runs: Vec<Vec<Px>>,
    pub(super) markers: Vec<Px>,
}

impl SeriesGeom {
    fn lines(runs: Vec<Vec<Px>>) -> Self {
        SeriesGeom {
            runs,
            markers: Vec::new(),
        }
    }

    fn markers(markers: Vec<Px>) -> Self {
        SeriesGeom {
            runs: Vec::new(),
            markers,
        }
    }

    /// Projects a series: markers for [`LineKind::Points`] (thinned out where
    /// they would overlap), decimated runs for lines.
    pub(super) fn project(sd: &SeriesData, m: &Mapping, s: f64) -> Self {
        match sd.kind {
            LineKind::Points => {
                Self::markers(project_markers(&sd.runs, m, 0.75 * MARKER_RADIUS * s))
            }
            _ => Self::lines(sd.runs.iter().map(|r| project_run(r, m)).collect()),
        }
    }

    /// The legend sample of a series: a line from `x0` to `x1` at height `y`,
    /// or for [`LineKind::Points`] one marker in its middle.
    pub(super) fn sample(kind: LineKind, x0: f64, x1: f64, y: f64) -> Self {
        match kind {
            LineKind::Points => Self::markers(vec![(to_px(0.5 * (x0 + x1)), to_px(y))]),
            _ => Self::lines(vec![vec![(to_px(x0), to_px(y)), (to_px(x1), to_px(y))]]),
        }
    }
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

/// Splits a polyline into dashes of length `on` separated by gaps of `off`
/// (both in pixels), continuing the pattern across vertices.
pub(super) fn dash_pieces(pts: &[Px], on: f64, off: f64) -> Vec<Vec<Px>> {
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

impl<DB: DrawingBackend> Painter<'_, DB> {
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
    pub(super) fn series(&self, geom: &SeriesGeom, kind: LineKind, color: &RGBColor) -> Result<()> {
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
