"""``Path``: references from numpy arrays. A path in a scenario runs as
the CLI runs the same scenario file, a controller fed a path follows it as
the simulator does, the interpolant and the time law do what they promise
(checked on the samples, not against stored numbers), and bad arrays are
refused with the argument's name."""

from __future__ import annotations

import math
import pickle
import shutil

import numpy as np
import pytest

import wmr_mpc
from conftest import REPO, read_csv
from test_controller import loop

WAYPOINTS = REPO / "scenarios" / "path-waypoints.toml"
LIMITS = dict(speed=1.0, acceleration=0.5, lateral_acceleration=0.5, wheel_speed=8.0, smoothing=0.2)
DURATION = 12.0


def waypoints() -> np.ndarray:
    return np.loadtxt(REPO / "scenarios" / "path-waypoints.csv", delimiter=",", skiprows=3)


def path_scenario(path: wmr_mpc.Path) -> wmr_mpc.Scenario:
    """The settings of scenarios/path-waypoints.toml, the reference from Python."""
    s = wmr_mpc.Scenario()
    s.update(
        {
            "name": "path-waypoints",
            "duration": DURATION,
            "plant.torque_limit": 20.0,
            "initial.x_c": -0.2,
            "initial.y_c": 0.0,
            "initial.phi": 0.0,
        }
    )
    s.reference = path
    return s


def test_a_path_from_numpy_runs_as_the_cli_runs_the_scenario_file(run_cli, tmp_path):
    # The shipped file and its CSV, shortened.
    shutil.copy(REPO / "scenarios" / "path-waypoints.csv", tmp_path)
    text = WAYPOINTS.read_text().replace("duration = 30.0", f"duration = {DURATION}")
    assert f"duration = {DURATION}" in text
    (tmp_path / "p.toml").write_text(text)
    header, rows = read_csv(run_cli.run(tmp_path / "p.toml") / "log.csv")

    s = path_scenario(wmr_mpc.Path(waypoints(), **LIMITS))
    assert s.reference.kind == "path"
    r = wmr_mpc.simulate(s)
    assert r.completed and len(r) == len(rows) == round(DURATION / s.controller.mpc.dt)
    for i, column in enumerate(header):
        if column in ("qp_status", "solve_us"):
            continue
        cli = np.array([float(row[i]) for row in rows])
        ours = r.log[column]
        nan = np.isnan(cli)
        assert np.array_equal(np.isnan(ours), nan), column
        assert np.max(np.abs(ours[~nan] - cli[~nan]), initial=0.0) < 1e-12, column
    # The robot moved along the path.
    assert np.max(r.log["x_ref"]) > 3.0


def test_a_controller_given_a_path_follows_it_as_the_simulator_does():
    path = wmr_mpc.Path(waypoints(), **LIMITS)
    s = path_scenario(path)
    expected = wmr_mpc.simulate(s).log
    # A controller built on the circle, given the path as a new plan.
    circle = s.copy()
    circle.reference = None
    controller = wmr_mpc.Controller(circle)
    controller.set_reference(path)
    assert controller.reference is path
    plant = wmr_mpc.Plant(s)
    states = []
    for _ in range(len(expected["t"])):
        states.append(plant.state)
        pose, wheel_speeds = plant.measure()
        plant.step(controller.compute(plant.t, pose, wheel_speeds))
        status = controller.last_step()["qp"]["status"]
        assert status in wmr_mpc.QP_STATUSES
    columns = ["x_c", "y_c", "phi", "theta_r", "theta_l", "omega_r", "omega_l"]
    assert np.array_equal(np.array(states), np.column_stack([expected[c] for c in columns]))
    # The same loop on the scenario itself.
    assert np.array_equal(loop(s), np.array(states))


