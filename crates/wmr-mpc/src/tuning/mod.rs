//! Tuning a controller's settings on closed-loop runs: what may be tuned
//! ([`SearchSpace`], one per [`ControllerKind`]), how a setting is scored
//! ([`criterion`]) and how the search goes ([`search`]). `wmr-mpc tune`
//! runs it in parallel and writes the trials; docs/tuning.md gives the
//! commands and the results.
//!
//! # Search spaces
//!
//! Each controller declares its tunable parameters: the key in its
//! `[controller.*]` table (an element of an array key is written
//! `r[1]`), a range `[low, high]`, a scale and what the parameter costs.
//! The search works in the unit cube: coordinate `u` in `[0, 1]` maps to
//! `low + u (high - low)` (linear scale) or `low (high/low)^u` (log scale),
//! rounded for an integer parameter (a horizon).
//!
//! # Cheapest wins
//!
//! Among the trials whose criterion is within [`TIE`] (1 %) of the best,
//! the chosen one is the cheapest ([`SearchSpace::cost`]): first the least
//! computation (the sum of the unit coordinates of the [`Cost::Compute`]
//! parameters, a horizon), then the softest gains (the same sum over the
//! [`Cost::Stiffness`] parameters), then the lower criterion, then the
//! earlier trial. The same rule applies to every controller.

pub mod criterion;
pub mod search;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::scenario::{ControllerKind, ControllerSettings, Scenario};

/// The tuning scenarios of the shipped defaults (suite scenarios): every
/// controller was tuned on these five, the whole suite but `fast-circle`.
///
/// Tuned on `paper-circle` and `figure-eight` alone, the defaults failed
/// out of sample (pure-pursuit's diverged on `line-offset`, `lemniscate`
/// and `rounded-square`: IAE 383, 189 and 203 m s), so the other shapes
/// of the suite (a straight line from an offset, a lemniscate, corners)
/// are tuned on too. `fast-circle` drives the robot beyond the torque
/// envelope on purpose (a stress test): tuning on it would trade tracking
/// everywhere else for its saturation, so it stays the out-of-sample check.
pub const SCENARIOS: &[&str] = &[
    "paper-circle",
    "figure-eight",
    "line-offset",
    "lemniscate",
    "rounded-square",
];

/// Criterion tolerance of the "cheapest wins" tie-break (relative).
pub const TIE: f64 = 0.01;

/// How a parameter's range is searched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scale {
    /// Uniform in the value.
    Linear,
    /// Uniform in the logarithm of the value (needs `low > 0`).
    Log,
}

impl Scale {
    /// `linear` or `log`.
    pub fn as_str(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
}

/// What a larger value of a parameter costs (for the tie-break).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Cost {
    /// Larger means more computation per step (a horizon).
    Compute,
    /// Larger means a stiffer controller (a gain or a weight on the error).
    Stiffness,
    /// Neither (a weight on the input, a look-ahead).
    None,
}

/// One tunable parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Param {
    /// Key in the controller's table (`q_pos`, `horizon`, `r[1]`).
    pub name: String,
    /// Smallest value searched.
    pub low: f64,
    /// Largest value searched.
    pub high: f64,
    /// How the range is searched.
    pub scale: Scale,
    /// Rounded to an integer.
    pub integer: bool,
    /// What a larger value costs.
    pub cost: Cost,
}

impl Param {
    fn new(name: &str, low: f64, high: f64, scale: Scale, cost: Cost) -> Param {
        Param {
            name: name.into(),
            low,
            high,
            scale,
            integer: false,
            cost,
        }
    }

    fn integer(name: &str, low: f64, high: f64, cost: Cost) -> Param {
        Param {
            integer: true,
            ..Param::new(name, low, high, Scale::Linear, cost)
        }
    }

