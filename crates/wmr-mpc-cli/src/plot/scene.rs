//! Scene: the backend-independent, cleaned-up data of a figure.

use plotters::style::RGBColor;

use super::scale::extent;
use super::style::{
    FIGURE_SIZE, PALETTE, PANELS_MAX_HEIGHT, PANELS_WIDTH, PANEL_GAP, PANEL_PLOT_HEIGHT,
};
use super::{Figure, LineKind};

pub(super) struct Scene<'a> {
    pub(super) title: &'a str,
    pub(super) x_label: &'a str,
    pub(super) panels: Vec<PanelData<'a>>,
    pub(super) equal_aspect: bool,
    /// Output size in pixels.
    pub(super) size: (u32, u32),
}

#[derive(Default)]
pub(super) struct PanelData<'a> {
    pub(super) subtitle: &'a str,
    pub(super) y_label: &'a str,
    pub(super) series: Vec<SeriesData<'a>>,
    pub(super) x_ext: Option<(f64, f64)>,
    pub(super) y_ext: Option<(f64, f64)>,
}

pub(super) struct SeriesData<'a> {
    pub(super) label: &'a str,
    pub(super) kind: LineKind,
    pub(super) color: RGBColor,
    /// Maximal runs of consecutive finite samples.
    pub(super) runs: Vec<Vec<(f64, f64)>>,
}

impl SeriesData<'_> {
    /// Whether the series has any finite sample (runs are never empty).
    pub(super) fn has_data(&self) -> bool {
        !self.runs.is_empty()
    }
}

impl<'a> Scene<'a> {
    pub(super) fn single(fig: &Figure<'a>) -> Self {
        Scene {
            title: fig.title,
            x_label: fig.x_label,
            panels: vec![PanelData::new("", fig)],
            equal_aspect: fig.equal_aspect,
            size: FIGURE_SIZE,
        }
    }

    pub(super) fn stacked(title: &'a str, figs: &[Figure<'a>]) -> Self {
        let x_label = figs
            .last()
            .map(|f| f.x_label)
            .filter(|l| !l.is_empty())
            .or_else(|| figs.iter().map(|f| f.x_label).find(|l| !l.is_empty()))
            .unwrap_or("");
        let mut panels: Vec<PanelData<'a>> =
            figs.iter().map(|f| PanelData::new(f.title, f)).collect();
        if panels.is_empty() {
            panels.push(PanelData::default());
        }
        let n = panels.len() as f64;
        let subtitles = panels.iter().filter(|p| !p.subtitle.is_empty()).count() as f64;
        let height = 250.0 + n * PANEL_PLOT_HEIGHT + (n - 1.0) * PANEL_GAP + subtitles * 33.0;
        let height = height.clamp(f64::from(FIGURE_SIZE.1), PANELS_MAX_HEIGHT);
        Scene {
            title,
            x_label,
            equal_aspect: figs.len() == 1 && figs[0].equal_aspect,
            panels,
            size: (PANELS_WIDTH, height as u32),
        }
    }
}

impl<'a> PanelData<'a> {
    fn new(subtitle: &'a str, fig: &Figure<'a>) -> Self {
        let series: Vec<SeriesData<'a>> = fig
            .series
            .iter()
            .enumerate()
            .map(|(i, s)| SeriesData {
                label: s.label,
                kind: s.style,
                color: PALETTE[i % PALETTE.len()],
                runs: finite_runs(s.x, s.y),
            })
            .collect();
        let points = || series.iter().flat_map(|s| s.runs.iter().flatten());
        PanelData {
            subtitle,
            y_label: fig.y_label,
            x_ext: extent(points().map(|p| p.0)),
            y_ext: extent(points().map(|p| p.1)),
            series,
        }
    }
}

/// Splits the samples into runs of consecutive finite points.
fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut current = Vec::new();
    for (&xi, &yi) in x.iter().zip(y) {
        if xi.is_finite() && yi.is_finite() {
            current.push((xi, yi));
        } else if !current.is_empty() {
            runs.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}
