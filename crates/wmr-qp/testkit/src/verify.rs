//! A KKT verifier written from the optimality conditions of the problem
//! class, for the tests. It does not call (or copy) `wmr_qp::kkt_residual`:
//! it forms the residuals with nalgebra's matrix products and scales them
//! with norms of whole vectors and matrices, so a bug in the library's
//! entry-wise scaling is not repeated here.
//!
//! For `min 1/2 u'Hu + f'u + sum_soft (rho1 s + 1/2 rho2 s^2)` subject to
//! `lo_i - s_i <= G_i u <= hi_i + s_i` (`s_i = 0` on hard rows), a point
//! `(u, y, s)` is optimal when
//!
//! 1. `H u + f + G' y = 0` (stationarity);
//! 2. every row holds (primal feasibility);
//! 3. `y_i > 0` only where `G_i u = hi_i + s_i`, `y_i < 0` only where
//!    `G_i u = lo_i - s_i` (sign and complementarity);
//! 4. on soft rows `s_i >= 0`, `|y_i| <= rho1_i + rho2_i s_i`, with
//!    equality when `s_i` exceeds `max(0, (lo_i - hi_i) / 2)` (the slack's
//!    own stationarity; at that least slack both sides may be active).

use nalgebra::{DMatrix, DVector};
use wmr_qp::QpProblem;

/// The worst relative violation of each condition.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Violations {
    /// `|H u + f + G'y|_inf / (1 + |f|_inf + |H|_inf (1 + |u|_inf) + |G|_1 (1 + |y|_inf))`.
    pub stationarity: f64,
    /// Largest row violation over `1 + |b| + |G_i|_1 (1 + |u|_inf)`.
    pub primal: f64,
    /// Largest `|y_i| / (1 + |y_i|)` times the relative distance of the row
    /// from the side its sign names (1 if that side is infinite).
    pub complementarity: f64,
    /// Largest violation of the slack conditions (hard rows: `|s|`).
    pub slack: f64,
}

impl Violations {
    /// The largest of the four.
    pub fn max(&self) -> f64 {
        let worst = self
            .stationarity
            .max(self.primal)
            .max(self.complementarity)
            .max(self.slack);
        if worst.is_nan() {
            f64::INFINITY
        } else {
            worst
        }
    }
}

/// The violations of the optimality conditions at `(u, y, s)`.
#[allow(clippy::too_many_arguments)]
pub fn kkt(
    p: &QpProblem,
    f: &[f64],
    lo: &[f64],
    hi: &[f64],
    u: &[f64],
    y: &[f64],
    s: &[f64],
) -> Violations {
    let uv = DVector::from_column_slice(u);
    let yv = DVector::from_column_slice(y);
    let fv = DVector::from_column_slice(f);
    let r = &p.h * &uv + &fv + p.g.transpose() * &yv;
    let u_size = 1.0 + uv.amax();
    let y_size = 1.0 + if y.is_empty() { 0.0 } else { yv.amax() };
    let h_inf = row_sum_max(&p.h);
    let g_1 = if p.g.nrows() == 0 {
        0.0
    } else {
        row_sum_max(&p.g.transpose())
    };
    let mut v = Violations {
        stationarity: r.amax() / (1.0 + fv.amax() + h_inf * u_size + g_1 * y_size),
        ..Violations::default()
    };
    let gu = &p.g * &uv;
    for i in 0..p.num_rows() {
        let g_row: f64 = p.g.row(i).iter().map(|x| x.abs()).sum();
        let scale = |b: f64| 1.0 + if b.is_finite() { b.abs() } else { 0.0 } + g_row * u_size;
        let (lower, upper) = (lo[i] - s[i], hi[i] + s[i]);
        v.primal = v
            .primal
            .max((lower - gu[i]).max(0.0) / scale(lo[i]))
            .max((gu[i] - upper).max(0.0) / scale(hi[i]));
        let side = if y[i] > 0.0 { upper } else { lower };
        if y[i] != 0.0 {
            let weight = y[i].abs() / (1.0 + y[i].abs());
            let gap = if side.is_finite() {
                (gu[i] - side).abs() / scale(side)
            } else {
                1.0
            };
            v.complementarity = v.complementarity.max(weight * gap);
        }
        match p.soft[i] {
            None => v.slack = v.slack.max(s[i].abs() / scale(0.0)),
            Some(pen) => {
                let cap = pen.linear + pen.quadratic * s[i];
                let least = (0.5 * (lo[i] - hi[i])).max(0.0);
                v.slack = v
                    .slack
                    .max((-s[i]).max(0.0) / scale(0.0))
                    .max((y[i].abs() - cap).max(0.0) / (1.0 + cap));
                let above = s[i] - least;
                if above > 0.0 {
                    let share = (above / scale(0.0)).min(1.0);
                    v.slack = v.slack.max(share * (cap - y[i].abs()).abs() / (1.0 + cap));
                }
            }
        }
    }
    v
}

