//! The Lagrange model `M(q) q'' + V(q, q') = E tau - A(q)' lambda` and its
//! reduction to the wheel speeds.

use nalgebra::{Matrix2, SMatrix, Vector2, Vector5};

use super::params::RobotParams;
use crate::error::Result;

/// 5 x 5 matrix (generalized coordinates).
pub type Matrix5 = SMatrix<f64, 5, 5>;
/// 5 x 2 matrix (coordinates x wheel speeds).
pub type Matrix5x2 = SMatrix<f64, 5, 2>;
/// 3 x 5 matrix (constraints x coordinates).
pub type Matrix3x5 = SMatrix<f64, 3, 5>;

/// Full state of the robot: generalized coordinates and wheel speeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotState {
    /// `q = (x_c, y_c, phi, theta_r, theta_l)`: centre of mass `P_c` in the
    /// world frame (m), heading (rad, unwrapped), right and left wheel angles (rad).
    pub q: Vector5<f64>,
    /// `nu = (theta_r', theta_l')`: wheel speeds (rad/s).
    pub nu: Vector2<f64>,
}

impl RobotState {
    /// The robot at rest at pose `(x_c, y_c, phi)` with wheel angles zero.
    pub fn at_rest(x_c: f64, y_c: f64, phi: f64) -> Self {
        RobotState {
            q: Vector5::new(x_c, y_c, phi, 0.0, 0.0),
            nu: Vector2::zeros(),
        }
    }

    /// Heading `phi`.
    pub fn phi(&self) -> f64 {
        self.q[2]
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.nu.iter()).all(|x| x.is_finite())
    }
}

/// The dynamic model of one robot: the matrices of the paper, as corrected in
/// the crate docs, for a fixed parameter set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotModel {
    params: RobotParams,
    /// `S' M S`, constant in `q` (the kinetic energy does not depend on the pose).
    reduced_mass: Matrix2<f64>,
    reduced_mass_inv: Matrix2<f64>,
    /// `c = r / (2b)` of [`RobotParams::c`], kept: the integrator's
    /// right-hand side uses it at every stage.
    c: f64,
    /// `c mu r` of [`reduced_velocity_terms`](Self::reduced_velocity_terms).
    velocity_gain: f64,
}

impl RobotModel {
    /// Builds the model after checking the parameters.
    pub fn new(params: RobotParams) -> Result<Self> {
        params.validate("robot")?;
        let reduced_mass = Self::reduced_mass_of(&params);
        let reduced_mass_inv = reduced_mass
            .try_inverse()
            .expect("S'MS is positive definite once the parameters are valid");
        let mu = params.mass() * params.d - params.coupling_coefficient();
        Ok(RobotModel {
            params,
            reduced_mass,
            reduced_mass_inv,
            c: params.c(),
            velocity_gain: params.c() * mu * params.r,
        })
    }

    /// `S' M S` of `params` (constant in `q`); [`RobotParams::validate`]
    /// checks that it can be inverted.
    pub(crate) fn reduced_mass_of(params: &RobotParams) -> Matrix2<f64> {
        let s = Self::null_space_of(params, 0.0);
        s.transpose() * Self::inertia_of(params, 0.0) * s
    }

    /// The parameters.
    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    fn inertia_of(p: &RobotParams, phi: f64) -> Matrix5 {
        let (s, c) = phi.sin_cos();
        let k = p.coupling_coefficient();
        let m = p.mass();
        let mut mm = Matrix5::zeros();
        mm[(0, 0)] = m;
        mm[(1, 1)] = m;
        mm[(0, 2)] = k * s;
        mm[(2, 0)] = k * s;
        mm[(1, 2)] = -k * c;
        mm[(2, 1)] = -k * c;
        mm[(2, 2)] = p.inertia();
        mm[(3, 3)] = p.i_w;
        mm[(4, 4)] = p.i_w;
        mm
    }

    fn null_space_of(p: &RobotParams, phi: f64) -> Matrix5x2 {
        let (s, co) = phi.sin_cos();
        Self::null_space_at(p, p.c(), s, co)
    }

    /// `S` for the heading whose sine and cosine are `s`, `co` (`c = r / (2b)`).
    fn null_space_at(p: &RobotParams, c: f64, s: f64, co: f64) -> Matrix5x2 {
        let (b, d) = (p.b, p.d);
        Matrix5x2::new(
            c * (b * co - d * s),
            c * (b * co + d * s),
            c * (b * s + d * co),
            c * (b * s - d * co),
            c,
            -c,
            1.0,
            0.0,
            0.0,
            1.0,
        )
    }

    /// Inertia matrix `M(q)` (it depends on the heading only).
    pub fn inertia(&self, phi: f64) -> Matrix5 {
        Self::inertia_of(&self.params, phi)
    }

    /// Velocity terms `V(q, q') q' = [kappa phi'^2 cos(phi), kappa phi'^2 sin(phi), 0, 0, 0]`.
    pub fn velocity_terms(&self, phi: f64, phi_dot: f64) -> Vector5<f64> {
        let k = self.params.coupling_coefficient() * phi_dot * phi_dot;
        Vector5::new(k * phi.cos(), k * phi.sin(), 0.0, 0.0, 0.0)
    }

