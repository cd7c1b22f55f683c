//! The gradient and the final check of the bounds path's point (module
//! `bounds_path`).
//!
//! **Gradient.** `H u + f` is formed as `(H_B u_B + H_F u_F) + f`, sums of
//! columns of the symmetric `H` (four at a time, which vectorises), the
//! fixed columns first. Their part `H_B u_B` also gives the reduced
//! right-hand side `-(f_F + H_FB u_B)` without a gather, and it is kept
//! with the fixed values `u_B` it belongs to: in the steady state of an
//! input-saturated MPC every variable is at the same bound step after step,
//! and the product is then reused (compared bit for bit, so the gradient is
//! the one a fresh solve forms). O(n |B|) + O(n |F|), or O(n) on reuse.
//!
//! **Small `n`** (`n <=` [`SMALL_N`], e.g. an MPC axis of horizon 10):
//! there the fixed set moves every step, the product above is never
//! reused, and forming it over gathered columns of length `n` costs
//! several instructions per product. So `u_F` is set to zero, each free
//! row's right-hand side is one dot product `-(f_r + H_r u) = -(f_r +
//! H_rB u_B)` (`|F| n` products), and after the reduced solve `H u + f`
//! is one dense product (`n^2`) by blocks of rows whose sums stay in
//! registers. The gradient is the same up to the order of the sums (the
//! check forms its residuals from whichever gradient was formed).
//!
//! **Check.** The same KKT residuals as the final check of the dual path
//! (module `verify`, relative to the same scales, in the problem's units),
//! specialised to the bounds path's point: the only nonzero multipliers are
//! those of the working bounds, at most one per variable, and every slack
//! is zero (soft rows are never working here, and every row holds). So
//!
//! * stationarity at variable `c`: `|g_c + G_ic y_i| / (1 + |f_c| +
//!   |H_c|_1 umax + |G_ic y_i|)` with `i` its working bound (none: `|g_c| /
//!   (1 + |f_c| + |H_c|_1 umax)`), `g = H u + f` formed as above;
//! * every row `i`: `max(lo_i - G_i u, G_i u - hi_i, 0) / (1 + |G_i|_1 umax +
//!   |b_i|)`;
//! * complementarity of a working bound: `|G_i u - b_i| / (1 + |G_i|_1 umax
//!   + |b_i|) * |y_i| / (1 + |y_i|)`.
//!
//! O(n + m), with no product `G' y` and no scan of the rows for
//! multipliers.
//!
//! **Fixed variables.** At a fixed variable `c` (working row `i`,
//! `a = G_ic`, bound `b`) the bounds path forms `u_c = fl(b fl(1/a))`, the
//! multiplier `y_i = fl(-g_c fl(1/a))` from the formed gradient, and the
//! row value `G_i u = fl(a u_c)` when every row is a simple bound (then
//! `b` itself when `a = +-1`: the row holds exactly), else
//! `fl(fl(fl(a u_c) fl(1/nu_i)) nu_i)` from the normalised row values (or
//! the same with `fl(a / nu_i)` from `Gh`). Each rounding is a factor `1 + d`,
//! `|d| <= u` (the unit roundoff; Higham, *Accuracy and Stability of
//! Numerical Algorithms*, 2nd ed., Section 2.2), so `a y_i = -g_c (1 + t)`
//! with `|t| <= 2u + u^2`: the formed `|g_c + fl(a y_i)|` is at most
//! `(3u + O(u^2)) |g_c|` while the scale holds `|a y_i| >= (1 - 3u) |g_c|`,
//! a relative stationarity residual below `4u`; and `G_i u = b (1 + t')`
//! with `|t'| <= 7u + O(u^2)`, a complementarity residual below `8u`.
//! [`FIXED_BOUND`] `= 16u` stands for both whenever it is within the
//! tolerance (always at the default `1e-9`; else they are formed). When a
//! multiplier is not that finite `fl(-g_c fl(1/a))` (set to zero for a
//! wrong sign at rounding level, or an overflow) they are formed as well.
//! (The rounding of
//! the gradient itself is the same for the formed residual: the bound
//! covers what the formed check would compute.)

use super::factor::dot;
use super::{DualActiveSet, Side};

/// The a-priori bound on the stationarity and complementarity residuals
/// at a fixed variable whose multiplier came from its gradient (module
/// docs): `16 u`, twice the worst case, with `u` the unit roundoff.
pub(super) const FIXED_BOUND: f64 = 16.0 * (f64::EPSILON / 2.0);

