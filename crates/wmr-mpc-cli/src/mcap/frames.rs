//! The robot's frames in `run.mcap` (ROS REP 103 and 105) and their maths.
//!
//! - `odom`: the scenario's world frame, fixed; the reference is given in it.
//! - `base_link`: the axle midpoint `P_0` on the ground, x forward, y left.
//!   The model's state is the centre of mass `P_c`, a distance `d` ahead of
//!   `P_0` on the body x axis, so `P_0 = P_c - d (cos phi, sin phi)`, with
//!   the heading `phi` as the yaw.
//! - `wheel_right`, `wheel_left`: the wheel centres at `(0, -b, r)` and
//!   `(0, b, r)` in `base_link`, turned by the wheel angle `theta` about
//!   their y axis (the axle). Rolling forward turns a wheel about +y: the
//!   contact point's velocity `v x + (w y) x (-r z) = (v - w r) x` vanishes
//!   for `w = v / r > 0`.
//! - `center_of_mass` at `(d, 0, 0)` and `output_point`, the controlled
//!   point, at `(d + x_r, y_r, 0)` in `base_link`: fixed (`/tf_static`).
//!
//! The body twist of `base_link` in `base_link` is `(v, 0, 0)` linear and
//! `(0, 0, omega)` angular with `v = r (nu_r + nu_l) / 2` (the speed of
//! `P_0`, which cannot slip sideways) and `omega = r (nu_r - nu_l) / (2 b)`,
//! the wheel speeds `nu` through the rolling constraints of the plant's model.

use anyhow::Result;
use nalgebra::Vector2;
use wmr_mpc::model::{RobotModel, RobotState};
use wmr_mpc::scenario::Scenario;

use super::messages::{Pose, Quat, Twist, Vec3};

/// The fixed world frame.
pub const ODOM: &str = "odom";
/// The axle midpoint.
pub const BASE_LINK: &str = "base_link";
/// The right wheel (at `y = -b`).
pub const WHEEL_RIGHT: &str = "wheel_right";
/// The left wheel (at `y = b`).
pub const WHEEL_LEFT: &str = "wheel_left";
/// The centre of mass `P_c`.
pub const CENTER_OF_MASS: &str = "center_of_mass";
/// The controlled output point.
pub const OUTPUT_POINT: &str = "output_point";
/// The wheel joints of `/joint_states` and of the URDF, right then left.
pub const JOINTS: [&str; 2] = ["wheel_right_joint", "wheel_left_joint"];

/// The geometry of the simulated robot (the plant's parameters).
#[derive(Clone, Copy, Debug)]
pub struct Geometry {
    model: RobotModel,
    /// Output point in `base_link` (m).
    point: Vector2<f64>,
}

impl Geometry {
    /// The plant's geometry and the scenario's output point.
    pub fn of(scenario: &Scenario) -> Result<Self> {
        let model = RobotModel::new(scenario.plant_params())?;
        let p = scenario.controller.output_point;
        Ok(Geometry {
            model,
            point: Vector2::new(model.params().d + p.x_r, p.y_r),
        })
    }

    fn d(&self) -> f64 {
        self.model.params().d
    }

    /// The pose of `base_link` in `odom`.
    pub fn base_link(&self, state: &RobotState) -> Pose {
        let phi = state.phi();
        let (s, c) = phi.sin_cos();
        Pose::planar(state.q[0] - self.d() * c, state.q[1] - self.d() * s, phi)
    }

    /// The body twist of `base_link`, in `base_link`.
    pub fn body_twist(&self, state: &RobotState) -> Twist {
        let v = self.model.body_velocity(&state.nu);
        Twist::planar(v[0], v[1])
    }

    /// The wheel centres in `base_link`, right then left.
    pub fn wheel_offsets(&self) -> [Vec3; 2] {
        let p = self.model.params();
        [Vec3::new(0.0, -p.b, p.r), Vec3::new(0.0, p.b, p.r)]
    }

    /// The wheel rotations for the wheel angles `(theta_r, theta_l)`.
    pub fn wheel_rotations(state: &RobotState) -> [Quat; 2] {
        [Quat::about_y(state.q[3]), Quat::about_y(state.q[4])]
    }

