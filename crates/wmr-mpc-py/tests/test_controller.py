"""``Controller`` and ``Plant``: a loop written in Python is the
simulator's loop, the output modes and odometry forms agree with the
formulas of the control API, and the plant does what its drive says."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import wmr_mpc


def loop(s: wmr_mpc.Scenario):
    """The closed loop in Python: the plant's sensor, the controller, the
    plant's drive; returns the states at the start of every step."""
    plant, controller = wmr_mpc.Plant(s), wmr_mpc.Controller(s)
    states = []
    for _ in range(round(s.duration / s.controller.mpc.dt)):
        states.append(plant.state)
        pose, wheel_speeds = plant.measure()
        command = controller.compute(plant.t, pose, wheel_speeds)
        plant.step(command)
    return np.array(states)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"controller.output": "wheel-speed", "controller.kind": "fl-pd"},
        {
            "controller.output": "twist",
            "controller.kind": "kanayama",
            "plant.noise.x": 0.02,
            "plant.noise.seed": 3,
            "plant.delay": 1,
        },
        {"plant.motor_lag": 0.03, "plant.torque_limit": 8.0},
    ],
    ids=["torque", "wheel-speed", "twist-noise-delay", "lag-saturation"],
)
def test_a_python_loop_is_the_simulators_loop(changes):
    s = wmr_mpc.Scenario()
    s.update({"duration": 3.0, **changes})
    log = wmr_mpc.simulate(s).log
    states = loop(s)
    columns = ["x_c", "y_c", "phi", "theta_r", "theta_l", "omega_r", "omega_l"]
    expected = np.column_stack([log[c] for c in columns])
    assert states.shape == expected.shape
    assert np.array_equal(states, expected)


def test_output_modes_are_the_set_points_of_one_step():
    s = wmr_mpc.Scenario()
    pose, wheels = (2.3, 0.1, 1.4), (1.0, 1.5)
    commands = {}
    for mode in ("torque", "wheel-speed", "twist"):
        s.controller.output = mode
        c = wmr_mpc.Controller(s)
        assert c.output == mode
        commands[mode] = c.compute(0.0, pose, wheels)
        step = c.last_step()
    # The output mode as an argument: the same commands.
    base = wmr_mpc.Scenario()
    for mode, command in commands.items():
        c = wmr_mpc.Controller(base, output=mode)
        assert c.output == mode and c.scenario.controller.output == mode
        assert np.array_equal(c.compute(0.0, pose, wheels), command)
    with pytest.raises(ValueError, match="controller.output: unknown variant `wheel_speed`"):
        wmr_mpc.Controller(base, output="wheel_speed")
    # Every mode's command is one form of the same step.
    assert np.array_equal(commands["torque"], step["torque"])
    assert np.array_equal(commands["wheel-speed"], step["wheel_speed"])
    assert np.array_equal(commands["twist"], step["twist"])
    # The twist of the wheel-speed set-points (module docs of odometry).
    r, b = s.robot.r, s.robot.b
    wr, wl = step["wheel_speed"]
    assert step["twist"] == pytest.approx([r * (wr + wl) / 2, r * (wr - wl) / (2 * b)], rel=1e-12)


def test_odometry_as_twist_or_wheel_speeds_gives_one_command():
    s = wmr_mpc.Scenario()
    r, b = s.robot.r, s.robot.b
    wr, wl = 3.0, 2.0
    twist = (r * (wr + wl) / 2, r * (wr - wl) / (2 * b))
    a = wmr_mpc.Controller(s).compute(0.5, (2.0, 0.5, 1.0), (wr, wl))
    c = wmr_mpc.Controller(s).compute(0.5, (2.0, 0.5, 1.0), twist=twist)
    assert c == pytest.approx(a, rel=1e-12, abs=1e-12)


def test_last_step_and_prediction():
    s = wmr_mpc.Scenario()
    c = wmr_mpc.Controller(s)
    assert c.last_step() is None and c.prediction() is None
    pose = (2.2, 0.1, 1.5)
    c.compute(0.0, pose, (0.0, 0.0))
    step = c.last_step()
    assert step["t"] == 0.0 and step["qp"]["status"] == "solved"
    # The state of the controller's model: the centre of mass, d ahead.
    d = s.robot.d
    assert step["state"][:3] == pytest.approx([2.2 + d * math.cos(1.5), 0.1 + d * math.sin(1.5), 1.5])
    p = c.prediction()
    n = s.controller.mpc.horizon
    assert p["outputs"].shape == (n + 1, 2) and p["inputs"].shape == (n, 2)
    assert p["t0"] == 0.0 and p["dt"] == s.controller.mpc.dt
    # Entry 0: the output point of the measured pose, x_r ahead of the centre of mass.
    ahead = d + s.controller.output_point.x_r
    assert p["outputs"][0] == pytest.approx([2.2 + ahead * math.cos(1.5), 0.1 + ahead * math.sin(1.5)])
    assert np.array_equal(p["inputs"][0], step["v"])
    assert wmr_mpc.Controller(s, "kanayama").prediction() is None


