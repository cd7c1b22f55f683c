//! Tests of `verify`: the bounds on the stationarity residual against
//! residuals formed in twice the working precision, and the row tests
//! against their definitions (a child module of `verify`, in its own file).

use super::super::factor::CholeskyFactor;
use super::super::DualActiveSet;
use super::*;

/// `sum_k a_k b_k` to about twice the working precision (Ogita, Rump
/// and Oishi's Dot2: error-free products and sums).
fn dot2(a: &[f64], b: &[f64]) -> f64 {
    let (mut s, mut c) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        let p = x * y;
        let pe = x.mul_add(*y, -p);
        let t = s + p;
        let z = t - s;
        let se = (s - (t - z)) + (p - z);
        s = t;
        c += pe + se;
    }
    s + c
}

#[test]
fn the_bound_on_the_dual_paths_stationarity_holds() {
    // Random QPs with general rows (so the dual path runs), H with
    // condition numbers 1 to 1e10; the bound, wherever it is finite,
    // must cover the stationarity residual formed in twice the
    // working precision.
    let mut used = 0;
    for (case, t) in [1.0, 1e-3, 1e-6, 1e-10].iter().enumerate() {
        for seed in 0..6u64 {
            let (n, m) = (10, 16);
            let v =
                |i: usize, j: usize| (((i * 31 + j * 17) as u64 + seed * 7) as f64 * 0.61).sin();
            let b = DMatrix::from_fn(n, n, v);
            let h = &b * b.transpose() + DMatrix::identity(n, n) * *t;
            let h = (&h + h.transpose()) * 0.5;
            let g = DMatrix::from_fn(m, n, |i, j| {
                if i < n {
                    f64::from(u8::from(i == j))
                } else {
                    v(i + 50, j)
                }
            });
            let soft = (0..m)
                .map(|i| {
                    (i % 5 == 4).then_some(crate::problem::SoftPenalty {
                        linear: 2.0,
                        quadratic: if i % 2 == 0 { 0.0 } else { 1.0 },
                    })
                })
                .collect();
            let p = QpProblem {
                h: h.clone(),
                g: g.clone(),
                soft,
            };
            let settings = crate::DualActiveSetSettings {
                warm_start: false,
                ..Default::default()
            };
            let mut qp = DualActiveSet::new(&p, settings).unwrap();
            // A small cost: the rows, pushed away from 0, set the
            // multipliers, so the terms of the bound beyond the
            // unconstrained point's carry it.
            let f: Vec<f64> = (0..n).map(|i| 1e-6 * v(i + 99, 3)).collect();
            let lo: Vec<f64> = (0..m)
                .map(|i| {
                    if i < n {
                        0.5 + 0.1 * (i % 3) as f64
                    } else {
                        -50.0
                    }
                })
                .collect();
            let hi: Vec<f64> = (0..m).map(|i| if i < n { 3.0 } else { 50.0 }).collect();
            let info = crate::QpSolver::solve(&mut qp, &f, &lo, &hi);
            if info.status != crate::QpStatus::Solved || qp.ws.is_empty() {
                continue;
            }
            let umax = qp.u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let bound = qp.stationarity_bound(&f, umax);
            if !bound.is_finite() {
                continue;
            }
            used += 1;
            let mut worst: f64 = 0.0;
            for i in 0..n {
                let hrow: Vec<f64> = (0..n).map(|j| h[(i, j)]).collect();
                let grow: Vec<f64> = (0..m).map(|k| g[(k, i)]).collect();
                let mut a = hrow.clone();
                a.extend(&grow);
                a.push(1.0);
                let mut x = qp.u.clone();
                x.extend(&qp.y);
                x.push(f[i]);
                let r = dot2(&a, &x);
                let scale = 1.0 + f[i].abs() + qp.check.h_l1[i] * umax;
                worst = worst.max(r.abs() / scale);
            }
            assert!(
                worst <= bound,
                "case {case} seed {seed}: residual {worst:e} above the bound {bound:e}"
            );
        }
    }
    assert!(
        used >= 10,
        "only {used} dual-path solves with a finite bound"
    );
}

