//! Style constants: sizes (in pixels of the 1× output) and colours.

use plotters::style::RGBColor;

/// Output size of a single figure.
pub(super) const FIGURE_SIZE: (u32, u32) = (1000, 750);
/// Output width of a panel figure; its height grows with the panel count.
pub(super) const PANELS_WIDTH: u32 = 1000;
/// Height of one panel's plotting area (before it is squeezed to fit).
pub(super) const PANEL_PLOT_HEIGHT: f64 = 290.0;
/// Upper bound for the height of a panel figure.
pub(super) const PANELS_MAX_HEIGHT: f64 = 4000.0;

pub(super) const OUTER_MARGIN: f64 = 16.0;
pub(super) const PANEL_GAP: f64 = 20.0;

pub(super) const TITLE_SIZE: f64 = 27.0;
pub(super) const SUBTITLE_SIZE: f64 = 22.0;
pub(super) const AXIS_LABEL_SIZE: f64 = 22.0;
pub(super) const TICK_LABEL_SIZE: f64 = 19.0;
pub(super) const LEGEND_SIZE: f64 = 19.0;
pub(super) const NOTE_SIZE: f64 = 21.0;

pub(super) const LINE_WIDTH: f64 = 2.5;
pub(super) const FRAME_WIDTH: f64 = 1.25;
pub(super) const GRID_WIDTH: f64 = 1.0;
pub(super) const TICK_LENGTH: f64 = 6.0;
pub(super) const TICK_LABEL_GAP: f64 = 6.0;
pub(super) const MARKER_RADIUS: f64 = 3.5;
pub(super) const DASH_ON: f64 = 11.0;
pub(super) const DASH_OFF: f64 = 7.0;
/// Fraction of the data span added on each side of an axis range.
pub(super) const RANGE_MARGIN: f64 = 0.04;
/// Longest label drawn (characters); longer labels are ellipsized.
pub(super) const MAX_LABEL_CHARS: usize = 80;

pub(super) const LEGEND_PAD: f64 = 9.0;
/// Legend line sample: exactly three dashes of a dashed series.
pub(super) const LEGEND_SAMPLE: f64 = 3.0 * DASH_ON + 2.0 * DASH_OFF;
pub(super) const LEGEND_SAMPLE_GAP: f64 = 9.0;
pub(super) const LEGEND_ROW: f64 = 1.45; // × LEGEND_SIZE
pub(super) const LEGEND_INSET: f64 = 10.0;

pub(super) const TEXT: RGBColor = RGBColor(0x1a, 0x1a, 0x1a);
pub(super) const FRAME: RGBColor = RGBColor(0x26, 0x26, 0x26);
pub(super) const GRID: RGBColor = RGBColor(0xe3, 0xe3, 0xe3);
pub(super) const NOTE: RGBColor = RGBColor(0x70, 0x70, 0x70);
pub(super) const LEGEND_BORDER: RGBColor = RGBColor(0xb0, 0xb0, 0xb0);
pub(super) const BACKGROUND: RGBColor = RGBColor(0xff, 0xff, 0xff);

/// Okabe–Ito colour-blind-safe palette, yellow last (low contrast on white).
pub(super) const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xb2), // blue
    RGBColor(0xd5, 0x5e, 0x00), // vermillion
    RGBColor(0x00, 0x9e, 0x73), // bluish green
    RGBColor(0xcc, 0x79, 0xa7), // reddish purple
    RGBColor(0xe6, 0x9f, 0x00), // orange
    RGBColor(0x56, 0xb4, 0xe9), // sky blue
    RGBColor(0x00, 0x00, 0x00), // black
    RGBColor(0xf0, 0xe4, 0x42), // yellow
];
