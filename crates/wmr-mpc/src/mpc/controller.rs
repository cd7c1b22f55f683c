//! The paper's controller: feedback linearization plus one MPC per axis
//! (`constraint_mode = "box"`), or one coupled MPC of both axes with wheel
//! limits (`"wheel"`, [`CoupledQp`]).

use std::time::Instant;

use nalgebra::Vector2;

use super::axis::{AxisQp, AxisRef};
use super::coupled::CoupledQp;
use super::limits::ConstraintMode;
use super::observer::Observer;
use super::settings::MpcSettings;
use crate::control::{Command, Controller, Prediction, QpReport};
use crate::error::Result;
use crate::feedback::{FeedbackLinearization, OutputPoint};
use crate::model::{RobotModel, RobotState};
use crate::reference::{RefSample, Reference};

/// Feedback-linearization MPC (`fl-mpc`): set up once, then [`Controller::compute`]
/// every period `h` without allocating.
pub struct FlMpc {
    law: FeedbackLinearization,
    settings: MpcSettings,
    qps: Qps,
    samples: Vec<RefSample>,
    refs: Vec<AxisRef>,
    observer: Option<Observer>,
    plan: Plan,
}

/// The last step's plan: inputs `v_0 .. v_{N-1}` and the output positions
/// `y_0 .. y_N` they give on the double integrators.
struct Plan {
    t0: Option<f64>,
    inputs: Vec<Vector2<f64>>,
    outputs: Vec<Vector2<f64>>,
}

impl Plan {
    /// Rolls the double integrators `y'' = v` out exactly (zero-order hold)
    /// from `(y, y')` under `self.inputs`.
    fn roll_out(&mut self, t0: f64, h: f64, mut y: Vector2<f64>, mut y_dot: Vector2<f64>) {
        self.t0 = Some(t0);
        self.outputs[0] = y;
        for (v, out) in self.inputs.iter().zip(&mut self.outputs[1..]) {
            y += y_dot * h + v * (0.5 * h * h);
            y_dot += v * h;
            *out = y;
        }
    }
}

/// The QPs of the constraint mode.
enum Qps {
    /// One per axis.
    Box(Box<[AxisQp; 2]>),
    /// Both axes coupled by the wheel rows.
    Wheel(Box<CoupledQp>),
}

impl FlMpc {
    /// Builds the controller for the robot `model` (the controller's own
    /// parameter set), output point `point` and `settings`.
    pub fn new(model: RobotModel, point: OutputPoint, settings: MpcSettings) -> Result<Self> {
        settings.validate("controller.mpc")?;
        let law = FeedbackLinearization::new(model, point)?;
        let n = settings.horizon;
        Ok(FlMpc {
            law,
            qps: match settings.constraint_mode {
                ConstraintMode::Box => Qps::Box(Box::new([
                    AxisQp::new(&settings, 0)?,
                    AxisQp::new(&settings, 1)?,
                ])),
                ConstraintMode::Wheel => Qps::Wheel(Box::new(CoupledQp::new(&settings, law)?)),
            },
            settings,
            samples: vec![
                RefSample {
                    position: Vector2::zeros(),
                    velocity: Vector2::zeros(),
                    acceleration: Vector2::zeros(),
                };
                n + 1
            ],
            refs: vec![AxisRef::default(); n + 1],
            observer: settings
                .observer
                .map(|o| Observer::new(model, &o, settings.dt)),
            plan: Plan {
                t0: None,
                inputs: vec![Vector2::zeros(); n],
                outputs: vec![Vector2::zeros(); n + 1],
            },
        })
    }

