use super::criterion::{Criterion, RunScore};
use super::search::{choose, halton, influence, search, Point, Stage};
use super::*;

#[test]
fn every_controller_declares_a_valid_space_its_settings_accept() {
    let s = Scenario::default();
    for &kind in ControllerKind::ALL {
        let space = SearchSpace::of(kind);
        space.validate().unwrap();
        let now = space.current(&s.controller).unwrap();
        assert_eq!(now.len(), space.params.len(), "{kind}");
        // Both corners of the cube give settings the scenario accepts.
        for u in [0.0, 1.0] {
            let v = space.values(&vec![u; space.params.len()]);
            let t = space.scenario(&s, &v).unwrap();
            assert_eq!(space.current(&t.controller).unwrap(), v, "{kind}");
            assert_eq!(t.controller.kind, kind);
        }
    }
}

#[test]
fn values_and_unit_coordinates_invert_each_other() {
    let space = SearchSpace::of(ControllerKind::Nmpc);
    for p in &space.params {
        for u in [0.0, 0.25, 0.5, 1.0] {
            let v = p.value(u);
            assert!(v >= p.low && v <= p.high, "{} {v}", p.name);
            if !p.integer {
                assert!((p.unit(v) - u).abs() < 1e-12, "{}", p.name);
            }
        }
    }
    let k = &SearchSpace::of(ControllerKind::Kanayama).params[0];
    // Log scale: the middle is the geometric mean.
    assert!((k.value(0.5) - (k.low * k.high).sqrt()).abs() < 1e-12);
    let h = &space.params[0];
    assert_eq!(h.value(0.51), h.value(0.51).round());
}

#[test]
fn apply_sets_array_elements_and_the_snippet_parses() {
    let s = Scenario::default();
    let space = SearchSpace::of(ControllerKind::LtvMpc);
    let c = space.apply(&s.controller, &[12.0, 7.0, 0.5, 0.25]).unwrap();
    assert_eq!(c.ltv_mpc.horizon, 12);
    assert_eq!(c.ltv_mpc.wheel_gain, 7.0);
    assert_eq!(c.ltv_mpc.r, [0.5, 0.25]);
    assert_eq!(c.ltv_mpc.q, s.controller.ltv_mpc.q, "the rest is kept");
    let text = space
        .snippet(&s.controller, &[12.0, 7.0, 0.5, 0.25])
        .unwrap();
    let parsed = Scenario::from_toml(&text).unwrap();
    assert_eq!(parsed.controller.kind, ControllerKind::LtvMpc);
    assert_eq!(parsed.controller.ltv_mpc, c.ltv_mpc);
}

#[test]
fn bad_ranges_and_names_are_refused_with_the_field() {
    let mut space = SearchSpace::of(ControllerKind::Kanayama);
    let e = space
        .set_range("k_z", 1.0, 2.0, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("k_z") && e.contains("known: k_x"), "{e}");
    for (lo, hi, scale, needle) in [
        (2.0, 1.0, None, "inverted"),
        (1.0, 1.0, None, "empty"),
        (0.0, 1.0, Some(Scale::Log), "log scale"),
        (f64::NAN, 1.0, None, "finite"),
    ] {
        let e = space
            .set_range("k_x", lo, hi, scale)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("controller.kanayama.k_x") && e.contains(needle),
            "{e}"
        );
    }
    space
        .set_range("k_x", 1.0, 2.0, Some(Scale::Linear))
        .unwrap();
    assert_eq!(space.params[0].value(0.5), 1.5);
}

#[test]
fn the_criterion_adds_clipping_and_failure_penalties() {
    let c = Criterion::default();
    let ok = RunScore {
        iae: 0.5,
        itae: 0.1,
        clipped: 10,
        failure: None,
    };
    assert_eq!(c.term(&ok), 0.5 + 0.01 * 10.0);
    let failed = RunScore::failed("diverged".into());
    assert_eq!(c.total(&[ok, failed]), 0.6 + 1000.0);
}

