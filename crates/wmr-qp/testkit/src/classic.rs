//! Classic small QPs with published optima, entered from their published
//! definitions in
//!
//! > W. Hock and K. Schittkowski, *Test Examples for Nonlinear Programming
//! > Codes*, Lecture Notes in Economics and Mathematical Systems 187,
//! > Springer, 1981 (problems 21, 35, 51, 76, 118),
//!
//! rewritten in the form `1/2 u'Hu + f'u + constant` with two-sided rows
//! (a published `c(x) >= 0` becomes `lo <= G_i u`; simple bounds become
//! rows of `G` with one nonzero). Problem 51 has a positive *semi*-definite
//! Hessian (rank 4 of 5): a backend that needs `H` positive definite must
//! refuse it, not solve it wrongly.

use nalgebra::DMatrix;
use wmr_qp::QpProblem;

use crate::{Case, Expect};

const INF: f64 = f64::INFINITY;

/// All classic cases.
pub fn all() -> Vec<Case> {
    vec![hs21(), hs35(), hs51(), hs76(), hs118()]
}

/// A case from dense data: `h` row-major n x n, rows `(coefficients, lo, hi)`.
fn case(
    name: &str,
    n: usize,
    h: &[f64],
    f: &[f64],
    rows: &[(Vec<f64>, f64, f64)],
    expect: Expect,
) -> Case {
    let m = rows.len();
    let mut g = DMatrix::zeros(m, n);
    for (i, (coef, _, _)) in rows.iter().enumerate() {
        for (c, x) in coef.iter().enumerate() {
            g[(i, c)] = *x;
        }
    }
    Case {
        name: name.into(),
        problem: QpProblem {
            h: DMatrix::from_row_slice(n, n, h),
            g,
            soft: vec![None; m],
        },
        f: f.to_vec(),
        lo: rows.iter().map(|r| r.1).collect(),
        hi: rows.iter().map(|r| r.2).collect(),
        expect,
    }
}

/// Unit row `e_j` of length n.
fn unit(n: usize, j: usize) -> Vec<f64> {
    let mut e = vec![0.0; n];
    e[j] = 1.0;
    e
}

/// HS 21: `min 0.01 x1^2 + x2^2 - 100` s.t. `10 x1 - x2 - 10 >= 0`,
/// `2 <= x1 <= 50`, `-50 <= x2 <= 50`; `x* = (2, 0)`, `f* = -99.96`.
pub fn hs21() -> Case {
    let rows = vec![
        (vec![10.0, -1.0], 10.0, INF),
        (unit(2, 0), 2.0, 50.0),
        (unit(2, 1), -50.0, 50.0),
    ];
    let expect = Expect::Optimum {
        u: vec![2.0, 0.0],
        value: -99.96,
        constant: -100.0,
    };
    case(
        "HS21",
        2,
        &[0.02, 0.0, 0.0, 2.0],
        &[0.0, 0.0],
        &rows,
        expect,
    )
}

/// HS 35: `min 9 - 8x1 - 6x2 - 4x3 + 2x1^2 + 2x2^2 + x3^2 + 2x1x2 + 2x1x3`
/// s.t. `3 - x1 - x2 - 2x3 >= 0`, `x >= 0`; `x* = (4/3, 7/9, 4/9)`,
/// `f* = 1/9`.
pub fn hs35() -> Case {
    let h = [4.0, 2.0, 2.0, 2.0, 4.0, 0.0, 2.0, 0.0, 2.0];
    let rows = vec![
        (vec![1.0, 1.0, 2.0], -INF, 3.0),
        (unit(3, 0), 0.0, INF),
        (unit(3, 1), 0.0, INF),
        (unit(3, 2), 0.0, INF),
    ];
    let expect = Expect::Optimum {
        u: vec![4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0],
        value: 1.0 / 9.0,
        constant: 9.0,
    };
    case("HS35", 3, &h, &[-8.0, -6.0, -4.0], &rows, expect)
}

/// HS 51: `min (x1 - x2)^2 + (x2 + x3 - 2)^2 + (x4 - 1)^2 + (x5 - 1)^2`
/// s.t. `x1 + 3x2 = 4`, `x3 + x4 - 2x5 = 0`, `x2 - x5 = 0`;
/// `x* = (1, 1, 1, 1, 1)`, `f* = 0`. `H` is singular (rank 4).
pub fn hs51() -> Case {
    // (x1 - x2)^2 + (x2 + x3)^2 + x4^2 + x5^2 - 4(x2 + x3) - 2x4 - 2x5 + 6.
    #[rustfmt::skip]
    let h = [
        2.0, -2.0, 0.0, 0.0, 0.0,
        -2.0, 4.0, 2.0, 0.0, 0.0,
        0.0, 2.0, 2.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 2.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 2.0,
    ];
    let rows = vec![
        (vec![1.0, 3.0, 0.0, 0.0, 0.0], 4.0, 4.0),
        (vec![0.0, 0.0, 1.0, 1.0, -2.0], 0.0, 0.0),
        (vec![0.0, 1.0, 0.0, 0.0, -1.0], 0.0, 0.0),
    ];
    let expect = Expect::Optimum {
        u: vec![1.0; 5],
        value: 0.0,
        constant: 6.0,
    };
    case("HS51", 5, &h, &[0.0, -4.0, -4.0, -2.0, -2.0], &rows, expect)
}

