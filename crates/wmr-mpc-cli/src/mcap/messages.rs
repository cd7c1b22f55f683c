//! The ROS 2 messages of `run.mcap` as Rust values that encode themselves
//! in CDR ([`super::cdr`]) in the field order of their schema
//! ([`super::schemas`]).
//!
//! The types borrow their strings and sequences, so that a message is built
//! on the stack from the step record and scratch buffers the writer keeps.

use super::cdr::CdrWriter;
use super::schemas::{self, MsgDef};

/// A message of a known schema.
pub trait Message {
    /// Its schema.
    const DEF: &'static MsgDef;

    /// Appends the fields in CDR.
    fn encode(&self, w: &mut CdrWriter);
}

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1e9`.
    pub nanosec: u32,
}

impl Time {
    /// The time of `ns` nanoseconds (saturating past 2^31 s).
    pub fn from_nanos(ns: u64) -> Self {
        Time {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    fn encode(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Copy, Debug)]
pub struct Header<'a> {
    /// Time stamp.
    pub stamp: Time,
    /// Frame of the data.
    pub frame_id: &'a str,
}

impl Header<'_> {
    fn encode(&self, w: &mut CdrWriter) {
        self.stamp.encode(w);
        w.string(self.frame_id);
    }
}

/// `geometry_msgs/msg/Point` and `geometry_msgs/msg/Vector3` (the same fields).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl Vec3 {
    /// `(x, y, z)`.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3 { x, y, z }
    }

    fn encode(&self, w: &mut CdrWriter) {
        w.f64_array(&[self.x, self.y, self.z]);
    }
}

/// `geometry_msgs/msg/Quaternion` `(x, y, z, w)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quat {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quat {
    /// No rotation.
    pub const IDENTITY: Quat = Quat {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// Rotation by `angle` (rad) about the z axis: `(0, 0, sin a/2, cos a/2)`.
    pub fn about_z(angle: f64) -> Self {
        let (s, c) = (0.5 * angle).sin_cos();
        Quat {
            z: s,
            w: c,
            ..Quat::IDENTITY
        }
    }

    /// Rotation by `angle` (rad) about the y axis: `(0, sin a/2, 0, cos a/2)`.
    pub fn about_y(angle: f64) -> Self {
        let (s, c) = (0.5 * angle).sin_cos();
        Quat {
            y: s,
            w: c,
            ..Quat::IDENTITY
        }
    }

    fn encode(&self, w: &mut CdrWriter) {
        w.f64_array(&[self.x, self.y, self.z, self.w]);
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position (m).
    pub position: Vec3,
    /// Orientation.
    pub orientation: Quat,
}

impl Pose {
    /// The planar pose `(x, y)` with heading `yaw` (rad).
    pub fn planar(x: f64, y: f64, yaw: f64) -> Self {
        Pose {
            position: Vec3::new(x, y, 0.0),
            orientation: Quat::about_z(yaw),
        }
    }

    fn encode(&self, w: &mut CdrWriter) {
        self.position.encode(w);
        self.orientation.encode(w);
    }
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Clone, Copy, Debug)]
pub struct PoseStamped<'a> {
    /// Header.
    pub header: Header<'a>,
    /// Pose.
    pub pose: Pose,
}

impl Message for PoseStamped<'_> {
    const DEF: &'static MsgDef = &schemas::POSE_STAMPED;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        self.pose.encode(w);
    }
}

/// `geometry_msgs/msg/Twist`: linear (m/s) and angular (rad/s) velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Twist {
    /// Linear velocity (m/s).
    pub linear: Vec3,
    /// Angular velocity (rad/s).
    pub angular: Vec3,
}

impl Twist {
    /// The planar body twist: forward speed `v` (m/s), yaw rate `w` (rad/s).
    pub fn planar(v: f64, w: f64) -> Self {
        Twist {
            linear: Vec3::new(v, 0.0, 0.0),
            angular: Vec3::new(0.0, 0.0, w),
        }
    }

    fn encode(&self, w: &mut CdrWriter) {
        self.linear.encode(w);
        self.angular.encode(w);
    }
}

/// `geometry_msgs/msg/TwistStamped`.
#[derive(Clone, Copy, Debug)]
pub struct TwistStamped<'a> {
    /// Header (frame: the frame the twist is expressed in).
    pub header: Header<'a>,
    /// Twist.
    pub twist: Twist,
}

impl Message for TwistStamped<'_> {
    const DEF: &'static MsgDef = &schemas::TWIST_STAMPED;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        self.twist.encode(w);
    }
}

/// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in
/// `header.frame_id`.
#[derive(Clone, Copy, Debug)]
pub struct TransformStamped<'a> {
    /// Header (frame: the parent).
    pub header: Header<'a>,
    /// The child frame.
    pub child_frame_id: &'a str,
    /// Translation of the child's origin in the parent (m).
    pub translation: Vec3,
    /// Rotation from the child to the parent.
    pub rotation: Quat,
}

