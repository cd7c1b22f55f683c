//! The bounds path's prediction straight from the working set, without
//! the per-row pass of `predict`.
//!
//! `predict` gives row `i` the validated state of row
//! `src(i) = i + stride` when that row lies in `i`'s block, else of `i`
//! itself ([`DualActiveSetSettings::shift_stride`](super::DualActiveSetSettings::shift_stride)).
//! When the working set holds only hard rows on their hard piece and no
//! row is fixed (as after every solve the bounds path accepted, and after
//! a reset), the predicted working rows are the images of the working
//! rows `j`: `i = j - stride` if that is in `j`'s block, and `i = j` if
//! `j + stride` is not (or `stride = 0`), each kept where `predict` would
//! keep it (a finite bound on its side; a row with a multiplier has
//! `nu > 0`). So the bounds path's fixed variables follow in O(|W|) instead
//! of O(m), and `predict` runs only if the bounds path declines (the dual
//! path needs its `state_prev`).

use super::bounds_path::NONE;
use super::{DualActiveSet, RowState, Side};
use crate::problem::SolveInfo;

/// What [`DualActiveSet::bounds_path_shifted`] did.
pub(super) enum Shifted {
    /// The bounds path solved it.
    Solved(SolveInfo),
    /// The bounds path ran from this prediction and declined.
    Declined,
    /// The working set is not of that form, or a predicted row is not a
    /// simple bound: the usual `predict` and bounds path apply.
    NotApplicable,
}

impl DualActiveSet {
    /// Fills `bounds.var_row`, `var_side` from the working set as `predict`
    /// followed by the bounds path's reading of `state_prev` would; false
    /// if not applicable (module docs).
    pub(super) fn shifted_prediction(&mut self) -> bool {
        let m = self.m;
        let bp = &mut self.bounds;
        bp.var_row.fill(NONE);
        if self.special || !self.fixed.is_empty() {
            return false;
        }
        if !self.settings.warm_start {
            return true;
        }
        let stride = self.settings.shift_stride;
        let block = match self.settings.shift_block {
            0 => m,
            b => b,
        };
        let (lo_s, hi_s) = (&self.lo_s[..m], &self.hi_s[..m]);
        let (col, var_row, var_side) = (&bp.col[..m], &mut bp.var_row[..], &mut bp.var_side[..]);
        // Row i predicted working at `side` (if `predict` keeps it): false
        // if that is not for the bounds path.
        let mut fix = |i: usize, side: Side| {
            let b = if side == Side::Upper {
                hi_s[i]
            } else {
                lo_s[i]
            };
            if !b.is_finite() {
                return true;
            }
            let c = col[i];
            if c == NONE || var_row[c] != NONE {
                return false;
            }
            var_row[c] = i;
            var_side[c] = side;
            true
        };
        for &j in &self.ws {
            let side = match self.state[j] {
                RowState::Working { side, quad: false } => side,
                _ => return false,
            };
            let (start, end) = if block >= m {
                (0, m)
            } else {
                let start = j - j % block;
                (start, (start + block).min(m))
            };
            if stride > 0 && j >= start + stride && !fix(j - stride, side) {
                return false;
            }
            if (stride == 0 || j + stride >= end) && !fix(j, side) {
                return false;
            }
        }
        true
    }

    /// The bounds path from [`Self::shifted_prediction`] when it applies.
    pub(super) fn bounds_path_shifted(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> Shifted {
        // An empty working set is the unconstrained minimiser's case
        // (`accept_unconstrained`: one scan of the rows, the outputs zeroed
        // only if a path wrote them), also when every row is a simple
        // bound (the cold bounds path follows if a row is violated).
        if self.ws.is_empty() || !self.shifted_prediction() {
            return Shifted::NotApplicable;
        }
        // The passes write multipliers and slacks.
        self.outputs_zero = false;
        match self.bounds_passes(f, lo, hi) {
            Some(info) => Shifted::Solved(info),
            None => Shifted::Declined,
        }
    }
}
