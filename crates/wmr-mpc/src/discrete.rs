//! Exact zero-order-hold discretization.
//!
//! With the input held constant over a period `h`, `x' = A x + B u` becomes
//! `x_{k+1} = A_d x_k + B_d u_k` with `A_d = e^{A h}` and
//! `B_d = int_0^h e^{A s} ds B`. For the double integrator
//! `A = [[0, 1], [0, 0]]`, `B = [0, 1]'` the series stop after two terms:
//! `A_d = [[1, h], [0, 1]]`, `B_d = [h^2/2, h]'`.
//!
//! [`expm`] (scaling and squaring with a Taylor series) and [`zoh`] (the
//! exponential of the augmented matrix `[[A, B], [0, 0]] h`) compute the same
//! for any small system; the tests use them to check the closed form.

use nalgebra::{Matrix2, SMatrix, Vector2};

/// Exact discretization of the double integrator `y'' = u` over period `h`:
/// returns `(A_d, B_d)` for the state `(y, y')`.
pub fn double_integrator(h: f64) -> (Matrix2<f64>, Vector2<f64>) {
    (Matrix2::new(1.0, h, 0.0, 1.0), Vector2::new(0.5 * h * h, h))
}

/// Matrix exponential of a small square matrix by scaling and squaring with
/// a Taylor series (accurate to about machine precision for moderate norms).
pub fn expm<const D: usize>(a: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
    let norm = a.abs().row_sum().max();
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 {
        scale *= 0.5;
        squarings += 1;
    }
    let x = a * scale;
    let mut term = SMatrix::<f64, D, D>::identity();
    let mut sum = term;
    for k in 1..=20 {
        term = term * x / k as f64;
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// Zero-order hold of `x' = A x + B u` (state size `N`, input size `M`) over `h`,
/// through the exponential of the augmented `(N + M)`-square matrix `A_aug`
/// which the caller sizes (`A_aug` is `D x D`, `D = N + M`).
pub fn zoh<const N: usize, const M: usize, const D: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    h: f64,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, M>) {
    assert_eq!(D, N + M, "zoh: D must equal N + M");
    let mut aug = SMatrix::<f64, D, D>::zeros();
    aug.fixed_view_mut::<N, N>(0, 0).copy_from(&(a * h));
    aug.fixed_view_mut::<N, M>(0, N).copy_from(&(b * h));
    let e = expm(&aug);
    (
        e.fixed_view::<N, N>(0, 0).into_owned(),
        e.fixed_view::<N, M>(0, N).into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Vector1};

    #[test]
    fn double_integrator_equals_matrix_exponential() {
        for &h in &[1e-3, 0.01, 0.05, 0.1, 0.5, 2.0] {
            let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
            let b = Vector2::new(0.0, 1.0);
            let (ad, bd) = zoh::<2, 1, 3>(&a, &b, h);
            let (ad2, bd2) = double_integrator(h);
            assert!((ad - ad2).amax() < 1e-14 * (1.0 + h), "A_d at h = {h}");
            assert!((bd - bd2).amax() < 1e-14 * (1.0 + h * h), "B_d at h = {h}");
        }
    }

    #[test]
    fn expm_matches_scalar_and_rotation() {
        let e = expm(&Matrix1::new(1.3));
        assert!((e[0] - 1.3f64.exp()).abs() < 1e-13 * 1.3f64.exp());
        let w = 2.0;
        let e = expm(&Matrix2::new(0.0, -w, w, 0.0));
        assert!((e - Matrix2::new(w.cos(), -w.sin(), w.sin(), w.cos())).amax() < 1e-13);
        // First-order lag: B_d = (1 - e^{-h}) for x' = -x + u.
        let (ad, bd) = zoh::<1, 1, 2>(&Matrix1::new(-1.0), &Vector1::new(1.0), 0.3);
        assert!((ad[0] - (-0.3f64).exp()).abs() < 1e-14);
        assert!((bd[0] - (1.0 - (-0.3f64).exp())).abs() < 1e-14);
    }
}
