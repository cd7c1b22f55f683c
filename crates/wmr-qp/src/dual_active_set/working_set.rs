//! The iteration of [`DualActiveSet`]: warm start, dual steps with the
//! breakpoint ratio test, adding rows (with the null-space step for
//! dependent rows), primal check and refinement.

use super::factor::{axpy, max_abs};
use super::{DualActiveSet, Kind, RowState, Side};
use crate::problem::QpStatus;

/// The working-set factor is rebuilt from scratch after this many warm
/// starts that updated it, to keep rounding errors from accumulating.
const REBUILD_EVERY: u32 = 32;

/// Relative residual of the working rows above which the final multipliers
/// get one step of iterative refinement.
const REFINE_ABOVE: f64 = 1e-13;

/// Before a row enters, the working rows are refined if their largest
/// residual is at least this fraction of the entering row's violation: the
/// violation may then be their rounding error seen through a row that
/// depends on them (a copy of a working row, say), and adding that row
/// would make the dual look unbounded.
const REFINE_BEFORE_ADD: f64 = 1e-3;

/// Relative size below which a component of a null-space direction is
/// treated as zero.
const NULL_DIRECTION_TOLERANCE: f64 = 1e-11;

/// `gamma_k = k u / (1 - k u)` with the unit roundoff `u` (Higham, Section
/// 3.1): the relative error bound of a sum of `k` rounded terms.
fn gamma(k: usize) -> f64 {
    let ku = k as f64 * f64::EPSILON / 2.0;
    ku / (1.0 - ku)
}

/// Why a working-set change failed.
enum AddError {
    Infeasible,
    Numerical,
}

impl DualActiveSet {
    /// The predicted working set of this solve in `state_prev`: the
    /// previous one (shifted if asked), restricted to rows that are still
    /// valid with the current data; all inactive without warm start.
    /// Returns whether it is empty (a cold start); then `state_prev` is
    /// not written (it may hold an older prediction: readers treat a cold
    /// start as all inactive). Built from the k previous working and fixed
    /// rows (O(k log k) plus a clear of `state_prev`), or row by row when
    /// `4 k >= m` (both give the same prediction, in `targets` in row
    /// order); O(1) when k = 0.
    pub(super) fn predict(&mut self) -> bool {
        // Between solves the rows that are not inactive are exactly the
        // working and the fixed ones, with nonzero multipliers only there.
        debug_assert!(self.state_consistent());
        self.predicted_general = false;
        if !self.settings.warm_start || (self.ws.is_empty() && self.fixed.is_empty()) {
            return true;
        }
        let m = self.m;
        let stride = self.settings.shift_stride;
        let block = match self.settings.shift_block {
            0 => m,
            b => b,
        };
        let k = self.ws.len() + self.fixed.len();
        if 4 * k >= m {
            // Many rows were working: row by row, in row order.
            self.predict_by_rows(stride, block);
        } else {
            self.predict_by_list(stride, block);
        }
        let mut general = false;
        for &i in &self.targets {
            let simple = matches!(self.state_prev[i], RowState::Working { quad: false, .. })
                && self.bounds.is_simple(i);
            general |= !simple;
        }
        self.predicted_general = general;
        self.targets.is_empty()
    }

    /// [`Self::predict`]'s `state_prev` and `targets`, row by row. O(m).
    pub(super) fn predict_by_rows(&mut self, stride: usize, block: usize) {
        let m = self.m;
        self.targets.clear();
        let mut start = 0;
        while start < m {
            let end = (start + block).min(m);
            for i in start..end {
                let src = if stride > 0 && i + stride < end {
                    i + stride
                } else {
                    i
                };
                let target = match self.state[src] {
                    RowState::Inactive => RowState::Inactive,
                    state => self.validated(i, state),
                };
                self.state_prev[i] = target;
                if target != RowState::Inactive {
                    self.targets.push(i);
                }
            }
            start = end;
        }
    }

