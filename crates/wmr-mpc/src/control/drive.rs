//! What the controller sends to the robot's drive: wheel torques (the
//! paper's output), wheel-speed set-points, or a body twist (`cmd_vel`).
//!
//! Every controller of the bench computes wheel torques `tau` for the
//! measured state. A velocity-controlled drive takes set-points instead: the
//! controller then integrates its own planned motion over the period `h`,
//! with its model's wheel accelerations under `tau`,
//!
//! ```text
//! nu' = (S'MS)^-1 (tau - S'(M S' nu + V)),     nu* = nu + h nu'
//! ```
//!
//! and sends the wheel speeds `nu*` the robot should have at the end of the
//! period, or their twist `(v*, w*)` ([`twist_of_wheel_speeds`]). For the
//! linearizing controllers `nu'` is exactly the `Phi^-1 (v - Phi' nu)` of
//! the law, so the set-point carries the planned output acceleration `v`.

use nalgebra::Vector2;

use super::odometry::twist_of_wheel_speeds;
use crate::model::{RobotModel, RobotState};

/// Which command the controller outputs (`[controller] output`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum OutputMode {
    /// Wheel torques (N m), the paper's. Default.
    #[default]
    Torque,
    /// Wheel-speed set-points (rad/s) for a velocity-controlled drive.
    WheelSpeed,
    /// Body twist `(v, w)` (m/s, rad/s) of `base_link`, as `cmd_vel`.
    Twist,
}

impl OutputMode {
    /// The name used in scenario files.
    pub fn as_str(self) -> &'static str {
        match self {
            OutputMode::Torque => "torque",
            OutputMode::WheelSpeed => "wheel-speed",
            OutputMode::Twist => "twist",
        }
    }

    /// Whether the mode needs a velocity-controlled drive.
    pub fn is_velocity(self) -> bool {
        self != OutputMode::Torque
    }
}

/// The command for the drive, in the controller's output mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DriveCommand {
    /// Wheel torques (N m).
    Torque {
        /// Right wheel.
        right: f64,
        /// Left wheel.
        left: f64,
    },
    /// Wheel-speed set-points (rad/s).
    WheelSpeed {
        /// Right wheel.
        right: f64,
        /// Left wheel.
        left: f64,
    },
    /// Body twist of `base_link`.
    Twist {
        /// Forward speed (m/s).
        v: f64,
        /// Yaw rate (rad/s).
        w: f64,
    },
}

impl DriveCommand {
    /// The two numbers of the command, in its own units: `(right, left)`
    /// or `(v, w)`.
    pub fn values(&self) -> Vector2<f64> {
        match *self {
            DriveCommand::Torque { right, left } | DriveCommand::WheelSpeed { right, left } => {
                Vector2::new(right, left)
            }
            DriveCommand::Twist { v, w } => Vector2::new(v, w),
        }
    }

    /// The mode of the command.
    pub fn mode(&self) -> OutputMode {
        match self {
            DriveCommand::Torque { .. } => OutputMode::Torque,
            DriveCommand::WheelSpeed { .. } => OutputMode::WheelSpeed,
            DriveCommand::Twist { .. } => OutputMode::Twist,
        }
    }
}

/// One step's command in every form: the torques the controller computed
/// and the set-points they integrate to (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoints {
    /// Wheel torques `(tau_r, tau_l)` (N m).
    pub torque: Vector2<f64>,
    /// Wheel speeds at the end of the period `(omega_r, omega_l)` (rad/s).
    pub wheel_speed: Vector2<f64>,
    /// Their body twist `(v, w)` (m/s, rad/s).
    pub twist: Vector2<f64>,
}

impl Setpoints {
    /// The set-points of the torques `tau` at the controller's `state`, over
    /// the period `h`, on the controller's `model`.
    pub fn new(model: &RobotModel, state: &RobotState, tau: &Vector2<f64>, h: f64) -> Self {
        let wheel_speed = state.nu + model.wheel_acceleration(state, tau) * h;
        Setpoints {
            torque: *tau,
            wheel_speed,
            twist: twist_of_wheel_speeds(&wheel_speed, model.params()),
        }
    }

    /// The command of `mode`.
    pub fn command(&self, mode: OutputMode) -> DriveCommand {
        match mode {
            OutputMode::Torque => DriveCommand::Torque {
                right: self.torque[0],
                left: self.torque[1],
            },
            OutputMode::WheelSpeed => DriveCommand::WheelSpeed {
                right: self.wheel_speed[0],
                left: self.wheel_speed[1],
            },
            OutputMode::Twist => DriveCommand::Twist {
                v: self.twist[0],
                w: self.twist[1],
            },
        }
    }
}
