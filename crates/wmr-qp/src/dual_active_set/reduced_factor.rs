//! Cholesky factors of the bounds path's reduced matrices `H_FF` (the free
//! variables `F` of a pass, in increasing order).
//!
//! The factorization works row by row (`L_jc` from rows `< j` only), so
//! the factor of a leading block `H[..k, ..k]` is the leading block of the
//! factor of `H`, entry for entry, bit for bit. Two factors of the whole
//! `H` are therefore kept (formed once per `H`, O(n^3 / 3)):
//!
//! * `head`, of `H`: its leading `k x k` block is the factor of `H_FF` for
//!   `F = {0, .., k - 1}`;
//! * `tail`, of `J H J` (`J` reverses the order of the variables): its
//!   leading `k x k` block is the factor of `H_FF` for
//!   `F = {n - k, .., n - 1}` in reversed order.
//!
//! These are the free sets of an input-saturated MPC warm-started by the
//! shifted working set: the saturation spans the first or the last stages
//! of the horizon and moves by one stage per step, so `F` changes every
//! step and a cache of one factor would always miss, while with the two
//! edge factors the reduced solve is O(k^2) with no factorization. Any
//! other `F` is factored from `H_FF` (O(k^3 / 6)) and that factor kept
//! while `F` recurs.
//!
//! Factors are row-major with stride `n` (edges) or `k` (the cached one)
//! and hold `1 / L_jj` on the diagonal (one division per row, none in the
//! solves). All buffers are sized at set-up; nothing allocates.

/// Which factor serves the free set of the last [`ReducedFactor::prepare`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Source {
    Head,
    Tail,
    Cached,
}

/// The factors of the reduced matrices (module docs).
#[derive(Clone, Debug)]
pub(super) struct ReducedFactor {
    n: usize,
    /// Factor of `H` and of `J H J` (stride `n`), and how many leading
    /// rows of each factored (a leading block of that size or less is
    /// positive definite); `edges_valid`: they belong to the current `H`.
    head: Vec<f64>,
    tail: Vec<f64>,
    head_rows: usize,
    tail_rows: usize,
    edges_valid: bool,
    /// The free set of `cached` (first `n_cached` entries) and whether
    /// `cached` holds its factor (stride `n_cached`).
    cached_set: Vec<usize>,
    n_cached: usize,
    cached_valid: bool,
    cached: Vec<f64>,
    /// Size and factor of the last `prepare`.
    k: usize,
    source: Source,
}

/// Cholesky factorization in place of the row-major `k x k` matrix `a`
/// (row stride `stride`, lower triangle), row by row; the diagonal holds
/// `1 / L_jj`. Returns the number of rows factored: `k` unless a pivot is
/// not positive (or NaN) in row `j`, then `j`.
fn cholesky_in_place(a: &mut [f64], k: usize, stride: usize) -> usize {
    for j in 0..k {
        let (head, tail) = a.split_at_mut(j * stride);
        let row_j = &mut tail[..=j];
        for i in 0..j {
            let row_i = &head[i * stride..i * stride + i + 1];
            let (done, rest) = row_j.split_at_mut(i);
            let mut s = rest[0];
            for (a, b) in row_i[..i].iter().zip(done.iter()) {
                s -= a * b;
            }
            rest[0] = s * row_i[i];
        }
        let mut d = row_j[j];
        for &x in &row_j[..j] {
            d -= x * x;
        }
        // NaN fails too.
        if d.is_nan() || d <= 0.0 {
            return j;
        }
        row_j[j] = 1.0 / d.sqrt();
    }
    k
}

/// Solves `L L' x = b` in place for the row-major lower factor `l` (`k x k`,
/// row stride `stride`, diagonal inverted) of [`cholesky_in_place`]. For
/// `k <= 2` (most reduced solves of an input-saturated MPC) the same
/// operations in the same order written out, without loops: the same
/// result bit for bit.
fn cholesky_solve(l: &[f64], k: usize, stride: usize, x: &mut [f64]) {
    match k {
        1 => {
            let d0 = l[0];
            x[0] = x[0] * d0 * d0;
        }
        2 => {
            let (d0, l10, d1) = (l[0], l[stride], l[stride + 1]);
            let y0 = x[0] * d0;
            let z1 = (x[1] - l10 * y0) * d1 * d1;
            x[1] = z1;
            x[0] = (y0 - l10 * z1) * d0;
        }
        _ => cholesky_solve_rows(l, k, stride, x),
    }
}