    /// [`Self::predict`]'s `state_prev` and `targets` from the working and
    /// fixed rows. O(k log k) plus O(m) to clear `state_prev`.
    pub(super) fn predict_by_list(&mut self, stride: usize, block: usize) {
        let m = self.m;
        let k = self.ws.len() + self.fixed.len();
        self.targets.clear();
        self.state_prev.fill(RowState::Inactive);
        // Row i takes the state of row i + stride of its block, the
        // last `stride` rows of a block their own: so row j's state
        // goes to row j - stride if that is in j's block, and stays at
        // j if j is among the last `stride` rows of its block.
        for q in 0..k {
            let j = if q < self.ws.len() {
                self.ws[q]
            } else {
                self.fixed[q - self.ws.len()]
            };
            let start = j - j % block;
            let end = (start + block).min(m);
            let state = self.state[j];
            for (i, takes) in [
                (j.wrapping_sub(stride), stride > 0 && j >= start + stride),
                (j, stride == 0 || j + stride >= end),
            ] {
                if takes {
                    let target = self.validated(i, state);
                    self.state_prev[i] = target;
                    if target != RowState::Inactive {
                        self.targets.push(i);
                    }
                }
            }
        }
        // In row order, as `warm_start` appends them.
        self.targets.sort_unstable();
    }

    /// Whether the rows that are not inactive are exactly the working and
    /// fixed ones and the multipliers are zero elsewhere (the invariant
    /// between solves that [`Self::predict`] and
    /// [`Self::drop_working_set`] rest on).
    pub(super) fn state_consistent(&self) -> bool {
        let listed = self.ws.len() + self.fixed.len();
        let mut ok = self
            .state
            .iter()
            .filter(|s| **s != RowState::Inactive)
            .count()
            == listed;
        for &j in self.ws.iter().chain(&self.fixed) {
            ok &= self.state[j] != RowState::Inactive;
        }
        for i in 0..self.m {
            ok &= self.state[i] != RowState::Inactive || self.yh[i] == 0.0;
        }
        ok
    }

    /// Builds the starting working set from the prediction of
    /// [`Self::predict`] (restricted to linearly independent rows), or on a
    /// cold start the seed of [`super::DualActiveSetSettings::seed_simple_bounds`].
    /// The factor of the previous working set is reused (rows that leave
    /// are removed, rows that enter are appended) unless `G` changed or it
    /// has been updated for [`REBUILD_EVERY`] solves.
    pub(super) fn warm_start(&mut self, cold: bool) {
        let warm = self.settings.warm_start;
        if cold {
            // `predict` left `state_prev` and `targets` unwritten.
            self.state_prev.fill(RowState::Inactive);
            self.targets.clear();
            if self.settings.seed_simple_bounds {
                self.seed_simple_bounds();
            }
        }
        // `state` still describes the factor; `state_prev` is the target.
        self.factor_age += 1;
        if warm && !cold && self.factor_valid && self.factor_age < REBUILD_EVERY {
            for q in (0..self.ws.len()).rev() {
                let j = self.ws[q];
                let same_piece = matches!(
                    (self.state[j], self.state_prev[j]),
                    (RowState::Working { quad: a, .. }, RowState::Working { quad: b, .. }) if a == b
                );
                if !same_piece {
                    self.remove_at(q);
                    self.state[j] = RowState::Inactive;
                    self.yh[j] = 0.0;
                }
            }
        } else {
            for q in 0..self.ws.len() {
                let j = self.ws[q];
                self.state[j] = RowState::Inactive;
                self.yh[j] = 0.0;
            }
            self.ws.clear();
            self.factor.clear();
            self.n_hard = 0;
            self.factor_valid = true;
            self.factor_age = 0;
        }
        for &j in &self.ws {
            self.mark[j] = true;
        }
        // Only the previous working and fixed rows are not inactive
        // (`state_consistent`): the rest of the rows need nothing.
        for q in 0..self.fixed.len() {
            let j = self.fixed[q];
            self.state[j] = RowState::Inactive;
            self.yh[j] = 0.0;
        }
        self.fixed.clear();
        for t in 0..self.targets.len() {
            let i = self.targets[t];
            let target = self.state_prev[i];
            self.state[i] = target;
            self.yh[i] = 0.0;
            match target {
                RowState::Inactive => {}
                RowState::Working { side, quad } => {
                    if quad {
                        self.yh[i] = self.kink(i, side);
                    }
                    if !self.mark[i] && !self.try_append(i) {
                        self.state[i] = RowState::Inactive;
                        self.yh[i] = 0.0;
                    }
                }
                RowState::Fixed { side } => {
                    self.yh[i] = self.kink(i, side);
                    self.fixed.push(i);
                }
            }
        }
        for &j in &self.ws {
            self.mark[j] = false;
        }
    }

