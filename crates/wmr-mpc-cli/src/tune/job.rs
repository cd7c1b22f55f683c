//! What a tune job is: the controller, its search space (with `--param`
//! ranges), the scenarios, the budget and the criterion; read from the
//! command line or, for `--resume`, from the job file.

use anyhow::Result;
use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::tuning::criterion::Criterion;
use wmr_mpc::tuning::{Scale, SearchSpace};

use crate::UserError;

/// Largest accepted `--budget`.
pub const MAX_BUDGET: usize = 100_000;

/// A tune job.
pub struct Job {
    /// The controller.
    pub kind: ControllerKind,
    /// Its search space with the `--param` ranges applied.
    pub space: SearchSpace,
    /// The `--param` specs as given.
    pub params: Vec<String>,
    /// The tuning scenarios, resolved.
    pub scenarios: Vec<Scenario>,
    /// Largest number of trials.
    pub budget: usize,
    /// The criterion's weights.
    pub criterion: Criterion,
}

/// Parses `NAME=LOW:HIGH[:linear|log]` into `space`.
fn apply_param(space: &mut SearchSpace, spec: &str) -> Result<()> {
    let bad = |why: &str| -> anyhow::Error {
        UserError(format!(
            "--param {spec}: {why} (expected NAME=LOW:HIGH[:linear|log])"
        ))
        .into()
    };
    let (name, range) = spec.split_once('=').ok_or_else(|| bad("no '='"))?;
    let parts: Vec<&str> = range.split(':').collect();
    if parts.len() < 2 || parts.len() > 3 {
        return Err(bad("the range needs LOW:HIGH"));
    }
    let num = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| bad(&format!("{s:?} is not a number")))
    };
    let (low, high) = (num(parts[0])?, num(parts[1])?);
    let scale = match parts.get(2).map(|s| s.trim()) {
        None => None,
        Some("linear") => Some(Scale::Linear),
        Some("log") => Some(Scale::Log),
        Some(other) => return Err(bad(&format!("unknown scale {other:?}"))),
    };
    space
        .set_range(name.trim(), low, high, scale)
        .map_err(|e| UserError(format!("--param {spec}: {e}")).into())
}

impl Job {
    /// Checks and assembles a job; every error is a [`UserError`] naming
    /// the option and the value.
    pub fn new(
        kind: ControllerKind,
        params: Vec<String>,
        scenarios: Vec<Scenario>,
        budget: usize,
        criterion: Criterion,
    ) -> Result<Job> {
        if budget == 0 || budget > MAX_BUDGET {
            return Err(UserError(format!(
                "--budget = {budget}: must be between 1 and {MAX_BUDGET}"
            ))
            .into());
        }
        for (name, v) in [
            ("--clip-penalty", criterion.clip_penalty),
            ("fail_penalty", criterion.fail_penalty),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(UserError(format!("{name} = {v}: must be finite and >= 0")).into());
            }
        }
        let mut space = SearchSpace::of(kind);
        for (i, p) in params.iter().enumerate() {
            // A second range for one parameter would silently replace the
            // first.
            let name = |p: &str| p.split_once('=').map(|(n, _)| n.trim().to_string());
            if let Some(first) = params[..i]
                .iter()
                .find(|q| name(q).is_some() && name(q) == name(p))
            {
                return Err(UserError(format!(
                    "--param {p}: the parameter is already given a range (--param {first})"
                ))
                .into());
            }
            apply_param(&mut space, p)?;
        }
        space
            .validate()
            .map_err(|e| UserError(format!("search space: {e}")))?;
        if scenarios.is_empty() {
            return Err(UserError("--scenarios: no scenario given".into()).into());
        }
        for (i, s) in scenarios.iter().enumerate() {
            if scenarios[..i].iter().any(|t| t.name == s.name) {
                return Err(UserError(format!(
                    "--scenarios: {} is given twice (each scenario counts once)",
                    s.name
                ))
                .into());
            }
        }
        Ok(Job {
            kind,
            space,
            params,
            scenarios,
            budget,
            criterion,
        })
    }

    /// The job file's text.
    pub fn to_toml(&self) -> String {
        let mut t = toml::Table::new();
        t.insert("command".into(), "tune".into());
        t.insert("controller".into(), self.kind.as_str().into());
        t.insert("budget".into(), (self.budget as i64).into());
        t.insert(
            "params".into(),
            toml::Value::Array(self.params.iter().map(|p| p.as_str().into()).collect()),
        );
        t.insert("clip_penalty".into(), self.criterion.clip_penalty.into());
        t.insert("fail_penalty".into(), self.criterion.fail_penalty.into());
        t.insert(
            "scenarios".into(),
            toml::Value::Array(self.scenarios.iter().map(|s| s.to_toml().into()).collect()),
        );
        toml::to_string(&t).unwrap_or_default()
    }

    /// The job of a job file's table (written by [`Job::to_toml`]).
    pub fn from_table(t: &toml::Table) -> Result<Job> {
        let bad = |key: &str| -> anyhow::Error {
            UserError(format!("job.toml: {key} is missing or not valid")).into()
        };
        let kind: ControllerKind = t
            .get("controller")
            .and_then(|v| v.as_str())
            .ok_or_else(|| bad("controller"))?
            .parse()
            .map_err(|_| bad("controller"))?;
        let budget = t
            .get("budget")
            .and_then(|v| v.as_integer())
            .ok_or_else(|| bad("budget"))?;
        let strings = |key: &str| -> Result<Vec<String>> {
            t.get(key)
                .and_then(|v| v.as_array())
                .ok_or_else(|| bad(key))?
                .iter()
                .map(|v| v.as_str().map(String::from).ok_or_else(|| bad(key)))
                .collect()
        };
        let float = |key: &str| {
            t.get(key)
                .and_then(|v| v.as_float())
                .ok_or_else(|| bad(key))
        };
        let scenarios = strings("scenarios")?
            .iter()
            .map(|text| {
                Scenario::from_toml(text)
                    .map_err(|e| UserError(format!("job.toml: a scenario: {e}")).into())
            })
            .collect::<Result<Vec<_>>>()?;
        Job::new(
            kind,
            strings("params")?,
            scenarios,
            usize::try_from(budget).map_err(|_| bad("budget"))?,
            Criterion {
                clip_penalty: float("clip_penalty")?,
                fail_penalty: float("fail_penalty")?,
            },
        )
    }
}