    /// The fixed frames in `base_link`: (name, origin).
    pub fn fixed_frames(&self) -> [(&'static str, Vec3); 2] {
        [
            (CENTER_OF_MASS, Vec3::new(self.d(), 0.0, 0.0)),
            (OUTPUT_POINT, Vec3::new(self.point[0], self.point[1], 0.0)),
        ]
    }

    /// A URDF of the robot for `/robot_description`: a box body over the
    /// axle, two cylinder wheels on continuous joints named [`JOINTS`], and
    /// small spheres at the centre of mass and the output point, so that
    /// Foxglove's 3D panel draws the robot from `/tf`.
    pub fn urdf(&self) -> String {
        let p = self.model.params();
        let (b, r, d) = (p.b, p.r, p.d);
        let width = 0.2 * r;
        let body_y = (2.0 * b - 2.0 * width).max(width);
        let body_x = d.abs() + 2.0 * r;
        let [(com, c), (point, o)] = self.fixed_frames();
        let wheel = |name: &str, joint: &str, y: f64| {
            format!(
                r#"  <link name="{name}">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="{r}" length="{width}"/></geometry>
      <material name="wheel"><color rgba="0.15 0.15 0.15 1"/></material>
    </visual>
  </link>
  <joint name="{joint}" type="continuous">
    <parent link="{BASE_LINK}"/>
    <child link="{name}"/>
    <origin xyz="0 {y} {r}" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
"#
            )
        };
        let marker = |name: &str, at: Vec3, rgba: &str| {
            format!(
                r#"  <link name="{name}">
    <visual>
      <geometry><sphere radius="{radius}"/></geometry>
      <material name="{name}"><color rgba="{rgba}"/></material>
    </visual>
  </link>
  <joint name="{name}_joint" type="fixed">
    <parent link="{BASE_LINK}"/>
    <child link="{name}"/>
    <origin xyz="{x} {y} {z}" rpy="0 0 0"/>
  </joint>
"#,
                radius = 0.3 * r,
                x = at.x,
                y = at.y,
                z = at.z
            )
        };
        format!(
            r#"<?xml version="1.0"?>
<robot name="wmr_mpc">
  <link name="{BASE_LINK}">
    <visual>
      <origin xyz="{cx} 0 {r}" rpy="0 0 0"/>
      <geometry><box size="{body_x} {body_y} {r}"/></geometry>
      <material name="body"><color rgba="0.2 0.4 0.8 0.8"/></material>
    </visual>
  </link>
{right}{left}{com_marker}{point_marker}</robot>
"#,
            cx = 0.5 * d,
            right = wheel(WHEEL_RIGHT, JOINTS[0], -b),
            left = wheel(WHEEL_LEFT, JOINTS[1], b),
            com_marker = marker(com, c, "0.9 0.6 0.1 1"),
            point_marker = marker(point, o, "0.9 0.1 0.1 1"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wmr_mpc::feedback::FeedbackLinearization;

    fn scenario() -> Scenario {
        let mut s = Scenario::default();
        s.controller.output_point.y_r = 0.1;
        s
    }

    fn state() -> RobotState {
        RobotState {
            q: nalgebra::Vector5::new(1.0, -2.0, 0.7, 3.0, -1.0),
            nu: Vector2::new(2.0, 1.5),
        }
    }

    /// Rotates `(x, y)` of the body frame by the yaw of `pose`.
    fn to_odom(pose: &Pose, x: f64, y: f64) -> (f64, f64) {
        let yaw = 2.0 * pose.orientation.z.atan2(pose.orientation.w);
        let (s, c) = yaw.sin_cos();
        (
            pose.position.x + c * x - s * y,
            pose.position.y + s * x + c * y,
        )
    }

    /// `base_link` composed with the fixed frames gives back the centre of
    /// mass of the state and the output point the library measures.
    #[test]
    fn fixed_frames_compose_to_the_state_and_the_output_point() {
        let s = scenario();
        let g = Geometry::of(&s).unwrap();
        let x = state();
        let base = g.base_link(&x);
        let [(_, com), (_, p)] = g.fixed_frames();
        let (cx, cy) = to_odom(&base, com.x, com.y);
        assert!((cx - x.q[0]).abs() < 1e-12 && (cy - x.q[1]).abs() < 1e-12);
        let model = RobotModel::new(s.plant_params()).unwrap();
        let out = FeedbackLinearization::new(model, s.controller.output_point)
            .unwrap()
            .output(&x);
        let (px, py) = to_odom(&base, p.x, p.y);
        assert!((px - out[0]).abs() < 1e-12 && (py - out[1]).abs() < 1e-12);
    }

    /// The twist is the velocity of `base_link`: the time derivative of its
    /// position through `q' = S(q) nu` is `v (cos phi, sin phi)`, the yaw
    /// rate is `phi'`.
    #[test]
    fn body_twist_is_the_velocity_of_base_link() {
        let s = scenario();
        let g = Geometry::of(&s).unwrap();
        let model = RobotModel::new(s.plant_params()).unwrap();
        let x = state();
        let q_dot = model.null_space(x.phi()) * x.nu;
        let d = s.plant_params().d;
        let phi = x.phi();
        // P_0 = P_c - d (cos, sin): P_0' = P_c' + d phi' (sin, -cos).
        let vx = q_dot[0] + d * q_dot[2] * phi.sin();
        let vy = q_dot[1] - d * q_dot[2] * phi.cos();
        let t = g.body_twist(&x);
        assert!((t.linear.x * phi.cos() - vx).abs() < 1e-12);
        assert!((t.linear.x * phi.sin() - vy).abs() < 1e-12);
        assert!((t.angular.z - q_dot[2]).abs() < 1e-12);
    }

    #[test]
    fn urdf_names_every_frame_and_joint() {
        let u = Geometry::of(&scenario()).unwrap().urdf();
        for name in [
            BASE_LINK,
            WHEEL_RIGHT,
            WHEEL_LEFT,
            CENTER_OF_MASS,
            OUTPUT_POINT,
        ] {
            assert!(u.contains(&format!("<link name=\"{name}\">")), "{name}");
        }
        for joint in JOINTS {
            assert!(u.contains(&format!("<joint name=\"{joint}\" type=\"continuous\">")));
        }
        assert!(u.contains("<origin xyz=\"0 -0.75 0.15\""), "{u}");
    }
}