def test_a_timed_path_interpolates_its_points():
    t = np.linspace(0.0, 4.0, 9)
    points = np.column_stack([t, np.cos(t), np.sin(2 * t)])
    p = wmr_mpc.Path(points)
    assert p.timed and p.columns == ["t", "x", "y"] and p.limits is None
    assert (p.start_time, p.end_time) == (0.0, 4.0)
    assert np.array_equal(p.points, points)
    assert isinstance(p, wmr_mpc.Reference)
    assert np.max(np.abs(p.positions(t) - points[:, 1:])) < 1e-12
    # Between the points it stays near the curve sampled.
    between = t[:-1] + 0.25
    assert np.max(np.abs(p.positions(between) - np.column_stack([np.cos(between), np.sin(2 * between)]))) < 0.05
    # A straight line at constant speed: the velocity is the chord's.
    line = wmr_mpc.Path([[0.0, 0.0, 0.0], [1.0, 2.0, 1.0], [2.0, 4.0, 2.0]])
    _, velocity, acceleration = line.sample(0.7)
    assert velocity == pytest.approx([2.0, 1.0], abs=1e-12)
    assert acceleration == pytest.approx([0.0, 0.0], abs=1e-9)
    assert line.length == pytest.approx(2 * math.sqrt(5), rel=1e-9)


def test_an_untimed_path_keeps_its_limits():
    points = waypoints()
    p = wmr_mpc.Path(points, speed=0.8, acceleration=0.4)
    assert not p.timed and p.columns == ["x", "y"]
    assert p.limits == {
        "speed": 0.8,
        "acceleration": 0.4,
        "lateral_acceleration": 0.5,
        "wheel_speed": None,
        "smoothing": 0.2,
    }
    # From rest at the first point to rest at the last.
    start, v0, _ = p.sample(0.0)
    end, v1, _ = p.sample(p.end_time)
    assert start == pytest.approx(points[0], abs=1e-9) and end == pytest.approx(points[-1], abs=1e-9)
    assert np.hypot(*v0) < 1e-9 and np.hypot(*v1) < 1e-9
    # The curve passes through every waypoint, so it is at least the polyline.
    polyline = np.sum(np.hypot(*np.diff(points, axis=0).T))
    assert p.length >= polyline - 1e-9
    # Speed and acceleration along the path within the limits (finite differences).
    t = np.arange(0.0, p.end_time, 0.01)
    speeds = np.hypot(*np.diff(p.positions(t), axis=0).T) / 0.01
    assert np.max(speeds) <= 0.8 * (1 + 1e-3)
    profile = p.profile(0.01)
    assert np.max(profile["speed"]) <= 0.8 + 1e-9
    assert np.max(np.abs(profile["acceleration"])) <= 0.4 + 1e-9
    assert profile["s"][-1] == pytest.approx(p.length, rel=1e-6)
    # A later start (a new plan mid-run) from a speed.
    later = wmr_mpc.Path(points, start_time=5.0, start_speed=0.5)
    assert later.start_time == 5.0
    assert np.hypot(*later.sample(5.0)[1]) == pytest.approx(0.5, abs=1e-9)
    # Per-point speed caps: the columns named.
    capped = np.column_stack([points, np.full(len(points), 0.3)])
    slow = wmr_mpc.Path(capped, columns=["x", "y", "speed"])
    assert np.max(slow.profile(0.01)["speed"]) <= 0.3 + 1e-9


def test_paths_pickle():
    s = wmr_mpc.Scenario()
    s.robot.b = 0.3
    paths = [
        wmr_mpc.Path(waypoints(), **LIMITS, scenario=s),
        wmr_mpc.Path(waypoints(), start_time=2.0, start_speed=0.1),
        wmr_mpc.Path(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [3.0, 1.0, 2.0]])),
    ]
    t = np.linspace(0.0, 20.0, 101)
    for p in paths:
        q = pickle.loads(pickle.dumps(p))
        assert type(q) is wmr_mpc.Path
        assert np.array_equal(q.positions(t), p.positions(t))
        assert q.limits == p.limits and q.columns == p.columns
    # A controller keeps its path across pickling.
    c = wmr_mpc.Controller(s)
    c.set_reference(paths[0])
    c2 = pickle.loads(pickle.dumps(c))
    args = (0.0, (0.1, 0.0, 0.0), (0.0, 0.0))
    assert np.array_equal(c2.compute(*args), c.compute(*args))
    assert isinstance(c2.reference, wmr_mpc.Path)


def test_a_wheel_speed_limit_is_planned_for_the_controllers_robot():
    s = wmr_mpc.Scenario()
    s.robot.b = 0.3
    path = wmr_mpc.Path(waypoints(), wheel_speed=8.0)
    with pytest.raises(ValueError, match=r"wheel_speed limit was planned for another robot"):
        wmr_mpc.Controller(s).set_reference(path)
    wmr_mpc.Controller(s).set_reference(wmr_mpc.Path(waypoints(), wheel_speed=8.0, scenario=s))
    # Without a wheel-speed limit the geometry plays no part.
    wmr_mpc.Controller(s).set_reference(wmr_mpc.Path(waypoints()))