impl TransformStamped<'_> {
    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.string(self.child_frame_id);
        self.translation.encode(w);
        self.rotation.encode(w);
    }
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Clone, Copy, Debug)]
pub struct TfMessage<'a> {
    /// The transforms.
    pub transforms: &'a [TransformStamped<'a>],
}

impl Message for TfMessage<'_> {
    const DEF: &'static MsgDef = &schemas::TF_MESSAGE;

    fn encode(&self, w: &mut CdrWriter) {
        w.len(self.transforms.len());
        for t in self.transforms {
            t.encode(w);
        }
    }
}

/// `nav_msgs/msg/Odometry`, with zero covariances (the true state).
#[derive(Clone, Copy, Debug)]
pub struct Odometry<'a> {
    /// Header (frame: the pose's frame).
    pub header: Header<'a>,
    /// The frame of the twist.
    pub child_frame_id: &'a str,
    /// Pose of `child_frame_id` in `header.frame_id`.
    pub pose: Pose,
    /// Twist in `child_frame_id`.
    pub twist: Twist,
}

impl Message for Odometry<'_> {
    const DEF: &'static MsgDef = &schemas::ODOMETRY;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.string(self.child_frame_id);
        self.pose.encode(w);
        w.f64_array(&[0.0; 36]);
        self.twist.encode(w);
        w.f64_array(&[0.0; 36]);
    }
}

/// One pose of a path with its own time stamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedPose {
    /// When the path is there.
    pub stamp: Time,
    /// Where it is.
    pub pose: Pose,
}

/// `nav_msgs/msg/Path`; every pose is stamped in the path's frame.
#[derive(Clone, Copy, Debug)]
pub struct Path<'a> {
    /// Header.
    pub header: Header<'a>,
    /// The poses.
    pub poses: &'a [TimedPose],
}

impl Message for Path<'_> {
    const DEF: &'static MsgDef = &schemas::PATH;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.len(self.poses.len());
        for p in self.poses {
            Header {
                stamp: p.stamp,
                frame_id: self.header.frame_id,
            }
            .encode(w);
            p.pose.encode(w);
        }
    }
}

/// `sensor_msgs/msg/JointState`.
#[derive(Clone, Copy, Debug)]
pub struct JointState<'a> {
    /// Header.
    pub header: Header<'a>,
    /// Joint names.
    pub name: &'a [&'a str],
    /// Angles (rad).
    pub position: &'a [f64],
    /// Speeds (rad/s).
    pub velocity: &'a [f64],
    /// Torques (N m).
    pub effort: &'a [f64],
}

impl Message for JointState<'_> {
    const DEF: &'static MsgDef = &schemas::JOINT_STATE;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.string_seq(self.name);
        w.f64_seq(self.position);
        w.f64_seq(self.velocity);
        w.f64_seq(self.effort);
    }
}

/// `std_msgs/msg/Float64MultiArray` with one dimension, as ros2_control's
/// forward command controllers take it.
#[derive(Clone, Copy, Debug)]
pub struct Float64MultiArray<'a> {
    /// Label of the one dimension.
    pub label: &'a str,
    /// The values.
    pub data: &'a [f64],
}

impl Message for Float64MultiArray<'_> {
    const DEF: &'static MsgDef = &schemas::FLOAT64_MULTI_ARRAY;

    fn encode(&self, w: &mut CdrWriter) {
        let n = u32::try_from(self.data.len()).unwrap_or(u32::MAX);
        w.len(1); // layout.dim
        w.string(self.label);
        w.u32(n); // size
        w.u32(n); // stride
        w.u32(0); // layout.data_offset
        w.f64_seq(self.data);
    }
}

/// `std_msgs/msg/String`.
#[derive(Clone, Copy, Debug)]
pub struct RosString<'a>(pub &'a str);

impl Message for RosString<'_> {
    const DEF: &'static MsgDef = &schemas::STRING;

    fn encode(&self, w: &mut CdrWriter) {
        w.string(self.0);
    }
}

/// `sensor_msgs/msg/PointCloud2`: an unordered cloud (height 1) of points
/// with fields `x, y, z` in `float32`, little-endian, 12 bytes a point.
#[derive(Clone, Copy, Debug)]
pub struct PointCloud<'a> {
    /// Header.
    pub header: Header<'a>,
    /// The points (m).
    pub points: &'a [Vec3],
}

impl PointCloud<'_> {
    /// `sensor_msgs/PointField::FLOAT32`.
    const FLOAT32: u8 = 7;
    /// Bytes per point.
    const POINT_STEP: u32 = 12;
}

