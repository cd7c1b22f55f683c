//! Sizes, colours and text: the embedded font and the [`Pen`] that scales
//! sizes to a canvas (output pixels times `s`) and evens out the SVG and
//! raster backends' text.

use std::sync::OnceLock;

use anyhow::{anyhow, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The chart coordinates.
pub(super) type Coord = Cartesian2d<RangedCoordf64, RangedCoordf64>;

pub(super) const TITLE: f64 = 27.0;
pub(super) const SUBTITLE: f64 = 22.0;
pub(super) const AXIS_LABEL: f64 = 22.0;
pub(super) const TICK_LABEL: f64 = 19.0;
pub(super) const LEGEND: f64 = 19.0;
pub(super) const LINE: f64 = 2.5;
pub(super) const FRAME_LINE: f64 = 1.25;
pub(super) const TICK: f64 = 6.0;
pub(super) const MARKER: f64 = 3.5;
pub(super) const DASH: (f64, f64) = (11.0, 7.0);
pub(super) const MARGIN: f64 = 16.0;
pub(super) const LEGEND_PAD: f64 = 9.0;
pub(super) const LEGEND_SAMPLE: f64 = 3.0 * DASH.0 + 2.0 * DASH.1 + 9.0;
pub(super) const LEGEND_INSET: f64 = 10.0;
/// Longest label drawn (characters); longer ones end in "…".
pub(super) const MAX_LABEL: usize = 80;

pub(super) const TEXT: RGBColor = RGBColor(0x1a, 0x1a, 0x1a);
pub(super) const FRAME: RGBColor = RGBColor(0x26, 0x26, 0x26);
pub(super) const GRID: RGBColor = RGBColor(0xe3, 0xe3, 0xe3);
/// Okabe–Ito colour-blind-safe palette, yellow last (low contrast on white).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xb2),
    RGBColor(0xd5, 0x5e, 0x00),
    RGBColor(0x00, 0x9e, 0x73),
    RGBColor(0xcc, 0x79, 0xa7),
    RGBColor(0xe6, 0x9f, 0x00),
    RGBColor(0x56, 0xb4, 0xe9),
    RGBColor(0x00, 0x00, 0x00),
    RGBColor(0xf0, 0xe4, 0x42),
];

/// Family name of the embedded font, also written into SVG `font-family`.
pub(super) const FONT: &str = "DejaVu Sans, sans-serif";

/// Registers DejaVu Sans 2.37 (Bitstream Vera licence,
/// `assets/LICENSE-DejaVu.txt`) with plotters, once per process.
pub(super) fn register_font() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let bytes = include_bytes!("../../assets/DejaVuSans.ttf");
    let ok =
        DONE.get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_ok());
    ok.then_some(())
        .ok_or_else(|| anyhow!("the embedded DejaVu Sans font could not be parsed"))
}

/// Error of a plotters drawing call.
pub(super) fn drawing<E: std::error::Error + Send + Sync>(
    e: DrawingAreaErrorKind<E>,
) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// Text and line sizes for one backend at canvas scale `s`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Pen {
    pub(super) svg: bool,
    pub(super) s: f64,
}

impl Pen {
    /// Canvas pixels of `v` output pixels, at least 1.
    pub(super) fn px(&self, v: f64) -> u32 {
        (v * self.s).round().max(1.0) as u32
    }

    /// The font at nominal size `size`. ab_glyph scales DejaVu to an em of
    /// size / 1.164 (ascent + descent = size), the SVG backend writes
    /// size / 1.24: SVG sizes are raised so both have the same em.
    pub(super) fn font(&self, size: f64) -> TextStyle<'static> {
        let k = if self.svg { 1.24 / 1.164 } else { 1.0 };
        FontDesc::new(FontFamily::Name(FONT), size * self.s * k, FontStyle::Normal).color(&TEXT)
    }

    /// Width of `text` in canvas pixels, as plotters estimates it.
    pub(super) fn width(&self, text: &str, size: f64) -> f64 {
        self.font(size)
            .font
            .box_size(text)
            .map_or(0.0, |(w, _)| f64::from(w))
    }

    /// How far plotters' vertically centred text must move down to centre
    /// its capitals: ab_glyph draws the baseline size / 2 under the top of a
    /// size / 1.24 box, the SVG backend at 0.5 ex under the anchor.
    pub(super) fn centre_dy(&self, size: f64) -> i32 {
        let k = if self.svg { 0.08 } else { 0.216 };
        (k * size * self.s).round() as i32
    }

    /// Draws `text` centred at `at` (canvas pixels).
    pub(super) fn centred<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        text: &str,
        (size, grey): (f64, u8),
        at: (f64, f64),
    ) -> Result<()> {
        let grey = RGBColor(grey, grey, grey);
        let style = self.font(size).color(&grey);
        let style = style.pos(Pos::new(HPos::Center, VPos::Center));
        let at = (at.0 as i32, at.1 as i32 + self.centre_dy(size));
        area.draw_text(text, &style, at).map_err(drawing)
    }
}

/// `text` shortened to [`MAX_LABEL`] characters.
pub(super) fn ellipsize(text: &str) -> String {
    match text.char_indices().nth(MAX_LABEL - 1) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}
