//! `run.mcap`: a run as ROS 2 messages, for Foxglove, Rerun and rosbag2
//! tools (docs/mcap.md).
//!
//! An MCAP file of profile `ros2`: every channel has message encoding `cdr`
//! (serialized by [`cdr`]), a schema of encoding `ros2msg` ([`schemas`]) and
//! the channel metadata `offered_qos_profiles`. The messages ([`messages`])
//! describe the robot in the frames of [`frames`]; [`writer`] streams them
//! while the closed loop runs.

pub mod cdr;
pub mod frames;
pub mod messages;
pub mod schemas;
pub mod writer;

pub use writer::simulate;

/// The file name in a run folder.
pub const FILE_NAME: &str = "run.mcap";

/// The topic names (docs/mcap.md lists their types and counts).
pub mod topics {
    /// `tf2_msgs/msg/TFMessage`: `odom -> base_link -> wheel_right, wheel_left`, every step.
    pub const TF: &str = "/tf";
    /// `tf2_msgs/msg/TFMessage`: `base_link -> center_of_mass, output_point`, once.
    pub const TF_STATIC: &str = "/tf_static";
    /// `std_msgs/msg/String`: the URDF of the robot, once.
    pub const ROBOT_DESCRIPTION: &str = "/robot_description";
    /// `nav_msgs/msg/Odometry`: `base_link` in `odom`, every step.
    pub const ODOM: &str = "/odom";
    /// `geometry_msgs/msg/PoseStamped`: `base_link` in `odom`, every step.
    pub const POSE: &str = "/pose";
    /// `nav_msgs/msg/Path`: the whole reference, once.
    pub const REFERENCE_PATH: &str = "/reference/path";
    /// `nav_msgs/msg/Path`: the reference over the horizon, every step.
    pub const REFERENCE_WINDOW: &str = "/reference/window";
    /// `nav_msgs/msg/Path`: the predicted output point, every step with a prediction.
    pub const PREDICTION: &str = "/mpc/prediction";
    /// `sensor_msgs/msg/JointState`: wheel angles, speeds, torques, every step.
    pub const JOINT_STATES: &str = "/joint_states";
    /// The command in the controller's output mode, every step.
    pub const CMD: &str = "/cmd";
    /// `wmr_mpc_msgs/msg/MpcStatus`, every step.
    pub const STATUS: &str = "/mpc/status";
    /// `sensor_msgs/msg/PointCloud2`: [`REFERENCE_PATH`] as points (Rerun), once.
    pub const REFERENCE_PATH_POINTS: &str = "/reference/path/points";
    /// `sensor_msgs/msg/PointCloud2`: [`REFERENCE_WINDOW`] as points (Rerun).
    pub const REFERENCE_WINDOW_POINTS: &str = "/reference/window/points";
    /// `sensor_msgs/msg/PointCloud2`: [`PREDICTION`] as points (Rerun).
    pub const PREDICTION_POINTS: &str = "/mpc/prediction/points";
}
