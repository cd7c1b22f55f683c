//! The `ros2msg` schemas of the messages in `run.mcap`.
//!
//! An MCAP schema of encoding `ros2msg` is the `.msg` text of the message
//! followed by the text of every message type it uses, each one once, in the
//! concatenated form rosbag2 writes:
//!
//! ```text
//! <text of pkg/msg/Type>
//! ================================================================================
//! MSG: other_pkg/Dependency
//! <text of other_pkg/msg/Dependency>
//! ```
//!
//! Inside a section, a type name without a package (`Point position` in
//! `geometry_msgs/Pose`) belongs to the section's own package. The field
//! lists below are those of the ROS 2 interface packages (`builtin_interfaces`,
//! `std_msgs`, `geometry_msgs`, `nav_msgs`, `sensor_msgs`, `tf2_msgs`),
//! without their comments, plus the project's `wmr_mpc_msgs/msg/MpcStatus`.

/// One message type: its name, its `.msg` text and the types it uses.
#[derive(Debug)]
pub struct MsgDef {
    /// Full name, `package/msg/Type`.
    pub name: &'static str,
    /// The `.msg` text: one field (or constant) a line.
    pub text: &'static str,
    /// The message types the fields use directly.
    pub deps: &'static [&'static MsgDef],
}

impl MsgDef {
    /// The short name of a dependency section, `std_msgs/Header`.
    pub fn section_name(&self) -> String {
        self.name.replacen("/msg/", "/", 1)
    }

    /// Every type used, directly or not, each once, depth first in field order.
    pub fn closure(&self) -> Vec<&'static MsgDef> {
        fn visit(def: &MsgDef, out: &mut Vec<&'static MsgDef>) {
            for &dep in def.deps {
                if !out.iter().any(|d| d.name == dep.name) {
                    out.push(dep);
                    visit(dep, out);
                }
            }
        }
        let mut out = Vec::new();
        visit(self, &mut out);
        out
    }

    /// The MCAP schema data: the text and every dependency's section.
    pub fn schema(&self) -> String {
        let mut s = self.text.to_string();
        for dep in self.closure() {
            s.push_str(SEPARATOR);
            s.push_str("MSG: ");
            s.push_str(&dep.section_name());
            s.push('\n');
            s.push_str(dep.text);
        }
        s
    }
}

/// The line between two sections: 80 `=` on a line of their own.
const SEPARATOR: &str =
    "================================================================================\n";

/// `builtin_interfaces/msg/Time`.
pub const TIME: MsgDef = MsgDef {
    name: "builtin_interfaces/msg/Time",
    text: "int32 sec\nuint32 nanosec\n",
    deps: &[],
};

/// `std_msgs/msg/Header`.
pub const HEADER: MsgDef = MsgDef {
    name: "std_msgs/msg/Header",
    text: "builtin_interfaces/Time stamp\nstring frame_id\n",
    deps: &[&TIME],
};

/// `std_msgs/msg/String`.
pub const STRING: MsgDef = MsgDef {
    name: "std_msgs/msg/String",
    text: "string data\n",
    deps: &[],
};

/// `std_msgs/msg/MultiArrayDimension`.
pub const MULTI_ARRAY_DIMENSION: MsgDef = MsgDef {
    name: "std_msgs/msg/MultiArrayDimension",
    text: "string label\nuint32 size\nuint32 stride\n",
    deps: &[],
};

/// `std_msgs/msg/MultiArrayLayout`.
pub const MULTI_ARRAY_LAYOUT: MsgDef = MsgDef {
    name: "std_msgs/msg/MultiArrayLayout",
    text: "MultiArrayDimension[] dim\nuint32 data_offset\n",
    deps: &[&MULTI_ARRAY_DIMENSION],
};

/// `std_msgs/msg/Float64MultiArray`.
pub const FLOAT64_MULTI_ARRAY: MsgDef = MsgDef {
    name: "std_msgs/msg/Float64MultiArray",
    text: "MultiArrayLayout layout\nfloat64[] data\n",
    deps: &[&MULTI_ARRAY_LAYOUT],
};

/// `geometry_msgs/msg/Point`.
pub const POINT: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Point",
    text: "float64 x\nfloat64 y\nfloat64 z\n",
    deps: &[],
};

/// `geometry_msgs/msg/Vector3`.
pub const VECTOR3: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Vector3",
    text: "float64 x\nfloat64 y\nfloat64 z\n",
    deps: &[],
};

