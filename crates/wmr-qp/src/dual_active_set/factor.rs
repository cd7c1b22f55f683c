//! Dense factorizations used by the dual active-set solver: the Cholesky
//! factor of the Hessian (triangular solves only) and an updatable `L D L'`
//! factorization of the working-set Gram matrix.
//!
//! Everything works on preallocated flat row-major buffers; no method
//! allocates.

/// Lower-triangular Cholesky factor `L` of `H = L L'` (row-major, n x n).
#[derive(Clone, Debug)]
pub(super) struct CholeskyFactor {
    n: usize,
    l: Vec<f64>,
    /// First nonzero column of each row (a block-diagonal `H` has a
    /// block-diagonal `L`: the solves skip the zero blocks).
    first: Vec<usize>,
}

impl CholeskyFactor {
    /// Wraps the lower triangle of `l` (column-major nalgebra storage).
    pub(super) fn from_lower(l: &nalgebra::DMatrix<f64>) -> Self {
        let n = l.nrows();
        let mut flat = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..=r {
                flat[r * n + c] = l[(r, c)];
            }
        }
        let first = (0..n)
            .map(|r| (0..r).find(|&c| flat[r * n + c] != 0.0).unwrap_or(r))
            .collect();
        Self { n, l: flat, first }
    }

    /// Factors `h = L L'` into this factor's buffers (same n), refusing a
    /// pivot below `pivot_tolerance` of its diagonal as in the set-up:
    /// `Err((row, L_ii^2 / H_ii))`, the factor then holds garbage. No
    /// allocation. Row by row, four entries of a row at a time
    /// (`L_rc = (H_rc - L_r[..c] . L_c[..c]) / L_cc`: the four dot products
    /// over `..c` share the reads of row `r`, the few terms left within the
    /// block follow one by one).
    pub(super) fn refactor(
        &mut self,
        h: &nalgebra::DMatrix<f64>,
        pivot_tolerance: f64,
    ) -> Result<(), (usize, f64)> {
        let n = self.n;
        for r in 0..n {
            let (done, rest) = self.l.split_at_mut(r * n);
            let lr = &mut rest[..n];
            let mut c = 0;
            while c + 4 <= r {
                let prefix = |k: usize| &done[k * n..k * n + c];
                let d = dot4(
                    [prefix(c), prefix(c + 1), prefix(c + 2), prefix(c + 3)],
                    &lr[..c],
                );
                for (j, dj) in d.iter().enumerate() {
                    let k = c + j;
                    let lk = &done[k * n..k * n + k + 1];
                    let s = h[(r, k)] - dj - dot(&lr[c..k], &lk[c..k]);
                    lr[k] = s / lk[k];
                }
                c += 4;
            }
            for k in c..r {
                let lk = &done[k * n..k * n + k + 1];
                lr[k] = (h[(r, k)] - dot(&lr[..k], &lk[..k])) / lk[k];
            }
            let s = h[(r, r)] - dot(&lr[..r], &lr[..r]);
            let relative = s / h[(r, r)];
            let d = s.sqrt();
            if !(relative >= pivot_tolerance && d.is_finite()) {
                return Err((r, relative));
            }
            lr[r] = d;
            self.first[r] = (0..r).find(|&c| lr[c] != 0.0).unwrap_or(r);
        }
        Ok(())
    }

    /// Writes `X = L^{-1}` into `out` column by column (column `c` at
    /// `out[c * n..]`, zero above `c`). Four columns at a time: row `r` of
    /// the forward substitution, `X_rc = -(L_r[a..r] . X_c[a..r]) / L_rr`,
    /// reads `L_r` once for the four (from the block's first column on;
    /// the entries of a column above its own index are zero).
    pub(super) fn inverse_lower(&self, out: &mut [f64]) {
        let n = self.n;
        let mut c0 = 0;
        while c0 < n {
            let w = (n - c0).min(4);
            for c in c0..c0 + w {
                let col = &mut out[c * n..(c + 1) * n];
                col[..c].fill(0.0);
                col[c] = 1.0 / self.l[c * n + c];
            }
            // Rows inside the block: one column at a time.
            for c in c0..c0 + w {
                for r in c + 1..c0 + w {
                    let a = self.first[r].max(c);
                    let s = dot(&self.l[r * n + a..r * n + r], &out[c * n + a..c * n + r]);
                    out[c * n + r] = -s / self.l[r * n + r];
                }
            }
            for r in c0 + w..n {
                let a = self.first[r].max(c0);
                let lr = &self.l[r * n + a..r * n + r];
                let inv = 1.0 / self.l[r * n + r];
                if w == 4 {
                    let col = |c: usize| &out[c * n + a..c * n + r];
                    let d = dot4([col(c0), col(c0 + 1), col(c0 + 2), col(c0 + 3)], lr);
                    for (j, dj) in d.iter().enumerate() {
                        out[(c0 + j) * n + r] = -dj * inv;
                    }
                } else {
                    for c in c0..c0 + w {
                        let s = dot(lr, &out[c * n + a..c * n + r]);
                        out[c * n + r] = -s * inv;
                    }
                }
            }
            c0 += w;
        }
    }

    /// Overwrites `x` with `L^{-1} x`.
    pub(super) fn solve_lower(&self, x: &mut [f64]) {
        let n = self.n;
        for r in 0..n {
            let a = self.first[r];
            let row = &self.l[r * n + a..r * n + r];
            let s = dot(row, &x[a..r]);
            x[r] = (x[r] - s) / self.l[r * n + r];
        }
    }

    /// Writes `H^{-1} = L'^{-1} L^{-1}` into `out` (n x n, row-major; it
    /// is symmetric). O(n^3), for set-up.
    pub(super) fn inverse(&self, out: &mut [f64]) {
        let n = self.n;
        for c in 0..n {
            let col = &mut out[c * n..(c + 1) * n];
            col.fill(0.0);
            col[c] = 1.0;
            self.solve_lower(col);
            self.solve_upper(col);
        }
        // Exactly symmetric, so that rows and columns are interchangeable.
        for r in 0..n {
            for c in 0..r {
                let v = 0.5 * (out[r * n + c] + out[c * n + r]);
                out[r * n + c] = v;
                out[c * n + r] = v;
            }
        }
    }

    /// Overwrites `x` with `L'^{-1} x`.
    pub(super) fn solve_upper(&self, x: &mut [f64]) {
        let n = self.n;
        for r in (0..n).rev() {
            x[r] /= self.l[r * n + r];
            let xr = x[r];
            let a = self.first[r];
            let row = &self.l[r * n + a..r * n + r];
            for (xc, lc) in x[a..r].iter_mut().zip(row) {
                *xc -= lc * xr;
            }
        }
    }
}