def test_reset_and_set_reference():
    s = wmr_mpc.Scenario()
    args = (0.0, (2.2, 0.1, 1.5), (0.5, 0.4))
    fresh = wmr_mpc.Controller(s).compute(*args)
    c = wmr_mpc.Controller(s)
    c.compute(*args)
    c.compute(0.05, (2.21, 0.12, 1.52), (0.6, 0.5))
    c.reset()
    assert c.last_step() is None
    assert np.array_equal(c.compute(*args), fresh)
    # A new plan: the reference of another scenario.
    line = wmr_mpc.Scenario.preset("line-offset")
    on_line = wmr_mpc.Controller(line).compute(*args)
    c.reset()
    c.set_reference(wmr_mpc.Reference(line))
    assert np.array_equal(c.compute(*args), on_line)
    # A pickled controller keeps the new reference, not the warm start.
    c2 = pickle.loads(pickle.dumps(c))
    assert np.array_equal(c2.compute(*args), on_line)
    assert c2.kind == c.kind and c2.output == c.output


BAD_POSES = [
    ((1.0, 2.0), ValueError, r"pose must be 3 numbers \(x, y, yaw\), got 2 values"),
    (np.zeros((1, 3)), ValueError, r"pose must be 3 numbers \(x, y, yaw\), got an array of shape \(1, 3\)"),
    ((1.0, math.nan, 0.0), ValueError, r"pose\[1\] = NaN: must be finite"),
    (np.array([1.0, 2.0, np.inf]), ValueError, r"pose\[2\] = inf: must be finite"),
    ((1.0, "2", 0.0), TypeError, r"pose\[1\] = '2': must be a number, not str"),
    (np.array(["a", "b", "c"]), TypeError, r"pose\[0\] = np.str_\('a'\): must be a number"),
    ("xyz", TypeError, "pose must be a sequence or an array of numbers, not str"),
    (None, TypeError, "pose must be a sequence or an array of numbers, not NoneType"),
    ((1.0, True, 0.0), TypeError, r"pose\[1\] = True: must be a number, not bool"),
    (np.array([1 + 1j, 0, 0]), TypeError, r"pose\[0\] = .*: must be a number, not complex"),
]


@pytest.mark.parametrize("pose,error,message", BAD_POSES)
def test_bad_odometry_is_refused_with_its_name(pose, error, message):
    c = wmr_mpc.Controller(wmr_mpc.Scenario())
    with pytest.raises(error, match=message):
        c.compute(0.0, pose, (0.0, 0.0))
    assert c.last_step() is None


def test_other_bad_arguments():
    c = wmr_mpc.Controller(wmr_mpc.Scenario())
    pose = (2.0, 0.0, 1.5)
    with pytest.raises(ValueError, match=r"wheel_speeds must be 2 numbers \(omega_r, omega_l\), got 3 values"):
        c.compute(0.0, pose, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"t\[0\] = NaN: must be finite"):
        c.compute(math.nan, pose, (0.0, 0.0))
    with pytest.raises(TypeError, match="exactly one of wheel_speeds and twist"):
        c.compute(0.0, pose)
    with pytest.raises(TypeError, match="exactly one of wheel_speeds and twist"):
        c.compute(0.0, pose, (0.0, 0.0), twist=(0.0, 0.0))
    with pytest.raises(TypeError):
        c.compute("now", pose, (0.0, 0.0))
    # Integer arrays and lists are numbers too.
    assert np.array_equal(c.compute(0, np.array([2, 0, 1]), [0, 0]), wmr_mpc.Controller(wmr_mpc.Scenario()).compute(0.0, (2.0, 0.0, 1.0), (0.0, 0.0)))
    with pytest.raises(ValueError, match="controller = pid: is not a controller"):
        wmr_mpc.Controller(wmr_mpc.Scenario(), "pid")


def test_a_panic_becomes_an_exception():
    with pytest.raises(wmr_mpc.InternalError, match="wmr-mpc panicked: boom") as e:
        wmr_mpc._native._panic_for_tests("boom")
    assert isinstance(e.value, RuntimeError)
    # The interpreter goes on.
    assert wmr_mpc.simulate(wmr_mpc.Scenario.from_toml("duration = 0.5")).completed