/// `y += sum_j a[j] x[j]` over the given columns, four at a time.
fn add_columns(h: &[f64], n: usize, cols: &[usize], u: &[f64], y: &mut [f64]) {
    let y = &mut y[..n];
    let quads = cols.chunks_exact(4);
    let rest = quads.remainder();
    for q in quads {
        let (a0, a1, a2, a3) = (u[q[0]], u[q[1]], u[q[2]], u[q[3]]);
        let x0 = &h[q[0] * n..q[0] * n + n];
        let x1 = &h[q[1] * n..q[1] * n + n];
        let x2 = &h[q[2] * n..q[2] * n + n];
        let x3 = &h[q[3] * n..q[3] * n + n];
        for ((((yi, b0), b1), b2), b3) in y.iter_mut().zip(x0).zip(x1).zip(x2).zip(x3) {
            *yi += (a0 * b0 + a1 * b1) + (a2 * b2 + a3 * b3);
        }
    }
    for &c in rest {
        let a = u[c];
        for (yi, b) in y.iter_mut().zip(&h[c * n..c * n + n]) {
            *yi += a * b;
        }
    }
}

/// Up to this many variables the bounds path forms its gradient with the
/// small-`n` kernel ([`Gradient::form_small`]); above it with the fixed
/// part kept ([`Gradient::form_fixed_part`], [`Gradient::form`]).
pub(super) const SMALL_N: usize = 16;

/// `out = H u + f` for the symmetric row-major `h` (n x n, `n = u.len()`),
/// by blocks of rows: `out[r..r + B] = f[r..r + B] + sum_c u_c H[c, r..r + B]`
/// (column `c` of `H` is its row `c`, contiguous): one block of all rows
/// up to `n = 16`, else `B = 8` while possible and then 4, 2, 1 (the
/// block's sums stay in registers). Every entry adds its `n` products in
/// column order.
fn sym_mul_add(h: &[f64], u: &[f64], f: &[f64], out: &mut [f64]) {
    let n = u.len();
    let (h, f, out) = (&h[..n * n], &f[..n], &mut out[..n]);
    // Up to 16 rows in one block (at most eight SSE2 registers of sums):
    // one pass over the columns.
    macro_rules! one_block {
        ($($b:literal)*) => {
            match n {
                $($b => return block::<$b>(h, u, f, out, 0),)*
                _ => {}
            }
        };
    }
    one_block!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
    let mut r = 0;
    while r + 8 <= n {
        block::<8>(h, u, f, out, r);
        r += 8;
    }
    if r + 4 <= n {
        block::<4>(h, u, f, out, r);
        r += 4;
    }
    if r + 2 <= n {
        block::<2>(h, u, f, out, r);
        r += 2;
    }
    if r < n {
        block::<1>(h, u, f, out, r);
    }
}

/// Rows `r..r + B` of [`sym_mul_add`].
#[inline(always)]
fn block<const B: usize>(h: &[f64], u: &[f64], f: &[f64], out: &mut [f64], r: usize) {
    let n = u.len();
    let mut acc = [0.0; B];
    for (col, &x) in h.chunks_exact(n).zip(u) {
        let col: &[f64; B] = col[r..r + B].try_into().expect("block within the column");
        for (s, &c) in acc.iter_mut().zip(col) {
            *s += x * c;
        }
    }
    for ((o, &s), &f) in out[r..r + B].iter_mut().zip(&acc).zip(&f[r..r + B]) {
        *o = s + f;
    }
}

/// The cached product `H_B u_B` and the gradient's buffer.
#[derive(Clone, Debug)]
pub(super) struct Gradient {
    /// `H_B u_B` and what it was formed for: the fixed variables (first
    /// `n_key` entries) and their values; `valid`: all of it belongs to the
    /// current `H`.
    fixed_part: Vec<f64>,
    key_set: Vec<usize>,
    key_u: Vec<f64>,
    n_key: usize,
    valid: bool,
    /// `H u + f`.
    pub(super) grad: Vec<f64>,
}

impl Gradient {
    pub(super) fn new(n: usize) -> Self {
        Gradient {
            fixed_part: vec![0.0; n],
            key_set: vec![0; n],
            key_u: vec![0.0; n],
            n_key: 0,
            valid: false,
            grad: vec![0.0; n],
        }
    }

    /// Forgets the product (after `H` changed).
    pub(super) fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Makes `H_B u_B` ready ([`Self::fixed_part`]) for the fixed variables
    /// `fixed` (increasing) of `u`, reusing the last one if every `u_c` of
    /// `fixed` and the set are the same bit for bit.
    pub(super) fn form_fixed_part(&mut self, h: &[f64], fixed: &[usize], u: &[f64]) {
        let (n, q) = (self.fixed_part.len(), fixed.len());
        if self.valid && self.n_key == q {
            let same = fixed
                .iter()
                .zip(&self.key_set[..q])
                .zip(&self.key_u[..q])
                .all(|((&c, &k), &x)| c == k && u[c].to_bits() == x.to_bits());
            if same {
                return;
            }
        }
        for ((&c, k), x) in fixed.iter().zip(&mut self.key_set).zip(&mut self.key_u) {
            (*k, *x) = (c, u[c]);
        }
        self.n_key = q;
        self.fixed_part.fill(0.0);
        add_columns(h, n, fixed, u, &mut self.fixed_part);
        self.valid = true;
    }

