//! A planar curve through points, parametrized by its arc length.
//!
//! The points `p_i` get the chord-length parameter `lambda_i = sum |p_k -
//! p_{k-1}|` and the cubic spline `gamma(lambda)` through
//! them ([`spline`](super::spline)). Its arc length
//! `s(lambda) = int |gamma'|` is tabulated on a fine grid (each spline
//! interval cut into equal cells in `lambda`, five-point Gauss-Legendre per
//! cell: exact for polynomials up to degree 9, and `|gamma'|`, the square
//! root of a quartic without zeros, is smooth on a cell). The inverse `lambda(s)`
//! is the quintic Hermite interpolant of `lambda`, `lambda' = 1 / m` and
//! `lambda'' = -m' / m^3` (`m = |gamma'|`, `m' = gamma' . gamma'' / m`) at
//! the grid nodes, so `lambda(s)` is twice continuously differentiable and
//! `gamma(lambda(s))` is C2 in `s` with `|d gamma / ds| = 1` to the
//! interpolation error (`O(cell^6)`, below `1e-9` on the grid used).
//!
//! Derivatives in `s` by the chain rule:
//! `d gamma/ds = gamma' lambda'`, `d^2 gamma/ds^2 = gamma'' lambda'^2 +
//! gamma' lambda''`; curvature `kappa = (gamma' x gamma'') / m^3`.

use nalgebra::Vector2;

use super::lookup::IntervalIndex;
use super::piecewise::{quintic_hermite, CurvePoint};
use super::spline::Spline;

/// Why no curve fits the points ([`ArcLengthCurve::new`]): the caller,
/// which knows where the points came from (a file's rows, slices), says
/// where in its message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum NoCurve {
    /// The spline or its length is not finite (the chord length, m).
    Overflow(f64),
    /// The spline turns back on itself (a cusp) between points `i` and
    /// `i + 1` (0-based).
    Cusp(usize),
}

/// About this many grid cells over the whole curve (and at least
/// [`MIN_CELLS_PER_INTERVAL`] per spline interval).
pub(crate) const GRID_CELLS: usize = 4000;
/// Fewest grid cells per spline interval.
const MIN_CELLS_PER_INTERVAL: usize = 2;
/// Smallest accepted `|gamma'|` relative to its mean (1 for a chord-length
/// parametrization): below, the spline nearly stops and turns back (a cusp).
const MIN_PARAMETER_SPEED: f64 = 1e-3;

/// Gauss-Legendre nodes and weights on `[-1, 1]`, five points.
const GAUSS: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// One node of the arc-length grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GridNode {
    /// Arc length `s` (m).
    pub s: f64,
    /// Spline parameter `lambda`.
    pub lambda: f64,
    /// The spline interval the cell starting here lies in (the last for the
    /// final node).
    pub interval: usize,
    /// Signed curvature (1/m).
    pub curvature: f64,
}

/// The curve `gamma(s)`, `s` in `[0, L]`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ArcLengthCurve {
    spline: Spline,
    nodes: Vec<GridNode>,
    /// Arc length of the nodes, and their lookup.
    arc: Vec<f64>,
    index: IntervalIndex,
    /// Per cell: `lambda = sum c_k (s - s_j)^k`.
    inverse: Vec<[f64; 6]>,
}