def test_the_plant_saturates_and_measures():
    s = wmr_mpc.Scenario()
    s.update({"plant.wheel_speed_limit": math.inf, "plant.torque_limit": 5.0})
    plant = wmr_mpc.Plant(s)
    assert plant.drive == "torque" and plant.t == 0.0
    plant.step([100.0, -3.0])
    assert plant.applied_torque.tolist() == [5.0, -3.0]
    assert plant.t == s.controller.mpc.dt
    # Without noise the sensor reads the true pose and wheel speeds.
    pose, wheels = plant.measure()
    assert np.array_equal(pose, plant.pose) and np.array_equal(wheels, plant.wheel_speeds)
    # base_link is d behind the centre of mass.
    x_c, y_c, phi = plant.state[:3]
    d = s.robot.d
    assert plant.pose == pytest.approx([x_c - d * math.cos(phi), y_c - d * math.sin(phi), phi])
    with pytest.raises(ValueError, match=r"command\[1\] = NaN"):
        plant.step([1.0, math.nan])
    with pytest.raises(ValueError, match=r"command must be 2 numbers \(tau_r, tau_l\)"):
        plant.step([1.0])


def test_equal_torques_drive_straight_and_rest_stays_rest():
    s = wmr_mpc.Scenario()
    plant = wmr_mpc.Plant(s)
    start = np.array([1.0, 2.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    assert np.array_equal(plant.reset(start), start)
    for _ in range(20):
        plant.step([0.0, 0.0])
    assert np.array_equal(plant.state, start)
    for _ in range(20):
        state = plant.step([2.0, 2.0])
    # Heading kept, equal wheel speeds, motion along the heading.
    assert state[2] == pytest.approx(0.3, abs=1e-12)
    assert state[5] == pytest.approx(state[6], rel=1e-12)
    dx, dy = state[0] - 1.0, state[1] - 2.0
    assert math.atan2(dy, dx) == pytest.approx(0.3, abs=1e-9)
    assert plant.t == pytest.approx(40 * s.controller.mpc.dt)


def test_bad_seeds_and_argument_types_name_the_argument():
    plant = wmr_mpc.Plant(wmr_mpc.Scenario())
    with pytest.raises(ValueError, match=r"seed = -1: must be between 0 and 2\^64 - 1"):
        plant.reset(seed=-1)
    with pytest.raises(TypeError, match=r"seed = 1.5: must be an integer"):
        plant.reset(seed=1.5)
    # PyO3 names the argument of a wrong type in a note (PEP 678).
    with pytest.raises(TypeError) as e:
        wmr_mpc.Controller(wmr_mpc.Scenario(), output=3)
    assert "while processing 'output'" in getattr(e.value, "__notes__", [])


def test_sensor_noise_is_seeded():
    s = wmr_mpc.Scenario()
    s.update({"plant.noise.x": 0.1, "plant.noise.phi": 0.05})
    plant = wmr_mpc.Plant(s)

    def readings(seed):
        plant.reset(seed=seed)
        return np.array([plant.measure()[0] for _ in range(5)])

    assert np.array_equal(readings(1), readings(1))
    assert not np.array_equal(readings(1), readings(2))
    # The scenario's own seed is the default.
    s.plant.noise.seed = 2
    other = wmr_mpc.Plant(s)
    assert np.array_equal(np.array([other.measure()[0] for _ in range(5)]), readings(2))


def test_a_plant_state_that_blows_up_raises_and_is_kept():
    s = wmr_mpc.Scenario()
    s.update({"plant.torque_limit": math.inf, "plant.wheel_speed_limit": math.inf})
    plant = wmr_mpc.Plant(s)
    before = plant.state
    with pytest.raises(FloatingPointError, match="NaN or infinite"):
        plant.step([1e308, -1e308])
    assert np.array_equal(plant.state, before) and plant.t == 0.0


def test_pickled_plants_start_over():
    s = wmr_mpc.Scenario()
    plant = wmr_mpc.Plant(s)
    plant.step([1.0, 1.0])
    copy = pickle.loads(pickle.dumps(plant))
    assert copy.t == 0.0 and np.array_equal(copy.state, wmr_mpc.Plant(s).state)


def test_the_benchmark_helper_times_the_rust_loop():
    s = wmr_mpc.Scenario()
    odometry = np.array([[0.05 * k, 2.2, 0.0, 1.5, 0.0, 0.0] for k in range(20)])
    means = wmr_mpc._native._bench_compute(s, odometry, 3)
    assert len(means) == 3 and all(m > 0 and math.isfinite(m) for m in means)
    with pytest.raises(ValueError, match=r"odometry must be an array of shape \(n, 6\)"):
        wmr_mpc._native._bench_compute(s, odometry[:, :5], 1)
    with pytest.raises(ValueError, match="must not be empty"):
        wmr_mpc._native._bench_compute(s, odometry, 0)