/// `L D L'` factorization of the symmetric positive definite matrix
/// `K = P_WW + C_W` of the working set `W` (in working-set order), with unit
/// lower-triangular `L` and positive diagonal `D`.
///
/// Rows are appended at the end in O(k^2) and removed from any position in
/// O(k^2) (shift plus a rank-one update of the trailing block).
#[derive(Clone, Debug)]
pub(super) struct GramFactor {
    cap: usize,
    len: usize,
    /// Strictly lower part of `L`, row-major with stride `cap`.
    l: Vec<f64>,
    d: Vec<f64>,
    work: Vec<f64>,
}

impl GramFactor {
    /// An empty factor able to hold `cap` rows.
    pub(super) fn new(cap: usize) -> Self {
        Self {
            cap,
            len: 0,
            l: vec![0.0; cap * cap],
            d: vec![0.0; cap],
            work: vec![0.0; cap],
        }
    }

    /// Number of rows held.
    pub(super) fn len(&self) -> usize {
        self.len
    }

    /// Maximum number of rows.
    pub(super) fn capacity(&self) -> usize {
        self.cap
    }

    /// Forgets every row.
    pub(super) fn clear(&mut self) {
        self.len = 0;
    }

    /// For a candidate row with coupling column `col` (length `len`, the
    /// entries `K_{W,j}`) and diagonal `diag`, writes `z = L^{-1} col` and
    /// returns the pivot `diag - z' D^{-1} z` the row would get if appended.
    pub(super) fn pivot(&self, col: &[f64], diag: f64, z: &mut [f64]) -> f64 {
        let k = self.len;
        let mut piv = diag;
        for r in 0..k {
            let row = &self.l[r * self.cap..r * self.cap + r];
            let zr = col[r] - dot(row, &z[..r]);
            z[r] = zr;
            piv -= zr * zr / self.d[r];
        }
        piv
    }