/// [`cholesky_solve`] row by row, for any `k`.
fn cholesky_solve_rows(l: &[f64], k: usize, stride: usize, x: &mut [f64]) {
    let x = &mut x[..k];
    for r in 0..k {
        let row = &l[r * stride..r * stride + r + 1];
        let (done, rest) = x.split_at_mut(r);
        let mut s = rest[0];
        for (a, b) in row[..r].iter().zip(done.iter()) {
            s -= a * b;
        }
        rest[0] = s * row[r];
    }
    for r in (0..k).rev() {
        let row = &l[r * stride..r * stride + r + 1];
        let (head, rest) = x.split_at_mut(r);
        let xr = rest[0] * row[r];
        rest[0] = xr;
        for (a, b) in head.iter_mut().zip(&row[..r]) {
            *a -= b * xr;
        }
    }
}

impl ReducedFactor {
    pub(super) fn new(n: usize) -> Self {
        ReducedFactor {
            n,
            head: vec![0.0; n * n],
            tail: vec![0.0; n * n],
            head_rows: 0,
            tail_rows: 0,
            edges_valid: false,
            cached_set: vec![0; n],
            n_cached: 0,
            cached_valid: false,
            cached: vec![0.0; n * n],
            k: 0,
            source: Source::Cached,
        }
    }

    /// Forgets every factor (after `H` changed; also on a reset, so that a
    /// reset solver repeats a fresh one exactly).
    pub(super) fn invalidate(&mut self) {
        self.edges_valid = false;
        self.cached_valid = false;
    }

    /// Forms the two edge factors of the row-major `h` (n x n). O(n^3 / 3).
    fn factor_edges(&mut self, h: &[f64]) {
        let n = self.n;
        for r in 0..n {
            let (src, rev) = (&h[r * n..(r + 1) * n], n - 1 - r);
            self.head[r * n..(r + 1) * n].copy_from_slice(src);
            for (c, &x) in src.iter().enumerate() {
                self.tail[rev * n + (n - 1 - c)] = x;
            }
        }
        self.head_rows = cholesky_in_place(&mut self.head, n, n);
        self.tail_rows = cholesky_in_place(&mut self.tail, n, n);
        self.edges_valid = true;
    }

    /// Makes a factor of `H_FF` ready for [`Self::solve`] (`h` row-major
    /// n x n, `free` increasing, nonempty); false if `H_FF` did not factor.
    pub(super) fn prepare(&mut self, h: &[f64], free: &[usize]) -> bool {
        let (n, k) = (self.n, free.len());
        self.k = k;
        let head = free[k - 1] == k - 1;
        let tail = free[0] == n - k;
        if head || tail {
            if !self.edges_valid {
                self.factor_edges(h);
            }
            if head && k <= self.head_rows {
                self.source = Source::Head;
                return true;
            }
            if tail && k <= self.tail_rows {
                self.source = Source::Tail;
                return true;
            }
        }
        self.source = Source::Cached;
        if self.cached_valid && self.n_cached == k && self.cached_set[..k] == *free {
            return true;
        }
        for (t, &r) in free.iter().enumerate() {
            let row = &h[r * n..(r + 1) * n];
            let dst = &mut self.cached[t * k..(t + 1) * k];
            for (d, &c) in dst.iter_mut().zip(free) {
                *d = row[c];
            }
        }
        self.cached_set[..k].copy_from_slice(free);
        self.n_cached = k;
        self.cached_valid = cholesky_in_place(&mut self.cached[..k * k], k, k) == k;
        self.cached_valid
    }

    /// The factor used by the last [`Self::prepare`] (for tests).
    #[cfg(test)]
    pub(super) fn source(&self) -> Source {
        self.source
    }