    /// The value at unit coordinate `u` (clamped to `[0, 1]`).
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let v = match self.scale {
            Scale::Linear => self.low + u * (self.high - self.low),
            Scale::Log => self.low * (self.high / self.low).powf(u),
        };
        let v = v.clamp(self.low, self.high);
        if self.integer {
            v.round()
        } else {
            v
        }
    }

    /// The unit coordinate of value `v` (clamped to the range).
    pub fn unit(&self, v: f64) -> f64 {
        let v = v.clamp(self.low, self.high);
        let u = match self.scale {
            Scale::Linear => (v - self.low) / (self.high - self.low),
            Scale::Log => (v / self.low).ln() / (self.high / self.low).ln(),
        };
        u.clamp(0.0, 1.0)
    }

    /// Checks the range; `field` names the parameter in messages.
    fn validate(&self, field: &str) -> Result<()> {
        let range = format!("[{}, {}]", self.low, self.high);
        if !self.low.is_finite() || !self.high.is_finite() {
            return Err(Error::invalid(field, range, "the bounds must be finite"));
        }
        if self.low >= self.high {
            return Err(Error::invalid(
                field,
                range,
                "is empty or inverted (low must be below high)",
            ));
        }
        if self.scale == Scale::Log && self.low <= 0.0 {
            return Err(Error::invalid(
                field,
                range,
                "a log scale needs low > 0 (use a linear scale)",
            ));
        }
        if self.integer && self.high.floor() < self.low.ceil() {
            return Err(Error::invalid(field, range, "holds no integer"));
        }
        Ok(())
    }
}

/// The tunable parameters of one controller.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SearchSpace {
    /// The controller.
    pub kind: ControllerKind,
    /// Its table under `[controller]` (`mpc_tuned`, `kanayama`, ...).
    pub table: &'static str,
    /// The parameters, in search order.
    pub params: Vec<Param>,
}

impl SearchSpace {
    /// The declared space of `kind`:
    ///
    /// | controller | table | parameters (range, scale, cost) |
    /// |---|---|---|
    /// | `fl-mpc`, `fl-mpc-tuned`, `fl-mpc-wheel` | `mpc`, `mpc_tuned`, `mpc_wheel` | `q_pos` 1 to 1e7 log stiffness, `q_vel` 0.01 to 1e5 log stiffness (`r` stays 1: only the ratios matter) |
    /// | `fl-pd` | `fl_pd` | `kp` 1 to 400 log stiffness, `kd` 0.5 to 50 log stiffness |
    /// | `kanayama` | `kanayama` | `k_x` 0.5 to 100, `k_y` 0.5 to 200, `k_theta` 0.5 to 50, `wheel_gain` 2 to 60, all log stiffness |
    /// | `ltv-mpc` | `ltv_mpc` | `horizon` 5 to 40 integer compute, `wheel_gain` 2 to 60 log stiffness, `r[0]` and `r[1]` 0.001 to 10 log none |
    /// | `nmpc` | `nmpc` | `horizon` 5 to 40 integer compute, `terminal_position` 1 to 1e4 log stiffness, `terminal_heading` 0.5 to 5e3 log stiffness, `wheel_gain` 2 to 60 log stiffness |
    /// | `pure-pursuit` | `pure_pursuit` | `lookahead` 0.01 to 0.5 log none, `lookahead_time` 0.05 to 1.5 linear none, `k_s` 0.1 to 20 log stiffness, `wheel_gain` 2 to 60 log stiffness |
    pub fn of(kind: ControllerKind) -> SearchSpace {
        use Cost::{Compute, None as Free, Stiffness};
        use Scale::{Linear, Log};
        let p = Param::new;
        let wheel_gain = || p("wheel_gain", 2.0, 60.0, Log, Stiffness);
        let weights = || {
            vec![
                p("q_pos", 1.0, 1e7, Log, Stiffness),
                p("q_vel", 0.01, 1e5, Log, Stiffness),
            ]
        };
        let (table, params) = match kind {
            ControllerKind::FlMpc => ("mpc", weights()),
            ControllerKind::FlMpcTuned => ("mpc_tuned", weights()),
            ControllerKind::FlMpcWheel => ("mpc_wheel", weights()),
            ControllerKind::FlPd => (
                "fl_pd",
                vec![
                    p("kp", 1.0, 400.0, Log, Stiffness),
                    p("kd", 0.5, 50.0, Log, Stiffness),
                ],
            ),
            ControllerKind::Kanayama => (
                "kanayama",
                vec![
                    p("k_x", 0.5, 100.0, Log, Stiffness),
                    p("k_y", 0.5, 200.0, Log, Stiffness),
                    p("k_theta", 0.5, 50.0, Log, Stiffness),
                    wheel_gain(),
                ],
            ),
            ControllerKind::LtvMpc => (
                "ltv_mpc",
                vec![
                    Param::integer("horizon", 5.0, 40.0, Compute),
                    wheel_gain(),
                    p("r[0]", 0.001, 10.0, Log, Free),
                    p("r[1]", 0.001, 10.0, Log, Free),
                ],
            ),
            ControllerKind::Nmpc => (
                "nmpc",
                vec![
                    Param::integer("horizon", 5.0, 40.0, Compute),
                    p("terminal_position", 1.0, 1e4, Log, Stiffness),
                    p("terminal_heading", 0.5, 5e3, Log, Stiffness),
                    wheel_gain(),
                ],
            ),
            ControllerKind::PurePursuit => (
                "pure_pursuit",
                vec![
                    p("lookahead", 0.01, 0.5, Log, Free),
                    p("lookahead_time", 0.05, 1.5, Linear, Free),
                    p("k_s", 0.1, 20.0, Log, Stiffness),
                    wheel_gain(),
                ],
            ),
        };
        SearchSpace {
            kind,
            table,
            params,
        }
    }