    /// Appends the row whose `z` and pivot were computed by [`Self::pivot`].
    pub(super) fn append(&mut self, z: &[f64], piv: f64) {
        let k = self.len;
        debug_assert!(k < self.cap);
        let row = &mut self.l[k * self.cap..k * self.cap + k];
        for ((l, z), d) in row.iter_mut().zip(z).zip(&self.d) {
            *l = z / d;
        }
        self.d[k] = piv;
        self.len = k + 1;
    }

    /// Turns `z = L^{-1} col` (from [`Self::pivot`]) into `K^{-1} col`.
    pub(super) fn finish_solve(&self, z: &mut [f64]) {
        let k = self.len;
        for (z, d) in z[..k].iter_mut().zip(&self.d) {
            *z /= d;
        }
        self.solve_lt(&mut z[..k]);
    }

    /// Overwrites `b` (length `len`) with `K^{-1} b`.
    pub(super) fn solve(&self, b: &mut [f64]) {
        let k = self.len;
        for r in 0..k {
            let row = &self.l[r * self.cap..r * self.cap + r];
            b[r] -= dot(row, &b[..r]);
        }
        for (b, d) in b[..k].iter_mut().zip(&self.d) {
            *b /= d;
        }
        self.solve_lt(&mut b[..k]);
    }

    /// Overwrites `x` with `L'^{-1} x`.
    fn solve_lt(&self, x: &mut [f64]) {
        let k = x.len();
        for r in (0..k).rev() {
            let xr = x[r];
            let row = &self.l[r * self.cap..r * self.cap + r];
            for (xc, lc) in x[..r].iter_mut().zip(row) {
                *xc -= lc * xr;
            }
        }
    }

    /// Removes the row at position `q`: the rows below move up by one and
    /// the trailing block absorbs the rank-one term `d_q l_q l_q'`.
    pub(super) fn remove(&mut self, q: usize) {
        let k = self.len;
        debug_assert!(q < k);
        let cap = self.cap;
        // Column q below the diagonal, then close the gap in L and D.
        for r in q + 1..k {
            self.work[r - q - 1] = self.l[r * cap + q];
        }
        let mut alpha = self.d[q];
        for r in q + 1..k {
            let src = r * cap;
            let dst = (r - 1) * cap;
            self.l.copy_within(src..src + q, dst);
            self.l.copy_within(src + q + 1..src + r, dst + q);
            self.d[r - 1] = self.d[r];
        }
        self.len = k - 1;
        // Rank-one update of the trailing block (rows/cols q..k-1 now),
        // L~ D~ L~' = L D L' + alpha w w' (Gill, Golub, Murray, Saunders C1).
        let t = k - 1 - q;
        for j in 0..t {
            let p = self.work[j];
            if p == 0.0 {
                continue;
            }
            let dj = self.d[q + j];
            let dnew = dj + alpha * p * p;
            let beta = p * alpha / dnew;
            alpha *= dj / dnew;
            self.d[q + j] = dnew;
            for r in j + 1..t {
                let lrj = &mut self.l[(q + r) * cap + q + j];
                self.work[r] -= p * *lrj;
                *lrj += beta * self.work[r];
            }
        }
    }
}