    /// `H_B u_B` of the last [`Self::form_fixed_part`].
    pub(super) fn fixed_part(&self) -> &[f64] {
        &self.fixed_part
    }

    /// The small-`n` path (`n <= SMALL_N`): the reduced right-hand side
    /// `rhs_t = -(f_r + H_r u)` for `r = free[t]` from `u` whose free
    /// entries are zero (one dot product with row `r` of `H` each, which
    /// is `-(f_r + H_rB u_B)`), then `solve` puts the free values into
    /// `u`, then `grad = H u + f` by one dense product ([`sym_mul_add`]).
    /// No product is kept. False if `solve` is (`H_FF` did not factor).
    pub(super) fn form_small(
        &mut self,
        h: &[f64],
        free: &[usize],
        u: &mut [f64],
        f: &[f64],
        rhs: &mut [f64],
        solve: impl FnOnce(&mut [f64]) -> bool,
    ) -> bool {
        let n = u.len();
        if !free.is_empty() {
            for &r in free {
                u[r] = 0.0;
            }
            for (x, &r) in rhs.iter_mut().zip(free) {
                *x = -(f[r] + dot(&h[r * n..(r + 1) * n], u));
            }
            if !solve(rhs) {
                return false;
            }
            for (&r, &x) in free.iter().zip(&*rhs) {
                u[r] = x;
            }
        }
        sym_mul_add(h, u, f, &mut self.grad);
        true
    }

    /// `grad = (H_B u_B + H_F u_F) + f` after [`Self::form_fixed_part`].
    pub(super) fn form(&mut self, h: &[f64], free: &[usize], u: &[f64], f: &[f64]) {
        let n = self.grad.len();
        if free.is_empty() {
            // The same sums, in one pass.
            for ((g, &a), &x) in self.grad.iter_mut().zip(&self.fixed_part).zip(f) {
                *g = a + x;
            }
            return;
        }
        self.grad.copy_from_slice(&self.fixed_part);
        add_columns(h, n, free, u, &mut self.grad);
        for (g, x) in self.grad.iter_mut().zip(f) {
            *g += x;
        }
    }
}

impl DualActiveSet {
    /// `G_i u` in the problem's units at the bounds path's point: one
    /// product `G_ic u_c` when every row is a simple bound (module docs),
    /// else from the normalised row value, `w_i nu_i`.
    #[inline]
    pub(super) fn row_value(&self, i: usize) -> f64 {
        let bp = &self.bounds;
        if bp.all_simple() {
            bp.coef[i] * self.u[bp.col[i]]
        } else {
            self.w[i] * self.norm[i]
        }
    }

