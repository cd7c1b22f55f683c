//! The shipped defaults are what `wmr-mpc tune` finds (issue 13).
//!
//! Each controller's defaults were found by
//! `wmr-mpc tune --controller NAME --budget 200` on the five tuning
//! scenarios [`SCENARIOS`] (docs/tuning.md); [`SHIPPED`] records the criterion that
//! command reported for the chosen trial (its `best.toml`).
//!
//! - CI-sized checks: the defaults score that criterion within 1 %
//!   (nothing drifted: plant, metrics, controllers, defaults), and a
//!   Nelder-Mead refinement started at the defaults finds nothing more than
//!   1 % better (they are a local optimum of the criterion, up to the
//!   "cheapest wins" tie). Both take about 2 s in debug.
//! - The whole search, as the command runs it (ignored, 220 s in release on
//!   the 2-core development machine, most of it `ltv-mpc` and `nmpc`:
//!   `cargo test -p wmr-mpc --release --test tuning -- --ignored`):
//!   its chosen trial scores the shipped criterion within 1 % and has the
//!   shipped values.

use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::tuning::criterion::{self, Criterion};
use wmr_mpc::tuning::search::{self, Point};
use wmr_mpc::tuning::{SearchSpace, SCENARIOS};

/// The criterion of each controller's shipped defaults, as reported by its
/// tune (`# trial K of N: criterion J` in `best.toml`). `fl-mpc` keeps the
/// paper's weights, so it is not listed.
const SHIPPED: &[(ControllerKind, f64)] = &[
    (ControllerKind::FlMpcTuned, 3.0369132397056013),
    (ControllerKind::FlMpcWheel, 2.0706513127241206),
    (ControllerKind::FlPd, 3.103901192564769),
    (ControllerKind::Kanayama, 2.867570354350705),
    (ControllerKind::Nmpc, 3.3299502108348986),
    (ControllerKind::PurePursuit, 5.627618745416421),
    (ControllerKind::LtvMpc, 3.0779378977546266),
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
/// not beat them by more than 1 %. `nmpc` and `ltv-mpc` are left to the
/// ignored test (a trial takes about 0.3 s and 1 s in release, some 30
/// times that unoptimized).
#[test]
fn a_refinement_from_the_defaults_gains_less_than_one_percent() {
    let scenarios = scenarios();
    for &(kind, shipped) in SHIPPED {
        if matches!(kind, ControllerKind::Nmpc | ControllerKind::LtvMpc) {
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
#[ignore = "the full searches: about 4 min in release"]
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