    /// Constraint matrix `A(q)` of `A(q) q' = 0`: no side slip at `P_0`, rolling
    /// without slip of the right and left wheels.
    pub fn constraints(&self, phi: f64) -> Matrix3x5 {
        let (s, c) = phi.sin_cos();
        let p = &self.params;
        Matrix3x5::new(
            -s, c, -p.d, 0.0, 0.0, //
            -c, -s, -p.b, p.r, 0.0, //
            -c, -s, p.b, 0.0, p.r,
        )
    }

    /// Null-space matrix `S(q)` with `A(q) S(q) = 0` and `q' = S(q) nu`.
    pub fn null_space(&self, phi: f64) -> Matrix5x2 {
        let (s, co) = phi.sin_cos();
        Self::null_space_at(&self.params, self.c, s, co)
    }

    /// Time derivative `S'(q, q') = dS/dphi * phi'`.
    pub fn null_space_dot(&self, phi: f64, phi_dot: f64) -> Matrix5x2 {
        let (s, co) = phi.sin_cos();
        let p = &self.params;
        let c = p.c() * phi_dot;
        let (b, d) = (p.b, p.d);
        let mut sd = Matrix5x2::zeros();
        sd[(0, 0)] = c * (-b * s - d * co);
        sd[(0, 1)] = c * (-b * s + d * co);
        sd[(1, 0)] = c * (b * co - d * s);
        sd[(1, 1)] = c * (b * co + d * s);
        sd
    }

    /// Input matrix `E`: the torques act on the wheel angles, `S' E = I`.
    pub fn input_matrix(&self) -> Matrix5x2 {
        let mut e = Matrix5x2::zeros();
        e[(3, 0)] = 1.0;
        e[(4, 1)] = 1.0;
        e
    }

    /// Heading rate `phi' = r/(2b) (nu_r - nu_l)`.
    pub fn heading_rate(&self, nu: &Vector2<f64>) -> f64 {
        self.c * (nu[0] - nu[1])
    }

    /// Body speeds `(v, omega)`: forward speed of the axle midpoint and yaw rate.
    pub fn body_velocity(&self, nu: &Vector2<f64>) -> Vector2<f64> {
        let r = self.params.r;
        Vector2::new(0.5 * r * (nu[0] + nu[1]), self.heading_rate(nu))
    }

    /// Reduced inertia `S' M S` (2 x 2, constant).
    pub fn reduced_mass(&self) -> &Matrix2<f64> {
        &self.reduced_mass
    }

    /// Inverse of the reduced inertia.
    pub fn reduced_mass_inv(&self) -> &Matrix2<f64> {
        &self.reduced_mass_inv
    }

    /// Reduced velocity terms `S' (M S' nu + V)`. For this model they do not
    /// depend on the pose: with `mu = m d - kappa` and `phi' = c (nu_r - nu_l)`,
    ///
    /// ```text
    /// S' (M S' nu + V) = c mu phi' r (nu_l, -nu_r)
    /// ```
    ///
    /// (multiply out `M S' nu + V`: its heading row is `-kappa phi' v`, its
    /// position rows `phi' (m v + ...)` rotate with `S`, and the products
    /// with `S'` lose every `phi`). They do no work: `nu' S'(M S' nu + V) = 0`.
    /// `tests/model_identities.rs` checks the form against the matrices.
    pub fn reduced_velocity_terms(&self, nu: &Vector2<f64>) -> Vector2<f64> {
        let k = self.velocity_gain * self.heading_rate(nu);
        Vector2::new(k * nu[1], -k * nu[0])
    }

    /// Wheel accelerations of the reduced model
    /// `nu' = (S'MS)^-1 (tau - S'(M S' nu + V))`.
    pub fn wheel_acceleration(&self, state: &RobotState, tau: &Vector2<f64>) -> Vector2<f64> {
        self.reduced_mass_inv * (tau - self.reduced_velocity_terms(&state.nu))
    }

    /// Torques that produce wheel accelerations `nu_dot` (inverse dynamics).
    pub fn torque_for(&self, state: &RobotState, nu_dot: &Vector2<f64>) -> Vector2<f64> {
        self.reduced_mass * nu_dot + self.reduced_velocity_terms(&state.nu)
    }

    /// State derivative `(q', nu') = (S(q) nu, nu')` under torques `tau`.
    pub fn derivative(
        &self,
        state: &RobotState,
        tau: &Vector2<f64>,
    ) -> (Vector5<f64>, Vector2<f64>) {
        (
            self.null_space(state.phi()) * state.nu,
            self.wheel_acceleration(state, tau),
        )
    }

    /// [`derivative`](Self::derivative) at wheel speeds `nu` with the sine
    /// and cosine of the heading given (`(sin phi, cos phi)`), for
    /// integrators that have them (the derivative depends on the state
    /// through `nu` and the heading only).
    pub(crate) fn derivative_at(
        &self,
        nu: &Vector2<f64>,
        tau: &Vector2<f64>,
        (s, c): (f64, f64),
    ) -> (Vector5<f64>, Vector2<f64>) {
        (
            Self::null_space_at(&self.params, self.c, s, c) * nu,
            self.reduced_mass_inv * (tau - self.reduced_velocity_terms(nu)),
        )
    }

    /// Kinetic energy `T = 1/2 nu' S'MS nu`.
    pub fn kinetic_energy(&self, nu: &Vector2<f64>) -> f64 {
        0.5 * nu.dot(&(self.reduced_mass * nu))
    }
}
