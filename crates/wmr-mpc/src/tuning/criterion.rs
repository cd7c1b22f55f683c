//! The tuning criterion: one number per setting of the parameters, lower
//! is better.
//!
//! For each tuning scenario `s` the controller runs the whole scenario in
//! closed loop, and the criterion is
//!
//! ```text
//! J = sum_s [ IAE_s + clip_penalty * clipped_s ]        every run completed
//! ```
//!
//! with `IAE_s = int |y - y*| dt` (m s) and `clipped_s` the number of
//! control steps at which the plant clipped the commanded torque
//! ([`Metrics::saturated_steps`]). A run that fails (it does not complete:
//! NaN, divergence, too many QP fallbacks; or its settings are refused; or
//! it panics) scores [`Criterion::fail_penalty`] in place of its term, so a
//! failed trial ranks behind every completed one while the search can
//! still compare it.

use std::panic::{catch_unwind, AssertUnwindSafe};

use serde::Serialize;

use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sweep::panic_message;

use super::SearchSpace;

/// The weights of the criterion (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Criterion {
    /// Added per control step with a clipped torque (m s). Default 0.01:
    /// a clipped step counts as much as a 0.2 m error held for one 0.05 s
    /// period.
    pub clip_penalty: f64,
    /// The term of a failed run (m s). Default 1000, more than any
    /// completed run of the suite scores.
    pub fail_penalty: f64,
}

impl Default for Criterion {
    fn default() -> Self {
        Criterion {
            clip_penalty: 0.01,
            fail_penalty: 1000.0,
        }
    }
}

/// What one run of a trial gave.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunScore {
    /// IAE (m s); NaN if the run did not complete.
    pub iae: f64,
    /// ITAE (m s^2); NaN if the run did not complete.
    pub itae: f64,
    /// Steps with a clipped torque.
    pub clipped: usize,
    /// Why the run failed, if it did.
    pub failure: Option<String>,
}

impl RunScore {
    /// A run that failed for `reason`.
    pub fn failed(reason: String) -> RunScore {
        RunScore {
            iae: f64::NAN,
            itae: f64::NAN,
            clipped: 0,
            failure: Some(reason),
        }
    }
}

impl Criterion {
    /// The criterion's term of one run.
    pub fn term(&self, r: &RunScore) -> f64 {
        match r.failure {
            Some(_) => self.fail_penalty,
            None => r.iae + self.clip_penalty * r.clipped as f64,
        }
    }

    /// The criterion of a trial's runs (their terms summed in order).
    pub fn total(&self, runs: &[RunScore]) -> f64 {
        runs.iter().map(|r| self.term(r)).sum()
    }
}

/// Runs `scenario` with the controller of `space` at parameter values
/// `values`; every failure, a panic included, is a failed run with its
/// reason.
pub fn run(space: &SearchSpace, scenario: &Scenario, values: &[f64]) -> RunScore {
    let s = match space.scenario(scenario, values) {
        Ok(s) => s,
        Err(e) => return RunScore::failed(format!("refused: {e}")),
    };
    score(|| s.simulate())
}

/// Scores the run `simulate` makes; a refusal or a panic is a failed run.
fn score(simulate: impl FnOnce() -> crate::Result<crate::sim::Simulation>) -> RunScore {
    match catch_unwind(AssertUnwindSafe(simulate)) {
        Err(panic) => RunScore::failed(panic_message(panic.as_ref())),
        Ok(Err(e)) => RunScore::failed(format!("refused: {e}")),
        Ok(Ok(sim)) => {
            let m = Metrics::of(&sim);
            if !m.completed || !m.iae.is_finite() {
                let why = m.failure.unwrap_or_else(|| "IAE is not finite".into());
                return RunScore::failed(why);
            }
            RunScore {
                iae: m.iae,
                itae: m.itae,
                clipped: m.saturated_steps,
                failure: None,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_is_a_failed_run_not_the_end_of_the_search() {
        let r = score(|| panic!("boom in a trial"));
        assert_eq!(r.failure.as_deref(), Some("panicked: boom in a trial"));
        assert_eq!(Criterion::default().term(&r), 1000.0);
        let s = Scenario {
            duration: 0.5,
            ..Scenario::default()
        };
        let ok = score(|| s.simulate());
        assert!(ok.failure.is_none() && ok.iae > 0.0, "{ok:?}");
    }
}
