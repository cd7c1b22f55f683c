//! QP instances of `wmr-mpc bench`, recorded from closed-loop runs of
//! `fl-mpc` on the full dynamic model: after every control step the fixed
//! data of each axis' QP (`AxisQp::problem`: `H`, `G`, soft rows, and the
//! condensed prediction it was formed from, `AxisQp::condensed`) and the
//! step's data (`AxisQp::data`: `f`, `lo`, `hi`, and the QP's initial state
//! `AxisQp::initial_state`, from which the sparse state-space form of the
//! same QP is written) are kept, in the order the controller solved them, so a replay shows each backend the real
//! sequence its warm start sees.
//!
//! This file depends on the library only: the criterion benchmark
//! `crates/wmr-mpc/benches/qp_solve.rs` includes it too.

use wmr_mpc::control::Controller;
use wmr_mpc::feedback::OutputPoint;
use wmr_mpc::model::RobotModel;
use wmr_mpc::mpc::prediction::Condensed;
use wmr_mpc::mpc::{AxisBounds, FlMpc, MpcSettings};
use wmr_mpc::qp::QpProblem;
use wmr_mpc::scenario::{ControllerKind, Scenario};

/// The two instance classes of the bench.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// (a) The paper circle with soft position bounds `|x|, |y| <= 2.3 m`
    /// and soft velocity bounds `|x'|, |y'| <= 1.9 m/s` (the reference
    /// speed is 2 m/s): output bounds active on part of the steps.
    OutputBounds,
    /// (b) The paper circle (centripetal acceleration 2 m/s^2) with
    /// `a_max = 1`, i.e. `|v_i| <= 1 m/s^2`: the input saturates on most of
    /// the horizon.
    Saturation,
}

impl Class {
    /// Both classes, in table order.
    pub const ALL: [Class; 2] = [Class::OutputBounds, Class::Saturation];

    /// Label used in tables and benchmark names.
    pub fn label(self) -> &'static str {
        match self {
            Class::OutputBounds => "a: output bounds",
            Class::Saturation => "b: input saturation",
        }
    }

    /// Short name for benchmark ids.
    pub fn id(self) -> &'static str {
        match self {
            Class::OutputBounds => "bounds",
            Class::Saturation => "saturation",
        }
    }

    /// The scenario of the class with horizon `n`, run for `duration` s.
    pub fn scenario(self, n: usize, duration: f64) -> Scenario {
        let mut s = Scenario {
            duration,
            ..Scenario::default()
        };
        let mpc = &mut s.controller.mpc;
        mpc.horizon = n;
        match self {
            Class::OutputBounds => {
                mpc.position_bounds = Some(AxisBounds {
                    x: [-2.3, 2.3],
                    y: [-2.3, 2.3],
                });
                mpc.velocity_bounds = Some(AxisBounds {
                    x: [-1.9, 1.9],
                    y: [-1.9, 1.9],
                });
            }
            Class::Saturation => mpc.a_max = 1.0,
        }
        s
    }
}

/// The data of one solve.
#[derive(Clone, Debug)]
pub struct Instance {
    /// Linear cost `f`.
    pub f: Vec<f64>,
    /// Lower bounds.
    pub lo: Vec<f64>,
    /// Upper bounds.
    pub hi: Vec<f64>,
    /// The axis' initial state `z_0` (per-axis QPs; `None` for the coupled
    /// QP): what OSQP's sparse form is built from (feature `osqp`).
    #[allow(dead_code)]
    // read only with the feature `osqp` (this file is also included by wmr-mpc's benches)
    pub z0: Option<[f64; 2]>,
}

/// The recorded QPs of one closed-loop run.
pub struct Recording {
    /// The fixed QPs solved at every step, in order: those of the two axes
    /// (0 = x, 1 = y) in box mode, the coupled QP in wheel mode.
    pub problems: Vec<QpProblem>,
    /// The condensed prediction of each problem (per-axis QPs; empty for
    /// the coupled QP): what OSQP's sparse form is built from (feature
    /// `osqp`).
    #[allow(dead_code)]
    // read only with the feature `osqp` (this file is also included by wmr-mpc's benches)
    pub condensed: Vec<Condensed>,
    /// Solves in the order of the run: step `k`, problem `p` at
    /// `k * problems.len() + p`.
    pub instances: Vec<Instance>,
}

impl Recording {
    /// The fixed QP of instance `i`.
    pub fn problem_of(&self, i: usize) -> &QpProblem {
        &self.problems[i % self.problems.len()]
    }
}

/// Runs `scenario` in closed loop with `fl-mpc` and records its QPs: the
/// measured states of the run are replayed, in order, through a fresh
/// `FlMpc` (the same sequence of solves and warm starts as in the run),
/// which copies each axis' QP data after every step.
pub fn record(scenario: &Scenario) -> wmr_mpc::Result<Recording> {
    let model = RobotModel::new(scenario.robot)?;
    let point: OutputPoint = scenario.controller.output_point;
    let settings: MpcSettings = scenario.controller.mpc;
    let mut mpc = FlMpc::new(model, point, settings)?;
    let Some([x, y]) = mpc.axes() else {
        return Err(wmr_mpc::Error::invalid(
            "controller.mpc.constraint_mode",
            "\"wheel\"",
            "the per-axis bench needs the box mode",
        ));
    };
    let problems = vec![x.problem().clone(), y.problem().clone()];
    let condensed = vec![x.condensed().clone(), y.condensed().clone()];
    let sim = scenario.simulate_with(ControllerKind::FlMpc)?;
    let reference = scenario.build_reference()?;
    let mut instances = Vec::with_capacity(2 * sim.records.len());
    for r in &sim.records {
        mpc.compute(r.t, &r.measured, reference.as_ref());
        for axis in mpc.axes().into_iter().flatten() {
            let (f, lo, hi) = axis.data();
            instances.push(Instance {
                f: f.to_vec(),
                lo: lo.to_vec(),
                hi: hi.to_vec(),
                z0: Some(axis.initial_state().into()),
            });
        }
    }
    Ok(Recording {
        problems,
        condensed,
        instances,
    })
}
