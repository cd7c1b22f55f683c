//! What a robot measures: the pose of `base_link` and its wheel speeds (or
//! body twist), and the conversion to the model's coordinates.
//!
//! Frames follow ROS REP 103: `base_link` sits at the axle midpoint `P_0`,
//! x forward, y left; the pose is that of `base_link` in the world (`odom`)
//! frame. The dynamic model's coordinates are those of the centre of mass
//! `P_c`, a distance `d` ahead of `P_0` on the body's x axis, so
//!
//! ```text
//! x_c = x + d cos(yaw),   y_c = y + d sin(yaw),   phi = yaw
//! ```
//!
//! and back. The wheel speeds `nu = (omega_r, omega_l)` and the body twist
//! `(v, w)` of `base_link` (forward speed of `P_0`, yaw rate) are related by
//!
//! ```text
//! v = r (omega_r + omega_l) / 2,   w = r (omega_r - omega_l) / (2 b)
//! omega_r = (v + b w) / r,         omega_l = (v - b w) / r
//! ```
//!
//! The wheel angles do not enter any controller (the model is invariant in
//! them): a state built from odometry has them at zero.

use nalgebra::{Vector2, Vector5};

use crate::model::{RobotParams, RobotState};

/// A planar pose: position (m) and heading (rad) of a frame in the world frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose2 {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading, counter-clockwise from the world x axis (rad).
    pub yaw: f64,
}

/// How the robot reports its motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Wheel speeds from the encoders (rad/s).
    WheelSpeeds {
        /// Right wheel.
        right: f64,
        /// Left wheel.
        left: f64,
    },
    /// Body twist of `base_link`, as in `nav_msgs/Odometry`.
    Twist {
        /// Forward speed (m/s).
        v: f64,
        /// Yaw rate (rad/s).
        w: f64,
    },
}

/// One odometry measurement: the `base_link` pose and the robot's motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Odometry {
    /// Pose of `base_link` (the axle midpoint) in the world frame.
    pub pose: Pose2,
    /// Wheel speeds or body twist.
    pub motion: Motion,
}

impl Odometry {
    /// The odometry of `state` (model coordinates) for a robot with
    /// parameters `params`, reporting wheel speeds.
    pub fn of_state(state: &RobotState, params: &RobotParams) -> Self {
        let (s, c) = state.phi().sin_cos();
        Odometry {
            pose: Pose2 {
                x: state.q[0] - params.d * c,
                y: state.q[1] - params.d * s,
                yaw: state.phi(),
            },
            motion: Motion::WheelSpeeds {
                right: state.nu[0],
                left: state.nu[1],
            },
        }
    }

    /// The same measurement reporting the body twist instead of wheel speeds.
    pub fn with_twist(self, params: &RobotParams) -> Self {
        let twist = twist_of_wheel_speeds(&self.wheel_speeds(params), params);
        Odometry {
            motion: Motion::Twist {
                v: twist[0],
                w: twist[1],
            },
            ..self
        }
    }

    /// Wheel speeds `(omega_r, omega_l)` (rad/s), converted from the twist
    /// if that is what was measured.
    pub fn wheel_speeds(&self, params: &RobotParams) -> Vector2<f64> {
        match self.motion {
            Motion::WheelSpeeds { right, left } => Vector2::new(right, left),
            Motion::Twist { v, w } => wheel_speeds_of_twist(&Vector2::new(v, w), params),
        }
    }

    /// The model state (centre-of-mass coordinates, wheel angles zero) of a
    /// robot with parameters `params`.
    pub fn to_state(&self, params: &RobotParams) -> RobotState {
        let Pose2 { x, y, yaw } = self.pose;
        let (s, c) = yaw.sin_cos();
        RobotState {
            q: Vector5::new(x + params.d * c, y + params.d * s, yaw, 0.0, 0.0),
            nu: self.wheel_speeds(params),
        }
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        let motion = match self.motion {
            Motion::WheelSpeeds { right, left } => [right, left],
            Motion::Twist { v, w } => [v, w],
        };
        [self.pose.x, self.pose.y, self.pose.yaw]
            .iter()
            .chain(&motion)
            .all(|x| x.is_finite())
    }
}

/// Body twist `(v, w)` of wheel speeds `nu` (module docs).
pub fn twist_of_wheel_speeds(nu: &Vector2<f64>, params: &RobotParams) -> Vector2<f64> {
    Vector2::new(
        0.5 * params.r * (nu[0] + nu[1]),
        params.c() * (nu[0] - nu[1]),
    )
}

/// Wheel speeds `(omega_r, omega_l)` of the body twist `(v, w)` (module docs).
pub fn wheel_speeds_of_twist(twist: &Vector2<f64>, params: &RobotParams) -> Vector2<f64> {
    let (v, w) = (twist[0], twist[1]);
    Vector2::new((v + params.b * w) / params.r, (v - params.b * w) / params.r)
}