/// [`kkt`]'s largest violation.
#[allow(clippy::too_many_arguments)]
pub fn residual(
    p: &QpProblem,
    f: &[f64],
    lo: &[f64],
    hi: &[f64],
    u: &[f64],
    y: &[f64],
    s: &[f64],
) -> f64 {
    kkt(p, f, lo, hi, u, y, s).max()
}

/// The objective `1/2 u'Hu + f'u + sum_soft (rho1 s + 1/2 rho2 s^2)`.
pub fn objective(p: &QpProblem, f: &[f64], u: &[f64], s: &[f64]) -> f64 {
    let uv = DVector::from_column_slice(u);
    let quad = 0.5 * uv.dot(&(&p.h * &uv));
    let lin: f64 = f.iter().zip(u).map(|(a, b)| a * b).sum();
    let pen: f64 = p
        .soft
        .iter()
        .zip(s)
        .filter_map(|(q, s)| q.map(|q| q.linear * s + 0.5 * q.quadratic * s * s))
        .sum();
    quad + lin + pen
}

/// Whether `ray` proves that the hard rows admit no point (Farkas): zero
/// on soft rows, `G' r = 0` up to `tol` times the size of its terms, and
/// `sum_i (hi_i max(r_i, 0) + lo_i min(r_i, 0)) < 0` by more than `tol`
/// times the size of its terms, using finite bounds only.
pub fn is_farkas_ray(p: &QpProblem, lo: &[f64], hi: &[f64], ray: &[f64], tol: f64) -> bool {
    let rv = DVector::from_column_slice(ray);
    let combination = p.g.transpose() * &rv;
    let size = p.g.abs().transpose() * rv.abs();
    let mut support = 0.0;
    let mut support_size = 0.0;
    for i in 0..ray.len() {
        if ray[i] == 0.0 {
            continue;
        }
        let b = if ray[i] > 0.0 { hi[i] } else { lo[i] };
        if p.soft[i].is_some() || !b.is_finite() {
            return false;
        }
        support += b * ray[i];
        support_size += (b * ray[i]).abs();
    }
    size.amax() > 0.0 && combination.amax() <= tol * size.amax() && support < -tol * support_size
}

/// Largest absolute row sum (the infinity norm).
fn row_sum_max(a: &DMatrix<f64>) -> f64 {
    (0..a.nrows())
        .map(|i| a.row(i).iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use wmr_qp::SoftPenalty;

    fn one_row(soft: Option<SoftPenalty>) -> QpProblem {
        QpProblem {
            h: DMatrix::identity(1, 1),
            g: DMatrix::from_element(1, 1, 1.0),
            soft: vec![soft],
        }
    }

    #[test]
    fn the_optimum_of_a_bounded_scalar_passes_and_wrong_points_fail() {
        // min 1/2 u^2 - 2u, u <= 1: u = 1, y = 1.
        let p = one_row(None);
        let k = |u: f64, y: f64| kkt(&p, &[-2.0], &[-1e30], &[1.0], &[u], &[y], &[0.0]).max();
        assert!(k(1.0, 1.0) < 1e-15);
        assert!(k(1.0, 0.0) > 0.1, "stationarity");
        assert!(k(2.0, 0.0) > 0.1, "row");
        assert!(k(0.5, 1.5) > 0.05, "complementarity");
        assert!(k(1.0, -1.0) > 0.1, "sign");
    }

    #[test]
    fn soft_rows_need_their_slack_conditions() {
        // min 1/2 u^2 - 5u, u <= 1 soft with rho1 = 1, rho2 = 1:
        // u = 1 + s, stationarity u - 5 + y = 0, y = 1 + s: s = 1.5, u = 2.5.
        let pen = SoftPenalty {
            linear: 1.0,
            quadratic: 1.0,
        };
        let p = one_row(Some(pen));
        let k = |u: f64, y: f64, s: f64| kkt(&p, &[-5.0], &[-1e30], &[1.0], &[u], &[y], &[s]).max();
        assert!(k(2.5, 2.5, 1.5) < 1e-15);
        assert!(k(2.0, 3.0, 1.0) > 0.1, "multiplier above the cap");
        assert!(k(1.0, 4.0, 0.0) > 0.1, "no slack although y > rho1");
    }

    #[test]
    fn a_pair_of_contradicting_rows_has_a_farkas_ray() {
        // u <= -1 and u >= 1 (two rows of one variable).
        let p = QpProblem {
            h: DMatrix::identity(1, 1),
            g: DMatrix::from_column_slice(2, 1, &[1.0, 1.0]),
            soft: vec![None, None],
        };
        let (lo, hi) = ([-1e300, 1.0], [-1.0, 1e300]);
        assert!(is_farkas_ray(&p, &lo, &hi, &[1.0, -1.0], 1e-12));
        // Rows that do not cancel, or bounds that agree, prove nothing.
        assert!(!is_farkas_ray(&p, &lo, &hi, &[1.0, -0.5], 1e-12));
        assert!(!is_farkas_ray(
            &p,
            &[-1e300, -2.0],
            &hi,
            &[1.0, -1.0],
            1e-12
        ));
    }
}
