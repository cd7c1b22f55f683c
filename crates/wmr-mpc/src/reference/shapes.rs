//! Analytic reference shapes.

use nalgebra::Vector2;

use super::{RefSample, Reference};

/// Circle `c + R (cos(w t + p), sin(w t + p))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Centre (m).
    pub center: Vector2<f64>,
    /// Radius `R` (m).
    pub radius: f64,
    /// Angular rate `w` (rad/s); negative runs clockwise.
    pub rate: f64,
    /// Angle at `t = 0` (rad).
    pub phase: f64,
}

impl Reference for Circle {
    fn sample(&self, t: f64) -> RefSample {
        let a = self.rate * t + self.phase;
        let (s, c) = a.sin_cos();
        let (r, w) = (self.radius, self.rate);
        RefSample {
            position: self.center + Vector2::new(r * c, r * s),
            velocity: Vector2::new(-r * w * s, r * w * c),
            acceleration: Vector2::new(-r * w * w * c, -r * w * w * s),
        }
    }

    /// Rotates the unit vector of the first time by `w dt` per sample: one
    /// `sin_cos` for the whole grid (the rounding grows by about one unit in
    /// the last place per sample).
    fn sample_grid(&self, t0: f64, dt: f64, out: &mut [RefSample]) {
        let (s0, c0) = (self.rate * t0 + self.phase).sin_cos();
        let (sd, cd) = (self.rate * dt).sin_cos();
        let (r, w) = (self.radius, self.rate);
        let (mut s, mut c) = (s0, c0);
        for sample in out.iter_mut() {
            *sample = RefSample {
                position: self.center + Vector2::new(r * c, r * s),
                velocity: Vector2::new(-r * w * s, r * w * c),
                acceleration: Vector2::new(-r * w * w * c, -r * w * w * s),
            };
            (s, c) = (s * cd + c * sd, c * cd - s * sd);
        }
    }
}

/// Smooth figure-eight (lemniscate of Gerono)
/// `c + (A_x sin(w t), A_y sin(w t) cos(w t))`: crosses itself at the centre,
/// one loop each side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FigureEight {
    /// Centre (m).
    pub center: Vector2<f64>,
    /// Half width `A_x` (m).
    pub amplitude_x: f64,
    /// Amplitude `A_y` (m); the loops are `A_y` high.
    pub amplitude_y: f64,
    /// Rate `w` (rad/s); one full figure takes `2 pi / w`.
    pub rate: f64,
}

impl Reference for FigureEight {
    fn sample(&self, t: f64) -> RefSample {
        let w = self.rate;
        let (s, c) = (w * t).sin_cos();
        let (s2, c2) = (2.0 * w * t).sin_cos();
        let (ax, ay) = (self.amplitude_x, 0.5 * self.amplitude_y);
        RefSample {
            position: self.center + Vector2::new(ax * s, ay * s2),
            velocity: Vector2::new(ax * w * c, 2.0 * ay * w * c2),
            acceleration: Vector2::new(-ax * w * w * s, -4.0 * ay * w * w * s2),
        }
    }
}

/// Straight line `p_0 + u t` at constant velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// Position at `t = 0` (m).
    pub start: Vector2<f64>,
    /// Constant velocity (m/s).
    pub velocity: Vector2<f64>,
}

impl Reference for Line {
    fn sample(&self, t: f64) -> RefSample {
        RefSample {
            position: self.start + self.velocity * t,
            velocity: self.velocity,
            acceleration: Vector2::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Velocity and acceleration are the derivatives of position (central
    /// differences).
    fn check_derivatives(r: &dyn Reference) {
        let h = 1e-5;
        for i in 0..50 {
            let t = 0.37 * i as f64;
            let (a, b, m) = (r.sample(t - h), r.sample(t + h), r.sample(t));
            let dv = (b.position - a.position) / (2.0 * h);
            let da = (b.velocity - a.velocity) / (2.0 * h);
            assert!((dv - m.velocity).amax() < 1e-7, "velocity at t = {t}");
            assert!(
                (da - m.acceleration).amax() < 1e-7,
                "acceleration at t = {t}"
            );
        }
    }

    #[test]
    fn derivatives_are_consistent() {
        check_derivatives(&Circle {
            center: Vector2::new(0.5, -1.0),
            radius: 2.0,
            rate: 1.0,
            phase: 0.3,
        });
        check_derivatives(&FigureEight {
            center: Vector2::zeros(),
            amplitude_x: 3.0,
            amplitude_y: 2.0,
            rate: 0.4,
        });
        check_derivatives(&Line {
            start: Vector2::new(1.0, 2.0),
            velocity: Vector2::new(1.0, -0.5),
        });
    }

    #[test]
    fn paper_circle_values() {
        let c = Circle {
            center: Vector2::zeros(),
            radius: 2.0,
            rate: 1.0,
            phase: 0.0,
        };
        let s = c.sample(0.0);
        assert_eq!(s.position, Vector2::new(2.0, 0.0));
        assert_eq!(s.velocity, Vector2::new(0.0, 2.0));
        assert_eq!(s.acceleration, Vector2::new(-2.0, 0.0));
        assert!((s.turn_rate() - 1.0).abs() < 1e-15);
    }

    /// The circle's rotated grid is its samples at the grid's times.
    #[test]
    fn the_circle_grid_is_its_samples() {
        for (rate, phase, t0, dt) in [
            (1.0, 0.0, 0.0, 0.05),
            (-1.6, 2.0, 17.35, 0.05),
            (0.3, -1.0, 1e4, 0.01),
        ] {
            let c = Circle {
                center: Vector2::new(0.5, -1.0),
                radius: 2.0,
                rate,
                phase,
            };
            let mut grid = [c.sample(0.0); 51];
            c.sample_grid(t0, dt, &mut grid);
            for (j, g) in grid.iter().enumerate() {
                let s = c.sample(t0 + j as f64 * dt);
                // Rounding of the rotation, and of the time t0 + j dt (up
                // to |w| t0 eps in the angle).
                let tol = 1e-14 * (1.0 + (rate * t0).abs()) * (1.0 + j as f64);
                assert!((g.position - s.position).amax() < 2.0 * tol, "{j}");
                assert!((g.velocity - s.velocity).amax() < 4.0 * tol, "{j}");
                assert!((g.acceleration - s.acceleration).amax() < 8.0 * tol, "{j}");
            }
        }
    }
}
