//! The legend: its entries and size, its placement where it hides the least
//! data, and its drawing.

use anyhow::Result;
use plotters::backend::DrawingBackend;
use plotters::style::text_anchor::HPos;

use super::draw::{Rect, SeriesGeom};
use super::painter::{ellipsize, to_px, Painter, Px, VRef};
use super::scene::PanelData;
use super::style::{
    BACKGROUND, LEGEND_BORDER, LEGEND_INSET, LEGEND_PAD, LEGEND_ROW, LEGEND_SAMPLE,
    LEGEND_SAMPLE_GAP, LEGEND_SIZE, LINE_WIDTH, TEXT,
};

struct LegendEntry {
    series: usize,
    text: String,
}

pub(super) struct Legend {
    entries: Vec<LegendEntry>,
    pub(super) w: f64,
    pub(super) h: f64,
}

pub(super) fn build_legend<DB: DrawingBackend>(
    p: &Painter<DB>,
    panel: &PanelData,
) -> Option<Legend> {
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

    fn mark_px(&mut self, p: Px) {
        self.mark(f64::from(p.0), f64::from(p.1));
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

    /// Marks the ink of a projected series.
    fn mark_geom(&mut self, g: &SeriesGeom) {
        for run in &g.runs {
            if let [only] = run.as_slice() {
                self.mark_px(*only);
            }
            for seg in run.windows(2) {
                self.mark_segment(seg[0], seg[1]);
            }
        }
        for &q in &g.markers {
            self.mark_px(q);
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

/// Places `legend` in the plotting area `rect` holding the series `geoms`:
/// tries candidate positions (top-left corners) in order of preference and
/// returns the one covering the least ink, with its ink score (0 when the
/// legend hides no data).
pub(super) fn place_legend(
    legend: &Legend,
    rect: Rect,
    geoms: &[SeriesGeom],
    s: f64,
) -> ((f64, f64), usize) {
    let mut occ = Occupancy::new(rect, 4.0 * s);
    for g in geoms {
        occ.mark_geom(g);
    }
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

/// Draws `lg` with its top-left corner at `(x, y)`.
pub(super) fn draw_legend<DB: DrawingBackend>(
    p: &Painter<DB>,
    pd: &PanelData,
    lg: &Legend,
    (x, y): (f64, f64),
) -> Result<()> {
    let s = p.s;
    let (x0, y0, x1, y1) = (to_px(x), to_px(y), to_px(x + lg.w), to_px(y + lg.h));
    let b = p.width(1.0) as i32;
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
        let geom = SeriesGeom::sample(sd.kind, sx0, sx1, cy);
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
