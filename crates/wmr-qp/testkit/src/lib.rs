//! Test code shared by the solver suites of `wmr-qp` (`DualActiveSet`) and
//! `wmr-mpc` (`ClarabelQp`): a KKT verifier written from the optimality
//! conditions ([`verify`], independent of `wmr_qp::kkt_residual`), classic
//! small QPs with published optima ([`classic`]) and generated families of
//! hard cases ([`families`]).

pub mod classic;
pub mod families;
pub mod verify;

use wmr_qp::QpProblem;

/// One QP with the data of one solve.
#[derive(Clone, Debug)]
pub struct Case {
    /// Name for messages.
    pub name: String,
    /// The fixed data.
    pub problem: QpProblem,
    /// Linear cost.
    pub f: Vec<f64>,
    /// Lower bounds.
    pub lo: Vec<f64>,
    /// Upper bounds.
    pub hi: Vec<f64>,
    /// What is known about the answer.
    pub expect: Expect,
}

/// What is known about a case's answer.
#[derive(Clone, Debug)]
pub enum Expect {
    /// A published optimum: the point and the objective value including
    /// `constant` (the part of the published objective that is not in
    /// `1/2 u'Hu + f'u`).
    Optimum {
        /// The optimal point.
        u: Vec<f64>,
        /// The optimal value of the published objective.
        value: f64,
        /// Constant term of the published objective.
        constant: f64,
    },
    /// Feasible; the optimum is not known in closed form.
    Feasible,
    /// Infeasible, with a dual ray that proves it (checked by
    /// [`verify::is_farkas_ray`]).
    Infeasible {
        /// The ray, one entry per row.
        ray: Vec<f64>,
    },
}