impl Message for PointCloud<'_> {
    const DEF: &'static MsgDef = &schemas::POINT_CLOUD2;

    fn encode(&self, w: &mut CdrWriter) {
        let n = u32::try_from(self.points.len()).unwrap_or(u32::MAX);
        self.header.encode(w);
        w.u32(1); // height
        w.u32(n); // width
        w.len(3);
        for (name, offset) in [("x", 0), ("y", 4), ("z", 8)] {
            w.string(name);
            w.u32(offset);
            w.u8(Self::FLOAT32);
            w.u32(1); // count
        }
        w.bool(false); // is_bigendian
        w.u32(Self::POINT_STEP);
        w.u32(Self::POINT_STEP.saturating_mul(n)); // row_step
        w.len(self.points.len() * Self::POINT_STEP as usize);
        for p in self.points {
            // The cloud's data is a byte sequence: no alignment inside it.
            for v in [p.x, p.y, p.z] {
                w.raw(&(v as f32).to_le_bytes());
            }
        }
        w.bool(true); // is_dense
    }
}

/// `wmr_mpc_msgs/msg/MpcStatus`.
#[derive(Clone, Copy, Debug)]
pub struct MpcStatus<'a> {
    /// Header.
    pub header: Header<'a>,
    /// QP status name (`none` without a QP).
    pub qp_status: &'a str,
    /// QP iterations.
    pub qp_iterations: u32,
    /// Active rows.
    pub active_rows: u32,
    /// QP solve time (s).
    pub solve_time: f64,
    /// Controller step time (s).
    pub compute_time: f64,
    /// Tracking error `(e_x, e_y)` (m).
    pub error: [f64; 2],
}

impl Message for MpcStatus<'_> {
    const DEF: &'static MsgDef = &schemas::MPC_STATUS;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.string(self.qp_status);
        w.u32(self.qp_iterations);
        w.u32(self.active_rows);
        w.f64(self.solve_time);
        w.f64(self.compute_time);
        w.f64(self.error[0]);
        w.f64(self.error[1]);
        w.f64(self.error[0].hypot(self.error[1]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(m: &impl Message) -> Vec<u8> {
        let mut w = CdrWriter::new();
        m.encode(w.begin());
        w.bytes().to_vec()
    }

    #[test]
    fn time_splits_nanoseconds() {
        assert_eq!(
            Time::from_nanos(2_500_000_001),
            Time {
                sec: 2,
                nanosec: 500_000_001
            }
        );
    }

    #[test]
    fn quaternions_are_unit_and_half_angle() {
        let q = Quat::about_z(std::f64::consts::PI);
        assert!((q.z - 1.0).abs() < 1e-15 && q.w.abs() < 1e-15);
        let q = Quat::about_y(1.0);
        assert!((q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0).abs() < 1e-15);
        assert!((q.y - 0.5f64.sin()).abs() < 1e-15);
    }

    /// `PoseStamped { stamp 3 s 4 ns, frame "map", pose (1, 2, 0), yaw 0 }`,
    /// byte by byte: header (4 + 4 + 4 + "map\0"), which ends at payload
    /// offset 16, already 8-aligned, then seven doubles.
    #[test]
    fn pose_stamped_bytes() {
        let m = PoseStamped {
            header: Header {
                stamp: Time { sec: 3, nanosec: 4 },
                frame_id: "map",
            },
            pose: Pose::planar(1.0, 2.0, 0.0),
        };
        let mut e = vec![0, 1, 0, 0, 3, 0, 0, 0, 4, 0, 0, 0, 4, 0, 0, 0];
        e.extend(b"map\0");
        for v in [1.0f64, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0] {
            e.extend(v.to_le_bytes());
        }
        assert_eq!(bytes(&m), e);
    }

    /// A point cloud's byte data follows its count with no padding, and the
    /// closing `bool` directly after the last byte.
    #[test]
    fn point_cloud_layout() {
        let m = PointCloud {
            header: Header {
                stamp: Time::default(),
                frame_id: "",
            },
            points: &[Vec3::new(1.0, 2.0, 3.0)],
        };
        let b = bytes(&m);
        // Header: 4 + 4 + 4 + 1 ("\0") = 13; pad to 16; height, width: 16..24;
        // fields count 24..28; each field: len 4 + "x\0" 2 + pad 2 + offset 4
        // + datatype 1 + pad 3 + count 4 = 20, so 28..88; is_bigendian 88;
        // pad to 92; point_step 92..96; row_step 96..100; count 100..104;
        // 12 bytes 104..116; is_dense 116.
        assert_eq!(b.len(), 4 + 117);
        let p = &b[4..];
        assert_eq!(&p[100..104], &12u32.to_le_bytes());
        assert_eq!(&p[104..108], &1.0f32.to_le_bytes());
        assert_eq!(&p[112..116], &3.0f32.to_le_bytes());
        assert_eq!(p[116], 1);
        assert_eq!(p[88], 0);
        assert_eq!(&p[96..100], &12u32.to_le_bytes());
    }
}