#[test]
fn the_bound_on_the_unconstrained_residual_holds() {
    // H = B B' + t I for t from 1 down to 1e-10, n = 12.
    let n = 12;
    let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
    for t in [1.0, 1e-4, 1e-7, 1e-10] {
        let h = &b * b.transpose() + DMatrix::identity(n, n) * t;
        let h = (&h + h.transpose()) * 0.5;
        let l = nalgebra::Cholesky::new(h.clone()).unwrap().l();
        let mut x = vec![0.0; n * n];
        CholeskyFactor::from_lower(&l).inverse(&mut x);
        let bound = inverse_residual_bound(&h, &x);
        let f: Vec<f64> = (0..n).map(|i| 100.0 * (i as f64 * 1.3).cos()).collect();
        let fmax = f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let u0: Vec<f64> = (0..n)
            .map(|r| -(0..n).map(|c| x[c * n + r] * f[c]).sum::<f64>())
            .collect();
        let r = &h * nalgebra::DVector::from_column_slice(&u0)
            + nalgebra::DVector::from_column_slice(&f);
        for i in 0..n {
            assert!(
                r[i].abs() <= bound[i] * fmax,
                "t = {t}, row {i}: {:e} > {:e}",
                r[i].abs(),
                bound[i] * fmax
            );
        }
    }
}

/// Random QPs whose unconstrained minimiser is the solution (wide
/// unit bounds), `H` with condition numbers 1 to 1e10 and costs whose
/// entries range from 0 to 1e3: the reported residual (the O(1) bound
/// on the stationarity) covers the relative stationarity residual
/// formed in twice the working precision, and is never below the
/// per-row bound `max_i bound_i / scale_i` (module docs) written here.
#[test]
fn the_bound_on_the_unconstrained_points_stationarity_holds() {
    let mut used = 0;
    for (case, t) in [1.0, 1e-3, 1e-6, 1e-10].iter().enumerate() {
        for seed in 0..6u64 {
            let n = 10;
            let v =
                |i: usize, j: usize| (((i * 29 + j * 13) as u64 + seed * 5) as f64 * 0.53).sin();
            let b = DMatrix::from_fn(n, n, v);
            let h = &b * b.transpose() + DMatrix::identity(n, n) * *t;
            // Odd seeds: rows of very different sizes (the extremes of
            // |H_i|_1 are far apart).
            let d = DMatrix::from_fn(n, n, |i, j| {
                let k = if seed % 2 == 1 { (i % 3) as i32 - 1 } else { 0 };
                if i == j {
                    10f64.powi(k)
                } else {
                    0.0
                }
            });
            let h = &d * h * &d;
            let h = (&h + h.transpose()) * 0.5;
            let p = QpProblem {
                h: h.clone(),
                g: DMatrix::identity(n, n),
                soft: vec![None; n],
            };
            let mut qp = DualActiveSet::new(&p, Default::default()).unwrap();
            let (lo, hi) = (vec![-1e300; n], vec![1e300; n]);
            // Entries of every size, one exactly zero: the smallest
            // scale is not at the largest `|f_i|`.
            let f: Vec<f64> = (0..n)
                .map(|i| [1e3, 0.0, 1e-8, 1.0, -30.0][i % 5] * (1.0 + v(i + 77, 1)))
                .collect();
            let info = crate::QpSolver::solve(&mut qp, &f, &lo, &hi);
            assert_eq!(
                info.status,
                crate::QpStatus::Solved,
                "case {case} seed {seed}"
            );
            assert_eq!((info.iterations, info.active_rows), (0, 0));
            let reported = qp.last_residual();
            let umax = qp.u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let (c, bd) = (&qp.check, qp.u0_bound);
            let mut worst: f64 = 0.0;
            let mut per_row: f64 = 0.0;
            for i in 0..n {
                let mut a: Vec<f64> = (0..n).map(|j| h[(i, j)]).collect();
                a.push(1.0);
                let mut x = qp.u.clone();
                x.push(f[i]);
                let scale = 1.0 + f[i].abs() + c.h_l1[i] * umax;
                worst = worst.max(dot2(&a, &x).abs() / scale);
                let bound_i =
                    c.residual_bound[i] * bd.f_scale + bd.residual + c.h_l1[i] * bd.u_error;
                per_row = per_row.max(bound_i / scale);
            }
            if !per_row.is_finite() || per_row > 1e-9 {
                continue;
            }
            used += 1;
            assert!(
                worst <= reported && per_row <= reported,
                "case {case} seed {seed}: residual {worst:e}, per-row bound {per_row:e}, \
                 reported {reported:e}"
            );
        }
    }
    assert!(used >= 12, "only {used} solves with a finite bound");
}