    /// Marks the simple-bound rows (one nonzero in `G`) that the
    /// unconstrained minimiser violates as working rows of the target.
    fn seed_simple_bounds(&mut self) {
        let ptol = self.settings.primal_tolerance;
        for i in 0..self.m {
            let (a, b) = self.span[i];
            if self.norm[i] == 0.0 || b != a + 1 {
                continue;
            }
            let (w, l, h) = (self.w0[i], self.lo_s[i], self.hi_s[i]);
            let side = if w - h > ptol * (1.0 + h.abs()) {
                Side::Upper
            } else if l - w > ptol * (1.0 + l.abs()) {
                Side::Lower
            } else {
                continue;
            };
            self.state_prev[i] = RowState::Working { side, quad: false };
            self.targets.push(i);
        }
    }

    /// `state` if row `i` can start in it with the current data, else inactive.
    #[inline]
    fn validated(&self, i: usize, state: RowState) -> RowState {
        if self.norm[i] == 0.0 {
            return RowState::Inactive;
        }
        let ok = match state {
            RowState::Inactive => true,
            RowState::Working { side, quad } => {
                self.side_is_finite(i, side) && (!quad || self.kind[i] == Kind::SoftQuad)
            }
            RowState::Fixed { side } => self.kind[i] != Kind::Hard && self.side_is_finite(i, side),
        };
        if ok {
            state
        } else {
            RowState::Inactive
        }
    }

    /// Runs the dual active-set iteration from the current (dual-feasible)
    /// multipliers. Returns the status and the number of changes; `u` and
    /// `w` belong to the final multipliers.
    pub(super) fn run(&mut self) -> (QpStatus, u32) {
        let max = self.settings.max_iterations;
        let mut iterations = 0u32;
        let mut refined = false;
        // Whether `u`, `w` are already those of the current multipliers
        // (after a refinement step, which updates them in place).
        let mut fresh = false;
        self.clear_skips();
        loop {
            if !fresh {
                if !self.ws.is_empty() {
                    self.solve_eqp();
                    if let Some((q, bp)) = self.ratio_test_eqp() {
                        self.transition(q, bp);
                        self.clear_skips();
                        iterations += 1;
                        if iterations >= max {
                            self.primal();
                            return (QpStatus::MaxIterations, iterations);
                        }
                        continue;
                    }
                }
                self.primal();
            }
            fresh = false;
            match self.most_violated() {
                None => {
                    if !refined && self.refine(0.0) {
                        refined = true;
                        fresh = true;
                        continue;
                    }
                    return (QpStatus::Solved, iterations);
                }
                Some(_) if iterations >= max => {
                    return (QpStatus::MaxIterations, iterations);
                }
                Some((j, dir, score)) => {
                    if !refined && self.refine(REFINE_BEFORE_ADD * score) {
                        refined = true;
                        fresh = true;
                        continue;
                    }
                    if self.state[j] == RowState::Inactive && self.satisfied_by_twin(j) {
                        // Its violation is the rounding of the working rows.
                        self.skip[j] = true;
                        self.skipped.push(j);
                        fresh = true;
                        continue;
                    }
                    match self.add(j, dir, &mut iterations) {
                        Ok(()) => self.clear_skips(),
                        Err(e) => {
                            self.primal();
                            let status = match e {
                                AddError::Infeasible => QpStatus::Infeasible,
                                AddError::Numerical => QpStatus::NumericalError,
                            };
                            return (status, iterations);
                        }
                    }
                    refined = false;
                }
            }
        }
    }

    /// Forgets the rows skipped since the working set last changed.
    fn clear_skips(&mut self) {
        for &i in &self.skipped {
            self.skip[i] = false;
        }
        self.skipped.clear();
    }

    /// A working row on its hard piece that row `j` is a copy of (scaled,
    /// possibly negated: `|P_qj| >= 1 - singular_tolerance / 2`, so `j`'s
    /// pivot against it alone is below the singular tolerance), with the
    /// sign of `P_qj`.
    fn twin_of(&self, j: usize) -> Option<(usize, f64)> {
        let tol = 0.5 * self.settings.singular_tolerance;
        let row = &self.gram[j * self.m..(j + 1) * self.m];
        self.ws
            .iter()
            .find(|&&q| {
                matches!(self.state[q], RowState::Working { quad: false, .. })
                    && row[q].abs() >= 1.0 - tol
            })
            .map(|&q| (q, row[q].signum()))
    }