/// `geometry_msgs/msg/Quaternion` (with the default values of ROS 2's file).
pub const QUATERNION: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Quaternion",
    text: "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    deps: &[],
};

/// `geometry_msgs/msg/Pose`.
pub const POSE: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Pose",
    text: "Point position\nQuaternion orientation\n",
    deps: &[&POINT, &QUATERNION],
};

/// `geometry_msgs/msg/PoseStamped`.
pub const POSE_STAMPED: MsgDef = MsgDef {
    name: "geometry_msgs/msg/PoseStamped",
    text: "std_msgs/Header header\nPose pose\n",
    deps: &[&HEADER, &POSE],
};

/// `geometry_msgs/msg/PoseWithCovariance`.
pub const POSE_WITH_COVARIANCE: MsgDef = MsgDef {
    name: "geometry_msgs/msg/PoseWithCovariance",
    text: "Pose pose\nfloat64[36] covariance\n",
    deps: &[&POSE],
};

/// `geometry_msgs/msg/Twist`.
pub const TWIST: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Twist",
    text: "Vector3 linear\nVector3 angular\n",
    deps: &[&VECTOR3],
};

/// `geometry_msgs/msg/TwistStamped`.
pub const TWIST_STAMPED: MsgDef = MsgDef {
    name: "geometry_msgs/msg/TwistStamped",
    text: "std_msgs/Header header\nTwist twist\n",
    deps: &[&HEADER, &TWIST],
};

/// `geometry_msgs/msg/TwistWithCovariance`.
pub const TWIST_WITH_COVARIANCE: MsgDef = MsgDef {
    name: "geometry_msgs/msg/TwistWithCovariance",
    text: "Twist twist\nfloat64[36] covariance\n",
    deps: &[&TWIST],
};

/// `geometry_msgs/msg/Transform`.
pub const TRANSFORM: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Transform",
    text: "Vector3 translation\nQuaternion rotation\n",
    deps: &[&VECTOR3, &QUATERNION],
};

/// `geometry_msgs/msg/TransformStamped`.
pub const TRANSFORM_STAMPED: MsgDef = MsgDef {
    name: "geometry_msgs/msg/TransformStamped",
    text: "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    deps: &[&HEADER, &TRANSFORM],
};

/// `tf2_msgs/msg/TFMessage`.
pub const TF_MESSAGE: MsgDef = MsgDef {
    name: "tf2_msgs/msg/TFMessage",
    text: "geometry_msgs/TransformStamped[] transforms\n",
    deps: &[&TRANSFORM_STAMPED],
};

/// `nav_msgs/msg/Odometry`.
pub const ODOMETRY: MsgDef = MsgDef {
    name: "nav_msgs/msg/Odometry",
    text: "std_msgs/Header header\nstring child_frame_id\n\
           geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
    deps: &[&HEADER, &POSE_WITH_COVARIANCE, &TWIST_WITH_COVARIANCE],
};

/// `nav_msgs/msg/Path`.
pub const PATH: MsgDef = MsgDef {
    name: "nav_msgs/msg/Path",
    text: "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
    deps: &[&HEADER, &POSE_STAMPED],
};

/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: MsgDef = MsgDef {
    name: "sensor_msgs/msg/JointState",
    text: "std_msgs/Header header\nstring[] name\nfloat64[] position\n\
           float64[] velocity\nfloat64[] effort\n",
    deps: &[&HEADER],
};

/// `sensor_msgs/msg/PointField` (with its datatype constants).
pub const POINT_FIELD: MsgDef = MsgDef {
    name: "sensor_msgs/msg/PointField",
    text: "uint8 INT8 = 1\nuint8 UINT8 = 2\nuint8 INT16 = 3\nuint8 UINT16 = 4\n\
           uint8 INT32 = 5\nuint8 UINT32 = 6\nuint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\n\
           string name\nuint32 offset\nuint8 datatype\nuint32 count\n",
    deps: &[],
};

/// `sensor_msgs/msg/PointCloud2`.
pub const POINT_CLOUD2: MsgDef = MsgDef {
    name: "sensor_msgs/msg/PointCloud2",
    text: "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\n\
           bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
    deps: &[&HEADER, &POINT_FIELD],
};