/// The O(1) bound of `unconstrained_stationarity` against the per-row
/// bound `max_i bound_i / scale_i` (module docs), on set-up data and
/// bound terms chosen so that each term decides in one of the cases:
/// the cost's entries, `|H_i|_1 umax`, and each term of the numerator.
#[test]
fn the_unconstrained_bound_is_never_below_the_per_row_bound() {
    let n = 4;
    let p = QpProblem {
        h: DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 2.0, 5.0, 10.0])),
        g: DMatrix::identity(n, n),
        soft: vec![None; n],
    };
    let mut qp = DualActiveSet::new(&p, Default::default()).unwrap();
    qp.check.residual_bound = vec![3e-16, 1e-16, 2e-16, 5e-17];
    qp.check.set_maxima();
    let t = 1e-12;
    // (f, f_scale, residual, u_error, u0_max)
    let cases = [
        ([0.0f64, 1e3, 1e3, 1e3], t, 0.0, 0.0, 0.0),
        ([0.0; 4], t, 0.0, 0.0, 1.0),
        ([0.0; 4], 0.0, t, 0.0, 0.0),
        ([0.0; 4], 0.0, 0.0, t, 0.0),
        ([1.0, -2.0, 0.5, 3.0], t, t, t, 0.3),
    ];
    for (k, (f, f_scale, residual, u_error, umax)) in cases.into_iter().enumerate() {
        qp.u0_bound = crate::dual_active_set::cost_basis::Bound {
            f_scale,
            residual,
            u_error,
        };
        qp.u0_max = umax;
        let c = &qp.check;
        let per_row = (0..n)
            .map(|i| {
                let bound = c.residual_bound[i] * f_scale + residual + c.h_l1[i] * u_error;
                bound / (1.0 + f[i].abs() + c.h_l1[i] * umax)
            })
            .fold(0.0f64, f64::max);
        let got = qp.unconstrained_stationarity(&f);
        assert!(
            per_row > 0.0 && got <= 1e-9,
            "case {k}: {per_row:e}, {got:e}"
        );
        assert!(
            got >= per_row,
            "case {k}: {got:e} below the per-row {per_row:e}"
        );
    }
}

/// The set-up extremes follow a new `H`: its rows' `|H_i|_1`, and no
/// a-priori bound (the residual is then formed).
#[test]
fn a_new_hessian_updates_the_extremes_of_the_bound() {
    let h = |d: [f64; 3]| DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d.to_vec()));
    let p = QpProblem {
        h: h([1.0, 2.0, 4.0]),
        g: DMatrix::identity(3, 3),
        soft: vec![None; 3],
    };
    let mut qp = DualActiveSet::new(&p, Default::default()).unwrap();
    let c = &qp.check;
    assert_eq!((c.h_l1_min, c.h_l1_max), (1.0, 4.0));
    assert!(c.residual_bound_max.is_finite() && c.residual_bound_max > 0.0);
    qp.update_hessian(&h([3.0, 0.5, 8.0])).unwrap();
    let c = &qp.check;
    assert_eq!((c.h_l1_min, c.h_l1_max), (0.5, 8.0));
    assert_eq!(c.residual_bound_max, f64::INFINITY);
    let f = [1.0, -1.0, 2.0];
    let info = crate::QpSolver::solve(&mut qp, &f, &[-1e9; 3], &[1e9; 3]);
    assert_eq!((info.status, info.iterations), (crate::QpStatus::Solved, 0));
    assert!(
        qp.last_residual() <= 1e-15,
        "formed: {:e}",
        qp.last_residual()
    );
}