    /// Whether row `j` is a copy of a working hard-piece row whose target
    /// lies within `j`'s bounds (up to the primal tolerance): then `j` holds
    /// in exact arithmetic wherever that row does, and a violation is the
    /// rounding of the working rows. Adding it would make `K` singular and
    /// its null-space step look unbounded (a false `Infeasible`).
    fn satisfied_by_twin(&self, j: usize) -> bool {
        let Some((q, sign)) = self.twin_of(j) else {
            return false;
        };
        let v = sign * self.target(q).0;
        let ptol = self.settings.primal_tolerance;
        let (l, h) = (self.lo_s[j], self.hi_s[j]);
        v - h <= ptol * (1.0 + h.abs()) && l - v <= ptol * (1.0 + l.abs())
    }

    /// `+-rho1h` of row `i` on `side`.
    fn kink(&self, i: usize, side: Side) -> f64 {
        match side {
            Side::Upper => self.r1[i],
            Side::Lower => -self.r1[i],
        }
    }

    fn side_is_finite(&self, i: usize, side: Side) -> bool {
        match side {
            Side::Upper => self.hi_s[i].is_finite(),
            Side::Lower => self.lo_s[i].is_finite(),
        }
    }

    /// `(b_j, c_j)` of the equation `mh_j v - c_j yh_j = b_j` of working row `j`.
    fn target(&self, j: usize) -> (f64, f64) {
        match self.state[j] {
            RowState::Working { side, quad: false } => match side {
                Side::Upper => (self.hi_s[j], 0.0),
                Side::Lower => (self.lo_s[j], 0.0),
            },
            RowState::Working { side, quad: true } => {
                let c = self.cq[j];
                match side {
                    Side::Upper => (self.hi_s[j] - self.r1[j] * c, c),
                    Side::Lower => (self.lo_s[j] + self.r1[j] * c, c),
                }
            }
            _ => (0.0, 0.0),
        }
    }

    /// The interval of the piece working row `j` is on.
    fn interval(&self, j: usize) -> (f64, f64) {
        let r1 = self.r1[j];
        match self.state[j] {
            RowState::Working { quad: false, .. } if self.lo_s[j] == self.hi_s[j] => (-r1, r1),
            RowState::Working {
                side: Side::Upper,
                quad: false,
            } => (0.0, r1),
            RowState::Working {
                side: Side::Lower,
                quad: false,
            } => (-r1, 0.0),
            RowState::Working {
                side: Side::Upper,
                quad: true,
            } => (r1, f64::INFINITY),
            RowState::Working {
                side: Side::Lower,
                quad: true,
            } => (f64::NEG_INFINITY, -r1),
            _ => (0.0, 0.0),
        }
    }

    /// Appends working row `j` to the factor if it is independent of the
    /// working rows (always, on the slack piece). Returns whether it did.
    fn try_append(&mut self, j: usize) -> bool {
        self.append_checked(j, false)
    }

    /// [`Self::try_append`]; with `force` a hard row is accepted with any
    /// positive pivot (used once a slack piece has made the system regular).
    fn append_checked(&mut self, j: usize, force: bool) -> bool {
        let k = self.factor.len();
        let m = self.m;
        for (c, &i) in self.col.iter_mut().zip(&self.ws) {
            *c = self.gram[i * m + j];
        }
        let (_, c) = self.target(j);
        let diag = self.gram[j * m + j] + c;
        let piv = self.factor.pivot(&self.col[..k], diag, &mut self.zbuf);
        let hard = c == 0.0;
        // `zbuf` must hold L^{-1} col even when the row is refused: the
        // null-space step of `add` uses it.
        let accept = k < self.factor.capacity()
            && if hard {
                let tol = if force {
                    0.0
                } else {
                    self.settings.singular_tolerance * diag
                };
                // A copy of a working hard row is dependent whatever its
                // pivot says (rounding in an ill-conditioned K can make it
                // look independent).
                self.n_hard < self.n && piv > tol && (force || self.twin_of(j).is_none())
            } else {
                piv > 0.0
            };
        if accept {
            self.factor.append(&self.zbuf, piv);
            self.ws.push(j);
            if hard {
                self.n_hard += 1;
            }
        }
        accept
    }

    /// Removes the working row at position `q` from the factor.
    fn remove_at(&mut self, q: usize) {
        if let RowState::Working { quad: false, .. } = self.state[self.ws[q]] {
            self.n_hard -= 1;
        }
        self.factor.remove(q);
        self.ws.remove(q);
    }

