//! Sampled path references: a timed path (`t, x, y`, e.g. a planner's
//! trajectory or a recorded one) or an untimed one (`x, y`, waypoints or a
//! planner's geometric path) that gets the fastest time law under limits.
//!
//! Both interpolate their points: the points are where the robot must be
//! (waypoints, samples of a trajectory), and both curves are C2, since the
//! reference acceleration is fed forward into the torque (Akima or monotone
//! cubics, only C1, would make it jump). A smoothing spline would trade
//! passing through the points for a parameter to choose; the inputs here
//! are plans, not noisy measurements.
//!
//! - An **untimed** path is the cubic spline with not-a-knot ends through
//!   the points in chord length ([`spline`](super::spline), with the error
//!   derivation), reparametrized by arc length
//!   ([`arc_length`](super::arc_length)) and run along by the time law of
//!   [`time_law`](super::time_law). For waypoints the shape is what counts:
//!   the cubic spline is the classic interpolant of waypoints (the natural
//!   one is the interpolant of least `int S''^2`, a linearized bending
//!   energy), and not-a-knot ends need no end slopes the points do not
//!   give, where the natural spline forces zero curvature at the ends.
//! - A **timed** path is the C2 quintic Hermite interpolant `(x(t), y(t))`
//!   through the samples, its derivatives at the knots from local fits of
//!   degree 6 ([`hermite`](super::hermite), with the error derivation). For
//!   samples of a trajectory the accuracy of the acceleration is what
//!   counts: the quintic's error is `O(h^4)` against the cubic spline's
//!   `O(h^2)`. Measured on the paper's circle sampled at 10 Hz, in the
//!   closed loop with the paper's weights: the cubic spline puts the output
//!   point 1.0 mm from the analytic run (0.4 mm of it a steady bias: the
//!   MPC samples the acceleration on and half-way between knots), the
//!   quintic 0.6 micrometres (the unit test `timed_interpolant_in_the_closed_loop`).
//!
//! The price of interpolation: between sparse, irregular points an
//! interpolant can overshoot (it is not shape preserving), so points should
//! be spaced evenly enough for the turns they describe.
//!
//! Outside its time span the reference rests: at the first point before
//! the start, at the last point after the end, with zero velocity and
//! acceleration. An untimed path starts and ends at rest and is C2 in time
//! throughout (started at a speed `u_0 > 0` it jumps from rest to `u_0` at
//! its start time, where a new plan takes over from a moving robot); a
//! timed path is C2 between its first and last time and jumps to rest
//! outside unless its samples start and end at rest.
//!
//! Sampling costs two or three binary searches (`O(log n)`) and a few
//! polynomial evaluations, and allocates nothing.

use nalgebra::Vector2;

use super::arc_length::{length_on, ArcLengthCurve};
use super::hermite::QuinticHermite;
use super::path_table::{check_values, Column, Locator};
use super::time_law::{along, SpeedLimits, SpeedProfile, Start};
use super::{RefSample, Reference};
use crate::error::{Error, Result};

/// A path reference through sampled points (see the [module docs](self)).
///
/// ```
/// use wmr_mpc::reference::{Path, PathTable, Reference, SpeedLimits, Start};
///
/// // Waypoints with a time law: from rest at t = 0 to rest at the end.
/// let limits = SpeedLimits { speed: 0.8, ..SpeedLimits::default() };
/// let path = Path::untimed(&[0.0, 2.0, 3.0, 3.0], &[0.0, 0.0, 1.0, 3.0], None, &limits)?;
/// let r = path.sample(2.0); // position, velocity, acceleration at t = 2 s
/// assert!(r.speed() <= 0.8 + 1e-9);
/// let profile = path.profile().unwrap(); // arc length, speed, time: for a figure
/// assert!(profile.samples(0.1).iter().all(|p| p.speed <= 0.8 + 1e-9));
///
/// // A new plan from the current state: at t = 5 s, moving at 0.5 m/s.
/// let start = Start { time: 5.0, speed: 0.5, heading: None };
/// let next = Path::untimed_from(&[3.0, 3.0, 1.0], &[3.0, 5.0, 6.0], None, &limits, start)?;
/// assert!((next.sample(5.0).speed() - 0.5).abs() < 1e-12);
///
/// // A timed path from a CSV text (t, x, y).
/// let table = PathTable::from_csv("t,x,y\n0,0,0\n1,1,0\n2,2,0.5\n", "plan.csv")?;
/// let timed = table.to_path(&limits, Start::default())?;
/// assert_eq!(timed.end_time(), 2.0);
/// # Ok::<(), wmr_mpc::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    shape: Shape,
}

#[derive(Clone, Debug, PartialEq)]
enum Shape {
    /// The interpolant in time, and its arc length.
    Timed { spline: QuinticHermite, length: f64 },
    /// The curve in arc length and its time law.
    Untimed {
        curve: ArcLengthCurve,
        profile: Box<SpeedProfile>,
    },
}

