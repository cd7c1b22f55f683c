//! Layout: the plotting rectangles of the panels, their axes and legends,
//! and the positions of title and axis labels, all in output pixels.

use plotters::backend::DrawingBackend;

use super::draw::{Mapping, Rect, SeriesGeom};
use super::legend::{build_legend, place_legend, Legend};
use super::painter::Painter;
use super::scale::{equalize, nice_step, padded_range, step_for, Axis};
use super::scene::{PanelData, Scene};
use super::style::{
    AXIS_LABEL_SIZE, LEGEND_INSET, OUTER_MARGIN, PANEL_GAP, SUBTITLE_SIZE, TICK_LABEL_GAP,
    TICK_LABEL_SIZE, TICK_LENGTH, TITLE_SIZE,
};

pub(super) struct PanelLayout {
    pub(super) rect: Rect,
    pub(super) x: Axis,
    pub(super) y: Axis,
    pub(super) geoms: Vec<SeriesGeom>,
    pub(super) legend: Option<(Legend, (f64, f64))>,
}

impl PanelLayout {
    /// The panel's data → pixel mapping.
    pub(super) fn mapping(&self) -> Mapping {
        Mapping {
            rect: self.rect,
            x: self.x.range,
            y: self.y.range,
        }
    }
}

pub(super) struct Layout {
    pub(super) panels: Vec<PanelLayout>,
    /// Left edge of the y-axis label column.
    pub(super) y_label_x: f64,
    pub(super) title_y: f64,
    pub(super) title_size: f64,
    pub(super) x_label_y: f64,
    pub(super) x_label_size: f64,
}

/// Fits one panel into `rect`: axis ranges, ticks, projected data and the
/// legend position.
fn fit_panel<DB: DrawingBackend>(
    p: &Painter<DB>,
    panel: &PanelData,
    x_base: (f64, f64),
    rect: Rect,
    equal: bool,
) -> PanelLayout {
    let legend = build_legend(p, panel);
    let (mut fitted, score) = fit_axes(p, panel, x_base, rect, equal, 0.0, legend);
    // If the legend hides data wherever it goes, make room for it above the
    // data (unless that would take too much of the panel) and fit again.
    let headroom = match &fitted.legend {
        Some((lg, _)) if score > 0 => {
            Some((lg.h + 2.0 * LEGEND_INSET * p.s) / rect.h()).filter(|&need| need < 0.45)
        }
        _ => None,
    };
    match headroom {
        Some(headroom) => {
            let legend = fitted.legend.take().map(|(lg, _)| lg);
            fit_axes(p, panel, x_base, rect, equal, headroom, legend).0
        }
        None => fitted,
    }
}

/// [`fit_panel`] with the fraction `headroom` of the plot height kept free
/// above the data; also returns the ink score of the legend position.
fn fit_axes<DB: DrawingBackend>(
    p: &Painter<DB>,
    panel: &PanelData,
    x_base: (f64, f64),
    rect: Rect,
    equal: bool,
    headroom: f64,
    legend: Option<Legend>,
) -> (PanelLayout, usize) {
    let s = p.s;
    let y_base = padded_range(panel.y_ext);
    let y_top = y_base.0 + (y_base.1 - y_base.0) / (1.0 - headroom);
    let (xr, yr) = if equal {
        equalize(x_base, (y_base.0, y_top), rect.w(), rect.h())
    } else {
        (x_base, (y_base.0, y_top))
    };
    let mut x_step = step_for(xr, rect.w(), 120.0 * s);
    let mut y_step = step_for(yr, rect.h(), 75.0 * s);
    if equal {
        // Square grid cells.
        x_step = x_step.max(y_step);
        y_step = x_step;
    }
    let mut x = Axis::new(xr, x_step);
    // Make sure x tick labels do not collide.
    for _ in 0..6 {
        let widest = x
            .labels()
            .map(|(_, l)| p.text_width(&l, TICK_LABEL_SIZE))
            .fold(0.0, f64::max);
        let spacing = x_step / (xr.1 - xr.0) * rect.w();
        if widest + 14.0 * s <= spacing {
            break;
        }
        x_step = nice_step(x_step * 1.01);
        x = Axis::new(xr, x_step);
    }
    let y = Axis::new(yr, y_step);
    let m = Mapping { rect, x: xr, y: yr };
    let geoms: Vec<SeriesGeom> = panel
        .series
        .iter()
        .map(|sd| SeriesGeom::project(sd, &m, s))
        .collect();
    let (legend, score) = match legend {
        Some(lg) => {
            let (pos, score) = place_legend(&lg, rect, &geoms, s);
            (Some((lg, pos)), score)
        }
        None => (None, 0),
    };
    let fitted = PanelLayout {
        rect,
        x,
        y,
        geoms,
        legend,
    };
    (fitted, score)
}

