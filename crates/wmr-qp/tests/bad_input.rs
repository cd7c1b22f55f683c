//! Bad input gives a `QpError` that names the entry and its value (set-up
//! and `try_solve`), or a status that is never `Solved` (`solve`); never a
//! panic.

use nalgebra::DMatrix;
use wmr_qp::{DualActiveSet, DualActiveSetSettings, QpError, QpProblem, QpSolver, QpStatus};

const INF: f64 = f64::INFINITY;

fn problem() -> QpProblem {
    QpProblem {
        h: DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]),
        g: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 1.0]),
        soft: vec![None, None],
    }
}

fn new(p: &QpProblem) -> Result<DualActiveSet, QpError> {
    DualActiveSet::new(p, DualActiveSetSettings::default())
}

#[test]
fn set_up_data_with_nan_or_inf_is_refused_by_entry() {
    for (field, value) in [("H", f64::NAN), ("H", INF), ("G", f64::NAN), ("G", -INF)] {
        let mut p = problem();
        let m = if field == "H" { &mut p.h } else { &mut p.g };
        m[(1, 0)] = value;
        if field == "H" {
            p.h[(0, 1)] = value;
        }
        let e = new(&p).unwrap_err();
        assert!(
            matches!(e, QpError::NotFinite { field: f, row: 0 | 1, col: Some(0 | 1), .. } if f == field),
            "{e:?}"
        );
        assert!(e.to_string().contains(field), "{e}");
    }
    let mut p = problem();
    p.h[(0, 1)] = 0.7;
    assert!(matches!(
        new(&p),
        Err(QpError::NotSymmetric { row: 1, col: 0, .. })
    ));
    let mut p = problem();
    p.soft.pop();
    assert!(matches!(new(&p), Err(QpError::Shape { .. })));
}

#[test]
fn per_solve_data_is_refused_by_entry_and_never_solved() {
    let mut qp = new(&problem()).unwrap();
    let (f, lo, hi) = ([1.0, -1.0], [-1.0, -1.0], [1.0, 1.0]);
    type Data = (Vec<f64>, Vec<f64>, Vec<f64>, &'static str);
    let cases: Vec<Data> = vec![
        (vec![f64::NAN, 0.0], lo.to_vec(), hi.to_vec(), "f[0]"),
        (vec![0.0, INF], lo.to_vec(), hi.to_vec(), "f[1]"),
        (f.to_vec(), vec![-1.0, f64::NAN], hi.to_vec(), "lo[1]"),
        (f.to_vec(), vec![INF, -1.0], hi.to_vec(), "lo[0]"),
        (f.to_vec(), lo.to_vec(), vec![-INF, 1.0], "hi[0]"),
        (f.to_vec(), lo.to_vec(), vec![1.0], "hi"),
        (vec![1.0], lo.to_vec(), hi.to_vec(), "f"),
        (f.to_vec(), vec![2.0, -1.0], hi.to_vec(), "row 0"),
    ];
    for (f, lo, hi, name) in cases {
        let e = qp.try_solve(&f, &lo, &hi).unwrap_err();
        assert!(e.to_string().contains(name), "{name}: {e}");
        let status = qp.solve(&f, &lo, &hi).status;
        let want = if name == "row 0" {
            QpStatus::Infeasible
        } else {
            QpStatus::InvalidData
        };
        assert_eq!(status, want, "{name}");
    }
    // Good data still solves, through both entry points.
    assert_eq!(qp.try_solve(&f, &lo, &hi).unwrap().status, QpStatus::Solved);
}

#[test]
fn bad_settings_name_the_setting() {
    let bad = DualActiveSetSettings {
        check_tolerance: 2.0,
        ..DualActiveSetSettings::default()
    };
    let e = DualActiveSet::new(&problem(), bad).unwrap_err();
    assert!(e.to_string().contains("check_tolerance = 2"), "{e}");
}