/// Dot product of two equally long slices.
#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Four independent accumulators let the compiler use SIMD lanes.
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Four dot products `rows[r] . x` (each row at least as long as `x`),
/// reading `x` once; four accumulators per row as in [`dot`].
pub(super) fn dot4(rows: [&[f64]; 4], x: &[f64]) -> [f64; 4] {
    let len = x.len();
    let [r0, r1, r2, r3] = rows.map(|r| &r[..len]);
    let mut acc = [[0.0; 4]; 4];
    let quads = x
        .chunks_exact(4)
        .zip(r0.chunks_exact(4))
        .zip(r1.chunks_exact(4))
        .zip(r2.chunks_exact(4))
        .zip(r3.chunks_exact(4));
    for ((((x, a), b), c), d) in quads {
        for (acc, r) in acc.iter_mut().zip([a, b, c, d]) {
            acc[0] += r[0] * x[0];
            acc[1] += r[1] * x[1];
            acc[2] += r[2] * x[2];
            acc[3] += r[3] * x[3];
        }
    }
    let body = len - len % 4;
    let mut out = [0.0; 4];
    for ((o, a), row) in out.iter_mut().zip(&acc).zip([r0, r1, r2, r3]) {
        let tail: f64 = row[body..].iter().zip(&x[body..]).map(|(r, x)| r * x).sum();
        *o = (a[0] + a[1]) + (a[2] + a[3]) + tail;
    }
    out
}

/// `max_i |v_i|` (0 for an empty slice; NaN entries are passed over, as by
/// `f64::max`), with four independent compare-and-select chains instead of
/// one chain of `f64::max`.
#[inline]
pub(super) fn max_abs(v: &[f64]) -> f64 {
    #[inline]
    fn bigger(a: f64, b: f64) -> f64 {
        if b > a {
            b
        } else {
            a
        }
    }
    let mut m = [0.0f64; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..4 {
            m[k] = bigger(m[k], c[k].abs());
        }
    }
    for &x in rest {
        m[0] = bigger(m[0], x.abs());
    }
    bigger(bigger(m[0], m[1]), bigger(m[2], m[3]))
}

/// `min_i |v_i|` (infinite for an empty `v`; NaN entries passed over), in
/// four independent lanes.
#[inline]
pub(super) fn min_abs(v: &[f64]) -> f64 {
    #[inline]
    fn smaller(a: f64, b: f64) -> f64 {
        if b < a {
            b
        } else {
            a
        }
    }
    let mut m = [f64::INFINITY; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..4 {
            m[k] = smaller(m[k], c[k].abs());
        }
    }
    for &x in rest {
        m[0] = smaller(m[0], x.abs());
    }
    smaller(smaller(m[0], m[1]), smaller(m[2], m[3]))
}

/// [`max_abs`] and whether every entry is finite (`x * 0` is zero for a
/// finite `x`, NaN otherwise; four independent sums of those).
#[inline]
pub(super) fn max_abs_finite(v: &[f64]) -> (f64, bool) {
    #[inline]
    fn bigger(a: f64, b: f64) -> f64 {
        if b > a {
            b
        } else {
            a
        }
    }
    let (mut m, mut z) = ([0.0f64; 4], [0.0f64; 4]);
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..4 {
            m[k] = bigger(m[k], c[k].abs());
            z[k] += c[k] * 0.0;
        }
    }
    for &x in rest {
        m[0] = bigger(m[0], x.abs());
        z[0] += x * 0.0;
    }
    let finite = (z[0] + z[1]) + (z[2] + z[3]) == 0.0;
    (bigger(bigger(m[0], m[1]), bigger(m[2], m[3])), finite)
}

