//! The KKT conditions of the problem class ([`crate::problem`]) as one
//! relative residual, for tests and for callers that want to check a
//! solution themselves.

use crate::problem::QpProblem;

/// Largest violation of the KKT conditions of `problem` at `(u, y, s)` for
/// the linear cost `f` and bounds `lo`, `hi`: stationarity, primal
/// feasibility (with slacks), sign and complementarity of the multipliers,
/// and the slack conditions of soft rows. Entries are relative: each is
/// divided by `1 +` the size of the terms it sums, which is what rounding
/// allows: `|f_i| + sum_j |H_ij u_j| + sum_k |G_ki y_k|` for stationarity,
/// `sum_j |G_kj u_j| + |bound|` for a row.
///
/// A soft row with `lo > hi` has one slack for both sides, `s >= d =
/// (lo - hi) / 2`; it is checked as the equivalent soft equality row at
/// `mid = (lo + hi) / 2` with slack `s - d` and `rho1 + rho2 d` (at `s = d`
/// both sides are active and the conditions only ask `|y| <= rho1 + rho2 d`).
pub fn kkt_residual(
    problem: &QpProblem,
    f: &[f64],
    lo: &[f64],
    hi: &[f64],
    u: &[f64],
    y: &[f64],
    s: &[f64],
) -> f64 {
    let n = problem.num_variables();
    let m = problem.num_rows();
    let mut worst: f64 = 0.0;
    // Stationarity H u + f + G' y = 0.
    for i in 0..n {
        let mut r = f[i];
        let mut scale = 1.0 + f[i].abs();
        for j in 0..n {
            r += problem.h[(i, j)] * u[j];
            scale += (problem.h[(i, j)] * u[j]).abs();
        }
        for k in 0..m {
            r += problem.g[(k, i)] * y[k];
            scale += (problem.g[(k, i)] * y[k]).abs();
        }
        worst = worst.max(r.abs() / scale);
    }
    for k in 0..m {
        let gu: f64 = (0..n).map(|j| problem.g[(k, j)] * u[j]).sum();
        let scale = 1.0
            + (0..n)
                .map(|j| (problem.g[(k, j)] * u[j]).abs())
                .sum::<f64>();
        let (mut lo_k, mut hi_k, mut slack, mut soft) = (lo[k], hi[k], s[k], problem.soft[k]);
        if let Some(p) = soft.as_mut().filter(|_| lo_k > hi_k) {
            let d = 0.5 * (lo_k - hi_k);
            let mid = 0.5 * (lo_k + hi_k);
            p.linear += p.quadratic * d;
            (lo_k, hi_k, slack) = (mid, mid, slack - d);
        }
        // Primal feasibility.
        worst = worst.max((lo_k - slack - gu).max(0.0) / (scale + lo_k.abs().min(1e300)));
        worst = worst.max((gu - hi_k - slack).max(0.0) / (scale + hi_k.abs().min(1e300)));
        // Complementarity: y < 0 only at the lower bound, y > 0 only at the upper.
        let violation = if y[k] < 0.0 {
            if lo_k.is_finite() {
                (gu - (lo_k - slack)).abs() / (scale + lo_k.abs()) * -y[k]
            } else {
                -y[k]
            }
        } else if y[k] > 0.0 {
            if hi_k.is_finite() {
                (hi_k + slack - gu).abs() / (scale + hi_k.abs()) * y[k]
            } else {
                y[k]
            }
        } else {
            0.0
        };
        worst = worst.max(violation);
        match soft {
            None => worst = worst.max(slack.abs()),
            Some(p) => {
                // s >= 0; |y| <= rho1 + rho2 s, with equality when s > 0.
                worst = worst.max((-slack).max(0.0));
                let cap = p.linear + p.quadratic * slack;
                worst = worst.max((y[k].abs() - cap).max(0.0) / (1.0 + cap));
                if slack > 0.0 {
                    worst = worst.max(slack * (cap - y[k].abs()).abs() / (1.0 + cap));
                }
            }
        }
    }
    worst
}