/// The unconstrained try's row tests against their definitions, on
/// rows with finite, infinite and huge bounds and values inside, at,
/// within and beyond the tolerance of a bound, and far outside.
#[test]
fn the_row_tests_are_their_definitions() {
    let inf = f64::INFINITY;
    let ptol = 1e-10;
    let bounds = [-inf, -1e300, -2.0, -1.0, 0.0, 1.0, 3.0, 1e300, inf];
    // Multiples of the tolerance at the anchor (away from its edge,
    // where the two ways of rounding may differ).
    let offsets = [-1e9, -2.0, -0.5, 0.0, 0.5, 2.0, 1e9].map(|k| k * ptol);
    for &l in &bounds {
        for &h in bounds.iter().filter(|&&h| h >= l && h > -inf && l < inf) {
            let anchors = [l, h, 0.5 * (l + h), 0.0];
            for w in anchors
                .iter()
                .filter(|a| a.is_finite())
                .flat_map(|&a| offsets.map(|o| a + o * (1.0 + a.abs())))
            {
                let (tl, th) = (ptol * (1.0 + l.abs()), ptol * (1.0 + h.abs()));
                let holds = (l == -inf || w >= l - tl) && (h == inf || w <= h + th);
                let active = (l > -inf && (w - l).abs() <= tl) || (h < inf && (w - h).abs() <= th);
                let case = format!("w = {w:e}, lo = {l:e}, hi = {h:e}");
                assert_eq!(unconstrained_row_holds(w, l, h, ptol), holds, "{case}");
                if holds {
                    assert_eq!(unconstrained_row_active(w, l, h, ptol), active, "{case}");
                }
                // Clear: finite bounds, each cleared by more than its
                // tolerance.
                let clear = l > -inf && h < inf && w - l > tl && h - w > th;
                assert_eq!(unconstrained_row_clear(w, l, h, ptol), clear, "{case}");
            }
        }
    }
}

/// A clear row holds in the problem's units (the proof in
/// `unconstrained_rows`), checked at the tightest tolerance it is
/// used with, on rows of many norms and bounds, at the first values
/// that clear a bound and a few steps on.
#[test]
fn a_clear_row_holds_in_the_problems_units() {
    let ptol = CLEAR_ROW_TOLERANCE;
    let mut tried = 0;
    for k in 0..400 {
        let nu = 10f64.powf(-3.0 + 6.0 * (k as f64 * 0.618).fract()) * (1.0 + 0.01 * k as f64);
        for lo in [-7.7e6f64, -3.3, -1.0, -1e-9, 0.0, 1e-12, 0.3, 2.5, 9.9e5] {
            let hi = lo + 1.0 + lo.abs();
            let inv = 1.0 / nu;
            let (ls, hs) = (lo * inv, hi * inv);
            // The first values past each bound's tolerance, then on.
            let tl = ptol * (1.0 + ls.abs());
            let th = ptol * (1.0 + hs.abs());
            let mut w = ls + tl;
            let mut v = hs - th;
            for _ in 0..8 {
                for x in [w, v] {
                    if unconstrained_row_clear(x, ls, hs, ptol) {
                        tried += 1;
                        let gu = x * nu;
                        assert!(lo <= gu && gu <= hi, "nu {nu:e}, lo {lo:e}: {gu:e}");
                    }
                }
                w = w.next_up();
                v = v.next_down();
            }
        }
    }
    assert!(tried > 20_000, "{tried}");
}

/// Below `CLEAR_ROW_TOLERANCE` the rows are always tested in the
/// problem's units; at or above it a clear row is not (here the
/// scaled bounds are set inconsistent with the problem's on purpose,
/// so that only the test in the problem's units sees the violation).
#[test]
fn below_the_clear_row_tolerance_every_row_is_tested_in_the_problems_units() {
    let p = QpProblem {
        h: DMatrix::from_element(1, 1, 1.0),
        g: DMatrix::from_element(1, 1, 2.0),
        soft: vec![None],
    };
    for (ptol, tested) in [
        (1e-300, true),
        (0.5 * CLEAR_ROW_TOLERANCE, true),
        (1e-10, false),
    ] {
        let settings = crate::DualActiveSetSettings {
            primal_tolerance: ptol,
            ..Default::default()
        };
        let mut qp = DualActiveSet::new(&p, settings).unwrap();
        // u0 = 1: w0 = 1, G u = 2; scaled bounds [0, 2] clear it,
        // the problem's [2.5, 3] do not.
        crate::QpSolver::solve(&mut qp, &[-1.0], &[0.0], &[4.0]);
        (qp.w0[0], qp.lo_s[0], qp.hi_s[0], qp.u0_max) = (1.0, 0.0, 2.0, 1.0);
        let (ok, active, rows) = qp.unconstrained_rows(&[2.5], &[3.0]);
        assert!(ok && active == 0, "ptol {ptol:e}");
        assert_eq!(rows > 0.0, tested, "ptol {ptol:e}: residual {rows:e}");
    }
}