    /// Solves the working-set equations for `ystar`.
    fn solve_eqp(&mut self) {
        let m = self.m;
        let k = self.ws.len();
        for q in 0..k {
            let j = self.ws[q];
            let (b, _) = self.target(j);
            let row = &self.gram[j * m..(j + 1) * m];
            let coupled: f64 = self.fixed.iter().map(|&o| row[o] * self.yh[o]).sum();
            self.ystar[q] = self.w0[j] - b - coupled;
        }
        self.factor.solve(&mut self.ystar[..k]);
    }

    /// Moves the multipliers towards `ystar`. On a breakpoint, stops there
    /// and returns the position of the blocking row and the breakpoint.
    fn ratio_test_eqp(&mut self) -> Option<(usize, f64)> {
        let k = self.ws.len();
        let ymax = (0..k).fold(0.0f64, |a, q| {
            a.max(self.ystar[q].abs()).max(self.yh[self.ws[q]].abs())
        });
        let tol = self.settings.dual_tolerance * (1.0 + ymax);
        let mut alpha = 1.0;
        let mut block = None;
        for q in 0..k {
            let j = self.ws[q];
            let (a, b) = self.interval(j);
            // Kept for the update below.
            (self.col[q], self.zbuf[q]) = (a, b);
            let (y, t) = (self.yh[j], self.ystar[q]);
            let (bp, cut) = if t < a - tol {
                (a, ((a - y) / (t - y)).max(0.0))
            } else if t > b + tol {
                (b, ((b - y) / (t - y)).max(0.0))
            } else {
                continue;
            };
            if cut < alpha {
                alpha = cut;
                block = Some((q, bp));
            }
        }
        for q in 0..k {
            let j = self.ws[q];
            let (a, b) = (self.col[q], self.zbuf[q]);
            let y = self.yh[j] + alpha * (self.ystar[q] - self.yh[j]);
            self.yh[j] = y.clamp(a, b);
        }
        if let Some((q, bp)) = block {
            self.yh[self.ws[q]] = bp;
        }
        block
    }

    /// Working row at position `q` has reached breakpoint `bp` of its piece.
    fn transition(&mut self, q: usize, bp: f64) {
        let j = self.ws[q];
        let RowState::Working { quad, .. } = self.state[j] else {
            return;
        };
        self.remove_at(q);
        self.yh[j] = bp;
        let side = if bp > 0.0 { Side::Upper } else { Side::Lower };
        if quad {
            // Back onto the hard piece, or parked at the kink if dependent.
            self.state[j] = RowState::Working { side, quad: false };
            if !self.try_append(j) {
                self.state[j] = RowState::Fixed { side };
                self.fixed.push(j);
            }
        } else if bp == 0.0 {
            self.state[j] = RowState::Inactive;
        } else {
            self.enter_kink(j, side);
        }
    }

    /// Row `j` (not in the factor) has reached `+-rho1h` from the hard piece.
    fn enter_kink(&mut self, j: usize, side: Side) {
        self.yh[j] = self.kink(j, side);
        if self.kind[j] == Kind::SoftQuad {
            self.state[j] = RowState::Working { side, quad: true };
            if self.try_append(j) {
                return;
            }
        }
        self.state[j] = RowState::Fixed { side };
        self.fixed.push(j);
    }

