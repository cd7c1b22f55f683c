//! More reference shapes for the scenario suite: the lemniscate of
//! Bernoulli, a figure-eight of two tangent circles, and a rounded square.
//! The last two are piecewise analytic: position and velocity are
//! continuous, the acceleration jumps where a circle meets a circle or a
//! straight side meets an arc (the curvature does).

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Rotation2, Vector2};

use super::jet::Jet;
use super::{RefSample, Reference};

/// Lemniscate of Bernoulli `c + a (cos s, sin s cos s) / (1 + sin^2 s)`,
/// `s = w t`: starts at `c + (a, 0)` heading `+y`, crosses the centre at 45 degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lemniscate {
    /// Centre (m).
    pub center: Vector2<f64>,
    /// Half width `a` (m).
    pub amplitude: f64,
    /// Parameter rate `w` (rad/s); one figure takes `2 pi / w`.
    pub rate: f64,
}

impl Reference for Lemniscate {
    fn sample(&self, t: f64) -> RefSample {
        let s = Jet::linear(self.rate, t, 0.0);
        let (sin, cos) = (s.sin(), s.cos());
        let den = Jet::constant(1.0) + sin * sin;
        let x = cos / den * self.amplitude;
        let y = sin * cos / den * self.amplitude;
        RefSample {
            position: self.center + Vector2::new(x.v, y.v),
            velocity: Vector2::new(x.d1, y.d1),
            acceleration: Vector2::new(x.d2, y.d2),
        }
    }
}

/// Figure-eight of two circles of radius `R` touching at the origin: from
/// the origin heading `+y`, clockwise around the circle centred `(R, 0)`, then
/// counter-clockwise around the one centred `(-R, 0)`, at angular rate `w`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoCircles {
    /// Radius `R` of each circle (m).
    pub radius: f64,
    /// Angular rate `w` on each circle (rad/s, positive).
    pub rate: f64,
}

impl Reference for TwoCircles {
    fn sample(&self, t: f64) -> RefSample {
        let (r, w) = (self.radius, self.rate);
        let period = 2.0 * PI / w;
        let tau = t.rem_euclid(2.0 * period);
        let (center, theta, dir) = if tau < period {
            (Vector2::new(r, 0.0), PI - w * tau, -1.0)
        } else {
            (Vector2::new(-r, 0.0), w * (tau - period), 1.0)
        };
        let (s, c) = theta.sin_cos();
        RefSample {
            position: center + Vector2::new(r * c, r * s),
            velocity: Vector2::new(-s, c) * (dir * r * w),
            acceleration: Vector2::new(c, s) * (-r * w * w),
        }
    }
}

/// Rounded square, counter-clockwise at constant speed: four straight sides
/// of length `L` joined by quarter circles of radius `rho`, starting at the
/// middle of the bottom side heading `+x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoundedSquare {
    /// Centre (m).
    pub center: Vector2<f64>,
    /// Length of each straight side `L` (m).
    pub side: f64,
    /// Corner radius `rho` (m).
    pub corner_radius: f64,
    /// Speed along the path (m/s).
    pub speed: f64,
}

impl Reference for RoundedSquare {
    fn sample(&self, t: f64) -> RefSample {
        let (l, rho, v) = (self.side, self.corner_radius, self.speed);
        let unit = l + FRAC_PI_2 * rho;
        let s = (v * t + 0.5 * l).rem_euclid(4.0 * unit);
        let k = ((s / unit).floor() as i32).clamp(0, 3);
        let sigma = s - k as f64 * unit;
        // Side 0 (bottom) in the square's own frame, then rotated to side k.
        let (p, vel, acc) = if sigma < l {
            (
                Vector2::new(-0.5 * l + sigma, -(0.5 * l + rho)),
                Vector2::new(v, 0.0),
                Vector2::zeros(),
            )
        } else {
            let theta = -FRAC_PI_2 + (sigma - l) / rho;
            let (sn, cs) = theta.sin_cos();
            (
                Vector2::new(0.5 * l + rho * cs, -0.5 * l + rho * sn),
                Vector2::new(-sn, cs) * v,
                Vector2::new(cs, sn) * (-v * v / rho),
            )
        };
        let rot = Rotation2::new(k as f64 * FRAC_PI_2);
        RefSample {
            position: self.center + rot * p,
            velocity: rot * vel,
            acceleration: rot * acc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Velocity is the derivative of position everywhere, acceleration away
    /// from the junctions; position and velocity are continuous.
    fn check(r: &dyn Reference, junction: impl Fn(f64) -> bool) {
        let h = 1e-6;
        for i in 0..2000 {
            let t = 0.0123 * i as f64;
            let (a, b, m) = (r.sample(t - h), r.sample(t + h), r.sample(t));
            assert!(
                (b.position - a.position).norm() < 1e-4,
                "position jumps at {t}"
            );
            assert!(
                (b.velocity - a.velocity).norm() < 1e-3,
                "velocity jumps at {t}"
            );
            let dv = (b.position - a.position) / (2.0 * h);
            assert!((dv - m.velocity).amax() < 1e-5, "velocity at t = {t}");
            if !junction(t) {
                let da = (b.velocity - a.velocity) / (2.0 * h);
                assert!(
                    (da - m.acceleration).amax() < 1e-4,
                    "acceleration at t = {t}"
                );
            }
        }
    }

    #[test]
    fn lemniscate() {
        let l = Lemniscate {
            center: Vector2::new(1.0, 0.0),
            amplitude: 2.5,
            rate: 0.5,
        };
        check(&l, |_| false);
        let s = l.sample(0.0);
        assert!((s.position - Vector2::new(3.5, 0.0)).norm() < 1e-15);
        assert!(s.velocity[0].abs() < 1e-15 && s.velocity[1] > 0.0);
    }

    #[test]
    fn two_circles() {
        let c = TwoCircles {
            radius: 2.0,
            rate: 0.5,
        };
        let period = 2.0 * PI / 0.5;
        check(&c, |t| ((t / period).round() * period - t).abs() < 1e-5);
        let s = c.sample(0.0);
        assert!(s.position.norm() < 1e-15);
        assert!((s.velocity - Vector2::new(0.0, 1.0)).norm() < 1e-15);
    }

    #[test]
    fn rounded_square() {
        let q = RoundedSquare {
            center: Vector2::zeros(),
            side: 3.0,
            corner_radius: 0.5,
            speed: 1.0,
        };
        let unit = 3.0 + FRAC_PI_2 * 0.5;
        let near = |t: f64| {
            let s = (t + 1.5).rem_euclid(unit);
            s < 1e-5 || (s - 3.0).abs() < 1e-5 || (unit - s) < 1e-5
        };
        check(&q, near);
        for i in 0..500 {
            let s = q.sample(0.1 * i as f64);
            assert!((s.speed() - 1.0).abs() < 1e-12);
        }
    }
}
