//! The uncertainty of a Monte-Carlo sweep (`[uncertainty]` of a scenario):
//! distributions of the plant's parameter factors and of initial-pose
//! offsets, the seeded sampling of one run, and the success criterion.
//!
//! ```toml
//! [uncertainty]                      # factors on the plant's parameters
//! m_c = { uniform = [0.7, 1.3] }     # uniform on [low, high]
//! i_c = { normal = [1.0, 0.1] }      # normal [mean, std], truncated at 3 std
//! [uncertainty.initial]              # offsets added to [initial]
//! x_c = { normal = [0.0, 0.05] }     # (m)
//! phi = { uniform = [-0.1, 0.1] }    # (rad)
//! [uncertainty.success]              # success: |e| <= tube for all t >= after
//! tube = 0.05                        # (m)
//! after = 15.0                       # (s)
//! ```
//!
//! A sampled factor multiplies the scenario's `[plant.mismatch]` factor of
//! the same parameter. Run `i` of a sweep with seed `s` draws from ChaCha8
//! seeded with `s` on stream `i`: first the declared quantities in the order
//! of [`Uncertainty::names`], then the seed of its sensor noise. A run's
//! sample depends on `(s, i)` only, not on which thread runs it or when.

use rand::rngs::ChaCha8Rng;
use rand::{Rng, RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::error::{finite, non_negative, number, positive, Error, Result};
use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::{Mismatch, Simulation};

/// Truncation of the normal distribution (standard deviations).
pub const NORMAL_TRUNCATION: f64 = 3.0;

/// A distribution of one scalar.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", try_from = "RawDistribution")]
pub enum Distribution {
    /// Uniform on `[low, high]`: `{ uniform = [low, high] }`.
    Uniform([f64; 2]),
    /// Normal `[mean, std]`, truncated to `mean +- 3 std` by rejection:
    /// `{ normal = [mean, std] }`.
    Normal([f64; 2]),
}

/// A distribution as written, read as a plain table so that an unknown or
/// a second key is reported by name (an externally tagged enum only says
/// "wanted exactly 1 element").
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDistribution {
    #[serde(default, deserialize_with = "crate::fixed_array::exact_option")]
    uniform: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "crate::fixed_array::exact_option")]
    normal: Option<[f64; 2]>,
}

impl TryFrom<RawDistribution> for Distribution {
    type Error = &'static str;

    fn try_from(raw: RawDistribution) -> Result<Self, Self::Error> {
        match (raw.uniform, raw.normal) {
            (Some(u), None) => Ok(Distribution::Uniform(u)),
            (None, Some(n)) => Ok(Distribution::Normal(n)),
            _ => Err("a distribution is one of `uniform = [low, high]` or `normal = [mean, std]`"),
        }
    }
}

impl Distribution {
    /// One draw.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            Distribution::Uniform([low, high]) => {
                // 53 random bits: u in [0, 1).
                let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
                low + (high - low) * u
            }
            Distribution::Normal([mean, std]) => loop {
                let z: f64 = rng.sample(StandardNormal);
                if z.abs() <= NORMAL_TRUNCATION {
                    break mean + std * z;
                }
            },
        }
    }

    /// The smallest and largest value a draw can take.
    pub fn support(&self) -> [f64; 2] {
        match *self {
            Distribution::Uniform(range) => range,
            Distribution::Normal([mean, std]) => [
                mean - NORMAL_TRUNCATION * std,
                mean + NORMAL_TRUNCATION * std,
            ],
        }
    }

    fn validate(&self, field: &str) -> Result<()> {
        match *self {
            Distribution::Uniform([low, high]) => {
                if !(low.is_finite() && high.is_finite() && low <= high) {
                    return Err(Error::invalid(
                        field,
                        self,
                        "must be [low, high] with finite low <= high",
                    ));
                }
            }
            Distribution::Normal([mean, std]) => {
                finite(&format!("{field}.normal[0]"), mean)?;
                non_negative(&format!("{field}.normal[1]"), std)?;
            }
        }
        // A draw is `low + (high - low) u` or `mean + std z` with
        // `|z| <= 3`: both stay finite when the width and the support do.
        let [low, high] = self.support();
        if !(high - low).is_finite() || !low.is_finite() || !high.is_finite() {
            return Err(Error::invalid(
                field,
                self,
                "its draws can overflow: the width of its support must be finite",
            ));
        }
        Ok(())
    }
}

/// As written in a scenario file: `{ uniform = [low, high] }` or
/// `{ normal = [mean, std] }`.
impl std::fmt::Display for Distribution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Distribution::Uniform([low, high]) => {
                write!(f, "{{ uniform = [{}, {}] }}", number(*low), number(*high))
            }
            Distribution::Normal([mean, std]) => {
                write!(f, "{{ normal = [{}, {}] }}", number(*mean), number(*std))
            }
        }
    }
}

/// Offsets added to the initial pose. Default: none.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct InitialOffsets {
    /// Offset of `x_c` (m). Default none.
    pub x_c: Option<Distribution>,
    /// Offset of `y_c` (m). Default none.
    pub y_c: Option<Distribution>,
    /// Offset of the heading `phi` (rad). Default none.
    pub phi: Option<Distribution>,
}

/// When a run counts as a success: it completed and its tracking error
/// stayed within `tube` from `after` to the end. Default: 5 cm after 15 s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuccessCriterion {
    /// Radius of the tube (m). Default 0.05.
    pub tube: f64,
    /// Time from which the error must stay in the tube (s). Default 15.
    pub after: f64,
}