    /// The largest relative KKT residual of the bounds path's point `u`,
    /// `y` (zero slacks), whose gradient is in `bounds.gradient`; the rows
    /// are read as [`Self::row_value`] does (from `u` when every row is a
    /// simple bound, else from `w`; module docs). O(n + m).
    pub(super) fn bounds_residual(&self, f: &[f64], lo: &[f64], hi: &[f64]) -> f64 {
        let bp = &self.bounds;
        let c = &self.check;
        let (h_l1, g_l1) = (c.h_l1_all(), c.g_l1_all());
        let grad = &bp.gradient.grad;
        let umax = self.bounds.umax;
        // Compare-and-select maxima; a NaN anywhere makes the result
        // infinite.
        let (mut worst, mut nan) = (0.0f64, false);
        let mut offer = |x: f64| {
            nan |= x.is_nan();
            worst = if x > worst { x } else { worst };
        };
        let n = self.n;
        let (f, h_l1, grad) = (&f[..n], &h_l1[..n], &grad[..n]);
        for &v in &bp.free[..bp.n_free] {
            let scale = 1.0 + f[v].abs() + h_l1[v] * umax;
            offer(grad[v].abs() / scale);
        }
        let fixed = &bp.fixed[..bp.n_fixed];
        if FIXED_BOUND <= self.settings.check_tolerance && !bp.form_fixed {
            // Bounded a priori (module docs).
            if !fixed.is_empty() {
                offer(FIXED_BOUND);
            }
        } else {
            for &v in fixed {
                let i = bp.var_row[v];
                let y = self.y[i];
                let gy = bp.coef[i] * y;
                let scale = 1.0 + f[v].abs() + h_l1[v] * umax + gy.abs();
                offer((grad[v] + gy).abs() / scale);
                // Complementarity at the side it is fixed at.
                let side = match bp.var_side[v] {
                    Side::Upper => hi[i],
                    Side::Lower => lo[i],
                };
                let gu = self.row_value(i);
                let scale = 1.0 + g_l1[i] * umax + side.abs();
                offer((gu - side).abs() / scale * (y.abs() / (1.0 + y.abs())));
            }
        }
        let m = self.m;
        let mut row = |gu: f64, l: f64, h: f64, gl: f64| {
            let (below, above) = (l - gu, gu - h);
            if below > 0.0 || above > 0.0 {
                let scale = 1.0 + gl * umax;
                offer((below.max(0.0) / (scale + l.abs())).max(above.max(0.0) / (scale + h.abs())));
            }
        };
        if bp.all_simple() {
            let (u, col, coef) = (&self.u[..n], &bp.col[..m], &bp.coef[..m]);
            for i in 0..m {
                row(coef[i] * u[col[i]], lo[i], hi[i], g_l1[i]);
            }
        } else {
            let rows = self.w[..m]
                .iter()
                .zip(&self.norm[..m])
                .zip(&lo[..m])
                .zip(&hi[..m])
                .zip(&g_l1[..m]);
            for ((((&w, &nu), &l), &h), &gl) in rows {
                row(w * nu, l, h, gl);
            }
        }
        if nan {
            f64::INFINITY
        } else {
            worst
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric row-major matrix with all entries nonzero (positive
    /// definite by its diagonal).
    fn sym(n: usize) -> Vec<f64> {
        let mut h = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                let x = ((r + c) as f64 * 0.7).sin() + ((r * c) as f64 * 0.3).cos();
                h[r * n + c] = x + if r == c { 2.0 * n as f64 } else { 0.0 };
            }
        }
        h
    }

    /// `H u + f` row by row, in column order.
    fn naive(h: &[f64], u: &[f64], f: &[f64]) -> Vec<f64> {
        let n = u.len();
        (0..n)
            .map(|r| f[r] + (0..n).map(|c| h[r * n + c] * u[c]).sum::<f64>())
            .collect()
    }

    #[test]
    fn the_small_kernel_forms_the_gradient_and_the_right_hand_side() {
        // Every n up to the threshold (each block size and remainder),
        // free sets at the head, the tail, in the middle, none and all.
        for n in 1..=SMALL_N {
            let h = sym(n);
            let f: Vec<f64> = (0..n).map(|c| (c as f64 * 1.3).cos()).collect();
            let target: Vec<f64> = (0..n).map(|c| 0.5 - (c as f64 * 0.9).sin()).collect();
            let sets: Vec<Vec<usize>> = vec![
                vec![],
                (0..n).collect(),
                (0..n / 2).collect(),
                (n / 2..n).collect(),
                (0..n).filter(|c| c % 3 == 1).collect(),
            ];
            for free in &sets {
                let mut u = target.clone();
                // Stale values at the free variables must not matter.
                for &r in free {
                    u[r] = 1e3;
                }
                let mut g = Gradient::new(n);
                let mut rhs = vec![0.0; free.len()];
                let mut seen = Vec::new();
                let ok = g.form_small(&h, free, &mut u, &f, &mut rhs, |x| {
                    seen = x.to_vec();
                    for (x, &r) in x.iter_mut().zip(free) {
                        *x = target[r];
                    }
                    true
                });
                assert!(ok);
                assert_eq!(u, target, "n {n}, free {free:?}");
                // The right-hand side seen by the solve: -(f_F + H_FB u_B).
                for (&x, &r) in seen.iter().zip(free) {
                    let want: f64 = -(f[r]
                        + (0..n)
                            .filter(|c| !free.contains(c))
                            .map(|c| h[r * n + c] * target[c])
                            .sum::<f64>());
                    assert!(
                        (x - want).abs() <= 1e-12 * (1.0 + want.abs()),
                        "n {n}, row {r}"
                    );
                }
                let want = naive(&h, &target, &f);
                for (a, b) in g.grad.iter().zip(&want) {
                    assert!(
                        (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                        "n {n}: {a} vs {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_small_kernel_reports_a_failed_solve() {
        let n = 5;
        let (h, f) = (sym(n), vec![1.0; n]);
        let mut u = vec![0.5; n];
        let mut rhs = vec![0.0; 2];
        let mut g = Gradient::new(n);
        assert!(!g.form_small(&h, &[1, 2], &mut u, &f, &mut rhs, |_| false));
    }
}
