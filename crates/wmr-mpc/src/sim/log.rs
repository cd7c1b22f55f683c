//! The log of a closed-loop run: one row per control step, the columns of
//! the CLI's `log.csv` and of the Python package's `result.log`, defined
//! once here.
//!
//! Every column is a number of the step's [`StepRecord`] except
//! `qp_status`, the name of the step's worst QP status (`"none"` for
//! controllers without QPs, whose `solve_us`, `qp_iterations` and
//! `active_rows` are 0). `solve_us` is a wall-clock time: it differs from
//! run to run, every other column is a function of the scenario.

use std::borrow::Cow;
use std::fmt;

use super::StepRecord;

/// Columns of the log, in order: time; true state `(x_c, y_c, phi,
/// theta_r, theta_l, omega_r, omega_l)`; applied and commanded torques;
/// output point, reference and their error (`e_x, e_y` and its norm
/// `error`); the MPC input `v`; the QP report; the torques the motors
/// deliver; the wheel-speed and twist set-points.
pub const COLUMNS: [&str; 31] = [
    "t",
    "x_c",
    "y_c",
    "phi",
    "theta_r",
    "theta_l",
    "omega_r",
    "omega_l",
    "tau_r",
    "tau_l",
    "tau_cmd_r",
    "tau_cmd_l",
    "x_p",
    "y_p",
    "x_ref",
    "y_ref",
    "e_x",
    "e_y",
    "error",
    "v_x",
    "v_y",
    "solve_us",
    "qp_status",
    "qp_iterations",
    "active_rows",
    "tau_motor_r",
    "tau_motor_l",
    "omega_cmd_r",
    "omega_cmd_l",
    "v_cmd",
    "w_cmd",
];

/// One value of a table the library produces (a log row, a sweep row).
/// Its [`Display`](fmt::Display) is the text of a CSV cell: numbers in
/// Rust's shortest form that reads back to the same `f64` (`0.1`, `3`,
/// `1e-7`), booleans as `true`/`false`, a missing value empty.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell<'a> {
    /// A real number.
    Float(f64),
    /// A count or an index.
    Int(u64),
    /// A yes/no value.
    Bool(bool),
    /// A name or a message.
    Text(Cow<'a, str>),
    /// No value (a metric a run does not have).
    Missing,
}

impl fmt::Display for Cell<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Cell::Float(x) => write!(f, "{x}"),
            Cell::Int(n) => write!(f, "{n}"),
            Cell::Bool(b) => write!(f, "{b}"),
            Cell::Text(s) => f.write_str(s),
            Cell::Missing => Ok(()),
        }
    }
}

impl Cell<'_> {
    /// The value as a number: a float, a count, a boolean as 0 or 1; `None`
    /// for text and missing values.
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Cell::Float(x) => Some(x),
            Cell::Int(n) => Some(n as f64),
            Cell::Bool(b) => Some(f64::from(u8::from(b))),
            Cell::Text(_) | Cell::Missing => None,
        }
    }
}

/// The log row of `r`, in the order of [`COLUMNS`] (no allocation).
pub fn row(r: &StepRecord) -> [Cell<'static>; COLUMNS.len()] {
    let e = r.error();
    let q = &r.state.q;
    let (solve_us, status, iterations, active) = match &r.qp {
        Some(qp) => (
            qp.solve_us,
            qp.status.as_str(),
            qp.iterations.into(),
            qp.active_rows.into(),
        ),
        None => (0.0, "none", 0, 0),
    };
    let sp = &r.setpoints;
    let f = Cell::Float;
    [
        f(r.t),
        f(q[0]),
        f(q[1]),
        f(q[2]),
        f(q[3]),
        f(q[4]),
        f(r.state.nu[0]),
        f(r.state.nu[1]),
        f(r.tau[0]),
        f(r.tau[1]),
        f(r.tau_cmd[0]),
        f(r.tau_cmd[1]),
        f(r.point[0]),
        f(r.point[1]),
        f(r.reference[0]),
        f(r.reference[1]),
        f(e[0]),
        f(e[1]),
        f(e.norm()),
        f(r.v[0]),
        f(r.v[1]),
        f(solve_us),
        Cell::Text(Cow::Borrowed(status)),
        Cell::Int(iterations),
        Cell::Int(active),
        f(r.motor_torque[0]),
        f(r.motor_torque[1]),
        f(sp.wheel_speed[0]),
        f(sp.wheel_speed[1]),
        f(sp.twist[0]),
        f(sp.twist[1]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn cells_print_as_csv_text() {
        let cells = [
            Cell::Float(0.1),
            Cell::Float(3.0),
            Cell::Float(-1e-7),
            Cell::Float(f64::NAN),
            Cell::Int(42),
            Cell::Bool(true),
            Cell::Text("solved".into()),
            Cell::Missing,
        ];
        let text: Vec<String> = cells.iter().map(|c| c.to_string()).collect();
        assert_eq!(
            text,
            ["0.1", "3", "-0.0000001", "NaN", "42", "true", "solved", ""]
        );
        // The float text reads back to the same number.
        for x in [0.1, 1.0 / 3.0, -2.5e-300, 6.02e23] {
            let back: f64 = Cell::Float(x).to_string().parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits());
        }
    }

    #[test]
    fn rows_hold_the_record_in_column_order() {
        let scenario = Scenario {
            duration: 0.25,
            ..Scenario::default()
        };
        let sim = scenario.simulate().unwrap();
        let r = &sim.records[3];
        let row = row(r);
        let get = |name: &str| {
            let i = COLUMNS.iter().position(|c| *c == name).unwrap();
            row[i].clone()
        };
        assert_eq!(get("t"), Cell::Float(r.t));
        assert_eq!(get("phi"), Cell::Float(r.state.q[2]));
        assert_eq!(get("tau_cmd_l"), Cell::Float(r.tau_cmd[1]));
        assert_eq!(get("y_ref"), Cell::Float(r.reference[1]));
        let (ex, ey) = (get("e_x").as_f64().unwrap(), get("e_y").as_f64().unwrap());
        let norm = get("error").as_f64().unwrap();
        assert!((norm - ex.hypot(ey)).abs() <= 1e-15 * norm);
        assert_eq!(ex, r.point[0] - r.reference[0]);
        assert_eq!(get("qp_status"), Cell::Text("solved".into()));
        assert_eq!(get("w_cmd"), Cell::Float(r.setpoints.twist[1]));
        // Column names are unique.
        let mut names = COLUMNS.to_vec();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), COLUMNS.len());
    }
}