    /// Brings row `j` (inactive or fixed) into the working set, moving its
    /// multiplier in direction `dir` (+1: up).
    fn add(&mut self, j: usize, dir: f64, iterations: &mut u32) -> Result<(), AddError> {
        let up = if dir > 0.0 { Side::Upper } else { Side::Lower };
        match self.state[j] {
            RowState::Inactive => {
                self.state[j] = RowState::Working {
                    side: up,
                    quad: false,
                }
            }
            RowState::Fixed { side } => {
                let p = self.fixed.iter().position(|&o| o == j).unwrap_or(0);
                self.fixed.swap_remove(p);
                let away = side == up;
                self.state[j] = RowState::Working { side, quad: away };
                if away {
                    // Onto the slack piece (only rho2 > 0 rows ask for this).
                    *iterations += 1;
                    return if self.try_append(j) {
                        Ok(())
                    } else {
                        Err(AddError::Numerical)
                    };
                }
            }
            RowState::Working { .. } => return Ok(()),
        }
        // Each null-space step removes a row or moves one onto its slack
        // piece, so this bound is only reached through rounding trouble.
        let mut steps_left = 2 * self.factor.capacity() + 2;
        // Set once a blocking row moved onto its slack piece: its diagonal
        // `1 / rho2h` makes the enlarged system regular, however small the
        // pivot, and another null-space step would just move it back.
        let mut force = false;
        loop {
            *iterations += 1;
            if self.append_checked(j, force) {
                return Ok(());
            }
            if steps_left == 0 {
                return Err(AddError::Numerical);
            }
            steps_left -= 1;
            // Dependent: step along the null vector [-K^{-1} K_Wj; 1] * dir.
            let k = self.ws.len();
            self.factor.finish_solve(&mut self.zbuf[..k]);
            let (aj, bj) = self.interval(j);
            let yj = self.yh[j];
            let own_bp = if dir > 0.0 { bj } else { aj };
            let mut alpha = (own_bp - yj).abs();
            let mut block = None;
            // Components at rounding level are zero: they would only block
            // at absurd step lengths instead of reporting infeasibility.
            let xmax = self.zbuf[..k].iter().fold(1.0f64, |a, x| a.max(x.abs()));
            let dtol = NULL_DIRECTION_TOLERANCE * xmax;
            for q in 0..k {
                let d = -dir * self.zbuf[q];
                if d.abs() <= dtol {
                    continue;
                }
                let i = self.ws[q];
                let (a, b) = self.interval(i);
                let y = self.yh[i];
                let (bp, cut) = if d < 0.0 {
                    (a, (a - y) / d)
                } else if d > 0.0 {
                    (b, (b - y) / d)
                } else {
                    continue;
                };
                let cut = cut.max(0.0);
                if cut < alpha {
                    alpha = cut;
                    block = Some((q, bp));
                }
            }
            if !alpha.is_finite() {
                // The dual objective decreases without bound along the
                // direction: it is the ray that `finish` verifies.
                self.check.ray.fill(0.0);
                // Components on soft rows are rounding (their slack pieces
                // make K regular there) and are left out; the check of the
                // ray in `finish` tells whether that was right.
                for q in 0..k {
                    let d = -dir * self.zbuf[q];
                    let i = self.ws[q];
                    if d.abs() > dtol && self.hard[i] {
                        self.check.ray[i] = d * self.inv_norm[i];
                    }
                }
                self.check.ray[j] = dir * self.inv_norm[j];
                self.has_certificate = true;
                return Err(AddError::Infeasible);
            }
            for q in 0..k {
                let i = self.ws[q];
                let (a, b) = self.interval(i);
                self.yh[i] = (self.yh[i] - alpha * dir * self.zbuf[q]).clamp(a, b);
            }
            match block {
                Some((q, bp)) => {
                    let i = self.ws[q];
                    self.yh[i] = bp;
                    self.yh[j] = (yj + alpha * dir).clamp(aj, bj);
                    self.transition(q, bp);
                    force = matches!(self.state[i], RowState::Working { quad: true, .. });
                }
                None => {
                    // Row j itself reached a breakpoint of its hard piece.
                    if own_bp == 0.0 {
                        self.yh[j] = 0.0;
                        self.state[j] = RowState::Inactive;
                    } else {
                        let side = if own_bp > 0.0 {
                            Side::Upper
                        } else {
                            Side::Lower
                        };
                        self.enter_kink(j, side);
                    }
                    return Ok(());
                }
            }
        }
    }

    /// `u = u0 - sum_j H^{-1} gh_j' yh_j` and the normalised row values `w`.
    pub(super) fn primal(&mut self) {
        let n = self.n;
        self.u.copy_from_slice(&self.u0);
        if self.ws.is_empty() && self.fixed.is_empty() {
            // No multiplier: the unconstrained point and its row values.
            self.w.copy_from_slice(&self.w0);
            self.u_err = gamma(2) * self.u0_max;
            self.coef_err = 0.0;
            return;
        }
        let (mut terms, mut size) = (0usize, self.u0_max);
        for &j in self.ws.iter().chain(&self.fixed) {
            axpy(-self.yh[j], &self.zc[j * n..(j + 1) * n], &mut self.u);
            terms += 1;
            size += self.yh[j].abs() * self.check.zc_max(j);
        }
        // A sum of `u0` and `terms` rounded products (Higham, Section 3.1).
        self.u_err = gamma(terms + 2) * size;
        self.coef_err = 0.0;
        self.row_values();
    }

