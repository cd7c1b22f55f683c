//! The search: a global stage on a low-discrepancy sequence, then a local
//! Nelder-Mead refinement, in the unit cube of a [`SearchSpace`].
//!
//! With a budget of `B` trials:
//!
//! 1. **Start**: trial 0 is the given start, for `wmr-mpc tune` the centre
//!    of the cube, so that the result does not depend on the current
//!    defaults: the command that found the shipped defaults finds them
//!    again.
//! 2. **Global**: trials 1 to `max(1, B/2) - 1` are the points `1, 2, ...`
//!    of the Halton sequence (radical inverses in the first primes, one per
//!    parameter): evenly spread over the cube, no two alike.
//! 3. **Local**: Nelder-Mead (reflection 1, expansion 2, contraction 1/2,
//!    shrink 1/2; points projected onto the cube) from the best trial so
//!    far, with an initial simplex of steps 0.1 along each axis (-0.1 where
//!    +0.1 leaves the cube). It stops when the budget is spent (a batch
//!    that does not fit is not started), when the simplex is smaller than
//!    `1e-4` or when its values agree to `1e-9` (relative).
//!
//! Trials are asked for in batches (the global stage, an initial simplex,
//! a shrink) and each batch's points are fixed before any is evaluated, so
//! the trials and their order do not depend on how a caller spreads a batch
//! over threads. The result is then picked by "cheapest wins" ([`choose`]).

use serde::Serialize;

use super::{SearchSpace, TIE};

/// Which stage asked for a trial.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stage {
    /// Trial 0: the start (the centre of the cube).
    Start,
    /// A Halton point.
    Global,
    /// A Nelder-Mead point.
    Local,
}

impl Stage {
    /// `start`, `global` or `local`.
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Start => "start",
            Stage::Global => "global",
            Stage::Local => "local",
        }
    }
}

/// A point asked for: its trial index, stage and unit coordinates.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Point {
    /// Trial index (0, 1, ...).
    pub index: usize,
    /// The stage that asked for it.
    pub stage: Stage,
    /// Unit coordinates, one per parameter.
    pub unit: Vec<f64>,
}

/// The first primes: the Halton bases.
const PRIMES: [u32; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];

/// Point `i` of the Halton sequence in `dims` dimensions.
pub fn halton(i: u64, dims: usize) -> Vec<f64> {
    PRIMES
        .iter()
        .cycle()
        .take(dims)
        .map(|&b| {
            let (mut f, mut r, mut n) = (1.0, 0.0, i);
            while n > 0 {
                f /= b as f64;
                r += f * (n % b as u64) as f64;
                n /= b as u64;
            }
            r
        })
        .collect()
}

/// Runs the search (module docs) with at most `budget` trials from the
/// unit coordinates `start`. `eval` scores a batch of points (lower is
/// better, finite) in order; the result is every trial with its score,
/// in trial order.
pub fn search(
    dims: usize,
    budget: usize,
    start: Vec<f64>,
    eval: &mut dyn FnMut(&[Point]) -> Vec<f64>,
) -> Vec<(Point, f64)> {
    let mut trials: Vec<(Point, f64)> = Vec::new();
    let global = (budget / 2).max(1).min(budget);
    let mut batch = vec![Point {
        index: 0,
        stage: Stage::Start,
        unit: start.iter().map(|u| u.clamp(0.0, 1.0)).collect(),
    }];
    for i in 1..global {
        batch.push(Point {
            index: i,
            stage: Stage::Global,
            unit: halton(i as u64, dims),
        });
    }
    if budget == 0 {
        return trials;
    }
    let scores = eval(&batch);
    trials.extend(batch.into_iter().zip(scores));
    let best = best_index(&trials);
    let (x0, f0) = (trials[best].0.unit.clone(), trials[best].1);
    nelder_mead(x0, f0, &mut trials, &mut Asker { eval, budget });
    trials
}

/// The local stage alone: trial 0 at `start`, then Nelder-Mead from it
/// (module docs), at most `budget` trials in all.
pub fn refine(
    budget: usize,
    start: Vec<f64>,
    eval: &mut dyn FnMut(&[Point]) -> Vec<f64>,
) -> Vec<(Point, f64)> {
    let mut trials = Vec::new();
    if budget == 0 {
        return trials;
    }
    let first = Point {
        index: 0,
        stage: Stage::Start,
        unit: start.iter().map(|u| u.clamp(0.0, 1.0)).collect(),
    };
    let f0 = eval(std::slice::from_ref(&first))[0];
    let x0 = first.unit.clone();
    trials.push((first, f0));
    let mut ask = Asker { eval, budget };
    nelder_mead(x0, f0, &mut trials, &mut ask);
    trials
}

/// The trial with the lowest score (the earlier one of equal scores).
fn best_index(trials: &[(Point, f64)]) -> usize {
    let mut best = 0;
    for (i, t) in trials.iter().enumerate() {
        if t.1 < trials[best].1 {
            best = i;
        }
    }
    best
}

/// Asks for local points within the budget.
struct Asker<'a> {
    eval: &'a mut dyn FnMut(&[Point]) -> Vec<f64>,
    budget: usize,
}

impl Asker<'_> {
    /// Scores `units` as the next trials, or `None` (nothing evaluated)
    /// if they do not fit in the budget.
    fn ask(&mut self, units: Vec<Vec<f64>>, trials: &mut Vec<(Point, f64)>) -> Option<Vec<f64>> {
        if units.is_empty() || trials.len() + units.len() > self.budget {
            return None;
        }
        let points: Vec<Point> = units
            .into_iter()
            .enumerate()
            .map(|(k, unit)| Point {
                index: trials.len() + k,
                stage: Stage::Local,
                unit,
            })
            .collect();
        let scores = (self.eval)(&points);
        trials.extend(points.into_iter().zip(scores.iter().copied()));
        Some(scores)
    }
}

