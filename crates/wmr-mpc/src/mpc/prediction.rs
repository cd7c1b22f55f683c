//! Condensed prediction of one double-integrator axis over the horizon.
//!
//! With `x_{j+1} = A x_j + B u_j` the predicted states `X = (x_1, ..., x_N)`
//! are `X = Psi x_0 + Theta U`, `Psi = [A; A^2; ...; A^N]`,
//! `Theta[j][i] = A^(j-i) B` for `i <= j`. The cost
//! `sum_{j=1}^{N} x_j' Q_j x_j + r |U|^2` (with `Q_N = P`, the terminal weight)
//! is then `U' (Theta' Qbar Theta + r I) U + 2 x_0' Psi' Qbar Theta U + const`,
//! i.e. the QP `1/2 U' H U + f' U` with `H = Theta' Qbar Theta + r I`,
//! `f = Theta' Qbar Psi x_0` (both halved, which does not move the minimizer).

use nalgebra::{DMatrix, Matrix2, Vector2};

use crate::discrete::double_integrator;

/// Stabilizing solution `P` of the discrete algebraic Riccati equation
/// `P = Q + A'PA - A'PB (r + B'PB)^-1 B'PA`, by fixed-point iteration from `Q`.
pub fn dare(a: &Matrix2<f64>, b: &Vector2<f64>, q: &Matrix2<f64>, r: f64) -> Matrix2<f64> {
    let mut p = *q;
    for _ in 0..100_000 {
        let pb = p * b;
        let gain = (a.transpose() * pb) / (r + b.dot(&pb));
        let next = q + a.transpose() * p * a - gain * (pb.transpose() * a);
        let next = 0.5 * (next + next.transpose());
        let done = (next - p).amax() <= 1e-14 * (1.0 + p.amax());
        p = next;
        if done {
            break;
        }
    }
    p
}

/// The condensed matrices of one axis.
#[derive(Clone, Debug)]
pub struct Condensed {
    /// Horizon `N`.
    pub horizon: usize,
    /// `A_d`.
    pub a: Matrix2<f64>,
    /// `B_d`.
    pub b: Vector2<f64>,
    /// `Psi` (2N x 2); rows `2j, 2j+1` are position and velocity of `x_{j+1}`.
    pub psi: DMatrix<f64>,
    /// `Theta` (2N x N).
    pub theta: DMatrix<f64>,
    /// Weight of each predicted state (N entries; the last is the terminal weight).
    pub weights: Vec<Matrix2<f64>>,
    /// Input weight `r`.
    pub r: f64,
}

impl Condensed {
    /// Builds the prediction for horizon `n`, period `h`, stage weight `q`,
    /// input weight `r`, and terminal weight `p` (or `q` if `None`).
    pub fn new(n: usize, h: f64, q: Matrix2<f64>, r: f64, p: Option<Matrix2<f64>>) -> Self {
        let (a, b) = double_integrator(h);
        let mut psi = DMatrix::zeros(2 * n, 2);
        let mut theta = DMatrix::zeros(2 * n, n);
        let mut a_pow = a;
        for j in 0..n {
            psi.view_mut((2 * j, 0), (2, 2)).copy_from(&a_pow);
            a_pow = a * a_pow;
        }
        for i in 0..n {
            let mut col = b;
            for j in i..n {
                theta[(2 * j, i)] = col[0];
                theta[(2 * j + 1, i)] = col[1];
                col = a * col;
            }
        }
        let mut weights = vec![q; n];
        if let Some(p) = p {
            weights[n - 1] = p;
        }
        Condensed {
            horizon: n,
            a,
            b,
            psi,
            theta,
            weights,
            r,
        }
    }

    /// `Qbar Theta` row block helper: `Theta' Qbar` (N x 2N).
    pub fn theta_t_qbar(&self) -> DMatrix<f64> {
        let n = self.horizon;
        let mut qbar = DMatrix::zeros(2 * n, 2 * n);
        for (j, w) in self.weights.iter().enumerate() {
            qbar.view_mut((2 * j, 2 * j), (2, 2)).copy_from(w);
        }
        self.theta.transpose() * qbar
    }

    /// Hessian `H = Theta' Qbar Theta + r I` (N x N).
    pub fn hessian(&self) -> DMatrix<f64> {
        let mut h = self.theta_t_qbar() * &self.theta;
        for i in 0..self.horizon {
            h[(i, i)] += self.r;
        }
        0.5 * (&h + h.transpose())
    }

    /// Gain `F = Theta' Qbar Psi` (N x 2): `f = F x_0`.
    pub fn cost_gain(&self) -> DMatrix<f64> {
        self.theta_t_qbar() * &self.psi
    }
}

/// Finite-horizon LQ by the backward Riccati recursion: the optimal first
/// feedback gain `K_0` (`u_0 = -K_0 x_0`) for stage weight `q`, input weight
/// `r`, terminal weight `p_n` and horizon `n`. The unconstrained MPC must equal it.
pub fn finite_horizon_lq_gain(
    a: &Matrix2<f64>,
    b: &Vector2<f64>,
    q: &Matrix2<f64>,
    r: f64,
    p_n: &Matrix2<f64>,
    n: usize,
) -> nalgebra::RowVector2<f64> {
    let mut p = *p_n;
    let mut k = nalgebra::RowVector2::zeros();
    for step in 0..n {
        let pb = p * b;
        k = (pb.transpose() * a) / (r + b.dot(&pb));
        let next = a.transpose() * p * (a - b * k);
        // The stage cost of x_0 does not change the minimizer; leave it out on
        // the last step so that P_0 matches the cost on x_1..x_N.
        p = if step + 1 < n { q + next } else { next };
    }
    k
}
