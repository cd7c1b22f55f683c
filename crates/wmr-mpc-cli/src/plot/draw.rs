//! Drawing a laid-out chart with plotters: `ChartBuilder` label areas,
//! mesh, series, legend.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::chart::{Key, Layout, Spec};
use super::decimate::P;
use super::style::*;
use super::LineKind;

/// The chart of a layout on `area` (draws nothing).
pub(super) fn build<'b, DB: DrawingBackend>(
    area: &'b DrawingArea<DB, Shift>,
    lay: &Layout,
    pen: &Pen,
) -> Result<ChartContext<'b, DB, Coord>> {
    let m = pen.px(MARGIN);
    let (x, y) = (lay.x.range, lay.y.range);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin_top(lay.top)
        .margin_right(lay.right)
        .margin_bottom(m)
        .margin_left(m);
    builder.set_label_area_size(LabelAreaPosition::Left, lay.left);
    builder.set_label_area_size(LabelAreaPosition::Bottom, lay.bottom);
    builder
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(drawing)
}

/// Draws the runs of one series.
pub(super) fn draw_runs<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Coord>,
    runs: &[Vec<P>],
    (kind, colour): (LineKind, RGBColor),
    pen: &Pen,
) -> Result<()> {
    let style = colour.stroke_width(pen.px(LINE));
    let dot = |p: &P| Circle::new(*p, pen.px(MARKER), colour.filled());
    // plotters' pixel mapping overflows far outside the axes: clamp there
    // (and leave out non-finite samples of overlays).
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let band = |v: f64, r: &std::ops::Range<f64>| {
        v.clamp(11.0 * r.start - 10.0 * r.end, 11.0 * r.end - 10.0 * r.start)
    };
    let clamped = |r: &Vec<P>| {
        let finite = r.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
        finite
            .map(|p| (band(p.0, &xr), band(p.1, &yr)))
            .collect::<Vec<P>>()
    };
    for run in runs.iter().map(clamped) {
        let pts = run.iter().copied();
        match (kind, &run[..]) {
            (LineKind::Points, _) | (_, [_]) => chart.draw_series(run.iter().map(dot)),
            (LineKind::Dashed, _) => chart.draw_series(DashedLineSeries::new(
                pts,
                DASH.0 * pen.s,
                DASH.1 * pen.s,
                style,
            )),
            (LineKind::Solid, _) if pen.svg => chart.draw_series(LineSeries::new(pts, style)),
            // plotters fills a thick polyline as one even-odd polygon, with
            // holes where a path crosses itself: segments, discs at joints.
            (LineKind::Solid, _) => {
                let segments = run.windows(2).map(|s| PathElement::new(s.to_vec(), style));
                chart.draw_series(segments).map_err(drawing)?;
                let joint = (pen.px(LINE) / 2).max(1);
                chart.draw_series(pts.map(|p| Circle::new(p, joint, colour.filled())))
            }
        }
        .map_err(drawing)?;
    }
    Ok(())
}

/// Draws `text` centred at `(cx, cy)` (kept inside the area), shrunk to fit.
pub(super) fn title<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
    (cx, cy): (f64, f64),
    pen: &Pen,
) -> Result<()> {
    let (text, margin) = (ellipsize(text), MARGIN * pen.s);
    let (full, room) = (
        pen.width(&text, size),
        f64::from(area.dim_in_pixel().0) - 2.0 * margin,
    );
    let half = 0.5 * full.min(room);
    let cx = cx.clamp(margin + half, (margin + room - half).max(margin + half));
    pen.centred(
        area,
        &text,
        (size * (room / full).clamp(0.4, 1.0), 0x1a),
        (cx, cy),
    )
}

