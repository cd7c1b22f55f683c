//! Tracking and effort metrics of a closed-loop run.
//!
//! The tracking error is the distance `|y - y*|` between the output point and
//! the reference at each control step; integrals use the rectangle rule on
//! the control grid (`h` per step).
//!
//! **Settling time**: with `e_0` the initial error, the tube radius is
//! `max(0.05 e_0, 0.01 m)`; the settling time is the first time after which
//! the error stays inside the tube until the end of the run. It is
//! undefined (`None`) if the run ends outside the tube or entered it less
//! than [`SETTLE_HOLD`] before the end (too short to tell).

use std::collections::BTreeMap;

use serde::Serialize;

use crate::sim::{Outcome, Simulation};

/// Fraction of the initial error that defines the settling tube.
pub const TUBE_FRACTION: f64 = 0.05;
/// Smallest settling tube radius (m).
pub const TUBE_MIN: f64 = 0.01;
/// How long before the end of the run the error must have entered the tube
/// for the run to count as settled (s).
pub const SETTLE_HOLD: f64 = 1.0;

/// Metrics of one run (SI units; times of the solver in microseconds).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Control steps recorded.
    pub steps: usize,
    /// Whether the run completed (no NaN or divergence).
    pub completed: bool,
    /// Why it did not complete, if it did not.
    pub failure: Option<String>,
    /// Root-mean-square tracking error (m).
    pub rmse: f64,
    /// Largest tracking error (m).
    pub max_error: f64,
    /// Settling tube radius (m).
    pub settling_tube: f64,
    /// Settling time (s), `None` if the run never settles.
    pub settling_time: Option<f64>,
    /// Largest tracking error after the settling time (m).
    pub max_error_after_settling: Option<f64>,
    /// RMS tracking error over the last 5 s of the run (m).
    pub rmse_last_5s: f64,
    /// Largest tracking error over the last 5 s of the run (m).
    pub max_error_last_5s: f64,
    /// Integral of absolute error `int |e| dt` (m s).
    pub iae: f64,
    /// Integral of squared error `int |e|^2 dt` (m^2 s).
    pub ise: f64,
    /// Integral of time-weighted absolute error `int t |e| dt` (m s^2).
    pub itae: f64,
    /// Control effort `int (tau_r^2 + tau_l^2) dt` of the applied torques (N^2 m^2 s).
    pub torque_squared_integral: f64,
    /// Largest applied wheel torque `max |tau_i|` (N m).
    pub peak_torque: f64,
    /// Largest wheel speed `max |nu_i|` (rad/s).
    pub peak_wheel_speed: f64,
    /// Steps whose commanded torque exceeded the plant's limit (clipped).
    pub saturated_steps: usize,
    /// Steps with at least one active QP row at the solution.
    pub steps_with_active_bound: usize,
    /// Steps per QP status (worst status of the step).
    pub qp_status: BTreeMap<String, usize>,
    /// Steps on which a QP did not solve (iteration cap, numerical error,
    /// ...), so the controller applied its fallback input.
    pub qp_fallback_steps: usize,
    /// QP iterations per step: mean.
    pub qp_iterations_mean: f64,
    /// Solve time per step: median (us).
    pub solve_us_p50: f64,
    /// Solve time per step: 99th percentile (us).
    pub solve_us_p99: f64,
    /// Solve time per step: largest (us).
    pub solve_us_max: f64,
    /// Controller compute time per step (whole `compute` call): median (us).
    pub compute_us_p50: f64,
    /// Controller compute time per step: 99th percentile (us).
    pub compute_us_p99: f64,
}

/// Percentile `p` in `[0, 1]` of `values` (nearest rank on a sorted copy); 0 if empty.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let idx = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[idx]
}

impl Metrics {
    /// Computes the metrics of `sim`.
    pub fn of(sim: &Simulation) -> Metrics {
        let h = sim.dt;
        let r = &sim.records;
        let err: Vec<f64> = r.iter().map(|s| s.error().norm()).collect();
        let n = err.len();
        let e0 = err.first().copied().unwrap_or(0.0);
        let tube = (TUBE_FRACTION * e0).max(TUBE_MIN);
        let completed = sim.outcome == Outcome::Completed;
        // Last index outside the tube.
        let settle_idx = match err.iter().rposition(|&e| e > tube) {
            None => Some(0),
            Some(i) if i + 1 < n => Some(i + 1),
            Some(_) => None,
        };
        let t_end = r.last().map_or(0.0, |s| s.t);
        let settle_idx = settle_idx.filter(|&i| completed && r[i].t <= t_end - SETTLE_HOLD + 1e-9);
        let last5: Vec<f64> = r
            .iter()
            .zip(&err)
            .filter(|(s, _)| s.t >= t_end - 5.0 + 1e-9)
            .map(|(_, &e)| e)
            .collect();
        let rms = |v: &[f64]| {
            if v.is_empty() {
                0.0
            } else {
                (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
            }
        };
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        let compute: Vec<f64> = r.iter().map(|s| s.compute_us).collect();
        let mut qp_status = BTreeMap::new();
        let mut solve = Vec::new();
        let mut iterations = 0u64;
        let mut active = 0;
        let mut fallback = 0;
        for s in r {
            if let Some(q) = &s.qp {
                if !q.status.is_solved() {
                    fallback += 1;
                }
                *qp_status.entry(q.status.as_str().to_string()).or_insert(0) += 1;
                solve.push(q.solve_us);
                iterations += q.iterations as u64;
                if q.active_rows > 0 {
                    active += 1;
                }
            }
        }
        Metrics {
            steps: n,
            completed,
            failure: match &sim.outcome {
                Outcome::Completed => None,
                Outcome::NonFinite { step, quantity } => Some(format!(
                    "{quantity} became NaN or infinite at step {step} (t = {:.4} s)",
                    *step as f64 * h
                )),
            },
            rmse: rms(&err),
            max_error: max(&err),
            settling_tube: tube,
            settling_time: settle_idx.map(|i| r[i].t),
            max_error_after_settling: settle_idx.map(|i| max(&err[i..])),
            rmse_last_5s: rms(&last5),
            max_error_last_5s: max(&last5),
            iae: err.iter().sum::<f64>() * h,
            ise: err.iter().map(|e| e * e).sum::<f64>() * h,
            itae: r.iter().zip(&err).map(|(s, e)| s.t * e).sum::<f64>() * h,
            torque_squared_integral: r.iter().map(|s| s.tau.norm_squared()).sum::<f64>() * h,
            peak_torque: r.iter().map(|s| s.tau.amax()).fold(0.0, f64::max),
            peak_wheel_speed: r.iter().map(|s| s.state.nu.amax()).fold(0.0, f64::max),
            saturated_steps: r
                .iter()
                .filter(|s| (s.tau - s.tau_cmd).amax() > 1e-12 * (1.0 + s.tau_cmd.amax()))
                .count(),
            steps_with_active_bound: active,
            qp_status,
            qp_fallback_steps: fallback,
            qp_iterations_mean: if solve.is_empty() {
                0.0
            } else {
                iterations as f64 / solve.len() as f64
            },
            solve_us_p50: percentile(&solve, 0.5),
            solve_us_p99: percentile(&solve, 0.99),
            solve_us_max: max(&solve),
            compute_us_p50: percentile(&compute, 0.5),
            compute_us_p99: percentile(&compute, 0.99),
        }
    }
}
