//! The closed loop of the simulator (module docs of [`crate::sim`]).

use nalgebra::Vector2;

use std::sync::Arc;

use crate::control::odometry::wheel_speeds_of_twist;
use crate::control::{DriveCommand, Prediction, QpReport, Setpoints, Tracker};
use crate::error::Result;
use crate::feedback::FeedbackLinearization;
use crate::model::RobotState;
use crate::reference::{RefSample, Reference};

use super::{Drive, DriveInput, Plant, PlantState, Sensor, SensorNoise};

/// Everything recorded about one control step (state at the start of the step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// Time (s).
    pub t: f64,
    /// True state of the plant.
    pub state: RobotState,
    /// The odometry the controller was given (after noise and delay), as
    /// the controller's model state (centre of mass, wheel angles zero).
    pub measured: RobotState,
    /// Output point `(x_p, y_p)` (m).
    pub point: Vector2<f64>,
    /// Reference `(x_ref, y_ref)` (m).
    pub reference: Vector2<f64>,
    /// The controller's command in every form: its torques and the
    /// wheel-speed and twist set-points they integrate to.
    pub setpoints: Setpoints,
    /// Torques asked of the motors (N m): the controller's with the torque
    /// drive, the velocity drive's PI loops' at the start of the step.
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
        /// Which quantity: `"reference"`, `"command"` (the tracker refused
        /// a non-finite command), `"tracking error"`, `"commanded torque"`,
        /// `"torque"` (after saturation) at the start of step `step`, or
        /// `"state"` after integrating step `step - 1`.
        quantity: &'static str,
    },
    /// Stopped early: a plan that was to take over could not be built.
    Replan {
        /// Step index at which it was to take over.
        step: usize,
        /// Why it could not.
        reason: String,
    },
}

/// Builds a new reference when it takes over: from the step's time and the
/// old reference's sample then (see [`crate::reference::Replan::build`]).
pub type PlanBuilder = dyn Fn(f64, &RefSample) -> Result<Box<dyn Reference>> + Send + Sync;

/// A plan that replaces the tracker's reference during the run.
pub struct ScheduledPlan {
    /// It takes over at the first step whose time is at or after `at` (s),
    /// within `1e-9` of a period.
    pub at: f64,
    /// Builds it.
    pub build: Box<PlanBuilder>,
}

/// What an observer of the closed loop sees after each step.
#[derive(Clone, Copy)]
pub struct StepView<'a> {
    /// The step's record.
    pub record: &'a StepRecord,
    /// The controller's plan of the step ([`Tracker::prediction`]).
    pub prediction: Option<Prediction<'a>>,
    /// The reference the step followed (it changes at replans).
    pub reference: &'a dyn Reference,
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

/// What a closed-loop run needs besides the controller and its reference
/// (both in the [`Tracker`]).
pub struct ClosedLoop {
    /// The simulated robot.
    pub plant: Plant,
    /// Where the tracking error is measured (the plant's geometry and the
    /// scenario's output point).
    pub measure: FeedbackLinearization,
    /// Initial state.
    pub initial: RobotState,
    /// Noise of the measured odometry.
    pub noise: SensorNoise,
    /// Measurement delay (control periods).
    pub delay: usize,
    /// Control period `h` (s).
    pub dt: f64,
    /// Number of control steps.
    pub steps: usize,
    /// Plans that replace the tracker's reference during the run, in time
    /// order ([`Tracker::set_reference`]).
    pub replans: Vec<ScheduledPlan>,
}