    /// Solves `H_FF x = b` in place (`x`: `b` in the order of the free set
    /// of the last successful [`Self::prepare`]). O(k^2).
    pub(super) fn solve(&self, x: &mut [f64]) {
        let (n, k) = (self.n, self.k);
        let x = &mut x[..k];
        match self.source {
            Source::Head => cholesky_solve(&self.head, k, n, x),
            Source::Tail => {
                // Variable n - k + t is entry k - 1 - t in reversed order.
                x.reverse();
                cholesky_solve(&self.tail, k, n, x);
                x.reverse();
            }
            Source::Cached => cholesky_solve(&self.cached, k, k, x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A positive definite row-major matrix with all entries nonzero.
    fn spd(n: usize) -> Vec<f64> {
        let b: Vec<f64> = (0..n * n)
            .map(|i| ((i * 7 + 3) as f64 * 0.61).sin())
            .collect();
        let mut h = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                let s: f64 = (0..n).map(|t| b[r * n + t] * b[c * n + t]).sum();
                h[r * n + c] = s / n as f64 + if r == c { 0.3 } else { 0.0 };
            }
        }
        h
    }

    /// The factor of `H_FF` formed from scratch, and its solve of `b`.
    fn fresh(h: &[f64], n: usize, free: &[usize], b: &[f64]) -> Vec<f64> {
        let k = free.len();
        let mut a = vec![0.0; k * k];
        for (t, &r) in free.iter().enumerate() {
            for (s, &c) in free.iter().enumerate() {
                a[t * k + s] = h[r * n + c];
            }
        }
        assert_eq!(cholesky_in_place(&mut a, k, k), k);
        let mut x = b.to_vec();
        cholesky_solve(&a, k, k, &mut x);
        x
    }

    #[test]
    fn edge_and_cached_factors_solve_bit_for_bit_as_a_fresh_factor() {
        let n = 9;
        let h = spd(n);
        let mut rf = ReducedFactor::new(n);
        let sets: Vec<Vec<usize>> = vec![
            (0..n).collect(),
            (0..4).collect(),
            (0..1).collect(),
            (5..n).collect(),
            (n - 1..n).collect(),
            vec![1, 2, 6],
            vec![1, 2, 6],
            vec![0, 3, 8],
        ];
        let mut seen = [false; 3];
        for free in &sets {
            let b: Vec<f64> = free.iter().map(|&c| (c as f64 * 1.7).cos()).collect();
            assert!(rf.prepare(&h, free));
            seen[rf.source as usize] = true;
            let mut x = b.clone();
            rf.solve(&mut x);
            let want = fresh(&h, n, free, &b);
            // Head and cached: the same operations. Tail: the reversed
            // order sums in another order, within rounding.
            for (a, w) in x.iter().zip(&want) {
                if rf.source == Source::Tail {
                    assert!(
                        (a - w).abs() <= 1e-12 * (1.0 + w.abs()),
                        "{free:?}: {a} vs {w}"
                    );
                } else {
                    assert_eq!(a.to_bits(), w.to_bits(), "{free:?}");
                }
            }
        }
        assert_eq!(seen, [true, true, true]);
    }

    #[test]
    fn the_solves_of_one_and_two_rows_are_the_row_by_row_solve() {
        // Leading blocks of 1 and 2 rows of a factor with stride 3, and
        // right-hand sides of several signs and magnitudes.
        let mut l = spd(3);
        assert_eq!(cholesky_in_place(&mut l, 3, 3), 3);
        for (t, b) in [[1.0, -2.0], [0.3, 7.5], [-1e-3, 4e2]].iter().enumerate() {
            for k in 1..=2 {
                let (mut fast, mut rows) = (b[..k].to_vec(), b[..k].to_vec());
                cholesky_solve(&l, k, 3, &mut fast);
                cholesky_solve_rows(&l, k, 3, &mut rows);
                for (a, w) in fast.iter().zip(&rows) {
                    assert_eq!(a.to_bits(), w.to_bits(), "case {t}, k {k}");
                }
            }
        }
    }

    #[test]
    fn a_new_matrix_after_invalidate_is_factored_again() {
        let n = 6;
        let h = spd(n);
        let mut rf = ReducedFactor::new(n);
        let (head, mid): (Vec<usize>, Vec<usize>) = ((0..3).collect(), vec![1, 4]);
        assert!(rf.prepare(&h, &head));
        assert!(rf.prepare(&h, &mid));
        let h2: Vec<f64> = h.iter().map(|x| 2.0 * x).collect();
        rf.invalidate();
        for free in [&head, &mid] {
            let b = vec![1.0; free.len()];
            assert!(rf.prepare(&h2, free));
            let mut x = b.clone();
            rf.solve(&mut x);
            assert_eq!(x, fresh(&h2, n, free, &b));
        }
    }

    #[test]
    fn a_block_that_does_not_factor_is_refused() {
        // H = [[1, 2], [2, 1]] (indefinite): the head of size 1 factors,
        // size 2 does not, from the edges nor from scratch.
        let h = vec![1.0, 2.0, 2.0, 1.0];
        let mut rf = ReducedFactor::new(2);
        assert!(rf.prepare(&h, &[0]));
        assert!(!rf.prepare(&h, &[0, 1]));
        assert!(rf.prepare(&h, &[1]));
    }
}
