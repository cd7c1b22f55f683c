//! `DualActiveSet` on problems nobody here wrote the solver for: the
//! classic Hock-Schittkowski QPs with their published optima and the
//! generated hard families of `wmr-qp-testkit` (Hessians singular to
//! rounding, duplicate and nearly parallel rows, equality rows, infeasible
//! problems with known rays). Every answer is judged by the testkit's own
//! KKT verifier; the rule of all of them: never `Solved` on a wrong point.

use wmr_qp::{DualActiveSet, DualActiveSetSettings, QpError, QpSolver, QpStatus};
use wmr_qp_testkit::{classic, families, verify, Case, Expect};

/// The settings variants every case is solved with.
fn variants() -> [DualActiveSetSettings; 3] {
    [
        DualActiveSetSettings::default(),
        DualActiveSetSettings {
            warm_start: false,
            seed_simple_bounds: false,
            ..DualActiveSetSettings::default()
        },
        DualActiveSetSettings {
            shift_stride: 1,
            ..DualActiveSetSettings::default()
        },
    ]
}

/// What one solve did.
struct Outcome {
    status: QpStatus,
    /// The verifier's largest violation (for any status).
    violation: f64,
    solver: DualActiveSet,
}

/// Solves `case` twice (cold, then warm from itself) and checks the rule:
/// a `Solved` answer passes the verifier at `1e-9`, an `Infeasible` one
/// comes with a ray the verifier accepts. `None` if the set-up refused `H`.
fn solve(case: &Case, settings: DualActiveSetSettings) -> Option<Outcome> {
    let mut solver = match DualActiveSet::new(&case.problem, settings) {
        Ok(s) => s,
        Err(QpError::NotPositiveDefinite { .. }) => return None,
        Err(e) => panic!("{}: set-up error {e}", case.name),
    };
    let mut last = None;
    for _ in 0..2 {
        let info = solver.solve(&case.f, &case.lo, &case.hi);
        let (u, y, s) = (solver.solution(), solver.multipliers(), solver.slacks());
        let v = verify::kkt(&case.problem, &case.f, &case.lo, &case.hi, u, y, s).max();
        match info.status {
            QpStatus::Solved => {
                assert!(v <= 1e-9, "{}: Solved with KKT violation {v:e}", case.name)
            }
            QpStatus::Infeasible => {
                if let Some(ray) = solver.certificate() {
                    assert!(
                        verify::is_farkas_ray(&case.problem, &case.lo, &case.hi, ray, 1e-9),
                        "{}: Infeasible with a ray the verifier refuses: {ray:?}",
                        case.name
                    );
                }
            }
            _ => {}
        }
        last = Some((info.status, v));
    }
    let (status, violation) = last.unwrap();
    Some(Outcome {
        status,
        violation,
        solver,
    })
}

#[test]
fn hock_schittkowski_problems_reach_their_published_optima() {
    for case in classic::all() {
        let Expect::Optimum { u, value, constant } = &case.expect else {
            unreachable!()
        };
        for settings in variants() {
            let Some(out) = solve(&case, settings) else {
                // Only the semidefinite HS51 may be refused.
                assert_eq!(case.name, "HS51", "{} refused", case.name);
                continue;
            };
            assert_eq!(
                out.status,
                QpStatus::Solved,
                "{} ({:e})",
                case.name,
                out.violation
            );
            let got = out.solver.solution();
            for (a, b) in got.iter().zip(u) {
                assert!(
                    (a - b).abs() <= 1e-6 * (1.0 + b.abs()),
                    "{}: {got:?}",
                    case.name
                );
            }
            let f = verify::objective(&case.problem, &case.f, got, out.solver.slacks()) + constant;
            assert!(
                (f - value).abs() <= 1e-8 * (1.0 + value.abs()),
                "{}: objective {f} against {value}",
                case.name
            );
        }
    }
}

#[test]
fn the_semidefinite_hs51_is_refused_with_the_row_of_its_zero_pivot() {
    let case = classic::hs51();
    let e = DualActiveSet::new(&case.problem, DualActiveSetSettings::default()).unwrap_err();
    assert!(
        matches!(e, QpError::NotPositiveDefinite { row: 2, .. }),
        "{e:?}"
    );
}

#[test]
fn generated_families_never_get_a_wrong_solved() {
    let (mut solved, mut refused, mut other) = (0, 0, 0);
    for case in families::all(6) {
        for settings in variants() {
            let Some(out) = solve(&case, settings) else {
                refused += 1;
                continue;
            };
            match (&case.expect, out.status) {
                (Expect::Infeasible { ray }, status) => {
                    assert!(
                        verify::is_farkas_ray(&case.problem, &case.lo, &case.hi, ray, 1e-12),
                        "{}: the construction's ray",
                        case.name
                    );
                    assert_eq!(status, QpStatus::Infeasible, "{}", case.name);
                    assert!(out.solver.certificate().is_some(), "{}", case.name);
                }
                (_, QpStatus::Solved) => solved += 1,
                (_, status) => {
                    // Only nearly singular Hessians may fail to solve (from
                    // cond(H) = 1e8 on, rounding leaves KKT residuals above
                    // the 1e-9 of the final check: Inaccurate).
                    assert!(
                        case.name.starts_with("ill-conditioned") && !case.name.contains("cond=1e6"),
                        "{}: {status:?}",
                        case.name
                    );
                    other += 1;
                }
            }
        }
    }
    eprintln!("solved {solved}, refused {refused}, other statuses {other}");
    // The well-posed ones (cond(H) = 1e6, degenerate rows) all solve.
    assert!(solved >= 2 * 6 * variants().len(), "{solved}");
}
