//! The coupled two-axis QP of `constraint_mode = "wheel"` in `wmr-mpc bench`.
//!
//! The instances are the control steps of the shipped scenario
//! `fast-circle-wheel` (N = 20: 40 variables, 80 rows of wheel torque and
//! motor envelope; the torque limit binds on the transient, 10 s): the
//! closed loop runs once with `fl-mpc`, then its measured states are fed
//! in order to a [`CoupledQp`], which gives each step's QP data. On this
//! circle the rows are built once, on the first steps (the reference's
//! heading changes along the horizon then never move), so the QP is primed
//! by one pass over the steps and [`CoupledQp::reset`] (which forgets the
//! warm start and the previous solution, not the rows) before anything is
//! recorded or timed: every backend sees one fixed `G`, and the one-off
//! row build at start-up is not in the times. A scenario whose rows are
//! rebuilt after that is refused.
//!
//! Two kinds of rows are timed: the whole QP work of a control step as
//! `fl-mpc` does it ([`CoupledQp::update`], which predicts the trajectory
//! and forms the bounds, plus [`CoupledQp::solve`] with the dual
//! active-set solver), and each backend's solve of the recorded QPs, as
//! for the per-axis QPs.

use std::time::Instant;

use wmr_mpc::feedback::FeedbackLinearization;
use wmr_mpc::model::{RobotModel, RobotState};
use wmr_mpc::mpc::{CoupledQp, MpcSettings};
use wmr_mpc::reference::RefSample;
use wmr_mpc::scenario::{ControllerKind, Scenario};

use super::instances::{Instance, Recording};
use super::timing::quantile;

/// The shipped scenario the instances come from.
pub const SCENARIO: &str = "fast-circle-wheel";

/// One control step: time, measured state, reference samples over the horizon.
pub struct Step {
    t: f64,
    state: RobotState,
    samples: Vec<RefSample>,
}

/// The recorded steps and QPs of one closed loop in wheel mode.
pub struct CoupledRecording {
    /// The coupled QP of every step (one problem) and each step's data.
    pub recording: Recording,
    steps: Vec<Step>,
    settings: MpcSettings,
    law: FeedbackLinearization,
}

/// Runs [`SCENARIO`] for `duration` s and records its steps and QPs.
pub fn record(duration: f64) -> anyhow::Result<CoupledRecording> {
    let mut scenario = Scenario::preset(SCENARIO)?;
    scenario.duration = duration;
    let settings = scenario.controller.mpc;
    let model = RobotModel::new(scenario.robot)?;
    let point = scenario.controller.output_point;
    let law = FeedbackLinearization::new(model, point)?;
    let reference = scenario.build_reference()?;
    let sim = scenario.simulate_with(ControllerKind::FlMpc)?;
    let steps: Vec<Step> = sim
        .records
        .iter()
        .map(|r| (r.t, r.measured))
        .map(|(t, state)| Step {
            t,
            state,
            samples: (0..=settings.horizon)
                .map(|j| reference.sample(t + j as f64 * settings.dt))
                .collect(),
        })
        .collect();
    let mut qp = primed(&steps, &settings, law)?;
    let problem = qp.problem().clone();
    let mut instances = Vec::with_capacity(steps.len());
    for (k, s) in steps.iter().enumerate() {
        qp.update(s.t, &s.state, &s.samples);
        anyhow::ensure!(
            qp.refreshed_rows() == 0,
            "{SCENARIO}: rows rebuilt at step {k}; the replay needs a fixed G"
        );
        let (f, lo, hi) = qp.data();
        instances.push(Instance {
            f: f.to_vec(),
            lo: lo.to_vec(),
            hi: hi.to_vec(),
            z0: None,
        });
        qp.solve();
    }
    Ok(CoupledRecording {
        recording: Recording {
            problems: vec![problem],
            condensed: Vec::new(),
            instances,
        },
        steps,
        settings,
        law,
    })
}

/// A [`CoupledQp`] after one pass over `steps` and a reset (module docs).
fn primed(
    steps: &[Step],
    settings: &MpcSettings,
    law: FeedbackLinearization,
) -> anyhow::Result<CoupledQp> {
    let mut qp = CoupledQp::new(settings, law)?;
    for s in steps {
        qp.update(s.t, &s.state, &s.samples);
        qp.solve();
    }
    qp.reset();
    Ok(qp)
}

impl CoupledRecording {
    /// The fastest time (ns) of each step's [`CoupledQp::update`] plus
    /// [`CoupledQp::solve`] over `replays` replays, a freshly primed QP per
    /// replay.
    pub fn step_times(&self, replays: usize) -> anyhow::Result<(Vec<f64>, usize)> {
        let mut times = vec![f64::INFINITY; self.steps.len()];
        let mut done = 0;
        while done < replays {
            let mut qp = primed(&self.steps, &self.settings, self.law)?;
            for (time, s) in times.iter_mut().zip(&self.steps) {
                let t0 = Instant::now();
                qp.update(s.t, &s.state, &s.samples);
                let out = qp.solve();
                let ns = t0.elapsed().as_nanos() as f64;
                std::hint::black_box(out);
                *time = time.min(ns);
            }
            done += 1;
        }
        Ok((times, done))
    }
}

/// The `p`-quantile of `times_ns` (us) over the instances where `active`.
pub fn quantile_us_where(times_ns: &[f64], active: &[bool], p: f64) -> f64 {
    let picked: Vec<f64> = times_ns
        .iter()
        .zip(active)
        .filter(|(_, a)| **a)
        .map(|(t, _)| *t)
        .collect();
    quantile(&picked, p) * 1e-3
}

#[cfg(test)]
mod tests {
    use super::super::timing::{dual_active_set_unshifted, exact_solutions, measure_all, Build};
    use super::*;

    #[test]
    fn the_recorded_wheel_mode_qps_replay_exactly() {
        let rec = record(1.0).unwrap();
        let r = &rec.recording;
        assert_eq!(r.instances.len(), 20);
        assert_eq!(r.problems.len(), 1);
        let p = &r.problems[0];
        assert_eq!((p.num_variables(), p.num_rows()), (40, 80));
        let exact = exact_solutions(r).unwrap();
        assert_eq!(exact.by_clarabel, 0, "a cold solve failed the KKT check");
        // The torque limit binds from the start of this transient.
        assert!(exact.active.iter().all(|a| *a));
        let m = measure_all(r, &[Build::Dense(dual_active_set_unshifted)], &exact.u, 1).unwrap();
        let m = &m[0];
        assert!(m.not_solved.is_empty(), "{:?}", m.not_solved);
        assert!(m.max_error < 1e-9, "{}", m.max_error);
        assert!(m.max_kkt < 1e-9, "{}", m.max_kkt);
        let (times, reps) = rec.step_times(1).unwrap();
        assert_eq!((times.len(), reps), (20, 1));
        assert!(times.iter().all(|t| t.is_finite() && *t > 0.0));
        assert!(quantile_us_where(&times, &exact.active, 0.5) > 0.0);
    }
}
