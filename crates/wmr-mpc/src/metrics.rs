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
//!
//! **Completed or failed**: a run counts as completed when it ran for its
//! whole duration (no NaN or infinity, [`Outcome::Completed`]), every metric
//! is finite, and its QPs failed (the controller applied its fallback
//! input) on at most [`MAX_FALLBACK_SHARE`] of the steps that solved one.
//! Otherwise [`Metrics::failure`] says why. Statistics over an empty set
//! (solve times of a controller without QPs) are `None`.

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
/// Largest share of the QP steps on which the QP may fail (the controller
/// applying its fallback input) for the run to count as completed: 10 %.
/// Beyond it the run shows the fallback law, not the controller under
/// test; a few failed solves (a transient at a bound) are tolerated.
pub const MAX_FALLBACK_SHARE: f64 = 0.1;

/// Metrics of one run (SI units; times of the solver in microseconds).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Control steps recorded.
    pub steps: usize,
    /// Whether the run completed: ran to the end, finite metrics, QP
    /// fallback within [`MAX_FALLBACK_SHARE`] (module docs).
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
    /// QP iterations per step: mean (`None` without QP steps).
    pub qp_iterations_mean: Option<f64>,
    /// Solve time per step: median (us; `None` without QP steps).
    pub solve_us_p50: Option<f64>,
    /// Solve time per step: 99th percentile (us; `None` without QP steps).
    pub solve_us_p99: Option<f64>,
    /// Solve time per step: largest (us; `None` without QP steps).
    pub solve_us_max: Option<f64>,
    /// Controller compute time per step (whole `compute` call): median (us;
    /// `None` without steps).
    pub compute_us_p50: Option<f64>,
    /// Controller compute time per step: 99th percentile (us; `None`
    /// without steps).
    pub compute_us_p99: Option<f64>,
}

/// The `p`-quantile of `values`, `p` in `[0, 1]` (clamped; NaN counts as
/// 0), by the nearest-rank definition: the `k`-th smallest value with
/// `k = max(1, ceil(p n))`, so that at least a share `p` of the values
/// lie at or below it (the median of 4 values is the 2nd, p99 of 100 the
/// 99th, the maximum is `p = 1`). `p n` is rounded to 9 digits before the
/// ceiling, so that `0.99 * 100` counts as 99 whatever its last bit.
/// Values are ordered by `f64::total_cmp` (NaN last). `None` if empty.
/// The project's one quantile: metrics, sweeps, `wmr-mpc bench` and the
/// benches use it.
pub fn percentile(values: &[f64], p: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let p = if p.is_nan() { 0.0 } else { p.clamp(0.0, 1.0) };
    let rank = ((p * v.len() as f64 * 1e9).round() / 1e9).ceil() as usize;
    Some(v[rank.clamp(1, v.len()) - 1])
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
        let t_end = r.last().map_or(0.0, |s| s.t);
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
        let mut m = Metrics {
            steps: n,
            completed: false,
            failure: match &sim.outcome {
                Outcome::Completed => None,
                Outcome::NonFinite { step, quantity } => Some(format!(
                    "{quantity} became NaN or infinite at step {step} (t = {:.4} s)",
                    *step as f64 * h
                )),
                Outcome::Replan { step, reason } => Some(format!(
                    "the plan due at step {step} (t = {:.4} s) could not be built: {reason}",
                    *step as f64 * h
                )),
            },
            rmse: rms(&err),
            max_error: max(&err),
            settling_tube: tube,
            settling_time: None,
            max_error_after_settling: None,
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
            qp_iterations_mean: (!solve.is_empty()).then(|| iterations as f64 / solve.len() as f64),
            solve_us_p50: percentile(&solve, 0.5),
            solve_us_p99: percentile(&solve, 0.99),
            solve_us_max: percentile(&solve, 1.0),
            compute_us_p50: percentile(&compute, 0.5),
            compute_us_p99: percentile(&compute, 0.99),
        };
        if m.failure.is_none() {
            m.failure = m
                .non_finite()
                .or_else(|| fallback_failure(fallback, solve.len()));
        }
        m.completed = m.failure.is_none();
        if m.completed {
            // Last index outside the tube.
            let settle_idx = match err.iter().rposition(|&e| e > tube) {
                None => Some(0),
                Some(i) if i + 1 < n => Some(i + 1),
                Some(_) => None,
            };
            if let Some(i) = settle_idx.filter(|&i| r[i].t <= t_end - SETTLE_HOLD + 1e-9) {
                m.settling_time = Some(r[i].t);
                m.max_error_after_settling = Some(max(&err[i..]));
            }
        }
        m
    }

    /// The first metric that is not finite, as a failure reason.
    fn non_finite(&self) -> Option<String> {
        let values = [
            ("rmse", self.rmse),
            ("max_error", self.max_error),
            ("rmse_last_5s", self.rmse_last_5s),
            ("max_error_last_5s", self.max_error_last_5s),
            ("iae", self.iae),
            ("ise", self.ise),
            ("itae", self.itae),
            ("torque_squared_integral", self.torque_squared_integral),
            ("peak_torque", self.peak_torque),
            ("peak_wheel_speed", self.peak_wheel_speed),
        ];
        values
            .iter()
            .find(|(_, v)| !v.is_finite())
            .map(|(name, v)| {
                format!("metric {name} = {v} is not finite (the error or torque is too large)")
            })
    }
}

