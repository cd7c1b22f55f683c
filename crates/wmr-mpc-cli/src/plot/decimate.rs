//! Decimation: the subset of a series' samples that draws the same picture.
//!
//! Two passes, in plot pixels: (1) of consecutive samples in one pixel
//! column only the first, lowest, highest and last stay; (2) a segment that
//! only runs over pixels the series inked before (within a pixel, some of
//! them before the current stroke: a lap that retraces a converged one) is
//! dropped, breaking the line there. Both keep original samples, so plotters
//! maps them as usual.

/// A sample `(x, y)` in data units.
pub(super) type P = (f64, f64);

/// Segments marked within this many segments count as the current stroke.
const RECENT: u32 = 4;

/// Maximal runs of consecutive samples where `x` and `y` are finite.
pub(super) fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<P>> {
    let mut runs = vec![Vec::new()];
    for (&xi, &yi) in x.iter().zip(y) {
        match runs.last_mut() {
            Some(run) if xi.is_finite() && yi.is_finite() => run.push((xi, yi)),
            Some(run) if !run.is_empty() => runs.push(Vec::new()),
            _ => {}
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

/// The map from data to plot-area pixels (y down), in cells of `cell` px.
#[derive(Debug, Clone, Copy)]
pub(super) struct Map {
    pub(super) x: (f64, f64),
    pub(super) y: (f64, f64),
    /// Plot area size in pixels.
    pub(super) w: f64,
    pub(super) h: f64,
}

impl Map {
    /// Pixel position of a sample, clamped to a band around the plot.
    pub(super) fn px(&self, p: P) -> P {
        let fx = (p.0 - self.x.0) / (self.x.1 - self.x.0) * self.w;
        let fy = (self.y.1 - p.1) / (self.y.1 - self.y.0) * self.h;
        let band = |v: f64, len: f64| {
            if v.is_nan() {
                0.0
            } else {
                v.clamp(-len, 2.0 * len)
            }
        };
        (band(fx, self.w), band(fy, self.h))
    }
}

/// Which cells of a grid over the plot area are inked, and by which segment.
struct Grid {
    cell: f64,
    nx: usize,
    ny: usize,
    /// 0: empty; else the number of the segment that first inked the cell.
    stamp: Vec<u32>,
}

impl Grid {
    fn new(map: &Map, cell: f64) -> Self {
        let cell = cell.max(1.0);
        let n = |len: f64| (len / cell).ceil().clamp(1.0, 8192.0) as usize;
        let (nx, ny) = (n(map.w), n(map.h));
        Grid {
            cell,
            nx,
            ny,
            stamp: vec![0; nx * ny],
        }
    }

    /// The cell of a pixel (outside the plot area: the nearest edge cell).
    fn cell_of(&self, (x, y): P) -> (usize, usize) {
        let c = |v: f64, n: usize| ((v / self.cell).max(0.0) as usize).min(n - 1);
        (c(x, self.nx), c(y, self.ny))
    }

    fn index(&self, p: P) -> usize {
        let (cx, cy) = self.cell_of(p);
        cy * self.nx + cx
    }

    /// Marks the ink of segment number `k` from `a` to `b`. False if it
    /// only retraces ink: every cell along it was inked, some of them before
    /// the current stroke (the last [`RECENT`] segments) began.
    fn ink(&mut self, a: P, b: P, k: u32) -> bool {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let steps = (2.0 * len / self.cell).ceil().clamp(1.0, 65_536.0) as usize;
        let (mut empty, mut old) = (false, false);
        for i in 0..=steps {
            let f = i as f64 / steps as f64;
            let (cx, cy) = self.cell_of((a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f));
            let stamp = self.stamp[cy * self.nx + cx];
            empty |= stamp == 0;
            old |= stamp != 0 && stamp + RECENT <= k;
            let s = &mut self.stamp[cy * self.nx + cx];
            *s = if *s == 0 { k } else { *s };
        }
        empty || !old
    }
}

/// Pass 1: of consecutive samples in one pixel column, the first, lowest,
/// highest and last (indices into `run`).
fn by_column(run: &[P], map: &Map, cell: f64) -> Vec<usize> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < run.len() {
        let col = (map.px(run[i]).0 / cell).floor();
        let (mut lo, mut hi, mut j) = (i, i, i + 1);
        while j < run.len() && (map.px(run[j]).0 / cell).floor() == col {
            if run[j].1 < run[lo].1 {
                lo = j;
            }
            if run[j].1 > run[hi].1 {
                hi = j;
            }
            j += 1;
        }
        let mut keep = [i, lo, hi, j - 1];
        keep.sort_unstable();
        for (n, &k) in keep.iter().enumerate() {
            if n == 0 || k != keep[n - 1] {
                out.push(k);
            }
        }
        i = j;
    }
    out
}

/// The samples of a line series to draw at a resolution of `cell` pixels:
/// runs of indices into `run`, in order. A prefix of `run` keeps a prefix
/// of them (up to its last pixel column).
pub(super) fn keep(run: &[P], map: &Map, cell: f64) -> Vec<Vec<usize>> {
    decimate_with(&mut Grid::new(map, cell), &mut { RECENT }, run, map, cell)
}

fn decimate_with(grid: &mut Grid, k: &mut u32, run: &[P], map: &Map, cell: f64) -> Vec<Vec<usize>> {
    let idx = by_column(run, map, cell);
    if let [only] = idx.as_slice() {
        return vec![vec![*only]];
    }
    let mut out = Vec::new();
    let mut current: Vec<usize> = Vec::new();
    for seg in idx.windows(2) {
        *k += 1;
        if grid.ink(map.px(run[seg[0]]), map.px(run[seg[1]]), *k) {
            if current.is_empty() {
                current.push(seg[0]);
            }
            current.push(seg[1]);
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// [`keep`] for the runs of one series (sharing their ink), as samples.
pub(super) fn decimate(runs: &[Vec<P>], map: &Map, cell: f64) -> Vec<Vec<P>> {
    let (mut grid, mut k) = (Grid::new(map, cell), RECENT);
    let mut out = Vec::new();
    for run in runs {
        let kept = decimate_with(&mut grid, &mut k, run, map, cell);
        out.extend(
            kept.into_iter()
                .map(|r| r.into_iter().map(|i| run[i]).collect()),
        );
    }
    out
}

/// Markers of a point series, leaving out those that would land within
/// `cell` pixels of one already kept.
pub(super) fn thin_markers(runs: &[Vec<P>], map: &Map, cell: f64) -> Vec<P> {
    let mut grid = Grid::new(map, cell);
    let mut out = Vec::new();
    for &p in runs.iter().flatten() {
        let c = grid.index(map.px(p));
        if grid.stamp[c] == 0 {
            grid.stamp[c] = 1;
            out.push(p);
        }
    }
    out
}
