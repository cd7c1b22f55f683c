//! `ClarabelQp` on the peer problems of `wmr-qp-testkit` (the same suite
//! as `crates/wmr-qp/tests/peer_problems.rs` runs for `DualActiveSet`):
//! the Hock-Schittkowski QPs reach their published optima (the semidefinite
//! HS51 too: an interior-point method needs no positive definite `H`), and
//! on the generated hard families a `Solved` answer always passes the
//! testkit's KKT verifier.

use wmr_mpc::qp::{ClarabelQp, ClarabelSettings, QpError, QpSolver, QpStatus};
use wmr_qp_testkit::{classic, families, verify, Case, Expect};

/// Solves `case`; asserts that `Solved` passes the verifier at the
/// backend's check tolerance. `None` if the set-up refused `H`.
fn solve(case: &Case) -> Option<(QpStatus, ClarabelQp)> {
    let settings = ClarabelSettings::default();
    let mut qp = match ClarabelQp::new(&case.problem, settings) {
        Ok(qp) => qp,
        Err(QpError::NotPositiveDefinite { .. }) => return None,
        Err(e) => panic!("{}: {e}", case.name),
    };
    let info = qp.solve(&case.f, &case.lo, &case.hi);
    if info.status == QpStatus::Solved {
        let (u, y, s) = (qp.solution(), qp.multipliers(), qp.slacks());
        let v = verify::kkt(&case.problem, &case.f, &case.lo, &case.hi, u, y, s).max();
        assert!(
            v <= settings.check_tolerance,
            "{}: Solved with KKT violation {v:e}",
            case.name
        );
    }
    Some((info.status, qp))
}

#[test]
fn hock_schittkowski_problems_reach_their_published_optima() {
    for case in classic::all() {
        let Expect::Optimum { u, value, constant } = &case.expect else {
            unreachable!()
        };
        // ClarabelQp's own set-up check asks for a Cholesky factor of H.
        let Some((status, qp)) = solve(&case) else {
            assert_eq!(case.name, "HS51");
            continue;
        };
        assert_eq!(status, QpStatus::Solved, "{}", case.name);
        for (a, b) in qp.solution().iter().zip(u) {
            assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "{}", case.name);
        }
        let f = verify::objective(&case.problem, &case.f, qp.solution(), qp.slacks()) + constant;
        assert!(
            (f - value).abs() <= 1e-7 * (1.0 + value.abs()),
            "{}: {f}",
            case.name
        );
    }
}

#[test]
fn generated_families_never_get_a_wrong_solved() {
    let mut solved = 0;
    for case in families::all(3) {
        let Some((status, _)) = solve(&case) else {
            continue;
        };
        match case.expect {
            Expect::Infeasible { .. } => assert_ne!(status, QpStatus::Solved, "{}", case.name),
            _ => solved += usize::from(status == QpStatus::Solved),
        }
    }
    assert!(solved >= 6, "{solved}");
}