pub(super) fn layout<DB: DrawingBackend>(scene: &Scene, p: &Painter<DB>, w: f64, h: f64) -> Layout {
    let s = p.s;
    let outer = OUTER_MARGIN * s;
    let title_block = if scene.title.is_empty() {
        0.0
    } else {
        TITLE_SIZE * 1.55 * s
    };
    let title_size = p.fit_size(scene.title, TITLE_SIZE, w - 2.0 * outer);
    let x_tick_block = (TICK_LENGTH + TICK_LABEL_GAP + TICK_LABEL_SIZE * 0.75) * s;
    let x_label_block = if scene.x_label.is_empty() {
        0.0
    } else {
        (10.0 + AXIS_LABEL_SIZE * 0.95) * s
    };
    let y_label_block = if scene.panels.iter().any(|pd| !pd.y_label.is_empty()) {
        AXIS_LABEL_SIZE * 1.3 * s
    } else {
        0.0
    };
    let subtitle_block = |pd: &PanelData| {
        if pd.subtitle.is_empty() {
            if scene.title.is_empty() {
                0.0
            } else {
                4.0 * s
            }
        } else {
            SUBTITLE_SIZE * 1.5 * s
        }
    };
    let top = outer + title_block;
    let bottom = h - outer - x_label_block - x_tick_block;
    let n = scene.panels.len().max(1) as f64;
    let fixed: f64 =
        scene.panels.iter().map(subtitle_block).sum::<f64>() + (n - 1.0) * PANEL_GAP * s;
    let ph = ((bottom - top - fixed) / n).floor().max(20.0 * s);

    let x_ext = scene
        .panels
        .iter()
        .filter_map(|pd| pd.x_ext)
        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)));
    let x_base = padded_range(x_ext);
    // Scenes only ask for equal aspect when they have a single panel.
    let equal = scene.equal_aspect;

    let tick_space = (TICK_LENGTH + TICK_LABEL_GAP) * s;
    let mut y_tick_w = p.text_width("0.0", TICK_LABEL_SIZE);
    let mut right = 2.0 * outer;
    let mut iteration = 0;
    loop {
        let x0 = (outer + y_label_block + y_tick_w + tick_space).round();
        let x1 = (w - right).round().max(x0 + 20.0 * s);
        let mut y = top;
        let mut panels = Vec::with_capacity(scene.panels.len());
        for pd in &scene.panels {
            y += subtitle_block(pd);
            let rect = Rect {
                x0,
                y0: y.round(),
                x1,
                y1: (y + ph).round(),
            };
            panels.push(fit_panel(p, pd, x_base, rect, equal));
            y += ph + PANEL_GAP * s;
        }
        let need_tick_w = panels
            .iter()
            .flat_map(|pl| {
                pl.y.labels()
                    .map(|(_, l)| p.text_width(&l, TICK_LABEL_SIZE))
            })
            .fold(0.0, f64::max);
        let need_right = panels
            .last()
            .map(|pl| {
                let m = pl.mapping();
                pl.x.labels()
                    .map(|(t, l)| m.px(t) + 0.5 * p.text_width(&l, TICK_LABEL_SIZE) - x1)
                    .fold(0.0, f64::max)
                    + outer
            })
            .unwrap_or(0.0);
        let grow_ticks = need_tick_w > y_tick_w + 0.5;
        let grow_right = need_right > right + 0.5;
        iteration += 1;
        if (!grow_ticks && !grow_right) || iteration >= 5 {
            let last_bottom = panels.last().map(|pl| pl.rect.y1).unwrap_or(bottom);
            let plot_w = x1 - x0;
            return Layout {
                panels,
                y_label_x: outer,
                title_y: outer + 0.5 * title_block,
                title_size,
                x_label_y: last_bottom + x_tick_block + 10.0 * s,
                x_label_size: p.fit_size(scene.x_label, AXIS_LABEL_SIZE, plot_w),
            };
        }
        y_tick_w = y_tick_w.max(need_tick_w);
        right = right.max(need_right);
    }
}
