//! Painter: a thin layer over a plotters drawing area for text, rectangles
//! and axis-aligned lines, in output pixels.

use anyhow::Result;
use plotters::backend::DrawingBackend;
use plotters::coord::Shift;
use plotters::drawing::DrawingArea;
use plotters::element::Rectangle;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, FontDesc, FontFamily, FontStyle, FontTransform, RGBColor, TextStyle};

use super::backend::{drawing_error, Output};
use super::font::{FONT_ASCENT, FONT_CAP_HEIGHT, FONT_DESCENT, FONT_FAMILY, FONT_UNITS_PER_EM};
use super::style::MAX_LABEL_CHARS;

/// Which part of the text box a vertical coordinate refers to.
#[derive(Debug, Clone, Copy)]
pub(super) enum VRef {
    /// Top of capital letters / digits.
    CapTop,
    /// Middle of capital letters / digits.
    CapCenter,
}

pub(super) struct Painter<'a, DB: DrawingBackend> {
    pub(super) area: &'a DrawingArea<DB, Shift>,
    pub(super) out: Output,
    /// Pixels per 1× pixel.
    pub(super) s: f64,
}

/// A point in output pixels.
pub(super) type Px = (i32, i32);

/// Rounds to a pixel coordinate, saturating far outside the canvas.
pub(super) fn to_px(v: f64) -> i32 {
    if v.is_nan() {
        0
    } else {
        v.round().clamp(-1.0e6, 1.0e6) as i32
    }
}

/// Shortens `text` to at most `MAX_LABEL_CHARS` characters, ending in "…".
pub(super) fn ellipsize(text: &str) -> String {
    if text.chars().count() <= MAX_LABEL_CHARS {
        text.to_string()
    } else {
        let mut t: String = text.chars().take(MAX_LABEL_CHARS - 1).collect();
        t.push('\u{2026}');
        t
    }
}

impl<DB: DrawingBackend> Painter<'_, DB> {
    /// Em size in output pixels of text with nominal size `size`.
    fn em(&self, size: f64) -> f64 {
        size * self.s * FONT_UNITS_PER_EM / (FONT_ASCENT + FONT_DESCENT)
    }

    /// Font size passed to plotters for a nominal size (in 1× pixels).
    ///
    /// The ab_glyph rasterizer scales the font so that ascent + descent equals
    /// the size, whereas the SVG backend writes `font-size = size / 1.24`; the
    /// SVG size is corrected so both outputs have the same em size.
    fn font_size(&self, size: f64) -> f64 {
        match self.out {
            Output::Bitmap => size * self.s,
            Output::Svg => self.em(size) * 1.24,
        }
    }

    /// Offset from a `VPos::Top` anchor to the requested reference line,
    /// along the text's "down" direction.
    fn v_offset(&self, size: f64, vref: VRef) -> f64 {
        let em = self.em(size);
        let baseline = match self.out {
            // ab_glyph draws the baseline half a font size below the anchor.
            Output::Bitmap => 0.5 * size * self.s,
            // plotters-svg uses dy="0.76em" for top-anchored text.
            Output::Svg => 0.76 * em,
        };
        let cap = FONT_CAP_HEIGHT / FONT_UNITS_PER_EM * em;
        match vref {
            VRef::CapTop => baseline - cap,
            VRef::CapCenter => baseline - 0.5 * cap,
        }
    }

    fn font(&self, size: f64) -> FontDesc<'static> {
        FontDesc::new(
            FontFamily::Name(FONT_FAMILY),
            self.font_size(size),
            FontStyle::Normal,
        )
    }

    /// Width of `text` in output pixels.
    pub(super) fn text_width(&self, text: &str, size: f64) -> f64 {
        match self.font(size).box_size(text) {
            Ok((w, _)) => f64::from(w),
            Err(_) => 0.6 * self.font_size(size) * text.chars().count() as f64,
        }
    }

    /// Largest size ≤ `size` at which `text` is at most `max_w` wide.
    pub(super) fn fit_size(&self, text: &str, size: f64, max_w: f64) -> f64 {
        let w = self.text_width(text, size);
        if w <= max_w || w <= 0.0 {
            size
        } else {
            (size * max_w / w).max(size * 0.4)
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn text(
        &self,
        text: &str,
        (x, y): (f64, f64),
        size: f64,
        color: &RGBColor,
        h: HPos,
        vref: VRef,
        rotated: bool,
    ) -> Result<()> {
        if text.is_empty() {
            return Ok(());
        }
        let off = self.v_offset(size, vref);
        let mut style = TextStyle::from(self.font(size))
            .color(color)
            .pos(Pos::new(h, VPos::Top));
        let anchor = if rotated {
            // Rotate270: the text's "down" direction points to +x.
            style = style.transform(FontTransform::Rotate270);
            (x - off, y)
        } else {
            (x, y - off)
        };
        self.area
            .draw_text(text, &style, (to_px(anchor.0), to_px(anchor.1)))
            .map_err(drawing_error)
    }

    /// Line width in output pixels (at least 1).
    pub(super) fn width(&self, w: f64) -> u32 {
        (w * self.s).round().max(1.0) as u32
    }

    /// Filled axis-aligned rectangle `[x0, x1) × [y0, y1)`.
    pub(super) fn fill_rect(
        &self,
        x0: i32,
        y0: i32,
        x1: i32,
        y1: i32,
        color: &RGBColor,
    ) -> Result<()> {
        self.area
            .draw(&Rectangle::new([(x0, y0), (x1, y1)], color.filled()))
            .map_err(drawing_error)
    }

    /// Horizontal line of thickness `t` (1× px) centred on `y`.
    pub(super) fn hline(&self, x0: f64, x1: f64, y: f64, t: f64, color: &RGBColor) -> Result<()> {
        let t = f64::from(self.width(t));
        let y0 = (y - 0.5 * t).round();
        self.fill_rect(to_px(x0), to_px(y0), to_px(x1), to_px(y0 + t), color)
    }

    /// Vertical line of thickness `t` (1× px) centred on `x`.
    pub(super) fn vline(&self, x: f64, y0: f64, y1: f64, t: f64, color: &RGBColor) -> Result<()> {
        let t = f64::from(self.width(t));
        let x0 = (x - 0.5 * t).round();
        self.fill_rect(to_px(x0), to_px(y0), to_px(x0 + t), to_px(y1), color)
    }
}
