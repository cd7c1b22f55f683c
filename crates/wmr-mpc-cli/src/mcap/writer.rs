//! Streams a closed-loop run into an MCAP file as it runs.
//!
//! [`Recorder::create`] writes the header (profile `ros2`), the schemas and
//! channels, a `wmr_mpc` metadata record and the messages of time zero
//! (`/robot_description`, `/tf_static`, `/reference/path`);
//! [`Recorder::record`] writes one control step's messages; [`Recorder::finish`]
//! writes the summary section and the footer. Messages go out in chunks of
//! about 1 MiB, so memory stays flat however long the run. The first write
//! error is kept and returned by `finish`; the caller, which writes into a
//! staging folder, then drops the half-written file with the folder.
//!
//! Every message's log time and publish time is the step's simulated time in
//! nanoseconds, and so is its header stamp.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ::mcap::records::{MessageHeader, Metadata};
use ::mcap::{Compression, WriteOptions, Writer};
use anyhow::{anyhow, Context, Result};
use wmr_mpc::control::{DriveCommand, OutputMode, Prediction, Tracker};
use wmr_mpc::reference::Reference;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{ClosedLoop, Simulation, StepView};

use super::cdr::CdrWriter;
use super::frames::{self, Geometry};
use super::messages::{
    Float64MultiArray, Header, JointState, Message, MpcStatus, Odometry, Path as PathMsg,
    PointCloud, Pose, PoseStamped, RosString, TfMessage, Time, TimedPose, TransformStamped,
    TwistStamped, Vec3,
};
use super::schemas::{self, MsgDef};
use super::topics;

/// At most this many poses in the one `/reference/path` message.
pub const MAX_PATH_POSES: usize = 10_000;

/// The schema of `/cmd` in the output `mode`: wheel torques and wheel
/// speeds as `std_msgs/msg/Float64MultiArray` `[right, left]` (ros2_control's
/// forward command controllers take them so), the twist as
/// `geometry_msgs/msg/TwistStamped` in `base_link`.
fn command_schema(mode: OutputMode) -> &'static MsgDef {
    match mode {
        OutputMode::Torque | OutputMode::WheelSpeed => &schemas::FLOAT64_MULTI_ARRAY,
        OutputMode::Twist => &schemas::TWIST_STAMPED,
    }
}

/// What [`Recorder::finish`] reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Written {
    /// Messages in the file.
    pub messages: u64,
    /// File size (bytes).
    pub bytes: u64,
    /// Wall-clock time spent writing the file (s): creating it, every
    /// [`Recorder::record`] and finishing it, to take out of the closed loop's timing.
    pub record_time_s: f64,
}

/// The channels of the file (MCAP channel ids).
struct Channels {
    tf: u16,
    tf_static: u16,
    robot_description: u16,
    odom: u16,
    pose: u16,
    reference_path: u16,
    reference_window: u16,
    prediction: u16,
    joint_states: u16,
    status: u16,
    reference_path_points: u16,
    reference_window_points: u16,
    prediction_points: u16,
    /// `/cmd`, with the schema of the output mode.
    cmd: u16,
}

/// `offered_qos_profiles` as rosbag2 (Iron and later) writes it: a YAML list
/// of the publishers' profiles; the durations are RMW's "infinite".
fn qos_profile(latched: bool) -> String {
    let (depth, durability) = if latched {
        (1, "transient_local")
    } else {
        (10, "volatile")
    };
    let forever = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: keep_last\n  depth: {depth}\n  reliability: reliable\n  \
         durability: {durability}\n  deadline:{forever}\n  lifespan:{forever}\n  \
         liveliness: automatic\n  liveliness_lease_duration:{forever}\n  \
         avoid_ros_namespace_conventions: false"
    )
}