/// `wmr_mpc_msgs/msg/MpcStatus`: the project's own message, one per control step.
pub const MPC_STATUS: MsgDef = MsgDef {
    name: "wmr_mpc_msgs/msg/MpcStatus",
    text: "# One control step of a wmr-mpc closed loop.\n\
           std_msgs/Header header\n\
           # Worst QP status of the step, as log.csv's qp_status: solved, max_iterations,\n\
           # infeasible, numerical_error, invalid_data; none for controllers without a QP.\n\
           string qp_status\n\
           uint32 qp_iterations    # summed over the step's QPs\n\
           uint32 active_rows      # active rows at the solutions, summed\n\
           float64 solve_time      # wall-clock time of the step's QP solves (s)\n\
           float64 compute_time    # wall-clock time of the controller's whole step (s)\n\
           float64 error_x         # tracking error y - y* of the output point, odom frame (m)\n\
           float64 error_y\n\
           float64 error           # |y - y*| (m)\n",
    deps: &[&HEADER],
};

/// Every message type the file uses at the top level (a channel's schema).
#[cfg(test)]
pub const TOP_LEVEL: &[&MsgDef] = &[
    &TF_MESSAGE,
    &ODOMETRY,
    &POSE_STAMPED,
    &PATH,
    &JOINT_STATE,
    &FLOAT64_MULTI_ARRAY,
    &TWIST_STAMPED,
    &STRING,
    &POINT_CLOUD2,
    &MPC_STATUS,
];

#[cfg(test)]
mod tests {
    use super::*;

    const PRIMITIVES: &[&str] = &[
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
        "uint32", "int64", "uint64", "string", "wstring",
    ];

    /// The type of a field line, `Point` of `Point position`, without array
    /// brackets; `None` for comments, blank lines and constants.
    fn field_type(line: &str) -> Option<&str> {
        let line = line.split('#').next()?.trim();
        let (ty, rest) = line.split_once(' ')?;
        if rest.contains('=') {
            return None;
        }
        Some(ty.split('[').next().unwrap_or(ty))
    }

    /// Splits a schema into (section name, text) pairs, the first unnamed.
    fn sections(schema: &str) -> Vec<(String, String)> {
        let mut out = vec![(String::new(), String::new())];
        let mut lines = schema.lines().peekable();
        while let Some(line) = lines.next() {
            if line.len() == 80 && line.chars().all(|c| c == '=') {
                let name = lines.next().unwrap().strip_prefix("MSG: ").unwrap();
                out.push((name.to_string(), String::new()));
            } else {
                let text = &mut out.last_mut().unwrap().1;
                text.push_str(line);
                text.push('\n');
            }
        }
        out
    }

    /// Every non-primitive field type of every section resolves to exactly
    /// one section of the same schema (its package given, or the section's
    /// own), and every section is used: the schema is closed and minimal.
    #[test]
    fn every_schema_is_closed_under_its_field_types() {
        for def in TOP_LEVEL {
            let schema = def.schema();
            let secs = sections(&schema);
            let names: Vec<&str> = secs[1..].iter().map(|(n, _)| n.as_str()).collect();
            let mut used = vec![false; names.len()];
            for (i, (name, text)) in secs.iter().enumerate() {
                let package = if i == 0 {
                    def.name.split('/').next().unwrap()
                } else {
                    name.split('/').next().unwrap()
                };
                for ty in text.lines().filter_map(field_type) {
                    if PRIMITIVES.contains(&ty) {
                        continue;
                    }
                    let full = if ty.contains('/') {
                        ty.to_string()
                    } else {
                        format!("{package}/{ty}")
                    };
                    let hits: Vec<usize> = (0..names.len()).filter(|&j| names[j] == full).collect();
                    assert_eq!(hits.len(), 1, "{}: type {full} in {names:?}", def.name);
                    used[hits[0]] = true;
                }
            }
            assert!(used.iter().all(|&u| u), "{}: unused sections", def.name);
        }
    }

    #[test]
    fn odometry_schema_has_the_rosbag2_layout() {
        let s = ODOMETRY.schema();
        assert!(s.starts_with("std_msgs/Header header\nstring child_frame_id\n"));
        let order: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(
            order,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "geometry_msgs/TwistWithCovariance",
                "geometry_msgs/Twist",
                "geometry_msgs/Vector3",
            ]
        );
        assert!(s.contains(&format!("{SEPARATOR}MSG: std_msgs/Header\n")));
    }
}