    /// The field path of parameter `name` (`controller.kanayama.k_x`).
    pub fn field(&self, name: &str) -> String {
        format!("controller.{}.{name}", self.table)
    }

    /// Sets the range (and, if given, the scale) of parameter `name`; an
    /// unknown name or an unusable range is an error naming them.
    pub fn set_range(
        &mut self,
        name: &str,
        low: f64,
        high: f64,
        scale: Option<Scale>,
    ) -> Result<()> {
        let field = self.field(name);
        let known = self.names().join(", ");
        let Some(p) = self.params.iter_mut().find(|p| p.name == name) else {
            return Err(Error::invalid(
                "--param",
                name,
                format!(
                    "is not a tunable parameter of {} (known: {known})",
                    self.kind
                ),
            ));
        };
        let mut q = p.clone();
        q.low = low;
        q.high = high;
        if let Some(s) = scale {
            q.scale = s;
        }
        q.validate(&field)?;
        *p = q;
        Ok(())
    }

    /// The parameter names, in order.
    pub fn names(&self) -> Vec<&str> {
        self.params.iter().map(|p| p.name.as_str()).collect()
    }

    /// Checks every range.
    pub fn validate(&self) -> Result<()> {
        if self.params.is_empty() {
            return Err(Error::invalid(
                "controller",
                self.kind,
                "has no tunable parameters",
            ));
        }
        for p in &self.params {
            p.validate(&self.field(&p.name))?;
        }
        Ok(())
    }

    /// The values at unit coordinates `u`.
    pub fn values(&self, u: &[f64]) -> Vec<f64> {
        self.params
            .iter()
            .zip(u)
            .map(|(p, &u)| p.value(u))
            .collect()
    }

    /// The tie-break key of unit coordinates `u` (module docs): the sums of
    /// the coordinates of the compute and the stiffness parameters.
    pub fn cost(&self, u: &[f64]) -> [f64; 2] {
        let mut c = [0.0; 2];
        for (p, &u) in self.params.iter().zip(u) {
            match p.cost {
                Cost::Compute => c[0] += p.unit(p.value(u)),
                Cost::Stiffness => c[1] += p.unit(p.value(u)),
                Cost::None => {}
            }
        }
        c
    }

