//! Decimation: the subset of a series' samples that draws the same picture.
//!
//! In plot pixels (cells of `cell` canvas pixels), two passes: (1) of
//! consecutive samples in one column only the first, lowest, highest and
//! last stay; (2) a segment over cells all inked before, some of them by an
//! earlier stroke (not the last [`RECENT`] segments), is dropped and the
//! line broken there: a lap retracing a converged one costs nothing. Both
//! keep original samples, so plotters maps them as usual.

/// A sample `(x, y)` in data units.
pub(super) type P = (f64, f64);

/// Segments inked within this many segments count as the current stroke.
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

/// The map from data to plot-area pixels (y down).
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

/// Which cells of a grid over the plot area are inked, and by which segment
/// (0: none).
pub(super) struct Ink {
    map: Map,
    cell: f64,
    nx: usize,
    ny: usize,
    stamp: Vec<u32>,
    k: u32,
}

impl Ink {
    /// An empty grid of `cell`-pixel cells over `map`'s plot area.
    pub(super) fn new(map: &Map, cell: f64) -> Self {
        let cell = cell.max(1.0);
        let n = |len: f64| (len / cell).ceil().clamp(1.0, 8192.0) as usize;
        let (nx, ny) = (n(map.w), n(map.h));
        let stamp = vec![0; nx * ny];
        Ink {
            map: *map,
            cell,
            nx,
            ny,
            stamp,
            k: RECENT,
        }
    }

    /// The cell of a pixel (outside the plot area: the nearest edge cell).
    fn index(&self, (x, y): P) -> usize {
        let c = |v: f64, n: usize| ((v / self.cell).max(0.0) as usize).min(n - 1);
        c(y, self.ny) * self.nx + c(x, self.nx)
    }

    /// Inks the segment `a`–`b` (pixels); false if it only retraces old ink.
    fn segment(&mut self, a: P, b: P) -> bool {
        self.k += 1;
        let steps = (2.0 * (b.0 - a.0).hypot(b.1 - a.1) / self.cell).ceil();
        let steps = steps.clamp(1.0, 65_536.0) as usize;
        let (mut fresh, mut old) = (false, false);
        for i in 0..=steps {
            let f = i as f64 / steps as f64;
            let c = self.index((a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f));
            let s = &mut self.stamp[c];
            (fresh, old) = (fresh || *s == 0, old || (*s != 0 && *s + RECENT <= self.k));
            *s = if *s == 0 { self.k } else { *s };
        }
        fresh || !old
    }

    /// The samples of a line to draw: runs of indices into `run`, in order.
    /// A prefix of `run` keeps a prefix of them (up to its last column).
    pub(super) fn keep(&mut self, run: &[P]) -> Vec<Vec<usize>> {
        let map = self.map;
        let col = |i: usize| (map.px(run[i]).0 / self.cell).floor();
        let (mut idx, mut i) = (Vec::new(), 0);
        while i < run.len() {
            let j = (i + 1..run.len()).find(|&j| col(j) != col(i));
            let j = j.unwrap_or(run.len());
            let by_y = |a: &usize, b: &usize| run[*a].1.total_cmp(&run[*b].1);
            let (lo, hi) = ((i..j).min_by(by_y), (i..j).rev().max_by(by_y));
            let mut four = [i, lo.unwrap_or(i), hi.unwrap_or(i), j - 1];
            four.sort_unstable();
            for k in four {
                if idx.last() != Some(&k) {
                    idx.push(k);
                }
            }
            i = j;
        }
        if let [only] = idx[..] {
            return vec![vec![only]];
        }
        let (mut out, mut current) = (Vec::new(), Vec::new());
        for s in idx.windows(2) {
            if self.segment(map.px(run[s[0]]), map.px(run[s[1]])) {
                if current.is_empty() {
                    current.push(s[0]);
                }
                current.push(s[1]);
            } else if !current.is_empty() {
                out.push(std::mem::take(&mut current));
            }
        }
        out.extend((!current.is_empty()).then_some(current));
        out
    }
}

/// The runs of one series to draw (sharing their ink), as samples.
pub(super) fn decimate(runs: &[Vec<P>], map: &Map, cell: f64) -> Vec<Vec<P>> {
    let mut ink = Ink::new(map, cell);
    let kept = runs.iter().flat_map(|run| {
        let kept = ink.keep(run);
        kept.into_iter()
            .map(|r| r.into_iter().map(|i| run[i]).collect::<Vec<P>>())
    });
    kept.collect()
}

/// Markers of a point series, leaving out those within `cell` pixels of
/// one already kept.
pub(super) fn thin_markers(runs: &[Vec<P>], map: &Map, cell: f64) -> Vec<P> {
    let mut ink = Ink::new(map, cell);
    let mut fresh = |p: &&P| {
        let c = ink.index(map.px(**p));
        std::mem::replace(&mut ink.stamp[c], 1) == 0
    };
    runs.iter()
        .flatten()
        .filter(|p| fresh(p))
        .copied()
        .collect()
}