impl Default for SuccessCriterion {
    fn default() -> Self {
        SuccessCriterion {
            tube: 0.05,
            after: 15.0,
        }
    }
}

/// The verdict of [`SuccessCriterion::judge`] on one run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Verdict {
    /// Whether the run succeeded.
    pub success: bool,
    /// Largest tracking error from `after` on (m; infinite if the run failed).
    pub max_error_after: f64,
}

impl SuccessCriterion {
    /// Checks that `after` lies within a run of `duration` seconds
    /// (`prefix` names the setting, e.g. `uncertainty.success`).
    pub fn check_duration(&self, prefix: &str, duration: f64) -> Result<()> {
        if self.after >= duration {
            return Err(Error::invalid(
                format!("{prefix}.after"),
                self.after,
                format!("must be shorter than the duration {duration} s"),
            ));
        }
        Ok(())
    }

    /// Judges `sim`, whose metrics are `metrics` ([`Metrics::of`]): a run
    /// that did not complete ([`Metrics::completed`]) fails.
    pub fn judge(&self, sim: &Simulation, metrics: &Metrics) -> Verdict {
        if !metrics.completed {
            return Verdict {
                success: false,
                max_error_after: f64::INFINITY,
            };
        }
        let max = sim
            .records
            .iter()
            .filter(|r| r.t >= self.after - 1e-9)
            .map(|r| r.error().norm())
            .fold(0.0, f64::max);
        Verdict {
            success: max <= self.tube,
            max_error_after: max,
        }
    }
}

/// The `[uncertainty]` section: what a sweep draws for every run. Default:
/// nothing drawn, success 5 cm after 15 s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Uncertainty {
    /// Factor on the plant's `m_c`. Default none.
    pub m_c: Option<Distribution>,
    /// Factor on `m_w`. Default none.
    pub m_w: Option<Distribution>,
    /// Factor on `i_c`. Default none.
    pub i_c: Option<Distribution>,
    /// Factor on `i_w`. Default none.
    pub i_w: Option<Distribution>,
    /// Factor on `i_m`. Default none.
    pub i_m: Option<Distribution>,
    /// Factor on `r`. Default none.
    pub r: Option<Distribution>,
    /// Factor on `b`. Default none.
    pub b: Option<Distribution>,
    /// Factor on `d`. Default none.
    pub d: Option<Distribution>,
    /// Offsets of the initial pose.
    pub initial: InitialOffsets,
    /// The success criterion.
    pub success: SuccessCriterion,
}

/// One run of a sweep: what was drawn and the scenario to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Run index.
    pub index: u64,
    /// The drawn values, in the order of [`Uncertainty::names`].
    pub values: Vec<f64>,
    /// Seed of the run's sensor noise.
    pub noise_seed: u64,
    /// The scenario with the draws applied.
    pub scenario: Scenario,
}

impl Uncertainty {
    /// The declared quantities with their names (`m_c`, ..., `initial.x_c`, ...).
    fn declared(&self) -> Vec<(&'static str, Distribution)> {
        let factors = [
            self.m_c, self.m_w, self.i_c, self.i_w, self.i_m, self.r, self.b, self.d,
        ];
        let offsets = [
            ("initial.x_c", self.initial.x_c),
            ("initial.y_c", self.initial.y_c),
            ("initial.phi", self.initial.phi),
        ];
        Mismatch::NAMES
            .into_iter()
            .zip(factors)
            .chain(offsets)
            .filter_map(|(name, d)| d.map(|d| (name, d)))
            .collect()
    }

    /// Names of the drawn quantities, in drawing order.
    pub fn names(&self) -> Vec<&'static str> {
        self.declared().into_iter().map(|(n, _)| n).collect()
    }

    /// Whether nothing is drawn.
    pub fn is_empty(&self) -> bool {
        self.declared().is_empty()
    }

    /// Checks the distributions (factors must stay positive) and the
    /// criterion's values (that it fits the run's duration is checked by
    /// [`SuccessCriterion::check_duration`] when a sweep starts, so that a
    /// short scenario stays valid for single runs).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        for (name, d) in self.declared() {
            let field = format!("{prefix}.{name}");
            d.validate(&field)?;
            if !name.starts_with("initial.") && d.support()[0] <= 0.0 {
                return Err(Error::invalid(
                    field,
                    d,
                    "is a factor: every value it can draw must be positive \
                     (a normal is truncated at 3 std)",
                ));
            }
        }
        positive(&format!("{prefix}.success.tube"), self.success.tube)?;
        non_negative(&format!("{prefix}.success.after"), self.success.after)
    }

    /// Draws run `index` of the sweep with `seed` around `base` (module docs).
    pub fn sample(&self, base: &Scenario, seed: u64, index: u64) -> Sample {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index);
        let mut scenario = base.clone();
        let mut values = Vec::new();
        for (name, d) in self.declared() {
            let v = d.sample(&mut rng);
            values.push(v);
            match name {
                "initial.x_c" => scenario.initial.x_c += v,
                "initial.y_c" => scenario.initial.y_c += v,
                "initial.phi" => scenario.initial.phi += v,
                factor => {
                    if let Some(f) = scenario.plant.mismatch.factor_mut(factor) {
                        *f *= v;
                    }
                }
            }
        }
        // A TOML integer: 63 bits.
        let noise_seed = rng.next_u64() >> 1;
        scenario.plant.noise.seed = noise_seed;
        Sample {
            index,
            values,
            noise_seed,
            scenario,
        }
    }
}