    /// The controller table as a TOML table.
    fn table_of(&self, c: &ControllerSettings) -> Result<toml::Table> {
        let all = toml::Table::try_from(c).map_err(|e| Error::Parse(e.to_string()))?;
        match all.get(self.table) {
            Some(toml::Value::Table(t)) => Ok(t.clone()),
            _ => Err(Error::Parse(format!(
                "controller.{} is not a table",
                self.table
            ))),
        }
    }

    /// The current values of the parameters in `c`.
    pub fn current(&self, c: &ControllerSettings) -> Result<Vec<f64>> {
        let t = self.table_of(c)?;
        self.params
            .iter()
            .map(|p| {
                let (key, index) = split(&p.name);
                let v = t.get(key);
                let v = match (v, index) {
                    (Some(toml::Value::Array(a)), Some(i)) => a.get(i),
                    (v, None) => v,
                    _ => None,
                };
                match v {
                    Some(toml::Value::Float(x)) => Ok(*x),
                    Some(toml::Value::Integer(n)) => Ok(*n as f64),
                    _ => Err(Error::invalid(
                        self.field(&p.name),
                        "?",
                        "is not a number in the settings",
                    )),
                }
            })
            .collect()
    }

    /// The controller settings `c` with the parameters set to `values`.
    pub fn apply(&self, c: &ControllerSettings, values: &[f64]) -> Result<ControllerSettings> {
        let mut t = self.table_of(c)?;
        for (p, &v) in self.params.iter().zip(values) {
            let value = if p.integer {
                toml::Value::Integer(v.round() as i64)
            } else {
                toml::Value::Float(v)
            };
            let (key, index) = split(&p.name);
            match index {
                None => {
                    t.insert(key.into(), value);
                }
                Some(i) => match t.get_mut(key) {
                    Some(toml::Value::Array(a)) if i < a.len() => a[i] = value,
                    _ => {
                        return Err(Error::invalid(
                            self.field(&p.name),
                            v,
                            "names no element of an array",
                        ))
                    }
                },
            }
        }
        let mut all = toml::Table::try_from(c).map_err(|e| Error::Parse(e.to_string()))?;
        all.insert(self.table.into(), toml::Value::Table(t));
        toml::Value::Table(all)
            .try_into()
            .map_err(|e: toml::de::Error| Error::Parse(e.to_string()))
    }

    /// `scenario` with controller `self.kind` and the parameters set to
    /// `values`, validated.
    pub fn scenario(&self, scenario: &Scenario, values: &[f64]) -> Result<Scenario> {
        let mut s = scenario.clone();
        s.controller = self.apply(&scenario.controller, values)?;
        s.controller.kind = self.kind;
        s.validate()?;
        Ok(s)
    }

    /// A `[controller]` snippet with the parameters at `values`, ready to
    /// paste into a scenario file (an array parameter's whole array).
    pub fn snippet(&self, c: &ControllerSettings, values: &[f64]) -> Result<String> {
        let t = self.table_of(&self.apply(c, values)?)?;
        let mut mine = toml::Table::new();
        for p in &self.params {
            let key = split(&p.name).0;
            if let Some(v) = t.get(key) {
                mine.insert(key.into(), v.clone());
            }
        }
        let mut controller = toml::Table::new();
        controller.insert("kind".into(), self.kind.as_str().into());
        controller.insert(self.table.into(), toml::Value::Table(mine));
        let mut top = toml::Table::new();
        top.insert("controller".into(), toml::Value::Table(controller));
        toml::to_string(&top).map_err(|e| Error::Parse(e.to_string()))
    }
}

/// `r[1]` as `("r", Some(1))`, `q_pos` as `("q_pos", None)`.
fn split(name: &str) -> (&str, Option<usize>) {
    if let Some((key, rest)) = name.split_once('[') {
        if let Some(i) = rest.strip_suffix(']').and_then(|i| i.parse().ok()) {
            return (key, Some(i));
        }
    }
    (name, None)
}

#[cfg(test)]
mod tests;
