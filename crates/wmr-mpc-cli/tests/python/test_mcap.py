"""run.mcap read by readers the project did not write.

The release binary runs short scenarios; the files are decoded with
`mcap` + `mcap-ros2-support` (Foxglove's Python readers) and with `rosbags`
(its own CDR deserializer and msg parser), and compared with `log.csv` and
`config.toml` of the same run folder. When `rerun-sdk` is installed, Rerun's
MCAP reader says what it turns the file into.

Run from the repository root after `cargo build --release`:
    python -m pytest crates/wmr-mpc-cli/tests/python
(`WMR_MPC` names another binary.)
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import subprocess
import tomllib
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import DataEnd, Footer, Header
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from ruamel.yaml import YAML

ROOT = Path(__file__).resolve().parents[4]
BINARY = Path(os.environ.get("WMR_MPC", ROOT / "target" / "release" / "wmr-mpc"))

# Messages every step, and once at time zero.
PER_STEP = [
    "/tf",
    "/odom",
    "/pose",
    "/joint_states",
    "/cmd",
    "/mpc/status",
    "/reference/window",
    "/reference/window/points",
]
PREDICTION = ["/mpc/prediction", "/mpc/prediction/points"]
ONCE = ["/robot_description", "/tf_static", "/reference/path", "/reference/path/points"]

# A robot with d = 0.2 and an output point off the body axis, so that the
# frames' offsets matter in every check.
SCENARIO = """name = "mcap-test"
duration = 3.0
[robot]
d = 0.2
[controller]
kind = "{kind}"
output = "{output}"
[controller.output_point]
x_r = 0.3
y_r = 0.1
"""


def wmr_mpc(*args: str) -> subprocess.CompletedProcess:
    if not BINARY.exists():
        pytest.fail(f"{BINARY} missing: run `cargo build --release` first")
    return subprocess.run([str(BINARY), *args], capture_output=True, text=True)


class Run:
    """One run folder: its log, its config and its decoded MCAP."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.mcap = folder / "run.mcap"
        with open(folder / "log.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        self.log = {k: [r[k] for r in rows] for k in rows[0]}
        self.steps = len(rows)
        self.config = tomllib.loads((folder / "config.toml").read_text())
        self.messages = defaultdict(list)  # topic -> [(log_time, publish_time, msg)]
        with open(self.mcap, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            self.header = reader.get_header()
            self.summary = reader.get_summary()
            for _schema, channel, message, decoded in reader.iter_decoded_messages():
                self.messages[channel.topic].append(
                    (message.log_time, message.publish_time, decoded)
                )

    def col(self, name: str) -> np.ndarray:
        return np.array([float(x) for x in self.log[name]])

    def msgs(self, topic: str) -> list:
        return [m for _, _, m in self.messages[topic]]

    def robot(self, key: str) -> float:
        params = self.config["plant"].get("params") or self.config["robot"]
        return params[key]


def run_folder(tmp: Path, name: str, text: str) -> Path:
    scenario = tmp / f"{name}.toml"
    scenario.write_text(text)
    out = tmp / name
    done = wmr_mpc("run", str(scenario), "--no-png", "--out", str(out))
    assert done.returncode in (0, 1), done.stdout + done.stderr
    return out


@pytest.fixture(scope="module")
def tmp(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("mcap")


@pytest.fixture(scope="module")
def mpc(tmp) -> Run:
    return Run(run_folder(tmp, "mpc", SCENARIO.format(kind="fl-mpc", output="torque")))


@pytest.fixture(scope="module")
def kanayama(tmp) -> Run:
    return Run(run_folder(tmp, "kanayama", SCENARIO.format(kind="kanayama", output="torque")))


@pytest.fixture(scope="module")
def twist(tmp) -> Run:
    return Run(run_folder(tmp, "twist", SCENARIO.format(kind="fl-mpc", output="twist")))


@pytest.fixture(scope="module")
def boom(tmp) -> Run:
    text = (
        'name = "boom"\nduration = 2.0\n[plant]\ntorque_limit = inf\nwheel_speed_limit = inf\n'
        '[[plant.pulses]]\nstart = 1.0\nduration = 1e3\nforce = [1e6, 1e6]\n'
    )
    return Run(run_folder(tmp, "boom", text))


def yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def same_angle(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(np.abs(np.angle(np.exp(1j * (a - b)))) < 1e-12))


def nanos(t: np.ndarray) -> list[int]:
    return [round(x * 1e9) for x in t]


def stamp(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


# --- the file ---------------------------------------------------------------


def test_the_file_is_complete_with_summary_and_footer(mpc, boom):
    for run in (mpc, boom):
        with open(run.mcap, "rb") as f:
            records = list(StreamReader(f).records)
        assert isinstance(records[0], Header) and records[0].profile == "ros2"
        assert isinstance(records[-1], Footer)
        assert records[-1].summary_start > 0
        assert any(isinstance(r, DataEnd) for r in records)
        stats = run.summary.statistics
        assert stats.message_count == sum(len(v) for v in run.messages.values())


def test_channels_are_ros2_cdr_with_qos_profiles(mpc):
    summary = mpc.summary
    assert len(summary.channels) == len(PER_STEP + PREDICTION + ONCE)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == "ros2msg"
        assert schema.name.count("/msg/") == 1
        profiles = YAML(typ="safe").load(channel.metadata["offered_qos_profiles"])
        assert len(profiles) == 1
        p = profiles[0]
        assert p["reliability"] == "reliable" and p["history"] == "keep_last"
        latched = channel.topic in ONCE
        assert p["durability"] == ("transient_local" if latched else "volatile")
        for d in ("deadline", "lifespan", "liveliness_lease_duration"):
            assert set(p[d]) == {"sec", "nsec"}


def test_message_counts_are_the_steps(mpc, kanayama, twist, boom):
    assert mpc.steps == 60 and twist.steps == 60 and boom.steps == 22
    for run, predicts in ((mpc, True), (kanayama, False), (twist, True), (boom, True)):
        for topic in PER_STEP:
            assert len(run.messages[topic]) == run.steps, topic
        for topic in PREDICTION:
            assert len(run.messages[topic]) == (run.steps if predicts else 0), topic
        for topic in ONCE:
            assert len(run.messages[topic]) == 1, topic
    assert {s.name for s in kanayama.summary.schemas.values()} >= {"nav_msgs/msg/Path"}


def test_times_are_the_simulated_time(mpc):
    t = nanos(mpc.col("t"))
    for topic in PER_STEP + PREDICTION:
        got = mpc.messages[topic]
        assert [lt for lt, _, _ in got] == t, topic
        assert [pt for _, pt, _ in got] == t, topic
    for topic in ("/odom", "/pose", "/joint_states", "/mpc/status", "/mpc/prediction"):
        assert [stamp(m.header) for m in mpc.msgs(topic)] == t, topic


# --- poses and frames ---------------------------------------------------------


def base_link(run: Run):
    """base_link = P_c - d (cos phi, sin phi), from log.csv and config.toml."""
    d, phi = run.robot("d"), run.col("phi")
    return run.col("x_c") - d * np.cos(phi), run.col("y_c") - d * np.sin(phi), phi


def test_odom_pose_and_tf_are_the_base_link_of_the_log(mpc):
    x, y, phi = base_link(mpc)
    poses = {
        "/odom": [m.pose.pose for m in mpc.msgs("/odom")],
        "/pose": [m.pose for m in mpc.msgs("/pose")],
    }
    tf = [m.transforms[0] for m in mpc.msgs("/tf")]
    assert {(t.header.frame_id, t.child_frame_id) for t in tf} == {("odom", "base_link")}
    poses["/tf"] = [
        type("P", (), {"position": t.transform.translation, "orientation": t.transform.rotation})
        for t in tf
    ]
    for topic, ps in poses.items():
        np.testing.assert_allclose([p.position.x for p in ps], x, rtol=0, atol=1e-12, err_msg=topic)
        np.testing.assert_allclose([p.position.y for p in ps], y, rtol=0, atol=1e-12, err_msg=topic)
        assert all(p.position.z == 0.0 for p in ps)
        assert same_angle(np.array([yaw(p.orientation) for p in ps]), phi), topic
    odom = mpc.msgs("/odom")
    assert {(m.header.frame_id, m.child_frame_id) for m in odom} == {("odom", "base_link")}
    assert {m.header.frame_id for m in mpc.msgs("/pose")} == {"odom"}


def test_fixed_frames_put_the_output_point_where_the_log_has_it(mpc):
    (static,) = mpc.msgs("/tf_static")
    frames = {t.child_frame_id: t for t in static.transforms}
    assert {t.header.frame_id for t in static.transforms} == {"base_link"}
    x, y, phi = base_link(mpc)
    for name, (xs, ys) in {
        "output_point": (mpc.col("x_p"), mpc.col("y_p")),
        "center_of_mass": (mpc.col("x_c"), mpc.col("y_c")),
    }.items():
        o = frames[name].transform.translation
        np.testing.assert_allclose(x + np.cos(phi) * o.x - np.sin(phi) * o.y, xs, atol=1e-12)
        np.testing.assert_allclose(y + np.sin(phi) * o.x + np.cos(phi) * o.y, ys, atol=1e-12)


def test_wheels_turn_with_the_wheel_angles(mpc):
    b, r = mpc.robot("b"), mpc.robot("r")
    for side, (name, y) in enumerate([("wheel_right", -b), ("wheel_left", b)]):
        ts = [m.transforms[1 + side] for m in mpc.msgs("/tf")]
        assert {(t.header.frame_id, t.child_frame_id) for t in ts} == {("base_link", name)}
        assert all((t.transform.translation.x, t.transform.translation.y, t.transform.translation.z) == (0.0, y, r) for t in ts)
        q = [t.transform.rotation for t in ts]
        assert all(abs(a.x) + abs(a.z) == 0.0 for a in q)  # about the axle (y) only
        angle = np.array([2.0 * math.atan2(a.y, a.w) for a in q])
        assert same_angle(angle, mpc.col("theta_r" if side == 0 else "theta_l"))


def test_the_twist_is_the_velocity_of_base_link(mpc):
    b, r = mpc.robot("b"), mpc.robot("r")
    wr, wl = mpc.col("omega_r"), mpc.col("omega_l")
    tw = [m.twist.twist for m in mpc.msgs("/odom")]
    v = np.array([t.linear.x for t in tw])
    w = np.array([t.angular.z for t in tw])
    np.testing.assert_allclose(v, r * (wr + wl) / 2, atol=1e-12)
    np.testing.assert_allclose(w, r * (wr - wl) / (2 * b), atol=1e-12)
    assert all(t.linear.y == 0.0 and t.linear.z == 0.0 for t in tw)
    # Independent of the formula: the central difference of the logged
    # base_link positions is v along the heading, to O(h^2).
    x, y, phi = base_link(mpc)
    h = mpc.col("t")[1] - mpc.col("t")[0]
    dx, dy, dphi = (x[2:] - x[:-2]) / (2 * h), (y[2:] - y[:-2]) / (2 * h), (phi[2:] - phi[:-2]) / (2 * h)
    scale = np.max(np.abs(v))
    np.testing.assert_allclose(dx, v[1:-1] * np.cos(phi[1:-1]), atol=0.02 * scale)
    np.testing.assert_allclose(dy, v[1:-1] * np.sin(phi[1:-1]), atol=0.02 * scale)
    np.testing.assert_allclose(dphi, w[1:-1], atol=0.02 * np.max(np.abs(w)))


# --- joints, command, status ----------------------------------------------------


def test_joint_states_cmd_and_status_equal_the_log(mpc):
    js = mpc.msgs("/joint_states")
    assert {tuple(m.name) for m in js} == {("wheel_right_joint", "wheel_left_joint")}
    for field, cols in (
        ("position", ("theta_r", "theta_l")),
        ("velocity", ("omega_r", "omega_l")),
        ("effort", ("tau_motor_r", "tau_motor_l")),
    ):
        got = np.array([list(getattr(m, field)) for m in js])
        np.testing.assert_array_equal(got, np.column_stack([mpc.col(c) for c in cols]), err_msg=field)
    cmd = mpc.msgs("/cmd")
    assert {m.layout.dim[0].label for m in cmd} == {"wheel_torque_right_left"}
    np.testing.assert_array_equal(
        np.array([list(m.data) for m in cmd]),
        np.column_stack([mpc.col("tau_cmd_r"), mpc.col("tau_cmd_l")]),
    )
    st = mpc.msgs("/mpc/status")
    assert [m.qp_status for m in st] == mpc.log["qp_status"]
    assert [m.qp_iterations for m in st] == [int(x) for x in mpc.log["qp_iterations"]]
    assert [m.active_rows for m in st] == [int(x) for x in mpc.log["active_rows"]]
    np.testing.assert_allclose([m.solve_time * 1e6 for m in st], mpc.col("solve_us"), rtol=1e-12)
    np.testing.assert_array_equal([m.error_x for m in st], mpc.col("e_x"))
    np.testing.assert_array_equal([m.error_y for m in st], mpc.col("e_y"))
    np.testing.assert_allclose([m.error for m in st], mpc.col("error"), rtol=1e-15)


def test_cmd_of_a_twist_controller_is_a_twist_in_base_link(twist):
    (channel,) = [c for c in twist.summary.channels.values() if c.topic == "/cmd"]
    assert twist.summary.schemas[channel.schema_id].name == "geometry_msgs/msg/TwistStamped"
    cmd = twist.msgs("/cmd")
    assert {m.header.frame_id for m in cmd} == {"base_link"}
    v = np.array([m.twist.linear.x for m in cmd])
    assert all(m.twist.linear.y == 0.0 and m.twist.angular.x == 0.0 for m in cmd)
    # The set-point is the speed planned for the end of the step; the
    # velocity drive (40 rad/s bandwidth) follows it, so once moving the
    # robot's speed at the next step is within 2 % of it (0.4 % measured).
    odom_v = np.array([m.twist.twist.linear.x for m in twist.msgs("/odom")])
    assert np.max(np.abs(v[20:-1] - odom_v[21:])) < 0.02 * np.max(np.abs(odom_v))


# --- reference and prediction ---------------------------------------------------


def path_xy(path) -> np.ndarray:
    return np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])


def test_reference_window_and_prediction_over_the_horizon(mpc):
    n = mpc.config["controller"]["mpc"]["horizon"]
    h = mpc.config["controller"]["mpc"]["dt"]
    windows, predictions = mpc.msgs("/reference/window"), mpc.msgs("/mpc/prediction")
    for k, (win, pred) in enumerate(zip(windows, predictions)):
        assert len(win.poses) == n + 1 and len(pred.poses) == n + 1
        assert win.header.frame_id == "odom" and pred.header.frame_id == "odom"
        t0 = round(float(mpc.log["t"][k]) * 1e9)
        want = [t0 + round(i * h * 1e9) for i in range(n + 1)]
        for path in (win, pred):
            got = [stamp(p.header) for p in path.poses]
            assert all(abs(a - b) <= 1 for a, b in zip(got, want)), (k, got[:3], want[:3])
        # The window starts at the step's reference; the prediction at the
        # output point of the (noise-free) measured state.
        np.testing.assert_array_equal(path_xy(win)[0], [mpc.col("x_ref")[k], mpc.col("y_ref")[k]])
        np.testing.assert_allclose(path_xy(pred)[0], [mpc.col("x_p")[k], mpc.col("y_p")[k]], atol=1e-12)
    # The window of step k over i steps is the reference of step k + i.
    xr, yr = mpc.col("x_ref"), mpc.col("y_ref")
    for k in range(0, mpc.steps - n, 7):
        np.testing.assert_allclose(path_xy(windows[k]), np.column_stack([xr[k : k + n + 1], yr[k : k + n + 1]]), atol=1e-12)
    # The prediction of step k one step ahead is close to where the robot is
    # at step k + 1 (the plan is re-made each step, so only close).
    one_ahead = np.array([path_xy(p)[1] for p in predictions[:-1]])
    actual = np.column_stack([mpc.col("x_p")[1:], mpc.col("y_p")[1:]])
    assert np.max(np.linalg.norm(one_ahead - actual, axis=1)) < 0.05


def test_reference_path_once_and_points_match_paths(mpc):
    (ref,) = mpc.msgs("/reference/path")
    xy = path_xy(ref)
    assert len(xy) == mpc.steps + 1
    np.testing.assert_allclose(xy[:-1], np.column_stack([mpc.col("x_ref"), mpc.col("y_ref")]), atol=1e-12)
    for topic in ("/reference/path", "/reference/window", "/mpc/prediction"):
        for path, cloud in zip(mpc.msgs(topic), mpc.msgs(topic + "/points")):
            assert [f.name for f in cloud.fields] == ["x", "y", "z"]
            pts = np.frombuffer(bytes(cloud.data), dtype="<f4").reshape(-1, 3)
            assert cloud.width == len(pts) == len(path.poses) and cloud.height == 1
            np.testing.assert_allclose(pts[:, :2], path_xy(path), rtol=1e-6, atol=1e-6)


def test_robot_description_is_a_urdf_of_the_frames(mpc):
    (desc,) = mpc.msgs("/robot_description")
    import xml.etree.ElementTree as ET

    robot = ET.fromstring(desc.data)
    links = {l.get("name") for l in robot.findall("link")}
    assert links == {"base_link", "wheel_right", "wheel_left", "center_of_mass", "output_point"}
    joints = {j.get("name"): j for j in robot.findall("joint")}
    for name in ("wheel_right_joint", "wheel_left_joint"):
        assert joints[name].get("type") == "continuous"
        assert joints[name].find("axis").get("xyz") == "0 1 0"


# --- rosbags -----------------------------------------------------------------


def same(a, b, where="") -> None:
    """Field by field: a rosbags message equals an mcap_ros2 message."""
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            if f.name == "__msgtype__" or f.name.isupper():
                continue  # the type's name and constants: not in the CDR data
            same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, np.asarray(list(b) if not isinstance(b, (bytes, bytearray)) else np.frombuffer(b, np.uint8))), where
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{where}[{i}]")
    else:
        assert a == b, (where, a, b)


def test_rosbags_decodes_every_message_the_same(mpc, kanayama, twist):
    for run in (mpc, kanayama, twist):
        with AnyReader([run.mcap], default_typestore=get_typestore(Stores.EMPTY)) as reader:
            assert reader.message_count == sum(len(v) for v in run.messages.values())
            seen = defaultdict(int)
            for conn, t, raw in reader.messages():
                msg = reader.deserialize(raw, conn.msgtype)
                log_time, _, other = run.messages[conn.topic][seen[conn.topic]]
                assert t == log_time
                same(msg, other, conn.topic)
                seen[conn.topic] += 1
            for conn in reader.connections:
                assert conn.ext.serialization_format == "cdr"
                assert len(conn.ext.offered_qos_profiles) == 1
        assert dict(seen) == {k: len(v) for k, v in run.messages.items() if v}


# --- Rerun ---------------------------------------------------------------------


def test_rerun_draws_the_robot_the_paths_and_the_prediction(mpc):
    chunk = pytest.importorskip("rerun.chunk", reason="rerun-sdk not installed")
    reader = chunk.McapReader(mpc.mcap, timeline_type="duration_ns")
    info = reader.info()
    assert info.profile == "ros2" and info.summary_source == "embedded"
    columns = defaultdict(set)
    points = defaultdict(list)
    for c in reader.stream():
        batch = c.to_record_batch()
        columns[c.entity_path] |= {f.name for f in batch.schema if ":" in f.name}
        if "Points3D:positions" in batch.schema.names:
            for row in batch.column("Points3D:positions").to_pylist():
                if row is not None:
                    points[c.entity_path].append(np.array(row))
    want = {
        "/tf": "Transform3D:translation",
        "/tf_static": "Transform3D:translation",
        "/pose": "InstancePoses3D:translations",
        "/reference/path/points": "Points3D:positions",
        "/reference/window/points": "Points3D:positions",
        "/mpc/prediction/points": "Points3D:positions",
        "/joint_states/position": "Scalars:scalars",
        "/cmd": "Scalars:scalars",
        "/wmr_mpc/visual_geometries/base_link/visual_0": "Boxes3D:half_sizes",
        "/wmr_mpc/visual_geometries/wheel_right/visual_0": "Cylinders3D:radii",
    }
    for entity, column in want.items():
        assert column in columns[entity], (entity, sorted(columns[entity]))
    # nav_msgs/Path gets no visualization in Rerun: only its reflected fields.
    assert not any(c.startswith("Points3D") or c.startswith("LineStrips3D") for c in columns["/mpc/prediction"])
    # Rerun's points of the prediction are the predicted path (float32).
    got = points["/mpc/prediction/points"]
    assert len(got) == mpc.steps
    for cloud, path in zip(got, mpc.msgs("/mpc/prediction")):
        np.testing.assert_allclose(cloud[:, :2], path_xy(path), atol=1e-6)
