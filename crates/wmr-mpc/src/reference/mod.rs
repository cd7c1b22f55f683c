//! Reference trajectories for the output point: position, velocity and
//! acceleration at any time: analytic shapes, and [`Path`]s through sampled
//! points (timed, or untimed with a time law under speed, acceleration,
//! lateral-acceleration and wheel-speed limits).
//!
//! A controller reads `y*(t)`, `y*'(t)` and `y*''(t)`; the MPC reads them over
//! its whole horizon (preview). Implementations must be smooth where they are
//! sampled and cheap (they are called `N + 1` times per control step).

pub mod arc_length;
pub mod hermite;
pub mod jet;
mod lookup;
pub mod path;
#[cfg(feature = "scenario")]
mod path_spec;
mod path_table;
mod piecewise;
#[cfg(feature = "scenario")]
mod replan;
mod shapes;
#[cfg(feature = "scenario")]
mod spec;
pub mod spline;
mod suite;
pub mod time_law;

pub use path::Path;
#[cfg(feature = "scenario")]
pub use path_spec::{PathLimits, PathSource, PathSpec, ReadFile};
pub use path_table::{Column, PathTable};
#[cfg(feature = "scenario")]
pub use replan::{ReferenceSettings, Replan};
pub use shapes::{Circle, FigureEight, Line};
#[cfg(feature = "scenario")]
pub use spec::ReferenceSpec;
pub use suite::{Lemniscate, RoundedSquare, TwoCircles};
pub use time_law::{ProfilePoint, SpeedLimits, SpeedProfile, Start, WheelSpeedLimit};

use nalgebra::Vector2;

/// The reference at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefSample {
    /// Position `y*` (m).
    pub position: Vector2<f64>,
    /// Velocity `y*'` (m/s).
    pub velocity: Vector2<f64>,
    /// Acceleration `y*''` (m/s^2).
    pub acceleration: Vector2<f64>,
}

impl RefSample {
    /// Heading of the reference velocity (rad), `atan2(y', x')`.
    pub fn heading(&self) -> f64 {
        self.velocity[1].atan2(self.velocity[0])
    }

    /// Speed `|y*'|` (m/s).
    pub fn speed(&self) -> f64 {
        self.velocity.norm()
    }

    /// Turn rate of the velocity direction `(x' y'' - y' x'') / |y'|^2` (rad/s);
    /// zero when the reference is at rest.
    pub fn turn_rate(&self) -> f64 {
        let s2 = self.velocity.norm_squared();
        if s2 < 1e-12 {
            0.0
        } else {
            (self.velocity[0] * self.acceleration[1] - self.velocity[1] * self.acceleration[0]) / s2
        }
    }
}

/// A trajectory of the output point.
pub trait Reference: Send + Sync {
    /// Position, velocity and acceleration at time `t` (s).
    fn sample(&self, t: f64) -> RefSample;

    /// The samples at `t0 + j dt` for `j = 0 .. out.len()` (the MPC's
    /// preview), into `out`. The default calls [`sample`](Self::sample) at
    /// each time; a reference may do it cheaper (a circle rotates its first
    /// sample instead of evaluating `sin` and `cos` at every time).
    fn sample_grid(&self, t0: f64, dt: f64, out: &mut [RefSample]) {
        for (j, s) in out.iter_mut().enumerate() {
            *s = self.sample(t0 + j as f64 * dt);
        }
    }
}