/// Simulated time `t` (s) in nanoseconds.
fn nanos(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

/// Streams one run into an MCAP file.
pub struct Recorder {
    out: Writer<BufWriter<File>>,
    path: PathBuf,
    ch: Channels,
    /// Per channel: the schema's name and the last sequence number.
    channel_state: BTreeMap<u16, (&'static str, u32)>,
    cdr: CdrWriter,
    geometry: Geometry,
    /// The address of the reference of the last step: a new one (a replan)
    /// is published on `/reference/path`.
    plan: usize,
    /// The run's duration (s): how far a new plan is drawn.
    duration: f64,
    /// The controller's output mode: what `/cmd` carries.
    output: OutputMode,
    /// Window grid without a prediction: (dt, horizon N).
    default_grid: (f64, usize),
    poses: Vec<TimedPose>,
    points: Vec<Vec3>,
    error: Option<anyhow::Error>,
    busy: Duration,
}

impl Recorder {
    /// Creates `path` and writes everything of time zero.
    pub fn create(path: &Path, scenario: &Scenario, controller: &str) -> Result<Self> {
        Self::create_unnamed(path, scenario, controller)
            .with_context(|| format!("writing {}", path.display()))
    }

    fn create_unnamed(path: &Path, scenario: &Scenario, controller: &str) -> Result<Self> {
        let start = Instant::now();
        let file = File::create(path)?;
        let options = WriteOptions::new()
            .profile("ros2")
            .library(format!(
                "wmr-mpc {} ({})",
                env!("CARGO_PKG_VERSION"),
                ::mcap::LIBRARY_IDENTIFIER
            ))
            .compression(Some(Compression::Lz4));
        let mut out = options.create(BufWriter::new(file))?;
        let mut channel_state = BTreeMap::new();
        let mut add = |topic: &str, def: &'static MsgDef, latched: bool| -> Result<u16> {
            let id = add_channel(&mut out, topic, def, latched)?;
            channel_state.insert(id, (def.name, 0));
            Ok(id)
        };
        let ch = Channels {
            tf: add(topics::TF, &schemas::TF_MESSAGE, false)?,
            tf_static: add(topics::TF_STATIC, &schemas::TF_MESSAGE, true)?,
            robot_description: add(topics::ROBOT_DESCRIPTION, &schemas::STRING, true)?,
            odom: add(topics::ODOM, &schemas::ODOMETRY, false)?,
            pose: add(topics::POSE, &schemas::POSE_STAMPED, false)?,
            reference_path: add(topics::REFERENCE_PATH, &schemas::PATH, true)?,
            reference_window: add(topics::REFERENCE_WINDOW, &schemas::PATH, false)?,
            prediction: add(topics::PREDICTION, &schemas::PATH, false)?,
            joint_states: add(topics::JOINT_STATES, &schemas::JOINT_STATE, false)?,
            status: add(topics::STATUS, &schemas::MPC_STATUS, false)?,
            reference_path_points: add(
                topics::REFERENCE_PATH_POINTS,
                &schemas::POINT_CLOUD2,
                true,
            )?,
            reference_window_points: add(
                topics::REFERENCE_WINDOW_POINTS,
                &schemas::POINT_CLOUD2,
                false,
            )?,
            prediction_points: add(topics::PREDICTION_POINTS, &schemas::POINT_CLOUD2, false)?,
            cmd: add(
                topics::CMD,
                command_schema(scenario.controller.output),
                false,
            )?,
        };
        let metadata = BTreeMap::from([
            ("scenario".to_string(), scenario.name.clone()),
            ("controller".to_string(), controller.to_string()),
            ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
            ("dt".to_string(), scenario.controller.mpc.dt.to_string()),
            ("steps".to_string(), scenario.steps().to_string()),
        ]);
        out.write_metadata(&Metadata {
            name: "wmr_mpc".into(),
            metadata,
        })?;
        let mut rec = Recorder {
            out,
            path: path.to_path_buf(),
            ch,
            channel_state,
            cdr: CdrWriter::new(),
            geometry: Geometry::of(scenario)?,
            plan: 0,
            duration: scenario.duration,
            output: scenario.controller.output,
            default_grid: (scenario.controller.mpc.dt, scenario.controller.mpc.horizon),
            poses: Vec::new(),
            points: Vec::new(),
            error: None,
            busy: Duration::ZERO,
        };
        rec.write_time_zero(scenario)?;
        rec.busy = start.elapsed();
        Ok(rec)
    }

    /// `/robot_description`, `/tf_static` and the whole reference.
    fn write_time_zero(&mut self, scenario: &Scenario) -> Result<()> {
        let header = Header {
            stamp: Time::default(),
            frame_id: "",
        };
        let urdf = self.geometry.urdf();
        self.write(self.ch.robot_description, 0, &RosString(&urdf))?;
        let fixed = self
            .geometry
            .fixed_frames()
            .map(|(name, at)| TransformStamped {
                header: Header {
                    frame_id: frames::BASE_LINK,
                    ..header
                },
                child_frame_id: name,
                translation: at,
                rotation: super::messages::Quat::IDENTITY,
            });
        self.write(self.ch.tf_static, 0, &TfMessage { transforms: &fixed })?;
        let reference = scenario.build_reference()?;
        self.write_reference_path(reference.as_ref(), 0.0, scenario.steps())
    }

    /// `/reference/path`: `reference` from `t0` to the end of the run, at
    /// most [`MAX_PATH_POSES`] poses over its `steps` steps.
    fn write_reference_path(
        &mut self,
        reference: &dyn Reference,
        t0: f64,
        steps: usize,
    ) -> Result<()> {
        let n = steps.clamp(1, MAX_PATH_POSES);
        let h = (self.duration - t0).max(0.0) / n as f64;
        let mut poses = std::mem::take(&mut self.poses);
        poses.clear();
        poses.extend((0..=n).map(|j| {
            let t = t0 + j as f64 * h;
            let s = reference.sample(t);
            TimedPose {
                stamp: Time::from_nanos(nanos(t)),
                pose: Pose::planar(s.position[0], s.position[1], s.heading()),
            }
        }));
        let result = self.write_path(
            (self.ch.reference_path, self.ch.reference_path_points),
            nanos(t0),
            &poses,
        );
        self.poses = poses;
        result
    }

    /// Writes one control step; a write error is kept for [`Self::finish`].
    pub fn record(&mut self, view: StepView<'_>) {
        let record = view.record;
        if self.error.is_none() {
            let start = Instant::now();
            if let Err(e) = self.try_record(view) {
                let at = format!("writing {} at t = {} s", self.path.display(), record.t);
                self.error = Some(e.context(at));
            }
            self.busy += start.elapsed();
        }
    }

    fn try_record(&mut self, view: StepView<'_>) -> Result<()> {
        let (r, prediction) = (view.record, view.prediction);
        let plan = view.reference as *const dyn Reference as *const u8 as usize;
        if self.plan != 0 && plan != self.plan {
            let steps = ((self.duration - r.t) / self.default_grid.0)
                .ceil()
                .max(1.0) as usize;
            self.write_reference_path(view.reference, r.t, steps)?;
        }
        self.plan = plan;
        let ns = nanos(r.t);
        let stamp = Time::from_nanos(ns);
        let odom = Header {
            stamp,
            frame_id: frames::ODOM,
        };
        let base = self.geometry.base_link(&r.state);
        let twist = self.geometry.body_twist(&r.state);
        let at_base = Header {
            stamp,
            frame_id: frames::BASE_LINK,
        };
        let [right, left] = self.geometry.wheel_offsets();
        let [rot_r, rot_l] = Geometry::wheel_rotations(&r.state);
        let tf = [
            TransformStamped {
                header: odom,
                child_frame_id: frames::BASE_LINK,
                translation: base.position,
                rotation: base.orientation,
            },
            TransformStamped {
                header: at_base,
                child_frame_id: frames::WHEEL_RIGHT,
                translation: right,
                rotation: rot_r,
            },
            TransformStamped {
                header: at_base,
                child_frame_id: frames::WHEEL_LEFT,
                translation: left,
                rotation: rot_l,
            },
        ];
        self.write(self.ch.tf, ns, &TfMessage { transforms: &tf })?;
        let odometry = Odometry {
            header: odom,
            child_frame_id: frames::BASE_LINK,
            pose: base,
            twist,
        };
        self.write(self.ch.odom, ns, &odometry)?;
        let pose = PoseStamped {
            header: odom,
            pose: base,
        };
        self.write(self.ch.pose, ns, &pose)?;
        let joints = JointState {
            header: at_base,
            name: &frames::JOINTS,
            position: &[r.state.q[3], r.state.q[4]],
            velocity: r.state.nu.as_slice(),
            effort: r.motor_torque.as_slice(),
        };
        self.write(self.ch.joint_states, ns, &joints)?;
        self.write_command(ns, at_base, r.setpoints.command(self.output))?;
        let (qp_status, qp_iterations, active_rows, solve_us) = match &r.qp {
            Some(qp) => (
                qp.status.as_str(),
                qp.iterations,
                qp.active_rows,
                qp.solve_us,
            ),
            None => ("none", 0, 0, 0.0),
        };
        let e = r.error();
        let status = MpcStatus {
            header: odom,
            qp_status,
            qp_iterations,
            active_rows,
            solve_time: solve_us * 1e-6,
            compute_time: r.compute_us * 1e-6,
            error: [e[0], e[1]],
        };
        self.write(self.ch.status, ns, &status)?;
        self.write_horizon(ns, r.t, prediction, view.reference)
    }

    /// `/cmd`: the step's command in the output mode.
    fn write_command(&mut self, ns: u64, header: Header<'_>, command: DriveCommand) -> Result<()> {
        let values = command.values();
        match command {
            DriveCommand::Torque { .. } | DriveCommand::WheelSpeed { .. } => {
                let label = match command {
                    DriveCommand::Torque { .. } => "wheel_torque_right_left",
                    _ => "wheel_speed_right_left",
                };
                let array = Float64MultiArray {
                    label,
                    data: values.as_slice(),
                };
                self.write(self.ch.cmd, ns, &array)
            }
            DriveCommand::Twist { v, w } => {
                let twist = TwistStamped {
                    header,
                    twist: super::messages::Twist::planar(v, w),
                };
                self.write(self.ch.cmd, ns, &twist)
            }
        }
    }

    /// The reference window and the prediction over the horizon.
    fn write_horizon(
        &mut self,
        ns: u64,
        t: f64,
        prediction: Option<Prediction<'_>>,
        reference: &dyn Reference,
    ) -> Result<()> {
        let (t0, dt, n) = match &prediction {
            Some(p) => (p.t0, p.dt, p.outputs.len().saturating_sub(1)),
            None => (t, self.default_grid.0, self.default_grid.1),
        };
        let mut poses = std::mem::take(&mut self.poses);
        poses.clear();
        poses.extend((0..=n).map(|i| {
            let ti = t0 + i as f64 * dt;
            let s = reference.sample(ti);
            TimedPose {
                stamp: Time::from_nanos(nanos(ti)),
                pose: Pose::planar(s.position[0], s.position[1], s.heading()),
            }
        }));
        let mut result = self.write_path(
            (self.ch.reference_window, self.ch.reference_window_points),
            ns,
            &poses,
        );
        if let (Some(p), true) = (prediction, result.is_ok()) {
            poses.clear();
            let y = p.outputs;
            poses.extend(y.iter().enumerate().map(|(i, yi)| {
                // Heading along the predicted path: the chord to the next
                // point, the last point keeping the one before.
                let (a, b) = match i + 1 < y.len() {
                    true => (yi, &y[i + 1]),
                    false if i > 0 => (&y[i - 1], yi),
                    false => (yi, yi),
                };
                let chord = b - a;
                TimedPose {
                    stamp: Time::from_nanos(nanos(p.t0 + i as f64 * p.dt)),
                    pose: Pose::planar(yi[0], yi[1], chord[1].atan2(chord[0])),
                }
            }));
            result = self.write_path((self.ch.prediction, self.ch.prediction_points), ns, &poses);
        }
        self.poses = poses;
        result
    }

    /// A path as `nav_msgs/Path` and as a point cloud (for Rerun).
    fn write_path(
        &mut self,
        (path, cloud): (u16, u16),
        ns: u64,
        poses: &[TimedPose],
    ) -> Result<()> {
        let header = Header {
            stamp: Time::from_nanos(ns),
            frame_id: frames::ODOM,
        };
        self.write(path, ns, &PathMsg { header, poses })?;
        let mut points = std::mem::take(&mut self.points);
        points.clear();
        points.extend(poses.iter().map(|p| p.pose.position));
        let result = self.write(
            cloud,
            ns,
            &PointCloud {
                header,
                points: &points,
            },
        );
        self.points = points;
        result
    }

    /// Encodes `msg` and writes it on `channel` at `ns`.
    fn write<M: Message>(&mut self, channel: u16, ns: u64, msg: &M) -> Result<()> {
        msg.encode(self.cdr.begin());
        let Some((schema, sequence)) = self.channel_state.get_mut(&channel) else {
            return Err(anyhow!("no channel {channel} in {}", self.path.display()));
        };
        debug_assert_eq!(*schema, M::DEF.name, "message type of channel {channel}");
        *sequence = sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: channel,
            sequence: *sequence,
            log_time: ns,
            publish_time: ns,
        };
        Ok(self.out.write_to_known_channel(&header, self.cdr.bytes())?)
    }

    /// Writes the summary section and the footer; returns the first error
    /// of the run's writes instead, if there was one.
    pub fn finish(mut self) -> Result<Written> {
        let start = Instant::now();
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let path = self.path.clone();
        let summary = self
            .out
            .finish()
            .with_context(|| format!("finishing {}", path.display()))?;
        let file = self
            .out
            .into_inner()
            .into_inner()
            .map_err(|e| anyhow!("writing {}: {}", path.display(), e.error()))?;
        file.sync_all()
            .with_context(|| format!("writing {}", path.display()))?;
        let bytes = file.metadata()?.len();
        Ok(Written {
            messages: summary.stats.map_or(0, |s| s.message_count),
            bytes,
            record_time_s: (self.busy + start.elapsed()).as_secs_f64(),
        })
    }
}