/// `y += a x` for equally long slices.
#[inline]
pub(super) fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(k: usize, seed: u64) -> Vec<f64> {
        // A = B B' + I with a deterministic pseudo-random B.
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let b: Vec<f64> = (0..k * k).map(|_| next()).collect();
        let mut a = vec![0.0; k * k];
        for i in 0..k {
            for j in 0..k {
                a[i * k + j] = (0..k).map(|t| b[i * k + t] * b[j * k + t]).sum::<f64>();
            }
            a[i * k + i] += 1.0;
        }
        a
    }

    fn build(a: &[f64], k: usize, rows: &[usize]) -> GramFactor {
        let mut f = GramFactor::new(k);
        let mut col = vec![0.0; k];
        let mut z = vec![0.0; k];
        for (t, &i) in rows.iter().enumerate() {
            for (s, &j) in rows[..t].iter().enumerate() {
                col[s] = a[j * k + i];
            }
            let piv = f.pivot(&col[..t], a[i * k + i], &mut z);
            f.append(&z, piv);
        }
        f
    }

    fn check_solve(f: &GramFactor, a: &[f64], k: usize, rows: &[usize]) {
        let t = rows.len();
        assert_eq!(f.len(), t);
        let rhs: Vec<f64> = (0..t).map(|i| 1.0 + i as f64).collect();
        let mut x = rhs.clone();
        f.solve(&mut x);
        for (r, &i) in rows.iter().enumerate() {
            let ax: f64 = rows.iter().zip(&x).map(|(&j, xj)| a[i * k + j] * xj).sum();
            assert!((ax - rhs[r]).abs() < 1e-12, "row {r}: {ax} vs {}", rhs[r]);
        }
    }

    #[test]
    fn append_and_remove_keep_the_factorization_exact() {
        let k = 7;
        let a = spd(k, 3);
        let mut rows: Vec<usize> = (0..k).collect();
        let mut f = build(&a, k, &rows);
        check_solve(&f, &a, k, &rows);
        for q in [3, 0, 4, 1] {
            f.remove(q);
            rows.remove(q);
            check_solve(&f, &a, k, &rows);
        }
        // Appending after removals still works (rows are now 1, 4, 5).
        let mut col = vec![0.0; k];
        let mut z = vec![0.0; k];
        for (s, &j) in rows.iter().enumerate() {
            col[s] = a[j * k + 6];
        }
        let piv = f.pivot(&col[..rows.len()], a[6 * k + 6], &mut z);
        assert!(piv > 0.1);
        f.append(&z, piv);
        rows.push(6);
        check_solve(&f, &a, k, &rows);
        // A row already present has a zero pivot.
        for (s, &j) in rows.iter().enumerate() {
            col[s] = a[j * k + 4];
        }
        let piv = f.pivot(&col[..rows.len()], a[4 * k + 4], &mut z);
        assert!(piv.abs() < 1e-12);
    }

    #[test]
    fn pivot_is_schur_complement() {
        let k = 5;
        let a = spd(k, 11);
        let f = build(&a, k, &[0, 1, 2, 3]);
        let col: Vec<f64> = (0..4).map(|j| a[j * k + 4]).collect();
        let mut z = vec![0.0; k];
        let piv = f.pivot(&col, a[4 * k + 4], &mut z);
        let mut x = col.clone();
        f.solve(&mut x);
        let schur = a[4 * k + 4] - col.iter().zip(&x).map(|(c, x)| c * x).sum::<f64>();
        assert!((piv - schur).abs() < 1e-12);
        f.finish_solve(&mut z);
        for r in 0..4 {
            assert!((z[r] - x[r]).abs() < 1e-12);
        }
    }

    /// The blocked factor and inverse against nalgebra's Cholesky factor,
    /// for sizes around the block width and a block-diagonal `H`.
    #[test]
    fn refactor_and_inverse_lower_match_nalgebra() {
        for (k, blocks) in [
            (1, false),
            (3, false),
            (4, false),
            (7, false),
            (13, false),
            (12, true),
        ] {
            let mut a = nalgebra::DMatrix::from_row_slice(k, k, &spd(k, k as u64 + 1));
            if blocks {
                for r in 0..k {
                    for c in 0..k {
                        if (r < 5) != (c < 5) {
                            a[(r, c)] = 0.0;
                        }
                    }
                }
            }
            let l = nalgebra::Cholesky::new(a.clone()).unwrap().l();
            let mut f = CholeskyFactor::from_lower(&nalgebra::DMatrix::identity(k, k));
            f.refactor(&a, 1e-14).unwrap();
            for r in 0..k {
                for c in 0..=r {
                    let d = (f.l[r * k + c] - l[(r, c)]).abs();
                    assert!(d < 1e-12, "k={k}: L[{r}][{c}] differs by {d:e}");
                }
            }
            let mut x = vec![f64::NAN; k * k];
            f.inverse_lower(&mut x);
            let want = l.try_inverse().unwrap();
            for r in 0..k {
                for c in 0..k {
                    let d = (x[c * k + r] - want[(r, c)]).abs();
                    assert!(d < 1e-12, "k={k}: X[{r}][{c}] differs by {d:e}");
                }
            }
        }
        // A pivot below the tolerance is refused at its row.
        let mut a = nalgebra::DMatrix::from_row_slice(6, 6, &spd(6, 9));
        a[(5, 5)] = -1.0;
        let mut f = CholeskyFactor::from_lower(&nalgebra::DMatrix::identity(6, 6));
        assert_eq!(f.refactor(&a, 1e-14).unwrap_err().0, 5);
    }

    #[test]
    fn max_abs_finite_tells_non_finite_entries() {
        for len in 0..11 {
            let v: Vec<f64> = (0..len).map(|i| (i as f64 - 4.5) * 1e300).collect();
            assert_eq!(max_abs_finite(&v), (max_abs(&v), true), "len {len}");
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for at in 0..len {
                    let mut w = v.clone();
                    w[at] = bad;
                    assert!(!max_abs_finite(&w).1, "len {len}, {bad} at {at}");
                }
            }
        }
    }

    #[test]
    fn max_abs_is_the_largest_magnitude() {
        assert_eq!(max_abs(&[]), 0.0);
        for n in 0..11 {
            let v: Vec<f64> = (0..n).map(|i| ((i * 7) as f64 * 0.9).sin() * 3.0).collect();
            let want = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            assert_eq!(max_abs(&v), want, "n = {n}");
        }
        assert_eq!(max_abs(&[1.0, f64::NAN, -4.0, 2.0, 0.5]), 4.0);
        assert_eq!(max_abs(&[-f64::INFINITY, 1.0]), f64::INFINITY);
    }

    #[test]
    fn min_abs_is_the_smallest_magnitude() {
        assert_eq!(min_abs(&[]), f64::INFINITY);
        for n in 1..11 {
            let v: Vec<f64> = (0..n).map(|i| ((i * 5) as f64 * 0.7).cos() * 3.0).collect();
            let want = v.iter().fold(f64::INFINITY, |a, x| a.min(x.abs()));
            assert_eq!(min_abs(&v), want, "n = {n}");
            // The smallest in every place (each lane and the remainder).
            for at in 0..n {
                let mut w = v.clone();
                w[at] = -1e-300;
                assert_eq!(min_abs(&w), 1e-300, "n = {n}, at {at}");
            }
        }
        assert_eq!(min_abs(&[3.0, f64::NAN, -0.25, 2.0, 0.5]), 0.25);
    }

    #[test]
    fn cholesky_solves() {
        let h =
            nalgebra::DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let l = nalgebra::Cholesky::new(h.clone()).unwrap().l();
        let c = CholeskyFactor::from_lower(&l);
        let b = [1.0, -2.0, 0.5];
        let mut x = b;
        c.solve_lower(&mut x);
        c.solve_upper(&mut x);
        let hx = &h * nalgebra::DVector::from_column_slice(&x);
        for i in 0..3 {
            assert!((hx[i] - b[i]).abs() < 1e-14);
        }
    }
}