/// `a + t (b - a)`, projected onto the unit cube.
fn towards(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    a.iter()
        .zip(b)
        .map(|(&a, &b)| (a + t * (b - a)).clamp(0.0, 1.0))
        .collect()
}

/// Nelder-Mead from `x0` (score `f0`) until the budget or convergence.
fn nelder_mead(x0: Vec<f64>, f0: f64, trials: &mut Vec<(Point, f64)>, ask: &mut Asker<'_>) {
    let n = x0.len();
    let initial: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut x = x0.clone();
            x[i] = if x[i] + 0.1 <= 1.0 {
                x[i] + 0.1
            } else {
                x[i] - 0.1
            };
            x
        })
        .collect();
    let Some(scores) = ask.ask(initial.clone(), trials) else {
        return;
    };
    // Vertices with their score; sorted best first (stable: earlier first).
    let mut simplex: Vec<(Vec<f64>, f64)> = vec![(x0, f0)];
    simplex.extend(initial.into_iter().zip(scores));
    loop {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[n].1);
        let size = simplex
            .iter()
            .flat_map(|(x, _)| x.iter().zip(&simplex[0].0).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        if size < 1e-4 || (worst - best).abs() <= 1e-9 * best.abs().max(1e-12) {
            return;
        }
        let mut centroid = vec![0.0; n];
        for (x, _) in &simplex[..n] {
            for (c, v) in centroid.iter_mut().zip(x) {
                *c += v / n as f64;
            }
        }
        let xw = simplex[n].0.clone();
        let xr = towards(&centroid, &xw, -1.0);
        let Some(fr) = ask.ask(vec![xr.clone()], trials).map(|s| s[0]) else {
            return;
        };
        let second = simplex[n - 1].1;
        if fr < best {
            let xe = towards(&centroid, &xw, -2.0);
            let Some(fe) = ask.ask(vec![xe.clone()], trials).map(|s| s[0]) else {
                return;
            };
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
            continue;
        }
        if fr < second {
            simplex[n] = (xr, fr);
            continue;
        }
        // Contraction: outside (towards the reflection) or inside.
        let (xc, limit) = if fr < worst {
            (towards(&centroid, &xr, 0.5), fr)
        } else {
            (towards(&centroid, &xw, 0.5), worst)
        };
        let Some(fc) = ask.ask(vec![xc.clone()], trials).map(|s| s[0]) else {
            return;
        };
        if fc < limit {
            simplex[n] = (xc, fc);
            continue;
        }
        let x_best = simplex[0].0.clone();
        let shrunk: Vec<Vec<f64>> = simplex[1..]
            .iter()
            .map(|(x, _)| towards(&x_best, x, 0.5))
            .collect();
        let Some(scores) = ask.ask(shrunk.clone(), trials) else {
            return;
        };
        for (k, (x, f)) in shrunk.into_iter().zip(scores).enumerate() {
            simplex[k + 1] = (x, f);
        }
    }
}

/// The chosen trial by "cheapest wins" (module docs of [`super`]): among
/// the trials within [`TIE`] of the lowest score, the least
/// [`SearchSpace::cost`], then the lower score, then the earlier trial.
/// `None` without trials.
pub fn choose(space: &SearchSpace, trials: &[(Point, f64)]) -> Option<usize> {
    let best = trials.iter().map(|t| t.1).min_by(f64::total_cmp)?;
    let limit = best + TIE * best.abs();
    trials
        .iter()
        .enumerate()
        .filter(|(_, t)| t.1 <= limit)
        .min_by(|(i, a), (j, b)| {
            let (ca, cb) = (space.cost(&a.0.unit), space.cost(&b.0.unit));
            ca[0]
                .total_cmp(&cb[0])
                .then(ca[1].total_cmp(&cb[1]))
                .then(a.1.total_cmp(&b.1))
                .then(i.cmp(j))
        })
        .map(|(i, _)| i)
}

/// How much each parameter explains of the score over the start and global
/// trials: the trials are put in 4 bins along the parameter's unit
/// coordinate, and the share of the variance of `ln(score)` that the bin
/// means carry (a first-order sensitivity index, 0 to 1) is the
/// parameter's influence.
pub fn influence(dims: usize, trials: &[(Point, f64)]) -> Vec<f64> {
    let global: Vec<(&Point, f64)> = trials
        .iter()
        .filter(|t| t.0.stage != Stage::Local && t.1 > 0.0 && t.1.is_finite())
        .map(|t| (&t.0, t.1.ln()))
        .collect();
    let n = global.len() as f64;
    let mean = global.iter().map(|t| t.1).sum::<f64>() / n.max(1.0);
    let total = global.iter().map(|t| (t.1 - mean).powi(2)).sum::<f64>();
    (0..dims)
        .map(|d| {
            if total <= 0.0 {
                return 0.0;
            }
            let mut sums = [(0.0, 0usize); 4];
            for (p, y) in &global {
                let bin = ((p.unit[d] * 4.0) as usize).min(3);
                sums[bin].0 += y;
                sums[bin].1 += 1;
            }
            let between: f64 = sums
                .iter()
                .filter(|s| s.1 > 0)
                .map(|s| s.1 as f64 * (s.0 / s.1 as f64 - mean).powi(2))
                .sum();
            between / total
        })
        .collect()
}