/// Runs `closed_loop` with `tracker`, streaming the run into the MCAP
/// file `path` if there is one (the file is complete when this returns
/// `Ok`) and calling `observe` after each step as
/// [`ClosedLoop::run_with`] does.
pub fn simulate(
    closed_loop: &ClosedLoop,
    tracker: &mut Tracker,
    scenario: &Scenario,
    path: Option<&Path>,
    mut observe: impl FnMut(StepView<'_>),
) -> Result<(Simulation, Option<Written>)> {
    let mut recorder = match path {
        Some(p) => Some(Recorder::create(p, scenario, tracker.controller().name())?),
        None => None,
    };
    let sim = closed_loop.run_with(tracker, |view| {
        if let Some(r) = recorder.as_mut() {
            r.record(view);
        }
        observe(view);
    });
    let written = recorder.map(Recorder::finish).transpose()?;
    Ok((sim, written))
}

/// Adds the schema of `def` and a channel of `topic` with it.
fn add_channel(
    out: &mut Writer<BufWriter<File>>,
    topic: &str,
    def: &MsgDef,
    latched: bool,
) -> Result<u16> {
    let schema = out.add_schema(def.name, "ros2msg", def.schema().as_bytes())?;
    let metadata = BTreeMap::from([("offered_qos_profiles".to_string(), qos_profile(latched))]);
    Ok(out.add_channel(schema, topic, "cdr", &metadata)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    fn short_scenario() -> Scenario {
        Scenario {
            duration: 0.5,
            ..Scenario::default()
        }
    }

    fn temp_file(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("wmr-mpc-mcap-{}-{name}.mcap", std::process::id()))
    }

    /// `/cmd` carries the command of the scenario's output mode, with its
    /// schema: the values (decoded by hand from the CDR) are the records'
    /// set-points of that mode.
    #[test]
    fn the_cmd_channel_follows_the_output_mode() {
        for (mode, schema) in [
            (OutputMode::Torque, "std_msgs/msg/Float64MultiArray"),
            (OutputMode::WheelSpeed, "std_msgs/msg/Float64MultiArray"),
            (OutputMode::Twist, "geometry_msgs/msg/TwistStamped"),
        ] {
            let mut s = short_scenario();
            s.controller.output = mode;
            let path = temp_file(mode.as_str());
            let mut tracker = s.tracker().unwrap();
            let closed_loop = s.closed_loop().unwrap();
            let (sim, _) = simulate(&closed_loop, &mut tracker, &s, Some(&path), |_| {}).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            std::fs::remove_file(&path).ok();
            let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
            let cmd: Vec<_> = summary
                .channels
                .values()
                .filter(|c| c.topic == topics::CMD)
                .collect();
            assert_eq!(cmd.len(), 1, "{mode:?}");
            assert_eq!(cmd[0].schema.as_ref().unwrap().name, schema, "{mode:?}");
            let messages: Vec<_> = ::mcap::MessageStream::new(&bytes)
                .unwrap()
                .map(|m| m.unwrap())
                .filter(|m| m.channel.topic == topics::CMD)
                .collect();
            assert_eq!(messages.len(), sim.records.len());
            for (m, r) in messages.iter().zip(&sim.records) {
                let d = &m.data[4..];
                let f64_at = |at: usize| f64::from_le_bytes(d[at..at + 8].try_into().unwrap());
                let got = match mode {
                    // layout: dim count 4, label length 4 + 24 bytes
                    // "wheel_..._right_left\0" (23 or 22 + NUL), size, stride,
                    // data_offset, then the data count and the doubles.
                    OutputMode::Torque | OutputMode::WheelSpeed => {
                        let label = u32::from_le_bytes(d[4..8].try_into().unwrap()) as usize;
                        let count_at = (8 + label).next_multiple_of(4) + 12;
                        let first = (count_at + 4).next_multiple_of(8);
                        Vector2::new(f64_at(first), f64_at(first + 8))
                    }
                    // header: stamp 8, "base_link\0" 4 + 10, pad to 24;
                    // linear x at 24, angular z at 24 + 40.
                    OutputMode::Twist => Vector2::new(f64_at(24), f64_at(64)),
                };
                let want = match mode {
                    OutputMode::Torque => r.setpoints.torque,
                    OutputMode::WheelSpeed => r.setpoints.wheel_speed,
                    OutputMode::Twist => r.setpoints.twist,
                };
                assert_eq!(got, want, "{mode:?} at t = {}", r.t);
            }
        }
    }

    /// A full disk is an error naming the file, not a panic.
    #[test]
    fn a_full_disk_is_an_error_naming_the_file() {
        let full = Path::new("/dev/full");
        if !full.exists() {
            return;
        }
        let s = short_scenario();
        let closed_loop = s.closed_loop().unwrap();
        let mut tracker = s.tracker().unwrap();
        let err = simulate(&closed_loop, &mut tracker, &s, Some(full), |_| {}).unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.contains("/dev/full"), "{msg}");
    }

    #[test]
    fn qos_profile_is_the_rosbag2_yaml() {
        let q = qos_profile(true);
        assert!(q.starts_with("- history: keep_last\n  depth: 1\n"), "{q}");
        assert!(q.contains("\n  durability: transient_local\n"));
        assert!(q.contains("\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"));
        assert!(q.ends_with("\n  avoid_ros_namespace_conventions: false"));
        assert!(qos_profile(false).contains("durability: volatile"));
    }

    #[test]
    fn nanoseconds_of_step_times_are_exact() {
        assert_eq!(nanos(0.0), 0);
        assert_eq!(nanos(599.0 * 0.05), 29_950_000_000);
        assert_eq!(nanos(1e-9), 1);
    }
}