    /// The normalised row values `w = Gh u`.
    fn row_values(&mut self) {
        self.gh.mul(&self.u, &mut self.w);
    }

    /// The row to enter next, the direction of its multiplier and its
    /// violation: the largest normalised violation among inactive rows and
    /// fixed rows whose multiplier should move.
    fn most_violated(&self) -> Option<(usize, f64, f64)> {
        let ptol = self.settings.primal_tolerance;
        let thr = |b: f64| ptol * (1.0 + b.abs());
        // A branch-free scan first: if no row at all is outside its bounds
        // (the last call of most solves), only a fixed row can still ask
        // to move (inward, or outward onto its slack piece).
        let mut outside = false;
        for ((&w, &l), &h) in self.w.iter().zip(&self.lo_s).zip(&self.hi_s) {
            outside |= (w - h > thr(h)) | (l - w > thr(l));
        }
        if !outside && self.fixed.is_empty() {
            return None;
        }
        let mut best = None;
        let mut score = 0.0;
        let mut offer = |i: usize, v: f64, dir: f64| {
            if v > score {
                score = v;
                best = Some((i, dir));
            }
        };
        for i in 0..self.m {
            if self.norm[i] == 0.0 || self.skip[i] {
                continue;
            }
            let (w, l, h) = (self.w[i], self.lo_s[i], self.hi_s[i]);
            match self.state[i] {
                RowState::Inactive => {
                    if w - h > thr(h) {
                        offer(i, w - h, 1.0);
                    } else if l - w > thr(l) {
                        offer(i, l - w, -1.0);
                    }
                }
                RowState::Fixed { side } => {
                    let b = if side == Side::Upper { h } else { l };
                    let quad = self.kind[i] == Kind::SoftQuad;
                    let (inward, outward) = match side {
                        Side::Upper => (b - w, w - b),
                        Side::Lower => (w - b, b - w),
                    };
                    let sign = if side == Side::Upper { 1.0 } else { -1.0 };
                    if inward > thr(b) {
                        offer(i, inward, -sign);
                    } else if quad && outward > thr(b) {
                        offer(i, outward, sign);
                    }
                }
                RowState::Working { .. } => {}
            }
        }
        best.map(|(i, dir)| (i, dir, score))
    }

    /// One step of iterative refinement of the working multipliers against
    /// the directly computed row values, if their largest relative residual
    /// exceeds [`REFINE_ABOVE`] and their largest residual is at least
    /// `at_least`. Returns whether it changed them.
    fn refine(&mut self, at_least: f64) -> bool {
        let k = self.ws.len();
        if k == 0 {
            return false;
        }
        let (mut worst, mut largest) = (0.0f64, 0.0f64);
        for q in 0..k {
            let j = self.ws[q];
            let (b, c) = self.target(j);
            let e = self.w[j] - c * self.yh[j] - b;
            worst = worst.max(e.abs() / (1.0 + b.abs() + self.w[j].abs()));
            largest = largest.max(e.abs());
            self.ystar[q] = e;
        }
        if worst <= REFINE_ABOVE || largest < at_least {
            return false;
        }
        self.factor.solve(&mut self.ystar[..k]);
        // Update u in place: recomputing it from u0 would bring back the
        // rounding error of u0 - sum_j z_j yh_j when |u0| or |yh| is large.
        // For the same reason u moves by the correction itself, not by the
        // difference of the rounded multipliers (which is zero when the
        // correction is below the spacing of floats at |yh|).
        let n = self.n;
        let unit = f64::EPSILON / 2.0;
        let mut size = max_abs(&self.u);
        for q in 0..k {
            let j = self.ws[q];
            let (a, b) = self.interval(j);
            let (y0, dy) = (self.yh[j], self.ystar[q]);
            let y = (y0 + dy).clamp(a, b);
            let step = if y == y0 + dy { dy } else { y - y0 };
            axpy(-step, &self.zc[j * n..(j + 1) * n], &mut self.u);
            size += step.abs() * self.check.zc_max(j);
            // The multiplier kept (`y`, rounded) and the coefficient that
            // `u` moved by (`step`) differ by the rounding of `y0 + dy` or
            // of `y - y0`.
            self.coef_err += 2.0 * unit * (y.abs() + y0.abs()) * self.check.gh_max(j);
            self.yh[j] = y;
        }
        self.u_err += gamma(k + 2) * size;
        self.row_values();
        true
    }
}
