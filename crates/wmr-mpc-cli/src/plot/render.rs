//! Rendering: draws a laid-out scene (grid, data, frame, ticks, labels,
//! legends and title) onto a plotters drawing area.

use anyhow::Result;
use plotters::backend::DrawingBackend;
use plotters::coord::Shift;
use plotters::drawing::DrawingArea;
use plotters::style::text_anchor::HPos;

use super::backend::{drawing_error, Output};
use super::layout::layout;
use super::legend::draw_legend;
use super::painter::{ellipsize, to_px, Painter, VRef};
use super::scene::Scene;
use super::style::{
    AXIS_LABEL_SIZE, BACKGROUND, FRAME, FRAME_WIDTH, GRID, GRID_WIDTH, NOTE, NOTE_SIZE,
    OUTER_MARGIN, SUBTITLE_SIZE, TEXT, TICK_LABEL_GAP, TICK_LABEL_SIZE, TICK_LENGTH,
};
use super::LineKind;

pub(super) fn render<DB: DrawingBackend>(
    scene: &Scene,
    area: &DrawingArea<DB, Shift>,
    out: Output,
    scale: f64,
) -> Result<()> {
    let p = Painter {
        area,
        out,
        s: scale,
    };
    area.fill(&BACKGROUND).map_err(drawing_error)?;
    let (w, h) = area.dim_in_pixel();
    let lay = layout(scene, &p, f64::from(w), f64::from(h));
    let s = p.s;
    let n_panels = lay.panels.len();

    for (i, (pd, pl)) in scene.panels.iter().zip(&lay.panels).enumerate() {
        let r = pl.rect;
        let m = pl.mapping();
        // Grid.
        for &t in &pl.x.ticks {
            p.vline(m.px(t), r.y0, r.y1, GRID_WIDTH, &GRID)?;
        }
        for &t in &pl.y.ticks {
            p.hline(r.x0, r.x1, m.py(t), GRID_WIDTH, &GRID)?;
        }
        // Data. Dashed series (references, limits) go on top: their gaps
        // keep the data underneath visible where the two coincide.
        for dashed_pass in [false, true] {
            for (sd, g) in pd.series.iter().zip(&pl.geoms) {
                if (sd.kind == LineKind::Dashed) == dashed_pass {
                    p.series(g, sd.kind, &sd.color)?;
                }
            }
        }
        // Frame, drawn over the data so lines end cleanly at the axes.
        let fw = f64::from(p.width(FRAME_WIDTH));
        for (x0, y0, x1, y1) in [
            (r.x0 - fw, r.y0 - fw, r.x1 + fw, r.y0), // top
            (r.x0 - fw, r.y1, r.x1 + fw, r.y1 + fw), // bottom
            (r.x0 - fw, r.y0, r.x0, r.y1),           // left
            (r.x1, r.y0, r.x1 + fw, r.y1),           // right
        ] {
            p.fill_rect(to_px(x0), to_px(y0), to_px(x1), to_px(y1), &FRAME)?;
        }
        // Ticks and tick labels.
        let tick = TICK_LENGTH * s;
        for (t, label) in pl.y.labels() {
            let y = m.py(t);
            p.hline(r.x0 - fw - tick, r.x0 - fw, y, FRAME_WIDTH, &FRAME)?;
            p.text(
                &label,
                (r.x0 - fw - tick - TICK_LABEL_GAP * s, y),
                TICK_LABEL_SIZE,
                &TEXT,
                HPos::Right,
                VRef::CapCenter,
                false,
            )?;
        }
        let last = i + 1 == n_panels;
        for (t, label) in pl.x.labels() {
            let x = m.px(t);
            p.vline(x, r.y1 + fw, r.y1 + fw + tick, FRAME_WIDTH, &FRAME)?;
            if last {
                p.text(
                    &label,
                    (x, r.y1 + fw + tick + TICK_LABEL_GAP * s),
                    TICK_LABEL_SIZE,
                    &TEXT,
                    HPos::Center,
                    VRef::CapTop,
                    false,
                )?;
            }
        }
        // Axis label and sub-title.
        let y_label = ellipsize(pd.y_label);
        let y_size = p.fit_size(&y_label, AXIS_LABEL_SIZE, r.h());
        p.text(
            &y_label,
            (
                lay.y_label_x + 0.5 * AXIS_LABEL_SIZE * s,
                0.5 * (r.y0 + r.y1),
            ),
            y_size,
            &TEXT,
            HPos::Center,
            VRef::CapCenter,
            true,
        )?;
        if !pd.subtitle.is_empty() {
            let sub = ellipsize(pd.subtitle);
            let size = p.fit_size(&sub, SUBTITLE_SIZE, r.w());
            p.text(
                &sub,
                (0.5 * (r.x0 + r.x1), r.y0 - 0.7 * SUBTITLE_SIZE * s),
                size,
                &TEXT,
                HPos::Center,
                VRef::CapCenter,
                false,
            )?;
        }
        // Note for panels without data.
        if pd.x_ext.is_none() {
            p.text(
                "no finite data to plot",
                (0.5 * (r.x0 + r.x1), 0.5 * (r.y0 + r.y1)),
                NOTE_SIZE,
                &NOTE,
                HPos::Center,
                VRef::CapCenter,
                false,
            )?;
        }
        // Legend.
        if let Some((lg, pos)) = &pl.legend {
            draw_legend(&p, pd, lg, *pos)?;
        }
    }

    if let Some(first) = lay.panels.first() {
        let cx = 0.5 * (first.rect.x0 + first.rect.x1);
        let title = ellipsize(scene.title);
        let tw = p.text_width(&title, lay.title_size);
        // Centre over the axes unless that would push the title off the page.
        let half = 0.5 * tw;
        let margin = OUTER_MARGIN * s;
        let tx = cx.clamp(
            margin + half,
            (f64::from(w) - margin - half).max(margin + half),
        );
        p.text(
            &title,
            (tx, lay.title_y),
            lay.title_size,
            &TEXT,
            HPos::Center,
            VRef::CapCenter,
            false,
        )?;
        p.text(
            &ellipsize(scene.x_label),
            (cx, lay.x_label_y),
            lay.x_label_size,
            &TEXT,
            HPos::Center,
            VRef::CapTop,
            false,
        )?;
    }
    Ok(())
}
