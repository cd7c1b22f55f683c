//! The serde description of a reference, as written in scenario files.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::{Circle, FigureEight, Lemniscate, Line, Reference, RoundedSquare, TwoCircles};
use crate::error::{finite, positive, Error, Result};

/// A reference trajectory as a scenario names it (`kind = "circle"`, ...).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
#[non_exhaustive]
pub enum ReferenceSpec {
    /// [`Circle`]; the paper's is radius 2, rate 1, centre the origin.
    Circle {
        /// Centre (m). Default `[0, 0]`.
        #[serde(default)]
        center: [f64; 2],
        /// Radius (m). Default 2.
        #[serde(default = "two")]
        radius: f64,
        /// Angular rate (rad/s). Default 1.
        #[serde(default = "one")]
        rate: f64,
        /// Angle at `t = 0` (rad). Default 0.
        #[serde(default)]
        phase: f64,
    },
    /// [`FigureEight`].
    FigureEight {
        /// Centre (m). Default `[0, 0]`.
        #[serde(default)]
        center: [f64; 2],
        /// Half width (m). Default 2.
        #[serde(default = "two")]
        amplitude_x: f64,
        /// Loop height (m). Default 2.
        #[serde(default = "two")]
        amplitude_y: f64,
        /// Rate (rad/s). Default 0.5.
        #[serde(default = "half")]
        rate: f64,
    },
    /// [`Line`].
    Line {
        /// Position at `t = 0` (m). Default `[0, 0]`.
        #[serde(default)]
        start: [f64; 2],
        /// Velocity (m/s). Default `[1, 0]`.
        #[serde(default = "unit_x")]
        velocity: [f64; 2],
    },
    /// [`Lemniscate`] of Bernoulli.
    Lemniscate {
        /// Centre (m). Default `[0, 0]`.
        #[serde(default)]
        center: [f64; 2],
        /// Half width (m). Default 2.5.
        #[serde(default = "two_and_half")]
        amplitude: f64,
        /// Rate (rad/s). Default 0.5.
        #[serde(default = "half")]
        rate: f64,
    },
    /// [`TwoCircles`]: figure-eight of two tangent circles.
    TwoCircles {
        /// Radius of each circle (m). Default 2.
        #[serde(default = "two")]
        radius: f64,
        /// Angular rate (rad/s). Default 0.5.
        #[serde(default = "half")]
        rate: f64,
    },
    /// [`RoundedSquare`].
    RoundedSquare {
        /// Centre (m). Default `[0, 0]`.
        #[serde(default)]
        center: [f64; 2],
        /// Straight side length (m). Default 3.
        #[serde(default = "three")]
        side: f64,
        /// Corner radius (m). Default 0.5.
        #[serde(default = "half")]
        corner_radius: f64,
        /// Speed along the path (m/s). Default 1.
        #[serde(default = "one")]
        speed: f64,
    },
}

fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}
fn half() -> f64 {
    0.5
}
fn two_and_half() -> f64 {
    2.5
}
fn three() -> f64 {
    3.0
}
fn unit_x() -> [f64; 2] {
    [1.0, 0.0]
}

impl Default for ReferenceSpec {
    /// The paper's circle `(2 cos t, 2 sin t)`.
    fn default() -> Self {
        ReferenceSpec::Circle {
            center: [0.0, 0.0],
            radius: 2.0,
            rate: 1.0,
            phase: 0.0,
        }
    }
}

fn finite2(field: &str, v: [f64; 2]) -> Result<()> {
    finite(&format!("{field}[0]"), v[0])?;
    finite(&format!("{field}[1]"), v[1])
}

fn nonzero_rate(field: &str, rate: f64) -> Result<()> {
    if rate.is_finite() && rate != 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(field, rate, "must be finite and non-zero"))
    }
}

impl ReferenceSpec {
    /// Checks every value.
    pub fn validate(&self) -> Result<()> {
        match *self {
            ReferenceSpec::Circle {
                center,
                radius,
                rate,
                phase,
            } => {
                finite2("reference.center", center)?;
                positive("reference.radius", radius)?;
                nonzero_rate("reference.rate", rate)?;
                finite("reference.phase", phase)
            }
            ReferenceSpec::FigureEight {
                center,
                amplitude_x,
                amplitude_y,
                rate,
            } => {
                finite2("reference.center", center)?;
                positive("reference.amplitude_x", amplitude_x)?;
                positive("reference.amplitude_y", amplitude_y)?;
                nonzero_rate("reference.rate", rate)
            }
            ReferenceSpec::Line { start, velocity } => {
                finite2("reference.start", start)?;
                finite2("reference.velocity", velocity)
            }
            ReferenceSpec::Lemniscate {
                center,
                amplitude,
                rate,
            } => {
                finite2("reference.center", center)?;
                positive("reference.amplitude", amplitude)?;
                nonzero_rate("reference.rate", rate)
            }
            ReferenceSpec::TwoCircles { radius, rate } => {
                positive("reference.radius", radius)?;
                positive("reference.rate", rate)
            }
            ReferenceSpec::RoundedSquare {
                center,
                side,
                corner_radius,
                speed,
            } => {
                finite2("reference.center", center)?;
                positive("reference.side", side)?;
                positive("reference.corner_radius", corner_radius)?;
                positive("reference.speed", speed)
            }
        }
    }

    /// Builds the trajectory (after [`validate`](Self::validate)).
    pub fn build(&self) -> Result<Box<dyn Reference>> {
        self.validate()?;
        let v = |a: [f64; 2]| Vector2::new(a[0], a[1]);
        Ok(match *self {
            ReferenceSpec::Circle {
                center,
                radius,
                rate,
                phase,
            } => Box::new(Circle {
                center: v(center),
                radius,
                rate,
                phase,
            }),
            ReferenceSpec::FigureEight {
                center,
                amplitude_x,
                amplitude_y,
                rate,
            } => Box::new(FigureEight {
                center: v(center),
                amplitude_x,
                amplitude_y,
                rate,
            }),
            ReferenceSpec::Line { start, velocity } => Box::new(Line {
                start: v(start),
                velocity: v(velocity),
            }),
            ReferenceSpec::Lemniscate {
                center,
                amplitude,
                rate,
            } => Box::new(Lemniscate {
                center: v(center),
                amplitude,
                rate,
            }),
            ReferenceSpec::TwoCircles { radius, rate } => Box::new(TwoCircles { radius, rate }),
            ReferenceSpec::RoundedSquare {
                center,
                side,
                corner_radius,
                speed,
            } => Box::new(RoundedSquare {
                center: v(center),
                side,
                corner_radius,
                speed,
            }),
        })
    }
}
