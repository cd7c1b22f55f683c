//! Linear MPC on the two double integrators left by feedback linearization.
//!
//! Each axis `y_i'' = v_i` is discretized exactly (zero-order hold, period
//! `h`): `x_{k+1} = A x_k + B v_k` with `x = (y_i, y_i')`,
//! `A = [[1, h], [0, 1]]`, `B = [h^2/2, h]'`.
//!
//! **Error formulation** (default). With the reference known over the horizon,
//! the error `e = x - x*` obeys the same model with input `u~ = v - y*''`
//! (exactly so when the reference acceleration is constant over each period).
//! The QP over `U~ = (u~_0, ..., u~_{N-1})` minimizes
//!
//! ```text
//! sum_{j=1}^{N-1} e_j' Q e_j + e_N' P e_N + r sum_j u~_j^2,   Q = diag(q_pos, q_vel)
//! ```
//!
//! with `P` the solution of the discrete Riccati equation (so the finite
//! horizon behaves like the infinite one; `P = Q` if `terminal = false`),
//! subject to the hard input bounds `-a_max - y*''_j <= u~_j <= a_max - y*''_j`
//! and, optionally, soft bounds on the predicted position and velocity
//! (slack with an exact penalty, so the QP is always feasible). The first
//! input is applied: `v = u~_0 + y*''(t)`.
//!
//! **Literal formulation**: eq. (24) of the paper as printed, the cost
//! `sum (x_j - x*_j)' Q (x_j - x*_j) + r v_j^2` on the absolute state and
//! input. Following a circle needs a centripetal acceleration all the time,
//! which this cost penalizes; the robot settles on a smaller, lagging circle.
//!
//! **Wheel limits** (`constraint_mode = "wheel"`, not in the paper): instead
//! of the per-axis boxes, one QP over the inputs of both axes with rows for
//! the wheel torques (exact at the current step), wheel speeds, body speeds
//! and body accelerations along the horizon; see [`limits`] and [`coupled`].
//!
//! The condensed form is in [`prediction`], the per-axis QP in [`axis`], the
//! coupled QP in [`coupled`], the controller in [`FlMpc`].

pub mod axis;
mod controller;
pub mod coupled;
pub mod limits;
pub mod observer;
pub mod prediction;
mod settings;

pub use controller::FlMpc;
pub use coupled::CoupledQp;
pub use limits::{ConstraintMode, Limits};
pub use observer::{Observer, ObserverSettings};
pub use settings::{AxisBounds, Formulation, Interval, MpcSettings, SolverKind, MAX_HORIZON};