/// HS 76: `min x1^2 + 0.5x2^2 + x3^2 + 0.5x4^2 - x1x3 + x3x4 - x1 - 3x2 + x3 - x4`
/// s.t. `-x1 - 2x2 - x3 - x4 + 5 >= 0`, `-3x1 - x2 - 2x3 + x4 + 4 >= 0`,
/// `x2 + 4x3 - 1.5 >= 0`, `x >= 0`; `x* = (3/11, 23/11, 0, 6/11)`
/// (published: 0.2727273, 2.090909, -0.26e-10, 0.5454545),
/// `f* = -103/22 = -4.681818181`.
pub fn hs76() -> Case {
    #[rustfmt::skip]
    let h = [
        2.0, 0.0, -1.0, 0.0,
        0.0, 1.0, 0.0, 0.0,
        -1.0, 0.0, 2.0, 1.0,
        0.0, 0.0, 1.0, 1.0,
    ];
    let mut rows = vec![
        (vec![1.0, 2.0, 1.0, 1.0], -INF, 5.0),
        (vec![3.0, 1.0, 2.0, -1.0], -INF, 4.0),
        (vec![0.0, 1.0, 4.0, 0.0], 1.5, INF),
    ];
    rows.extend((0..4).map(|j| (unit(4, j), 0.0, INF)));
    let expect = Expect::Optimum {
        u: vec![3.0 / 11.0, 23.0 / 11.0, 0.0, 6.0 / 11.0],
        value: -103.0 / 22.0,
        constant: 0.0,
    };
    case("HS76", 4, &h, &[-1.0, -3.0, 1.0, -1.0], &rows, expect)
}

/// HS 118: 15 variables, `min sum_{k=0..4} (2.3 x_{3k+1} + 0.0001 x_{3k+1}^2
/// + 1.7 x_{3k+2} + 0.0001 x_{3k+2}^2 + 2.2 x_{3k+3} + 0.00015 x_{3k+3}^2)`
/// s.t. the ramp rows `0 <= x_{3j+i} - x_{3j-3+i} + 7 <= 13` (`i = 1, 3`) and
/// `<= 14` (`i = 2`) for `j = 1..4`, the demand rows
/// `x_{3k+1} + x_{3k+2} + x_{3k+3} >= 60, 50, 70, 85, 100`, and the bounds
/// `8 <= x1 <= 21`, `43 <= x2 <= 57`, `3 <= x3 <= 16`,
/// `0 <= x_{3k+1} <= 90`, `0 <= x_{3k+2} <= 120`, `0 <= x_{3k+3} <= 60`
/// (`k = 1..4`); `x* = (8, 49, 3, 1, 56, 0, 1, 63, 6, 3, 70, 12, 5, 77, 18)`,
/// `f* = 664.8204500`.
///
/// Its Hessian is tiny (`2e-4`): multipliers in `H`-norm units are large
/// against the problem's units.
pub fn hs118() -> Case {
    let n = 15;
    let mut h = vec![0.0; n * n];
    let mut f = vec![0.0; n];
    for k in 0..5 {
        for (i, (lin, quad)) in [(2.3, 1e-4), (1.7, 1e-4), (2.2, 1.5e-4)]
            .into_iter()
            .enumerate()
        {
            let j = 3 * k + i;
            h[j * n + j] = 2.0 * quad;
            f[j] = lin;
        }
    }
    let mut rows = Vec::new();
    for j in 1..5 {
        for (i, upper) in [(0, 13.0), (1, 14.0), (2, 13.0)] {
            let mut coef = vec![0.0; n];
            coef[3 * j + i] = 1.0;
            coef[3 * (j - 1) + i] = -1.0;
            rows.push((coef, -7.0, upper - 7.0));
        }
    }
    for (k, demand) in [60.0, 50.0, 70.0, 85.0, 100.0].into_iter().enumerate() {
        let mut coef = vec![0.0; n];
        coef[3 * k..3 * k + 3].fill(1.0);
        rows.push((coef, demand, INF));
    }
    let first = [(8.0, 21.0), (43.0, 57.0), (3.0, 16.0)];
    let later = [(0.0, 90.0), (0.0, 120.0), (0.0, 60.0)];
    for j in 0..n {
        let (lo, hi) = if j < 3 { first[j] } else { later[j % 3] };
        rows.push((unit(n, j), lo, hi));
    }
    let expect = Expect::Optimum {
        u: vec![
            8.0, 49.0, 3.0, 1.0, 56.0, 0.0, 1.0, 63.0, 6.0, 3.0, 70.0, 12.0, 5.0, 77.0, 18.0,
        ],
        value: 664.8204500,
        constant: 0.0,
    };
    case("HS118", n, &h, &f, &rows, expect)
}