BAD = [
    (np.zeros((5, 4)), {}, ValueError, r"points must be an array of shape \(n, 2\) or \(n, 3\), got shape \(5, 4\)"),
    (np.zeros(6), {}, ValueError, r"points must be an array of shape \(n, 2\) or \(n, 3\), got shape \(6,\)"),
    (np.zeros((2, 3, 1)), {}, ValueError, r"points must be an array of shape"),
    (np.array([[0.0, 0.0], [1.0, np.nan], [2.0, 0.0]]), {}, ValueError, r"points\[1\]\[1\] = NaN: must be finite"),
    (np.array([[0.0, 0.0], [np.inf, 1.0]]), {}, ValueError, r"points\[1\]\[0\] = inf: must be finite"),
    (np.array([["a", "b"], ["c", "d"]]), {}, TypeError, r"points\[0\]\[0\] = .*must be a number"),
    (np.array([[1 + 1j, 0], [2, 0]]), {}, TypeError, r"points\[0\]\[0\] = .*must be a number, not complex"),
    (np.array([[True, False], [False, True]]), {}, TypeError, r"points\[0\]\[0\] = .*must be a number, not bool"),
    ([[0.0, 0.0], [1.0, 0.0, 2.0]], {}, ValueError, r"points must be an array of shape .* but row 1 has 3 values"),
    ([], {}, ValueError, r"points must be an array of shape .* got no rows"),
    ("0,0;1,1", {}, TypeError, r"points must be a sequence or an array of numbers, not str"),
    (None, {}, TypeError, r"points must be a sequence or an array of numbers, not NoneType"),
    ([[0.0, 0.0]], {}, ValueError, r"points"),
    ([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]], {}, ValueError, r"points"),
    ([[0.0, 0.0], [1.0, 0.0]], {"speed": -1.0}, ValueError, r"speed = -1: must be positive"),
    ([[0.0, 0.0], [1.0, 0.0]], {"smoothing": math.nan}, ValueError, r"smoothing = NaN"),
    ([[0.0, 0.0], [1.0, 0.0]], {"speed": "fast"}, TypeError, r"speed = 'fast': must be a number, not str"),
    ([[0.0, 0.0], [1.0, 0.0]], {"start_time": math.inf}, ValueError, r"start_time = inf: must be finite"),
    ([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]], {"speed": 1.0}, ValueError, r"speed: a timed path .* untimed paths only"),
    ([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]], {"start_speed": 1.0}, ValueError, r"start_time, start_speed: a timed path"),
    ([[0.0, 0.0], [1.0, 0.0]], {"columns": ["x", "z"]}, ValueError, r'columns: "z" is not a column'),
    ([[0.0, 0.0], [1.0, 0.0]], {"columns": "xy"}, TypeError, r"columns must be a list of column names"),
    ([[0.0, 0.0], [1.0, 0.0]], {"columns": ["x", "y", "speed"]}, ValueError, r"points must be an array of shape \(n, 3\)"),
    ([[0.0, 0.0], [1.0, 0.0]], {"scenario": "paper-circle"}, TypeError, r"scenario must be a wmr_mpc.Scenario, not str"),
]


@pytest.mark.parametrize("points,kwargs,error,message", BAD)
def test_bad_paths_are_refused_naming_the_argument(points, kwargs, error, message):
    with pytest.raises(error, match=message):
        wmr_mpc.Path(points, **kwargs)


def test_bad_references_are_refused():
    c = wmr_mpc.Controller(wmr_mpc.Scenario())
    with pytest.raises(TypeError, match="reference must be a wmr_mpc.Path or a wmr_mpc.Reference, not ndarray"):
        c.set_reference(np.zeros((3, 2)))
    s = wmr_mpc.Scenario()
    with pytest.raises(ValueError, match="a scenario's path starts at t = 0 at rest"):
        s.reference = wmr_mpc.Path(waypoints(), start_time=1.0)
    assert s.reference.kind == "circle"
    # A Reference assigns its scenario's [reference].
    s.reference = wmr_mpc.Reference(wmr_mpc.Scenario.preset("line-offset"))
    assert s.reference.kind == "line"