#[test]
fn halton_points_are_radical_inverses() {
    let near = |a: Vec<f64>, b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-15);
    assert!(near(halton(1, 2), &[0.5, 1.0 / 3.0]));
    assert!(near(halton(2, 2), &[0.25, 2.0 / 3.0]));
    // 3 = 10 in base 3 (1/9), 3 in base 5 (3/5); 11 = 1011 in base 2, reversed.
    assert!(near(halton(3, 3), &[0.75, 1.0 / 9.0, 3.0 / 5.0]));
    assert!(near(halton(11, 1), &[0.8125])); // 0.1101 in base 2
}

/// A quadratic bowl with its minimum at `m`.
fn bowl(m: &[f64]) -> impl Fn(&[f64]) -> f64 + '_ {
    move |u| u.iter().zip(m).map(|(a, b)| (a - b).powi(2)).sum::<f64>() + 1.0
}

#[test]
fn the_search_finds_a_bowls_minimum_within_budget_and_in_order() {
    let m = [0.3, 0.7, 0.55];
    let f = bowl(&m);
    let mut asked = 0;
    let trials = search(3, 120, vec![0.9, 0.1, 0.9], &mut |pts: &[Point]| {
        asked += pts.len();
        pts.iter().map(|p| f(&p.unit)).collect()
    });
    assert!(trials.len() <= 120 && asked == trials.len());
    for (i, t) in trials.iter().enumerate() {
        assert_eq!(t.0.index, i);
    }
    assert_eq!(trials[0].0.stage, Stage::Start);
    assert_eq!(trials[1].0.stage, Stage::Global);
    assert_eq!(trials.last().unwrap().0.stage, Stage::Local);
    let best = trials.iter().map(|t| t.1).fold(f64::INFINITY, f64::min);
    assert!(best - 1.0 < 1e-4, "{best}");
    // The same search again asks for the same points.
    let again = search(3, 120, vec![0.9, 0.1, 0.9], &mut |pts: &[Point]| {
        pts.iter().map(|p| f(&p.unit)).collect()
    });
    assert_eq!(again, trials);
}

#[test]
fn a_budget_of_one_is_the_start_alone() {
    let trials = search(2, 1, vec![0.5, 0.5], &mut |pts: &[Point]| {
        vec![1.0; pts.len()]
    });
    assert_eq!(trials.len(), 1);
    assert_eq!(trials[0].0.stage, Stage::Start);
    assert!(search(2, 0, vec![0.5, 0.5], &mut |_: &[Point]| unreachable!()).is_empty());
}

#[test]
fn cheapest_wins_within_the_tie() {
    let space = SearchSpace::of(ControllerKind::Nmpc); // horizon first
    let t = |index, unit: Vec<f64>, score| {
        (
            Point {
                index,
                stage: Stage::Global,
                unit,
            },
            score,
        )
    };
    let trials = vec![
        t(0, vec![0.9, 0.1, 0.1, 0.1], 1.000),
        t(1, vec![0.2, 0.9, 0.9, 0.9], 1.009), // within 1 %, shorter horizon
        t(2, vec![0.1, 0.1, 0.1, 0.1], 1.020), // cheapest but 2 % worse
        t(3, vec![0.2, 0.5, 0.5, 0.5], 1.008), // same horizon, softer gains
    ];
    assert_eq!(choose(&space, &trials), Some(3));
    assert_eq!(choose(&space, &[]), None);
}

#[test]
fn influence_ranks_the_parameter_that_matters() {
    let trials: Vec<(Point, f64)> = (1..60)
        .map(|i| {
            let unit = halton(i, 3);
            let score = (1.0 + 10.0 * unit[1]).exp() + 0.01 * unit[0];
            (
                Point {
                    index: i as usize,
                    stage: Stage::Global,
                    unit,
                },
                score,
            )
        })
        .collect();
    let inf = influence(3, &trials);
    assert!(inf[1] > 0.8 && inf[0] < 0.1 && inf[2] < 0.1, "{inf:?}");
}