fn same_lengths(named: &[(&str, usize)]) -> Result<()> {
    let (first, n) = named[0];
    match named.iter().find(|&&(_, m)| m != n) {
        None => Ok(()),
        Some(&(name, m)) => Err(Error::Inconsistent {
            fields: format!("{first}, {name}"),
            reason: format!("{first} has {n} values, {name} {m}"),
        }),
    }
}

impl Path {
    /// The timed path through `(t[i], x[i], y[i])`: at least two points,
    /// finite values, `t` strictly increasing.
    pub fn timed(t: &[f64], x: &[f64], y: &[f64]) -> Result<Path> {
        same_lengths(&[("t", t.len()), ("x", x.len()), ("y", y.len())])?;
        let get = |c: Column| match c {
            Column::T => Some(t),
            Column::X => Some(x),
            Column::Y => Some(y),
            Column::Speed => None,
        };
        check_values(&[Column::T, Column::X, Column::Y], &get, Locator::Slices)?;
        let points = points(x, y);
        let spline = QuinticHermite::quintic_hermite(t, &points);
        let length = t
            .windows(2)
            .enumerate()
            .map(|(i, w)| length_on(&|u| spline.eval_on(i, u).d1.norm(), w[0], w[1]))
            .sum::<f64>();
        if !spline.is_finite() || !length.is_finite() {
            return Err(Error::Inconsistent {
                fields: "t, x, y".into(),
                reason: "the spline through the points overflows".into(),
            });
        }
        Ok(Path {
            shape: Shape::Timed { spline, length },
        })
    }

    /// The untimed path through `(x[i], y[i])` with the fastest time law
    /// under `limits`, from rest at `t = 0` (see [`Path::untimed_from`]).
    pub fn untimed(
        x: &[f64],
        y: &[f64],
        speed: Option<&[f64]>,
        limits: &SpeedLimits,
    ) -> Result<Path> {
        Path::untimed_from(x, y, speed, limits, Start::default())
    }

    /// The untimed path through `(x[i], y[i])` (at least two points, finite,
    /// consecutive points distinct), with optional speed caps `speed[i]`
    /// at the points (m/s, positive; linear in between), and the fastest
    /// time law under `limits` that leaves the first point at `start.time`
    /// with speed `start.speed` and stops at the last point. Fails when the
    /// path cannot be followed from that speed within the limits.
    pub fn untimed_from(
        x: &[f64],
        y: &[f64],
        speed: Option<&[f64]>,
        limits: &SpeedLimits,
        start: Start,
    ) -> Result<Path> {
        let mut lengths = vec![("x", x.len()), ("y", y.len())];
        if let Some(s) = speed {
            lengths.push(("speed", s.len()));
        }
        same_lengths(&lengths)?;
        let get = |c: Column| match c {
            Column::T => None,
            Column::X => Some(x),
            Column::Y => Some(y),
            Column::Speed => speed,
        };
        let columns: &[Column] = if speed.is_some() {
            &[Column::X, Column::Y, Column::Speed]
        } else {
            &[Column::X, Column::Y]
        };
        check_values(columns, &get, Locator::Slices)?;
        limits.validate("limits")?;
        let curve = ArcLengthCurve::new(&points(x, y))
            .map_err(|why| Locator::Slices.no_curve(why, x, y))?;
        let profile = Box::new(SpeedProfile::new(&curve, speed, limits, start)?);
        Ok(Path {
            shape: Shape::Untimed { curve, profile },
        })
    }

    /// Whether the path follows given times (else a time law).
    pub fn is_timed(&self) -> bool {
        matches!(self.shape, Shape::Timed { .. })
    }

    /// Time the path leaves its first point (s).
    pub fn start_time(&self) -> f64 {
        match &self.shape {
            Shape::Timed { spline, .. } => spline.knots()[0],
            Shape::Untimed { profile, .. } => profile.start_time(),
        }
    }

    /// Time the path reaches its last point (s).
    pub fn end_time(&self) -> f64 {
        match &self.shape {
            Shape::Timed { spline, .. } => spline.knots()[spline.knots().len() - 1],
            Shape::Untimed { profile, .. } => profile.end_time(),
        }
    }

    /// Arc length of the path (m).
    pub fn length(&self) -> f64 {
        match &self.shape {
            Shape::Timed { length, .. } => *length,
            Shape::Untimed { curve, .. } => curve.length(),
        }
    }

    /// The time law of an untimed path (arc length, speed and time, and the
    /// limit curve, e.g. for a figure); `None` for a timed path.
    pub fn profile(&self) -> Option<&SpeedProfile> {
        match &self.shape {
            Shape::Timed { .. } => None,
            Shape::Untimed { profile, .. } => Some(profile),
        }
    }
}

pub(crate) fn points(x: &[f64], y: &[f64]) -> Vec<Vector2<f64>> {
    x.iter().zip(y).map(|(&x, &y)| Vector2::new(x, y)).collect()
}

