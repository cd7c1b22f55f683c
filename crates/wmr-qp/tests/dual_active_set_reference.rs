//! The dual active-set solver against Clarabel on random strictly convex QPs
//! with active rows, and its KKT residuals checked independently.

mod common;

use common::{clarabel_reference, kkt_residual, random_instance, rel_diff, Instance, Rng};
use proptest::prelude::*;
use wmr_qp::problem::{QpSolver, QpStatus};
use wmr_qp::{DualActiveSet, DualActiveSetSettings};

/// Solves cold, checks status, KKT (< 1e-9) and the distance to Clarabel
/// (< 1e-7 relative, Clarabel's own accuracy). Returns that distance, or
/// `None` if Clarabel did not solve the instance.
fn check(inst: &Instance) -> Result<Option<f64>, TestCaseError> {
    let mut qp = DualActiveSet::new(&inst.problem, DualActiveSetSettings::default()).unwrap();
    let info = qp.solve(&inst.f, &inst.lo, &inst.hi);
    prop_assert_eq!(info.status, QpStatus::Solved, "{:?}", info);
    let kkt = kkt_residual(inst, qp.solution(), qp.multipliers(), qp.slacks());
    prop_assert!(kkt < 1e-9, "KKT residual {:e}", kkt);
    let Some(reference) = clarabel_reference(inst) else {
        return Ok(None);
    };
    let d = rel_diff(qp.solution(), &reference);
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