impl ArcLengthCurve {
    /// The curve through `points` (at least two, consecutive ones distinct,
    /// finite: checked by the caller). Fails when the spline overflows or
    /// has a cusp.
    pub fn new(points: &[Vector2<f64>]) -> Result<ArcLengthCurve, NoCurve> {
        let mut knots = Vec::with_capacity(points.len());
        knots.push(0.0);
        for w in points.windows(2) {
            knots.push(knots[knots.len() - 1] + (w[1] - w[0]).norm());
        }
        let spline = Spline::not_a_knot(&knots, points);
        let total = knots[knots.len() - 1];
        if !spline.is_finite() || !total.is_finite() {
            return Err(NoCurve::Overflow(total));
        }
        // Nodes uniform in lambda within each interval.
        let mut lambdas = Vec::new();
        let mut intervals = Vec::new();
        for i in 0..spline.intervals() {
            let (a, b) = (knots[i], knots[i + 1]);
            let cells =
                ((GRID_CELLS as f64 * (b - a) / total).ceil() as usize).max(MIN_CELLS_PER_INTERVAL);
            for q in 0..cells {
                lambdas.push(a + (b - a) * q as f64 / cells as f64);
                intervals.push(i);
            }
        }
        lambdas.push(total);
        intervals.push(spline.intervals() - 1);
        let at: Vec<CurvePoint> = lambdas
            .iter()
            .zip(&intervals)
            .map(|(&l, &i)| spline.eval_on(i, l))
            .collect();
        let min_speed = at.iter().map(|p| p.d1.norm()).fold(f64::INFINITY, f64::min);
        if min_speed < MIN_PARAMETER_SPEED {
            let worst = at
                .iter()
                .position(|p| p.d1.norm() == min_speed)
                .unwrap_or(0);
            return Err(NoCurve::Cusp(intervals[worst]));
        }
        let mut nodes = Vec::with_capacity(lambdas.len());
        let mut s = 0.0;
        for j in 0..lambdas.len() {
            if j > 0 {
                let i = intervals[j - 1];
                s += length_on(
                    &|l| spline.eval_on(i, l).d1.norm(),
                    lambdas[j - 1],
                    lambdas[j],
                );
            }
            let p = at[j];
            nodes.push(GridNode {
                s,
                lambda: lambdas[j],
                interval: intervals[j],
                curvature: curvature(&p),
            });
        }
        let inverse = (0..nodes.len() - 1)
            .map(|j| {
                let h = nodes[j + 1].s - nodes[j].s;
                let (d0, e0) = inverse_derivatives(&at[j]);
                let (d1, e1) = inverse_derivatives(&at[j + 1]);
                quintic_hermite(nodes[j].lambda, d0, e0, nodes[j + 1].lambda, d1, e1, h)
            })
            .collect();
        let arc: Vec<f64> = nodes.iter().map(|n| n.s).collect();
        Ok(ArcLengthCurve {
            spline,
            nodes,
            index: IntervalIndex::new(&arc),
            arc,
            inverse,
        })
    }

    /// Total arc length `L` (m).
    pub fn length(&self) -> f64 {
        self.nodes[self.nodes.len() - 1].s
    }

    /// The grid nodes, `s` from 0 to `L`.
    pub fn nodes(&self) -> &[GridNode] {
        &self.nodes
    }

    /// The spline knots (chord-length parameters of the points).
    pub fn knots(&self) -> &[f64] {
        self.spline.knots()
    }

    /// Signed curvature at spline parameter `lambda` on interval `i`.
    pub fn curvature_at(&self, i: usize, lambda: f64) -> f64 {
        curvature(&self.spline.eval_on(i, lambda))
    }

    /// Position, unit tangent `d gamma/ds` and `d^2 gamma/ds^2` at arc
    /// length `s` (clamped to `[0, L]`): an `O(1)` lookup, no allocation.
    pub fn eval(&self, s: f64) -> CurvePoint {
        let s = s.clamp(0.0, self.length());
        let j = self.index.interval(&self.arc, s);
        let c = &self.inverse[j];
        let u = s - self.arc[j];
        let lambda = c[0] + u * (c[1] + u * (c[2] + u * (c[3] + u * (c[4] + u * c[5]))));
        let dl = c[1] + u * (2.0 * c[2] + u * (3.0 * c[3] + u * (4.0 * c[4] + u * 5.0 * c[5])));
        let ddl = 2.0 * c[2] + u * (6.0 * c[3] + u * (12.0 * c[4] + u * 20.0 * c[5]));
        let g = self.spline.eval_on(self.nodes[j].interval, lambda);
        CurvePoint {
            value: g.value,
            d1: g.d1 * dl,
            d2: g.d2 * (dl * dl) + g.d1 * ddl,
        }
    }
}

/// `int_a^b speed`, five-point Gauss-Legendre (the arc length of a curve
/// piece of that parameter speed).
pub(crate) fn length_on(speed: &dyn Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    half * GAUSS
        .iter()
        .map(|&(x, w)| w * speed(mid + half * x))
        .sum::<f64>()
}

