//! The embedded text font and its registration with plotters.

use std::sync::OnceLock;

use anyhow::{anyhow, Result};
use plotters::style::{register_font, FontStyle};

/// Family name under which the embedded font is registered. The same string
/// is written verbatim into SVG `font-family` attributes, hence the CSS
/// fallback list.
pub(super) const FONT_FAMILY: &str = "DejaVu Sans, sans-serif";

/// DejaVu Sans 2.37 (Bitstream Vera licence, see `assets/LICENSE-DejaVu.txt`).
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

// DejaVu Sans metrics in font units (hhea ascender/descender, cap height).
pub(super) const FONT_UNITS_PER_EM: f64 = 2048.0;
pub(super) const FONT_ASCENT: f64 = 1901.0;
pub(super) const FONT_DESCENT: f64 = 483.0;
pub(super) const FONT_CAP_HEIGHT: f64 = 1493.0;

/// Registers the embedded font with plotters (once per process).
pub(super) fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "the embedded DejaVu Sans font could not be parsed".to_string())
        })
        .clone()
        .map_err(|e| anyhow!(e))
}