/// Whether `ray` (one entry per row) certifies that the hard rows of
/// `problem` admit no point for the bounds `lo`, `hi`: it is zero on soft
/// rows, uses only finite bounds, `|G' r|_inf <= tol max_c sum_i |G_ic r_i|`
/// and `sigma(r) = sum_i (hi_i max(r_i, 0) + lo_i min(r_i, 0)) <
/// -tol sum_i |b_i r_i|` (Farkas: any `u` with `lo <= G u <= hi` would give
/// `0 = r' G u <= sigma(r) < 0`). Allocates; for backends and tests.
pub fn certifies_infeasibility(
    problem: &QpProblem,
    lo: &[f64],
    hi: &[f64],
    ray: &[f64],
    tol: f64,
) -> bool {
    let (n, m) = (problem.num_variables(), problem.num_rows());
    if ray.len() != m || lo.len() != m || hi.len() != m {
        return false;
    }
    let mut gr = vec![0.0; n];
    let mut size = vec![0.0; n];
    let (mut sigma, mut sigma_abs) = (0.0, 0.0);
    for i in (0..m).filter(|&i| ray[i] != 0.0) {
        let r = ray[i];
        let b = if r > 0.0 { hi[i] } else { lo[i] };
        if problem.soft[i].is_some() || !b.is_finite() || !r.is_finite() {
            return false;
        }
        sigma += b * r;
        sigma_abs += (b * r).abs();
        for c in 0..n {
            gr[c] += problem.g[(i, c)] * r;
            size[c] += (problem.g[(i, c)] * r).abs();
        }
    }
    let size = size.iter().fold(0.0f64, |a, x| a.max(*x));
    let residual = gr.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    size > 0.0 && residual <= tol * size && sigma < -tol * sigma_abs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::SoftPenalty;
    use nalgebra::DMatrix;

    fn one_row(g: &[f64], soft: Option<SoftPenalty>) -> QpProblem {
        let n = g.len();
        QpProblem {
            h: DMatrix::identity(n, n),
            g: DMatrix::from_row_slice(1, n, g),
            soft: vec![soft],
        }
    }

    #[test]
    fn a_soft_row_with_reversed_bounds_is_checked_as_its_equality_row() {
        // lo = 1 > hi = -1: one slack s >= 1 covers both sides; at u = 0,
        // s = 1 both sides are active and y = 0 is a valid multiplier.
        let soft = SoftPenalty {
            linear: 1.0,
            quadratic: 1.0,
        };
        let p = one_row(&[1.0], Some(soft));
        let kkt =
            |u: f64, y: f64, s: f64| kkt_residual(&p, &[0.0], &[1.0], &[-1.0], &[u], &[y], &[s]);
        assert!(kkt(0.0, 0.0, 1.0) < 1e-15, "{}", kkt(0.0, 0.0, 1.0));
        // Too little slack, a wrong point, a multiplier over its cap.
        assert!(kkt(0.0, 0.0, 0.5) > 0.1);
        assert!(kkt(0.5, -0.5, 1.5) > 0.1);
        assert!(kkt(0.0, 0.0, 1.0).max(kkt(-2.5, 2.5, 1.0)) > 0.1);
    }

    #[test]
    fn row_residuals_are_relative_to_the_size_of_their_terms() {
        // G u = 1e8 (1 + 2^-52) - 1e8: rounding of terms of 1e8, not a violation.
        let p = one_row(&[1e8, -1e8], None);
        let u = [1.0 + f64::EPSILON, 1.0];
        let f = [-u[0], -u[1]];
        let r = kkt_residual(&p, &f, &[0.0], &[0.0], &u, &[0.0], &[0.0]);
        assert!(r < 1e-15, "{r}");
        // A real violation of the same absolute size on a row of unit terms.
        let q = one_row(&[1.0, -1.0], None);
        let v = [1.0 + 2e-8, 1.0];
        let r = kkt_residual(&q, &[-v[0], -v[1]], &[0.0], &[0.0], &v, &[0.0], &[0.0]);
        assert!(r > 5e-9, "{r}");
    }
}