impl ClosedLoop {
    /// Runs `tracker` in the loop; calls `observe` after each step with
    /// the step's record, the controller's plan of that step and the
    /// reference it followed ([`StepView`]), e.g. to stream a log or keep
    /// the plans of chosen steps.
    pub fn run_with(
        &self,
        tracker: &mut Tracker,
        mut observe: impl FnMut(StepView<'_>),
    ) -> Simulation {
        let mut records = Vec::with_capacity(self.steps);
        let mut sensor = Sensor::new(self.noise, self.delay, *self.plant.model().params());
        let mut plant = self.plant.initial_state(self.initial);
        let mut outcome = Outcome::Completed;
        let non_finite = |step, quantity| Outcome::NonFinite { step, quantity };
        let mut replans = self.replans.iter().peekable();
        'steps: for k in 0..self.steps {
            let t = k as f64 * self.dt;
            while let Some(plan) = replans.next_if(|p| t >= p.at - 1e-9 * self.dt) {
                let old = tracker.reference().sample(t);
                match (plan.build)(t, &old) {
                    Ok(new) => tracker.set_reference(Arc::from(new)),
                    Err(e) => {
                        outcome = Outcome::Replan {
                            step: k,
                            reason: e.to_string(),
                        };
                        break 'steps;
                    }
                }
            }
            let reference = tracker.reference().sample(t).position;
            if !reference.iter().all(|x| x.is_finite()) {
                outcome = non_finite(k, "reference");
                break;
            }
            let state = plant.robot;
            let odometry = sensor.measure(&state);
            let start = std::time::Instant::now();
            let command = tracker.compute(t, &odometry);
            let compute_us = start.elapsed().as_secs_f64() * 1e6;
            let (Ok(command), Some(step)) = (command, tracker.last_step()) else {
                outcome = non_finite(k, "command");
                break;
            };
            let (tau_cmd, tau, input) = self.drive_input(&plant, &command, &step.setpoints);
            let record = StepRecord {
                t,
                state,
                measured: step.state,
                point: self.measure.output(&state),
                reference,
                setpoints: step.setpoints,
                tau_cmd,
                tau,
                motor_torque: self.plant.delivered_torque(&plant, &tau),
                v: step.v,
                qp: step.qp,
                compute_us,
            };
            // The error first: finite positions far apart can overflow it.
            let checks = [
                ("tracking error", record.error()),
                ("commanded torque", record.tau_cmd),
                ("torque", tau),
            ];
            if let Some(&(quantity, _)) = checks
                .iter()
                .find(|(_, v)| !v.iter().all(|x| x.is_finite()))
            {
                outcome = non_finite(k, quantity);
                break;
            }
            records.push(record);
            observe(StepView {
                record: &record,
                prediction: tracker.prediction(),
                reference: tracker.reference().as_ref(),
            });
            plant = self.plant.step(t, &plant, &input, self.dt);
            if !plant.robot.is_finite() {
                outcome = non_finite(k + 1, "state");
                break;
            }
        }
        Simulation {
            records,
            outcome,
            dt: self.dt,
        }
    }

    /// Runs `tracker` in the loop.
    pub fn run(&self, tracker: &mut Tracker) -> Simulation {
        self.run_with(tracker, |_| {})
    }

    /// What the drive makes of `command`: the torques asked of the motors,
    /// the torques they pass on at the start of the step, and the input held
    /// over the period. The torque drive takes the controller's torques, the
    /// velocity drive its wheel-speed set-points (a twist converted with the
    /// robot's own geometry, as the robot's base does).
    fn drive_input(
        &self,
        plant: &PlantState,
        command: &DriveCommand,
        setpoints: &Setpoints,
    ) -> (Vector2<f64>, Vector2<f64>, DriveInput) {
        if self.plant.drive() == Drive::Torque {
            let tau = self
                .plant
                .applied_torque(&setpoints.torque, &plant.robot.nu);
            return (setpoints.torque, tau, DriveInput::Torque(tau));
        }
        let target = match *command {
            DriveCommand::Twist { v, w } => {
                wheel_speeds_of_twist(&Vector2::new(v, w), self.plant.model().params())
            }
            _ => setpoints.wheel_speed,
        };
        let (raw, tau) = self.plant.drive_torque(plant, &target);
        (raw, tau, DriveInput::WheelSpeed(target))
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::control::{OutputMode, Tracker};
    use crate::model::RobotModel;
    use crate::reference::{RefSample, Reference};
    use crate::scenario::{ControllerKind, Scenario};

    /// A reference standing still at `(x, 0)`.
    struct At(f64);

    impl Reference for At {
        fn sample(&self, _t: f64) -> RefSample {
            RefSample {
                position: Vector2::new(self.0, 0.0),
                velocity: Vector2::zeros(),
                acceleration: Vector2::zeros(),
            }
        }
    }

    /// The robot at `x_c` tracking [`At`]`(x_ref)` with `fl-mpc`, whose
    /// bounded input keeps its command finite whatever the error.
    fn run(x_c: f64, x_ref: f64) -> Simulation {
        let s = Scenario {
            duration: 0.5,
            ..Scenario::default()
        };
        let controller = s.build_controller(ControllerKind::FlMpc).unwrap();
        let model = RobotModel::new(s.robot).unwrap();
        let reference: Arc<dyn Reference> = Arc::new(At(x_ref));
        let mut tracker =
            Tracker::new(controller, model, reference, OutputMode::Torque, 0.05).unwrap();
        let mut closed_loop = s.closed_loop().unwrap();
        closed_loop.initial = RobotState::at_rest(x_c, 0.0, 0.0);
        closed_loop.run(&mut tracker)
    }

    #[test]
    fn a_tracking_error_that_overflows_stops_the_run() {
        // Both positions finite, their difference not.
        let sim = run(1.5e308, -1.5e308);
        assert_eq!(
            sim.outcome,
            Outcome::NonFinite {
                step: 0,
                quantity: "tracking error"
            }
        );
        assert!(sim.records.is_empty());
        // Far apart but finite: the run goes on.
        let sim = run(1e6, -1e6);
        assert_eq!(sim.records.len(), 10, "{:?}", sim.outcome);
    }
}
