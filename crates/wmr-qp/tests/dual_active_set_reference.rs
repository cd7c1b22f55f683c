//! The dual active-set solver against Clarabel on random strictly convex QPs
//! with active rows, and its KKT residuals checked independently.

mod common;

use common::{
    clarabel_reference, clarabel_reference_with, kkt_residual, random_instance, rel_diff, Instance,
    Rng,
};
use proptest::prelude::*;
use wmr_qp::problem::{QpSolver, QpStatus};
use wmr_qp::{DualActiveSet, DualActiveSetSettings};

/// Solves cold, checks status, KKT (< 1e-9) and the distance to Clarabel
/// (< 1e-7 relative, Clarabel's own accuracy). Clarabel's point at its
/// tolerance `1e-13` can itself be that far off (the seed of
/// [`clarabel_at_1e_13_can_be_the_inaccurate_one`]); then it is solved
/// again at `1e-14`, and the nearer of the two references counts. Returns
/// that distance, or `None` if Clarabel did not solve the instance.
fn check(inst: &Instance) -> Result<Option<f64>, TestCaseError> {
    let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
    let info = qp.solve(&inst.f, &inst.lo, &inst.hi);
    prop_assert_eq!(info.status, QpStatus::Solved, "{:?}", info);
    let kkt = kkt_residual(inst, qp.solution(), qp.multipliers(), qp.slacks());
    prop_assert!(kkt < 1e-9, "KKT residual {:e}", kkt);
    let Some(reference) = clarabel_reference(inst) else {
        return Ok(None);
    };
    let mut d = rel_diff(qp.solution(), &reference);
    if d >= 1e-7 {
        if let Some(tighter) = clarabel_reference_with(inst, 1e-14) {
            d = d.min(rel_diff(qp.solution(), &tighter));
        }
    }
    prop_assert!(d < 1e-7, "distance to Clarabel {:e}", d);
    Ok(Some(d))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn random_qps_match_clarabel(seed in any::<u64>(), n in 2usize..16, n_box in 0usize..20, n_gen in 0usize..25) {
        let inst = random_instance(&mut Rng::new(seed), n, n_box, n_gen);
        check(&inst)?;
    }

    #[test]
    fn mpc_sized_qps_match_clarabel(seed in any::<u64>()) {
        let inst = random_instance(&mut Rng::new(seed), 20, 20, 40);
        check(&inst)?;
    }
}

/// Distances to Clarabel over a fixed sample (n up to 41, m up to 200),
/// printed for the record (`--nocapture`).
#[test]
fn distance_to_clarabel_over_a_sample() {
    let mut distances = vec![];
    let (mut active, mut rows, mut skipped) = (0u64, 0u64, 0);
    for seed in 0..400 {
        let mut rng = Rng::new(seed);
        let n = 2 + rng.below(40);
        let (n_box, n_gen) = (rng.below(2 * n), rng.below(3 * n));
        let inst = random_instance(&mut rng, n, n_box, n_gen);
        let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
        active += u64::from(qp.solve(&inst.f, &inst.lo, &inst.hi).active_rows);
        rows += inst.lo.len() as u64;
        match check(&inst).unwrap() {
            Some(d) => distances.push(d),
            None => skipped += 1,
        }
    }
    distances.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let worst = *distances.last().unwrap();
    println!(
        "distance to Clarabel over {} instances ({skipped} not solved by Clarabel): median {:e}, worst {worst:e}; active rows {:.1}% of {rows}",
        distances.len(),
        distances[distances.len() / 2],
        100.0 * active as f64 / rows as f64
    );
    assert!(worst < 1e-7);
}

/// A seed that proptest found: the solver's point has KKT residual ~2e-15
/// (independent check) while Clarabel's lies 2e-7 away at `1e-13`, and
/// comes nearer as its tolerance tightens (6.7e-5, 6.1e-6, 5.1e-7 at
/// `1e-8`, `1e-10`, `1e-12`; 2.4e-8 at `1e-14`): the distance is
/// Clarabel's, and [`check`] passes on the tighter reference.
#[test]
fn clarabel_at_1e_13_can_be_the_inaccurate_one() {
    let inst = random_instance(&mut Rng::new(3817213597656609283), 12, 12, 9);
    let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
    assert_eq!(
        qp.solve(&inst.f, &inst.lo, &inst.hi).status,
        QpStatus::Solved
    );
    let kkt = kkt_residual(&inst, qp.solution(), qp.multipliers(), qp.slacks());
    assert!(kkt < 1e-12, "KKT residual {kkt:e}");
    let distance = |eps| rel_diff(qp.solution(), &clarabel_reference_with(&inst, eps).unwrap());
    let (loose, tight) = (distance(1e-13), distance(1e-14));
    assert!(
        tight < 1e-7 && tight < loose / 4.0,
        "{loose:e} -> {tight:e}"
    );
    assert!(check(&inst).unwrap().is_some());
}