/// Draws a planned chart: title, mesh, data, frame, legend.
pub(super) fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    spec: &Spec,
    lay: &Layout,
    pen: &Pen,
) -> Result<()> {
    let (fig, s) = (spec.fig, pen.s);
    if !fig.title.is_empty() {
        let cx = f64::from(pen.px(MARGIN) + lay.left) + 0.5 * lay.map.w;
        title(
            area,
            fig.title,
            spec.title_size,
            (cx, MARGIN * s + 0.5 * lay.title_h),
            pen,
        )?;
    }
    let mut chart = build(area, lay, pen)?;
    let (x, y) = (&lay.x, &lay.y);
    let x_fmt = |v: &f64| {
        if spec.x_labels {
            x.label(*v)
        } else {
            String::new()
        }
    };
    let (x_desc, y_desc) = (ellipsize(fig.x_label), ellipsize(fig.y_label));
    chart
        .configure_mesh()
        .bold_line_style(GRID.stroke_width(pen.px(1.0)))
        .max_light_lines(0)
        .axis_style(FRAME.stroke_width(pen.px(FRAME_LINE)))
        .set_all_tick_mark_size(pen.px(TICK))
        .label_style(pen.font(TICK_LABEL))
        .axis_desc_style(pen.font(AXIS_LABEL))
        .x_desc(if spec.x_labels { x_desc.as_str() } else { "" })
        .y_desc(y_desc.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&|v| y.label(*v))
        .y_label_offset(pen.centre_dy(TICK_LABEL))
        .x_labels(x.n)
        .y_labels(y.n)
        .draw()
        .map_err(drawing)?;
    let (len, dy, r) = (
        pen.px(LEGEND_SAMPLE - 9.0) as i32,
        pen.centre_dy(LEGEND),
        pen.px(MARKER),
    );
    for Key(label, kind, colour) in &spec.keys {
        let colour = PALETTE[colour % PALETTE.len()];
        let style = colour.stroke_width(pen.px(LINE));
        let (on, off) = (DASH.0 * s, DASH.1 * s);
        let anno = chart
            .draw_series(std::iter::empty::<Circle<P, u32>>())
            .map_err(drawing)?;
        let line = move |(x, y): (i32, i32)| vec![(x, y - dy), (x + len, y - dy)];
        match kind {
            LineKind::Solid => anno.legend(move |p| PathElement::new(line(p), style)),
            LineKind::Dashed => {
                anno.legend(move |p| DashedPathElement::new(line(p), on, off, style))
            }
            LineKind::Points => {
                anno.legend(move |(x, y)| Circle::new((x + len / 2, y - dy), r, colour.filled()))
            }
        }
        .label(label.as_str());
    }
    // Dashed series (references, limits) last: their gaps show what is under.
    for dashed in [false, true] {
        for (i, (ser, runs)) in fig.series.iter().zip(&lay.drawn).enumerate() {
            if (ser.style == LineKind::Dashed) == dashed {
                draw_runs(
                    &mut chart,
                    runs,
                    (ser.style, PALETTE[i % PALETTE.len()]),
                    pen,
                )?;
            }
        }
    }
    let plot = chart.plotting_area().strip_coord_spec();
    let (pw, ph) = plot.dim_in_pixel();
    let frame = Rectangle::new(
        [(0, 0), (pw as i32 - 1, ph as i32 - 1)],
        FRAME.stroke_width(pen.px(FRAME_LINE)),
    );
    plot.draw(&frame).map_err(drawing)?;
    if spec.runs.iter().all(|r| r.is_empty()) && spec.bounds.is_empty() {
        let at = (f64::from(pw / 2), f64::from(ph / 2));
        pen.centred(&plot, "no finite data to plot", (21.0, 0x70), at)?;
    }
    if let (Some(at), false) = (lay.legend, spec.keys.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::Coordinate(at.0, at.1.abs()))
            .margin(pen.px(LEGEND_PAD))
            .legend_area_size(pen.px(LEGEND_SAMPLE))
            .border_style(RGBColor(0xb0, 0xb0, 0xb0).stroke_width(pen.px(1.0)))
            .background_style(WHITE.filled())
            .label_font(pen.font(LEGEND))
            .draw()
            .map_err(drawing)?;
    }
    Ok(())
}
