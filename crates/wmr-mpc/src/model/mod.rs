//! The dynamic model of a differential-drive robot with nonholonomic constraints.
//!
//! Coordinates `q = (x_c, y_c, phi, theta_r, theta_l)`: the platform's centre
//! of mass `P_c`, which lies a distance `d` ahead of the axle midpoint `P_0`,
//! the heading, and the wheel angles. The wheels (radius `r`) are `2b` apart.
//! Three constraints `A(q) q' = 0` (no side slip, rolling without slip):
//!
//! ```text
//! A(q) = [ -sin phi   cos phi  -d  0  0 ]
//!        [ -cos phi  -sin phi  -b  r  0 ]
//!        [ -cos phi  -sin phi   b  0  r ]
//! ```
//!
//! The admissible velocities are `q' = S(q) nu` with `nu = (theta_r', theta_l')`
//! and, with `c = r/(2b)`,
//!
//! ```text
//! S(q) = [ c(b cos phi - d sin phi)   c(b cos phi + d sin phi) ]
//!        [ c(b sin phi + d cos phi)   c(b sin phi - d cos phi) ]
//!        [ c                          -c                       ]
//!        [ 1                           0                       ]
//!        [ 0                           1                       ]
//! ```
//!
//! Lagrange's equations `M(q) q'' + V(q, q') = E tau - A(q)' lambda` with
//! `m = m_c + 2 m_w`, `I = I_c + 2 m_w (d^2 + b^2) + 2 I_m` and the coupling
//! coefficient `kappa` ([`Coupling`]):
//! `M = [[m, 0, kappa sin phi, 0, 0], [0, m, -kappa cos phi, 0, 0],
//! [kappa sin phi, -kappa cos phi, I, 0, 0], [0, 0, 0, I_w, 0], [0, 0, 0, 0, I_w]]`,
//! `V = [kappa phi'^2 cos phi, kappa phi'^2 sin phi, 0, 0, 0]`, `E = [0; 0; 0; I_2]`.
//! Multiplying by `S'` (with `S' A' = 0` and `S' E = I`) removes the
//! constraint forces and leaves the reduced model
//!
//! ```text
//! S'MS nu' + S'(M S' nu + V) = tau .
//! ```
//!
//! `S'MS` does not depend on `q`: the kinetic energy
//! `T = 1/2 m (v^2 + d^2 omega^2) - kappa d omega^2 + 1/2 I omega^2 + 1/2 I_w |nu|^2`
//! (`v` the axle speed, `omega = phi'`) is the same in every pose.

mod dynamics;
mod params;

pub use dynamics::{Matrix3x5, Matrix5, Matrix5x2, RobotModel, RobotState};
pub use params::{Coupling, RobotParams};