/// The failure reason of `fallback` failed QP steps out of `qp_steps`, if
/// their share exceeds [`MAX_FALLBACK_SHARE`].
fn fallback_failure(fallback: usize, qp_steps: usize) -> Option<String> {
    let share = fallback as f64 / qp_steps.max(1) as f64;
    (share > MAX_FALLBACK_SHARE).then(|| {
        format!(
            "the QP failed and the fallback input was applied on {fallback} of {qp_steps} steps \
             ({:.0} %, more than the {:.0} % allowed)",
            100.0 * share,
            100.0 * MAX_FALLBACK_SHARE
        )
    })
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use super::*;
    use crate::control::{QpReport, Setpoints};
    use crate::model::RobotState;
    use crate::qp::QpStatus;
    use crate::sim::StepRecord;

    /// `n` steps of 0.1 s with tracking error `error` along x and the QP
    /// status `status(k)` of step `k` (no QP when `None`).
    fn sim(n: usize, error: f64, status: impl Fn(usize) -> Option<QpStatus>) -> Simulation {
        let state = RobotState::at_rest(0.0, 0.0, 0.0);
        let records = (0..n)
            .map(|k| StepRecord {
                t: k as f64 * 0.1,
                state,
                measured: state,
                point: Vector2::new(error, 0.0),
                reference: Vector2::zeros(),
                setpoints: Setpoints {
                    torque: Vector2::new(1.0, -1.0),
                    wheel_speed: Vector2::zeros(),
                    twist: Vector2::zeros(),
                },
                tau_cmd: Vector2::new(1.0, -1.0),
                tau: Vector2::new(1.0, -1.0),
                motor_torque: Vector2::new(1.0, -1.0),
                v: Vector2::zeros(),
                qp: status(k).map(|status| QpReport {
                    status,
                    iterations: 2,
                    active_rows: 0,
                    solve_us: k as f64,
                }),
                compute_us: 1.0,
            })
            .collect();
        Simulation {
            records,
            outcome: Outcome::Completed,
            dt: 0.1,
        }
    }

    #[test]
    fn percentile_of_nothing_is_none() {
        assert_eq!(percentile(&[], 0.5), None);
    }

    /// Nearest rank, against values worked out by hand: the `ceil(p n)`-th
    /// smallest (at least the first).
    #[test]
    fn percentile_is_the_nearest_rank() {
        let four = [3.0, 1.0, 2.0, 4.0];
        for (p, want) in [
            (0.0, 1.0),
            (0.25, 1.0),
            (0.26, 2.0),
            (0.5, 2.0),
            (0.75, 3.0),
            (0.76, 4.0),
            (1.0, 4.0),
            (-1.0, 1.0),
            (2.0, 4.0),
            (f64::NAN, 1.0),
        ] {
            assert_eq!(percentile(&four, p), Some(want), "p = {p}");
        }
        // 1..=100 shuffled: the p-quantile is 100 p for p in 1 % steps.
        let hundred: Vec<f64> = (0..100).map(|i| ((i * 37) % 100 + 1) as f64).collect();
        for (p, want) in [
            (0.5, 50.0),
            (0.9, 90.0),
            (0.95, 95.0),
            (0.99, 99.0),
            (0.999, 100.0),
        ] {
            assert_eq!(percentile(&hundred, p), Some(want), "p = {p}");
        }
        // Ten values: p99 is the largest, the median the 5th.
        let ten: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(percentile(&ten, 0.99), Some(10.0));
        assert_eq!(percentile(&ten, 0.5), Some(5.0));
        assert_eq!(percentile(&ten, 0.51), Some(6.0));
        assert_eq!(percentile(&[7.0], 0.01), Some(7.0));
        assert_eq!(percentile(&[2.0, f64::NAN, 1.0], 0.5), Some(2.0));
    }

    #[test]
    fn without_qps_the_solve_statistics_are_none() {
        let m = Metrics::of(&sim(30, 0.0, |_| None));
        assert!(m.completed, "{:?}", m.failure);
        assert_eq!(m.solve_us_p50, None);
        assert_eq!(m.solve_us_max, None);
        assert_eq!(m.qp_iterations_mean, None);
        assert_eq!(m.compute_us_p50, Some(1.0));
    }

    #[test]
    fn an_error_whose_square_overflows_fails_the_run() {
        // |e| = 1e200 is finite, |e|^2 = inf: ISE and RMSE cannot be.
        let m = Metrics::of(&sim(30, 1e200, |_| None));
        assert!(!m.completed);
        let why = m.failure.unwrap();
        assert!(why.contains("rmse") && why.contains("not finite"), "{why}");
        assert_eq!(m.settling_time, None);
    }

    #[test]
    fn qp_fallback_beyond_the_share_fails_the_run() {
        let failing = |every: usize| {
            move |k: usize| {
                Some(if k.is_multiple_of(every) {
                    QpStatus::MaxIterations
                } else {
                    QpStatus::Solved
                })
            }
        };
        // 100 QP steps: failed on 100, 20, 10 (exactly the share) and 5 of them.
        let all = Metrics::of(&sim(100, 0.0, failing(1)));
        assert!(!all.completed);
        assert!(all.failure.unwrap().contains("100 of 100 steps (100 %"));
        let many = Metrics::of(&sim(100, 0.0, failing(5)));
        assert_eq!(many.qp_fallback_steps, 20);
        assert!(!many.completed);
        for every in [10, 20] {
            let m = Metrics::of(&sim(100, 0.0, failing(every)));
            assert_eq!(m.qp_fallback_steps, 100 / every);
            assert!(m.completed, "{every}: {:?}", m.failure);
        }
        assert_eq!(all.solve_us_max, Some(99.0));
        assert_eq!(all.qp_iterations_mean, Some(2.0));
    }

    #[test]
    fn the_outcome_comes_first() {
        let mut s = sim(10, 1e200, |_| Some(QpStatus::MaxIterations));
        s.outcome = Outcome::NonFinite {
            step: 10,
            quantity: "state",
        };
        let why = Metrics::of(&s).failure.unwrap();
        assert!(
            why.starts_with("state became NaN or infinite at step 10"),
            "{why}"
        );
    }
}
