//! The normalised constraint rows `Gh` stored for fast products `Gh x`.
//!
//! The rows of an MPC's `G` are simple bounds and prediction rows whose
//! nonzeros form runs in every column (for the condensed double integrator
//! `[I; Theta]`: one entry of the identity block plus the lower triangle of
//! `Theta`). Stored column by column with the runs of nonzero rows of each
//! column, `Gh x` is a sum of contiguous `axpy`s over exactly those runs: no
//! per-row reductions, no work on the zero blocks, and loops the compiler
//! vectorises. Runs closer than [`MERGE_GAP`] rows are merged (a few zero
//! products cost less than another loop).

use super::factor::axpy;

/// Runs of one column separated by fewer zero rows than this are merged.
const MERGE_GAP: usize = 4;

/// An m x n matrix stored column-major with the runs of nonzero rows of each
/// column. Every buffer is allocated by [`Self::new`]; nothing allocates later.
#[derive(Clone, Debug)]
pub(super) struct RowMatrix {
    m: usize,
    n: usize,
    /// Entry `(i, c)` at `c * m + i`.
    values: Vec<f64>,
    /// Half-open row ranges `[a, b)`; those of column `c` are
    /// `runs[start[c]..start[c + 1]]`.
    runs: Vec<(usize, usize)>,
    start: Vec<usize>,
}

impl RowMatrix {
    /// A zero m x n matrix.
    pub(super) fn new(m: usize, n: usize) -> Self {
        // Merged runs are at least MERGE_GAP + 1 rows apart, so a column
        // holds at most ceil(m / (MERGE_GAP + 1)) of them.
        let per_column = m.div_ceil(MERGE_GAP + 1);
        Self {
            m,
            n,
            values: vec![0.0; m * n],
            runs: Vec::with_capacity(n * per_column),
            start: vec![0; n + 1],
        }
    }

    /// Overwrites row `i` with `row / d` (`row` of length n). Call
    /// [`Self::update_runs`] after the last row changed.
    pub(super) fn set_row_divided(&mut self, i: usize, row: &[f64], d: f64) {
        for (c, &x) in row.iter().enumerate() {
            self.values[c * self.m + i] = x / d;
        }
    }

    /// [`Self::set_row_divided`] on the columns `a..b` only, for a row whose
    /// entries outside them are zero already (and are zero in `row`).
    pub(super) fn set_row_span_divided(
        &mut self,
        i: usize,
        row: &[f64],
        (a, b): (usize, usize),
        d: f64,
    ) {
        for (c, &x) in row.iter().enumerate().take(b).skip(a) {
            self.values[c * self.m + i] = x / d;
        }
    }

    /// Sets row `i` to zero.
    pub(super) fn clear_row(&mut self, i: usize) {
        for c in 0..self.n {
            self.values[c * self.m + i] = 0.0;
        }
    }

    /// Recomputes the runs of nonzero rows. O(m n), no allocation.
    pub(super) fn update_runs(&mut self) {
        let m = self.m;
        self.runs.clear();
        for c in 0..self.n {
            self.start[c] = self.runs.len();
            let col = &self.values[c * m..(c + 1) * m];
            let mut current: Option<(usize, usize)> = None;
            for (i, _) in col.iter().enumerate().filter(|(_, x)| **x != 0.0) {
                current = match current {
                    Some((a, b)) if i < b + MERGE_GAP => Some((a, i + 1)),
                    Some(run) => {
                        self.runs.push(run);
                        Some((i, i + 1))
                    }
                    None => Some((i, i + 1)),
                };
            }
            if let Some(run) = current {
                self.runs.push(run);
            }
        }
        self.start[self.n] = self.runs.len();
    }

    /// `out = A x` (`x` length n, `out` length m).
    pub(super) fn mul(&self, x: &[f64], out: &mut [f64]) {
        let m = self.m;
        out.fill(0.0);
        for (c, &xc) in x.iter().enumerate() {
            if xc == 0.0 {
                continue;
            }
            let col = &self.values[c * m..(c + 1) * m];
            for &(a, b) in &self.runs[self.start[c]..self.start[c + 1]] {
                axpy(xc, &col[a..b], &mut out[a..b]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_matches_dense_product_with_gaps_and_zero_columns() {
        let (m, n) = (23, 6);
        let entry = |i: usize, c: usize| {
            // Sparse pattern: a diagonal, a block, scattered entries, an empty column.
            if c == 4 {
                0.0
            } else if i == c || (10..16).contains(&i) || (i * 7 + c * 3).is_multiple_of(11) {
                1.0 + (i * n + c) as f64 * 0.01
            } else {
                0.0
            }
        };
        let mut a = RowMatrix::new(m, n);
        let cap = a.runs.capacity();
        for i in 0..m {
            let row: Vec<f64> = (0..n).map(|c| entry(i, c)).collect();
            a.set_row_divided(i, &row, 1.0);
        }
        a.update_runs();
        assert_eq!(a.runs.capacity(), cap, "no reallocation");
        let x: Vec<f64> = (0..n).map(|c| 0.5 - c as f64).collect();
        let mut out = vec![f64::NAN; m];
        a.mul(&x, &mut out);
        for i in 0..m {
            let want: f64 = (0..n).map(|c| entry(i, c) * x[c]).sum();
            assert!(
                (out[i] - want).abs() < 1e-12,
                "row {i}: {} vs {want}",
                out[i]
            );
        }
        // A fully dense matrix stays within the capacity too.
        for i in 0..m {
            a.set_row_divided(i, &vec![1.0; n], 1.0);
        }
        a.update_runs();
        assert_eq!(a.runs.len(), n);
        // Worst case for the bound: nonzeros exactly MERGE_GAP + 1 apart.
        for i in 0..m {
            let v = if i % (MERGE_GAP + 1) == 0 { 1.0 } else { 0.0 };
            a.set_row_divided(i, &vec![v; n], 1.0);
        }
        a.update_runs();
        assert!(a.runs.len() <= cap);
        assert_eq!(a.runs.capacity(), cap, "no reallocation");
    }
}
