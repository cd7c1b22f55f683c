//! Settings of the dual active-set solver.

use crate::problem::QpError;

/// Settings of [`DualActiveSet`](super::DualActiveSet).
#[derive(Clone, Debug, PartialEq)]
pub struct DualActiveSetSettings {
    /// Cap on the number of working-set changes per solve (adds, drops,
    /// piece changes, null-space steps). Default `1000`.
    pub max_iterations: u32,
    /// A row counts as violated when its normalised violation
    /// `(G_i u - hi_i) / nu_i` (a distance in the `H`-norm) exceeds
    /// `primal_tolerance * (1 + |hi_i| / nu_i)`; likewise for `lo_i`.
    /// Default `1e-10`.
    pub primal_tolerance: f64,
    /// A working multiplier may overshoot a breakpoint by
    /// `dual_tolerance * (1 + max |yh|)` (scaled units) before the step is
    /// cut; the overshoot is clipped. Default `1e-12`.
    pub dual_tolerance: f64,
    /// A hard row whose pivot in the working-set factor is below
    /// `singular_tolerance` times its diagonal (its squared distance from
    /// the span of the working rows, in normalised units) is treated as
    /// linearly dependent. Default `1e-11`.
    pub singular_tolerance: f64,
    /// Start every solve from the previous working set. Default `true`.
    pub warm_start: bool,
    /// Shift of the warm start for receding-horizon use: row `i` starts from
    /// the previous state of row `i + shift_stride` when that row lies in the
    /// same block (see [`Self::shift_block`]), otherwise from its own previous
    /// state. `0` (the default) means no shift. For a stage-major row layout
    /// (all rows of stage 0, then stage 1, ...) set it to the rows per stage
    /// and `shift_block = 0`; for a block layout (N rows of one kind, then N
    /// of the next, ...) set it to `1` and `shift_block = N`.
    pub shift_stride: usize,
    /// Length of the blocks within which [`Self::shift_stride`] shifts;
    /// `0` (the default) means one block of all rows.
    pub shift_block: usize,
    /// On a cold start (no previous working set, or `warm_start = false`)
    /// start from the simple-bound rows (rows of `G` with one nonzero) that
    /// the unconstrained minimiser violates, instead of from an empty
    /// working set. Rows that should not be there leave through the ratio
    /// test (O(k^2) each). Halves the cold-start iterations when most inputs
    /// saturate. Default `true`.
    pub seed_simple_bounds: bool,
    /// Tolerance of the final check before `Solved` is reported (see
    /// [`DualActiveSet`](super::DualActiveSet)): every relative KKT residual of the final point in
    /// the problem's own units (stationarity, rows, multiplier signs,
    /// complementarity, slacks) must be at most this. A point that fails
    /// is reported as [`QpStatus::Inaccurate`](crate::QpStatus::Inaccurate);
    /// the same test, with the same tolerance, decides whether a dual ray
    /// certifies [`QpStatus::Infeasible`](crate::QpStatus::Infeasible).
    /// Default `1e-9`.
    pub check_tolerance: f64,
    /// `H` is refused as [`QpError::NotPositiveDefinite`] when a pivot of
    /// its Cholesky factorization `H = L L'` is below this share of its
    /// diagonal (`L_ii^2 < pivot_tolerance H_ii`): `H` is then singular to
    /// working precision (its condition number is at least about
    /// `1 / pivot_tolerance`) and `H^{-1}`, on which the method rests, is
    /// rounding noise. Default `1e-14`.
    pub pivot_tolerance: f64,
}

impl Default for DualActiveSetSettings {
    /// `max_iterations = 1000`, `primal_tolerance = 1e-10`,
    /// `dual_tolerance = 1e-12`, `singular_tolerance = 1e-11`,
    /// `warm_start = true`, `shift_stride = 0`, `shift_block = 0`,
    /// `seed_simple_bounds = true`, `check_tolerance = 1e-9`,
    /// `pivot_tolerance = 1e-14`.
    fn default() -> Self {
        Self {
            max_iterations: 1000,
            primal_tolerance: 1e-10,
            dual_tolerance: 1e-12,
            singular_tolerance: 1e-11,
            warm_start: true,
            shift_stride: 0,
            shift_block: 0,
            seed_simple_bounds: true,
            check_tolerance: 1e-9,
            pivot_tolerance: 1e-14,
        }
    }
}

impl DualActiveSetSettings {
    /// Checks that every tolerance lies in `(0, 1)` and the iteration cap is
    /// positive; the error names the setting.
    pub fn validate(&self) -> Result<(), QpError> {
        for (field, value) in [
            ("primal_tolerance", self.primal_tolerance),
            ("dual_tolerance", self.dual_tolerance),
            ("singular_tolerance", self.singular_tolerance),
            ("check_tolerance", self.check_tolerance),
            ("pivot_tolerance", self.pivot_tolerance),
        ] {
            if !(value.is_finite() && value > 0.0 && value < 1.0) {
                return Err(QpError::BadSetting {
                    field,
                    value,
                    range: "(0, 1)",
                });
            }
        }
        if self.max_iterations == 0 {
            return Err(QpError::BadSetting {
                field: "max_iterations",
                value: 0.0,
                range: "1 or more",
            });
        }
        Ok(())
    }
}
