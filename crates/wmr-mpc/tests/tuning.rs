//! The shipped defaults are what `wmr-mpc tune` finds (issue 13).
//!
//! Each controller's defaults were found by
//! `wmr-mpc tune --controller NAME --budget 200` on the tuning scenarios
//! [`SCENARIOS`] (docs/tuning.md); [`SHIPPED`] records the criterion that
//! command reported for the chosen trial (its `best.toml`).
//!
//! - CI-sized checks: the defaults score that criterion within 1 %
//!   (nothing drifted: plant, metrics, controllers, defaults), and a
//!   Nelder-Mead refinement started at the defaults finds nothing more than
//!   1 % better (they are a local optimum of the criterion, up to the
//!   "cheapest wins" tie).
//! - The whole search, as the command runs it (ignored, 31 s in release on
//!   the 2-core development machine:
//!   `cargo test -p wmr-mpc --release --test tuning -- --ignored`):
//!   its chosen trial scores the shipped criterion within 1 % and has the
//!   shipped values.

use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::tuning::criterion::{self, Criterion};
use wmr_mpc::tuning::search::{self, Point};
use wmr_mpc::tuning::{SearchSpace, SCENARIOS};

/// The criterion of each controller's shipped defaults, as reported by its
/// tune (`# trial K of N: criterion J` in `best.toml`). `fl-mpc` keeps the
/// paper's weights and `ltv-mpc`'s defaults live with its solver rework, so
/// neither is listed.
const SHIPPED: &[(ControllerKind, f64)] = &[
    (ControllerKind::FlMpcTuned, 1.51382858050752),
    (ControllerKind::FlMpcWheel, 0.8531089077706762),
    (ControllerKind::FlPd, 1.5239804400359152),
    (ControllerKind::Kanayama, 1.1850029570999236),
    (ControllerKind::Nmpc, 1.1604002626423182),
    (ControllerKind::PurePursuit, 1.24208225903879),
];

fn scenarios() -> Vec<Scenario> {
    SCENARIOS
        .iter()
        .map(|n| Scenario::preset(n).unwrap())
        .collect()
}

/// The criterion at parameter values `values` (sequential: the same
/// numbers as the command's parallel runs).
fn score(space: &SearchSpace, scenarios: &[Scenario], values: &[f64]) -> f64 {
    let runs: Vec<_> = scenarios
        .iter()
        .map(|s| criterion::run(space, s, values))
        .collect();
    Criterion::default().total(&runs)
}

fn evaluator<'a>(
    space: &'a SearchSpace,
    scenarios: &'a [Scenario],
) -> impl FnMut(&[Point]) -> Vec<f64> + 'a {
    move |points: &[Point]| {
        points
            .iter()
            .map(|p| score(space, scenarios, &space.values(&p.unit)))
            .collect()
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 0.01 * b
}

#[test]
fn the_shipped_defaults_score_their_criterion() {
    let scenarios = scenarios();
    for &(kind, shipped) in SHIPPED {
        let space = SearchSpace::of(kind);
        let defaults = space.current(&scenarios[0].controller).unwrap();
        let j = score(&space, &scenarios, &defaults);
        assert!(close(j, shipped), "{kind}: {j} against {shipped}");
    }
}

/// Nelder-Mead from the defaults (a small budget: 3 per parameter) does
/// not beat them by more than 1 %. `nmpc` is left to the ignored test
/// (about 0.3 s a trial in release, 30 times that unoptimized).
#[test]
fn a_refinement_from_the_defaults_gains_less_than_one_percent() {
    let scenarios = scenarios();
    for &(kind, shipped) in SHIPPED {
        if kind == ControllerKind::Nmpc {
            continue;
        }
        let space = SearchSpace::of(kind);
        let defaults = space.current(&scenarios[0].controller).unwrap();
        let start: Vec<f64> = space
            .params
            .iter()
            .zip(&defaults)
            .map(|(p, &v)| p.unit(v))
            .collect();
        let budget = 3 * space.params.len() + 1;
        let trials = search::refine(budget, start, &mut evaluator(&space, &scenarios));
        assert!(
            trials.len() > space.params.len(),
            "{kind}: {}",
            trials.len()
        );
        let best = trials.iter().map(|t| t.1).fold(f64::INFINITY, f64::min);
        assert!(best >= 0.99 * shipped, "{kind}: {best} beats {shipped}");
    }
}

/// The command's whole search for every controller of [`SHIPPED`]:
/// `wmr-mpc tune --controller NAME --budget 200`.
#[test]
#[ignore = "the full searches: about 30 s in release"]
fn tune_reproduces_the_shipped_defaults() {
    let scenarios = scenarios();
    for &(kind, shipped) in SHIPPED {
        let space = SearchSpace::of(kind);
        let start = vec![0.5; space.params.len()];
        let trials = search::search(
            space.params.len(),
            200,
            start,
            &mut evaluator(&space, &scenarios),
        );
        let chosen = search::choose(&space, &trials).unwrap();
        let j = trials[chosen].1;
        println!("{kind}: trial {chosen}, criterion {j}");
        assert!(close(j, shipped), "{kind}: {j} against {shipped}");
        let values = space.values(&trials[chosen].0.unit);
        let defaults = space.current(&scenarios[0].controller).unwrap();
        assert_eq!(values, defaults, "{kind}");
    }
}