/// Signed curvature `(gamma' x gamma'') / |gamma'|^3`.
fn curvature(p: &CurvePoint) -> f64 {
    let m = p.d1.norm();
    (p.d1[0] * p.d2[1] - p.d1[1] * p.d2[0]) / (m * m * m)
}

/// `d lambda / ds = 1 / m` and `d^2 lambda / ds^2 = -m' / m^3` at a point
/// of the spline (`m = |gamma'|`, `m' = gamma' . gamma'' / m`).
fn inverse_derivatives(p: &CurvePoint) -> (f64, f64) {
    let m = p.d1.norm();
    let dm = p.d1.dot(&p.d2) / m;
    (1.0 / m, -dm / (m * m * m))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle_points(radius: f64, n: usize, turns: f64) -> Vec<Vector2<f64>> {
        (0..=n)
            .map(|i| {
                let a = turns * std::f64::consts::TAU * i as f64 / n as f64;
                Vector2::new(radius * a.cos(), radius * a.sin())
            })
            .collect()
    }

    /// On points of a circle the curve has the circle's length and
    /// curvature, unit speed in `s`, and the circle's centripetal
    /// acceleration `1 / R` in `s`.
    #[test]
    fn circle_length_curvature_unit_speed() {
        let c = ArcLengthCurve::new(&circle_points(2.0, 64, 1.0)).unwrap();
        let l = 4.0 * std::f64::consts::PI;
        assert!(
            (c.length() - l).abs() < 1e-5,
            "length {} vs {l}",
            c.length()
        );
        for k in 0..=997 {
            let s = c.length() * k as f64 / 997.0;
            let p = c.eval(s);
            assert!(
                (p.d1.norm() - 1.0).abs() < 1e-9,
                "speed {} at s = {s}",
                p.d1.norm()
            );
            assert!(p.d1.dot(&p.d2).abs() < 1e-7, "d2 normal to d1 at s = {s}");
            // Curvature: 1e-3 inside, 1e-2 in the end intervals (an
            // O(h^2) error of the chord-length parameter there).
            let end = s < 0.2 || s > c.length() - 0.2;
            let tol = if end { 1e-2 } else { 1e-3 };
            assert!(
                (p.d2.norm() - 0.5).abs() < tol,
                "|d2| {} at s = {s}",
                p.d2.norm()
            );
            assert!((p.value.norm() - 2.0).abs() < 1e-5);
        }
        for n in c.nodes() {
            let end = n.s < 0.2 || n.s > c.length() - 0.2;
            let tol = if end { 1e-2 } else { 1e-3 };
            assert!((n.curvature - 0.5).abs() < tol, "curvature {}", n.curvature);
        }
    }

    /// `d1`, `d2` are the derivatives of the position in `s` (central
    /// differences), across grid cells and spline knots.
    #[test]
    fn derivatives_in_arc_length() {
        let pts: Vec<Vector2<f64>> = [
            (0.0, 0.0),
            (1.0, 0.2),
            (2.5, 1.5),
            (2.0, 3.0),
            (0.5, 3.2),
            (-1.0, 2.0),
        ]
        .iter()
        .map(|&(x, y)| Vector2::new(x, y))
        .collect();
        let c = ArcLengthCurve::new(&pts).unwrap();
        let h = 1e-5;
        for k in 1..400 {
            let s = c.length() * k as f64 / 400.0;
            let (a, b, m) = (c.eval(s - h), c.eval(s + h), c.eval(s));
            assert!(((b.value - a.value) / (2.0 * h) - m.d1).amax() < 1e-8);
            assert!(((b.d1 - a.d1) / (2.0 * h) - m.d2).amax() < 1e-6);
        }
        // The curve passes through the points.
        for (p, &lambda) in pts.iter().zip(c.knots()) {
            let i = c.nodes().iter().position(|n| n.lambda == lambda).unwrap();
            assert!((c.eval(c.nodes()[i].s).value - p).amax() < 1e-9);
        }
    }

    /// Points that fold back on themselves make a cusp: refused.
    #[test]
    fn cusp_is_refused() {
        let pts = [
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(0.0, 0.0),
        ];
        assert_eq!(ArcLengthCurve::new(&pts), Err(NoCurve::Cusp(1)));
    }
}