    /// The linearizing law.
    pub fn law(&self) -> &FeedbackLinearization {
        &self.law
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The per-axis QPs (`constraint_mode = "box"`; x then y), as last
    /// updated; `None` in wheel mode, which has one coupled QP instead
    /// ([`Self::coupled`]).
    pub fn axes(&self) -> Option<&[AxisQp; 2]> {
        match &self.qps {
            Qps::Box(axes) => Some(&**axes),
            Qps::Wheel(_) => None,
        }
    }

    /// The coupled QP (`constraint_mode = "wheel"`), as last updated.
    pub fn coupled(&self) -> Option<&CoupledQp> {
        match &self.qps {
            Qps::Box(_) => None,
            Qps::Wheel(qp) => Some(qp),
        }
    }

    /// Commanded output acceleration `v` for `state` at `t` and the QP report.
    pub fn output_acceleration(
        &mut self,
        t: f64,
        state: &RobotState,
        reference: &dyn Reference,
    ) -> (Vector2<f64>, QpReport) {
        let h = self.settings.dt;
        reference.sample_grid(t, h, &mut self.samples);
        let axes = match &mut self.qps {
            Qps::Box(axes) => axes,
            Qps::Wheel(qp) => {
                // The row update belongs to the QP's work of the step.
                let start = Instant::now();
                qp.update(t, state, &self.samples);
                let (v, info) = qp.solve();
                let report = QpReport {
                    status: info.status,
                    iterations: info.iterations,
                    active_rows: info.active_rows,
                    solve_us: start.elapsed().as_secs_f64() * 1e6,
                };
                self.plan.inputs.copy_from_slice(qp.planned_inputs());
                let (y, y_dot) = (self.law.output(state), self.law.output_velocity(state));
                self.plan.roll_out(t, h, y, y_dot);
                return (v, report);
            }
        };
        let y = self.law.output(state);
        let y_dot = self.law.output_velocity(state);
        let mut v = Vector2::zeros();
        let mut report = QpReport {
            status: crate::qp::QpStatus::Solved,
            iterations: 0,
            active_rows: 0,
            solve_us: 0.0,
        };
        for (i, axis) in axes.iter_mut().enumerate() {
            for (r, s) in self.refs.iter_mut().zip(&self.samples) {
                *r = AxisRef {
                    p: s.position[i],
                    v: s.velocity[i],
                    a: s.acceleration[i],
                };
            }
            axis.update(Vector2::new(y[i], y_dot[i]), &self.refs);
            let start = Instant::now();
            let (vi, info) = axis.solve(&self.refs);
            report.solve_us += start.elapsed().as_secs_f64() * 1e6;
            v[i] = vi;
            axis.write_plan(&self.refs, i, &mut self.plan.inputs);
            report.status = report.status.max(info.status);
            report.iterations += info.iterations;
            report.active_rows += info.active_rows;
        }
        self.plan.roll_out(t, h, y, y_dot);
        (v, report)
    }
}

impl Controller for FlMpc {
    fn name(&self) -> &'static str {
        "fl-mpc"
    }

    fn reset(&mut self) {
        // Rebuilding the backends would allocate; a cold start is enough.
        match &mut self.qps {
            Qps::Box(axes) => axes.iter_mut().for_each(AxisQp::reset),
            Qps::Wheel(qp) => qp.reset(),
        }
        if let Some(o) = &mut self.observer {
            o.reset();
        }
        self.plan.t0 = None;
    }

    fn prediction(&self) -> Option<Prediction<'_>> {
        Some(Prediction {
            t0: self.plan.t0?,
            dt: self.settings.dt,
            outputs: &self.plan.outputs,
            inputs: &self.plan.inputs,
        })
    }

    fn compute(&mut self, t: f64, state: &RobotState, reference: &dyn Reference) -> Command {
        let Some(mut observer) = self.observer.take() else {
            let (v, report) = self.output_acceleration(t, state, reference);
            return Command {
                tau: self.law.torque(state, &v),
                v,
                qp: Some(report),
            };
        };
        // With the observer: the MPC and the law act on the estimate of
        // the current state, and the torque cancels the estimated disturbance.
        let estimate = observer.update(state);
        if let Qps::Wheel(qp) = &mut self.qps {
            // The torque rows bound the law's torque plus the compensation.
            qp.set_torque_bias(observer.compensation());
        }
        let (v, report) = self.output_acceleration(t, &estimate, reference);
        let tau = self.law.torque(&estimate, &v) + observer.compensation();
        observer.commanded(&tau);
        self.observer = Some(observer);
        Command {
            tau,
            v,
            qp: Some(report),
        }
    }
}
