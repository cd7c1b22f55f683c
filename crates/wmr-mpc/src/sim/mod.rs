//! The closed loop: the controller drives the full dynamic model.
//!
//! Every period `h`: measure the state (through the [`Sensor`]'s noise and
//! delay), compute the torques from the measurement, saturate them in the
//! plant, integrate the reduced dynamics over `h` with the command held
//! (RK4 at `h / substeps`, with the motor lag and the disturbances of
//! [`effects`]), record the step. The plant and the controller hold
//! separate parameter sets. The controller never reads the true state; the
//! records and the tracking error use it.

pub mod effects;
mod plant;
mod sensor;

pub use effects::{Disturbances, ForcePulse, Frame, Mismatch, SensorNoise, Wheel, WheelSlip};
pub use plant::{rk4_step, Plant, PlantState};
pub use sensor::Sensor;

use nalgebra::Vector2;

use crate::control::{Controller, Prediction, QpReport};
use crate::feedback::FeedbackLinearization;
use crate::model::RobotState;
use crate::reference::Reference;

/// Everything recorded about one control step (state at the start of the step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// Time (s).
    pub t: f64,
    /// True state of the plant.
    pub state: RobotState,
    /// The state the controller was given (after noise and delay).
    pub measured: RobotState,
    /// Output point `(x_p, y_p)` (m).
    pub point: Vector2<f64>,
    /// Reference `(x_ref, y_ref)` (m).
    pub reference: Vector2<f64>,
    /// Commanded torques (N m).
    pub tau_cmd: Vector2<f64>,
    /// Torques passed on to the motors after saturation (N m): delivered
    /// as they are without motor lag.
    pub tau: Vector2<f64>,
    /// Torques the motors deliver at the start of the step (N m): `tau`
    /// without motor lag, the lag's state with it.
    pub motor_torque: Vector2<f64>,
    /// Commanded output acceleration (m/s^2; NaN if the controller has none).
    pub v: Vector2<f64>,
    /// QP statistics, if the controller solves QPs.
    pub qp: Option<QpReport>,
    /// Wall-clock time of the controller's whole `compute` call (microseconds).
    pub compute_us: f64,
}

impl StepRecord {
    /// Tracking error `point - reference` (m).
    pub fn error(&self) -> Vector2<f64> {
        self.point - self.reference
    }
}

/// How a closed-loop run ended.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Outcome {
    /// Ran for the whole duration.
    Completed,
    /// Stopped early: a quantity became NaN or infinite.
    NonFinite {
        /// Step index at which it happened.
        step: usize,
        /// Which quantity (`"state"`, `"torque"`, `"reference"`).
        quantity: &'static str,
    },
}

/// Result of a closed-loop run.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// One record per control step.
    pub records: Vec<StepRecord>,
    /// How it ended.
    pub outcome: Outcome,
    /// Control period (s).
    pub dt: f64,
}

/// What a closed-loop run needs besides the controller.
pub struct ClosedLoop<'a> {
    /// The simulated robot.
    pub plant: Plant,
    /// The reference of the output point.
    pub reference: &'a dyn Reference,
    /// Where the tracking error is measured (the plant's geometry and the
    /// scenario's output point).
    pub measure: FeedbackLinearization,
    /// Initial state.
    pub initial: RobotState,
    /// Noise of the measured state.
    pub noise: SensorNoise,
    /// Measurement delay (control periods).
    pub delay: usize,
    /// Control period `h` (s).
    pub dt: f64,
    /// Number of control steps.
    pub steps: usize,
}

impl ClosedLoop<'_> {
    /// Runs `controller` in the loop; calls `observe` after each step with
    /// the step's record and the controller's plan of that step
    /// ([`Controller::prediction`]), e.g. to stream a log or keep the plans
    /// of chosen steps.
    pub fn run_with(
        &self,
        controller: &mut dyn Controller,
        mut observe: impl FnMut(&StepRecord, Option<Prediction<'_>>),
    ) -> Simulation {
        let mut records = Vec::with_capacity(self.steps);
        let mut sensor = Sensor::new(self.noise, self.delay);
        let mut plant = self.plant.initial_state(self.initial);
        let mut outcome = Outcome::Completed;
        for k in 0..self.steps {
            let t = k as f64 * self.dt;
            let reference = self.reference.sample(t).position;
            if !reference.iter().all(|x| x.is_finite()) {
                outcome = Outcome::NonFinite {
                    step: k,
                    quantity: "reference",
                };
                break;
            }
            let state = plant.robot;
            let measured = sensor.measure(&state);
            let start = std::time::Instant::now();
            let command = controller.compute(t, &measured, self.reference);
            let compute_us = start.elapsed().as_secs_f64() * 1e6;
            let tau = self.plant.applied_torque(&command.tau, &plant.robot.nu);
            let record = StepRecord {
                t,
                state,
                measured,
                point: self.measure.output(&state),
                reference,
                tau_cmd: command.tau,
                tau,
                motor_torque: self.plant.delivered_torque(&plant, &tau),
                v: command.v,
                qp: command.qp,
                compute_us,
            };
            if !tau.iter().all(|x| x.is_finite()) {
                outcome = Outcome::NonFinite {
                    step: k,
                    quantity: "torque",
                };
                break;
            }
            records.push(record);
            observe(&record, controller.prediction());
            plant = self.plant.step(t, &plant, &tau, self.dt);
            if !plant.robot.is_finite() {
                outcome = Outcome::NonFinite {
                    step: k + 1,
                    quantity: "state",
                };
                break;
            }
        }
        Simulation {
            records,
            outcome,
            dt: self.dt,
        }
    }

    /// Runs `controller` in the loop.
    pub fn run(&self, controller: &mut dyn Controller) -> Simulation {
        self.run_with(controller, |_, _| {})
    }
}