impl Reference for Path {
    fn sample(&self, t: f64) -> RefSample {
        let rest = |position| RefSample {
            position,
            velocity: Vector2::zeros(),
            acceleration: Vector2::zeros(),
        };
        match &self.shape {
            Shape::Timed { spline, .. } => {
                let knots = spline.knots();
                if t.is_nan() || t < knots[0] {
                    return rest(spline.eval_on(0, knots[0]).value);
                }
                let n = spline.intervals();
                if t > knots[n] {
                    return rest(spline.eval_on(n - 1, knots[n]).value);
                }
                let p = spline.eval(t);
                RefSample {
                    position: p.value,
                    velocity: p.d1,
                    acceleration: p.d2,
                }
            }
            Shape::Untimed { curve, profile } => {
                let (position, velocity, acceleration) = along(curve, &profile.sample(t));
                RefSample {
                    position,
                    velocity,
                    acceleration,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::spline::Spline;
    use super::*;

    #[test]
    fn timed_path_rests_outside_its_times() {
        let p = Path::timed(&[1.0, 2.0, 3.0], &[0.0, 1.0, 2.0], &[0.0, 0.0, 1.0]).unwrap();
        let before = p.sample(0.5);
        assert_eq!(before.position, Vector2::new(0.0, 0.0));
        assert_eq!(before.velocity, Vector2::zeros());
        let after = p.sample(9.0);
        assert!((after.position - Vector2::new(2.0, 1.0)).amax() < 1e-15);
        assert_eq!(after.acceleration, Vector2::zeros());
        assert!((p.sample(2.0).position - Vector2::new(1.0, 0.0)).amax() < 1e-15);
        assert_eq!((p.start_time(), p.end_time()), (1.0, 3.0));
        assert!(p.is_timed() && p.profile().is_none());
    }

    /// Why a timed path is a quintic: the paper's circle sampled at 10 Hz,
    /// in the closed loop of `Scenario::default()`, through the cubic
    /// not-a-knot spline and through the path. Measured: the cubic's output
    /// point is up to 1.0e-3 m from the analytic run's (a 0.4 mm steady
    /// part), the path's 5.7e-7 m.
    #[test]
    fn timed_interpolant_in_the_closed_loop() {
        struct Cubic(Spline);
        impl Reference for Cubic {
            fn sample(&self, t: f64) -> RefSample {
                let k = self.0.knots();
                let i = k.partition_point(|&x| x <= t).clamp(1, k.len() - 1) - 1;
                let p = self.0.eval_on(i, t);
                RefSample {
                    position: p.value,
                    velocity: p.d1,
                    acceleration: p.d2,
                }
            }
        }
        let t: Vec<f64> = (0..=320).map(|k| k as f64 * 0.1).collect();
        let (x, y): (Vec<f64>, Vec<f64>) =
            t.iter().map(|&t| (2.0 * t.cos(), 2.0 * t.sin())).unzip();
        let scenario = crate::scenario::Scenario::default();
        let run = |r: std::sync::Arc<dyn Reference>| {
            let mut tracker = scenario.tracker().unwrap();
            tracker.set_reference(r);
            scenario.closed_loop().unwrap().run(&mut tracker).records
        };
        let analytic = scenario.simulate().unwrap().records;
        let apart = |r: std::sync::Arc<dyn Reference>| {
            run(r)
                .iter()
                .zip(&analytic)
                .map(|(a, b)| (a.point - b.point).norm())
                .fold(0.0, f64::max)
        };
        let cubic = apart(std::sync::Arc::new(Cubic(Spline::not_a_knot(
            &t,
            &points(&x, &y),
        ))));
        let quintic = apart(std::sync::Arc::new(Path::timed(&t, &x, &y).unwrap()));
        assert!(cubic > 0.9e-3, "cubic {cubic:e} m");
        assert!(quintic < 1e-6, "quintic {quintic:e} m");
    }

    #[test]
    fn slice_errors_name_the_index() {
        let e = Path::timed(&[0.0, 1.0], &[0.0], &[0.0, 1.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("t has 2 values, x 1"), "{e}");
        let e = Path::timed(&[0.0, 0.0], &[0.0, 1.0], &[0.0, 1.0])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("t[1] = 0: times must be strictly increasing"),
            "{e}"
        );
        let l = SpeedLimits::default();
        let e = Path::untimed(&[0.0, 1.0, 1.0], &[0.0, 1.0, 1.0], None, &l)
            .unwrap_err()
            .to_string();
        assert!(e.contains("point 2 = (1, 1): repeats"), "{e}");
        let e = Path::untimed(&[0.0], &[0.0], None, &l)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at least 2"), "{e}");
        let e = Path::untimed(&[0.0, 1.0], &[0.0, 0.0], Some(&[1.0, -1.0]), &l)
            .unwrap_err()
            .to_string();
        assert!(e.contains("speed[1] = -1"), "{e}");
        let bad = SpeedLimits { speed: 0.0, ..l };
        let e = Path::untimed(&[0.0, 1.0], &[0.0, 0.0], None, &bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("limits.speed = 0"), "{e}");
    }
}
