"""``simulate``: the log and metrics against the CLI's ``log.csv`` and
``summary.json`` of the same scenario, and the interpreter released while
it runs."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

import wmr_mpc
from conftest import read_csv, read_json

# Wall-clock times: they differ from run to run.
TIMING_COLUMNS = {"solve_us"}
TIMING_METRICS = {"solve_us_p50", "solve_us_p99", "solve_us_max", "compute_us_p50", "compute_us_p99"}

SCENARIOS = [
    # The paper's circle, shortened: fl-mpc, QP statistics in the log.
    ("paper-circle", {"duration": 6.0}),
    # A controller without QPs (qp_status "none"), the twist output on a
    # velocity drive, sensor noise and delay.
    (
        "figure-eight",
        {
            "duration": 4.0,
            "controller.kind": "kanayama",
            "controller.output": "twist",
            "plant.noise.x": 0.01,
            "plant.noise.omega": 0.05,
            "plant.noise.seed": 7,
            "plant.delay": 2,
        },
    ),
    # Motor lag and a force pulse: the plant's effects.
    (
        "line-offset",
        {
            "duration": 3.0,
            "plant.motor_lag": 0.02,
            "plant.pulses": [{"start": 1.0, "duration": 0.2, "force": [5.0, 0.0], "torque": 1.0}],
        },
    ),
]


def scenario_of(name: str, changes: dict) -> wmr_mpc.Scenario:
    s = wmr_mpc.Scenario.preset(name)
    s.update(changes)
    return s


@pytest.mark.parametrize("name,changes", SCENARIOS, ids=[s[0] for s in SCENARIOS])
def test_log_and_metrics_equal_the_cli(name, changes, run_cli, tmp_path):
    s = scenario_of(name, changes)
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    folder = run_cli.run(path)
    header, rows = read_csv(folder / "log.csv")

    r = wmr_mpc.simulate(s)
    assert r.completed and r.failure is None and r.outcome == "completed"
    assert list(r.log) == header == list(wmr_mpc.LOG_COLUMNS)
    assert len(r) == len(rows) == round(s.duration / s.controller.mpc.dt)
    for i, column in enumerate(header):
        values = r.log[column]
        assert values.shape == (len(rows),)
        if column == "qp_status":
            assert values.dtype.kind == "U"
            assert list(values) == [row[i] for row in rows]
            continue
        assert values.dtype == np.float64
        cli = np.array([float(row[i]) for row in rows])
        if column in TIMING_COLUMNS:
            assert np.all(np.isfinite(values)) and np.all(values >= 0)
            continue
        # NaN where the CLI wrote NaN (v of controllers without one).
        nan = np.isnan(cli)
        assert np.array_equal(np.isnan(values), nan), column
        assert np.max(np.abs(values[~nan] - cli[~nan]), initial=0.0) < 1e-12, column

    summary = read_json(folder / "summary.json")
    metrics = r.metrics
    assert set(metrics) == set(summary["metrics"])
    for key, value in summary["metrics"].items():
        if key in TIMING_METRICS:
            assert (value is None) == (metrics[key] is None), key
        else:
            assert metrics[key] == value, key
    if name == "figure-eight":
        assert set(r.log["qp_status"]) == {"none"}
        # The velocity drive: the twist set-points are in the log.
        assert np.any(r.log["v_cmd"] != 0)


def test_to_csv_writes_the_cli_log(run_cli, tmp_path):
    s = scenario_of(*SCENARIOS[0])
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    folder = run_cli.run(path)
    r = wmr_mpc.simulate(s)
    r.to_csv(tmp_path / "py.csv")
    ours = (tmp_path / "py.csv").read_text().splitlines()
    theirs = (folder / "log.csv").read_text().splitlines()
    assert ours[0] == theirs[0]
    assert len(ours) == len(theirs)
    solve = theirs[0].split(",").index("solve_us")
    for a, b in zip(ours[1:], theirs[1:]):
        a, b = a.split(","), b.split(",")
        del a[solve], b[solve]
        assert a == b


def test_another_controller_by_name():
    s = wmr_mpc.Scenario()
    s.duration = 2.0
    r = wmr_mpc.simulate(s, controller="fl-pd")
    assert r.controller == "fl-pd" and r.completed
    assert set(r.log["qp_status"]) == {"none"}
    with pytest.raises(ValueError, match="controller = nope: is not a controller"):
        wmr_mpc.simulate(s, controller="nope")


BOOM = """name = "boom"
duration = 2.0
[plant]
torque_limit = inf
wheel_speed_limit = inf
[[plant.pulses]]
start = 1.0
duration = 1e3
force = [1e6, 1e6]
"""


def test_a_run_that_blows_up_fails_as_in_the_cli(run_cli, tmp_path):
    path = tmp_path / "boom.toml"
    path.write_text(BOOM)
    p = run_cli("run", str(path), "--out", "run", "--no-png", check=False)
    assert p.returncode == 1, p.stderr
    summary = read_json(tmp_path / "run" / "summary.json")
    _, rows = read_csv(tmp_path / "run" / "log.csv")

    r = wmr_mpc.simulate(wmr_mpc.Scenario.from_toml(BOOM))
    assert not r.completed and r.outcome == "non-finite"
    assert r.failure == summary["failure"] == r.metrics["failure"]
    assert "state became NaN or infinite at step 22" in r.failure
    assert len(r) == len(rows) == 22
    assert np.array_equal(r.log["x_c"], [float(row[1]) for row in rows])


def overlaps(work, seconds: float) -> int:
    """Runs ``work`` in a thread and counts the main thread's loop turns
    that fall inside the middle 80 % of its run."""
    window = {}

    def worker():
        window["start"] = time.perf_counter()
        work()
        window["end"] = time.perf_counter()

    ticks = []
    t = threading.Thread(target=worker)
    t.start()
    while t.is_alive():
        ticks.append(time.perf_counter())
    t.join()
    a, b = window["start"], window["end"]
    assert b - a > seconds, f"the work took {b - a:.3f} s: too short to tell"
    margin = 0.1 * (b - a)
    return sum(1 for x in ticks if a + margin < x < b - margin)


def test_simulate_releases_the_interpreter():
    s = wmr_mpc.Scenario()
    s.duration = 3000.0  # 60,000 steps: about 0.2 s or more
    turns = overlaps(lambda: wmr_mpc.simulate(s), 0.03)
    # Holding the interpreter, the main thread could not turn at all.
    assert turns > 100, turns


def test_qp_statuses_are_the_libraries():
    # The statuses of wmr_qp::QpStatus (crates/wmr-qp/src/problem.rs), from
    # the most to the least trustworthy.
    assert wmr_mpc.QP_STATUSES == [
        "solved", "almost_solved", "inaccurate", "max_iterations",
        "infeasible", "numerical_error", "invalid_data",
    ]
    r = wmr_mpc.simulate(wmr_mpc.Scenario.from_toml("duration = 2.0"))
    assert set(r.metrics["qp_status"]) <= set(wmr_mpc.QP_STATUSES)
    assert set(r.log["qp_status"]) <= set(wmr_mpc.QP_STATUSES) | {"none"}


def test_to_csv_into_a_missing_folder_raises_its_os_error(tmp_path):
    r = wmr_mpc.simulate(scenario_of(*SCENARIOS[0]))
    with pytest.raises(FileNotFoundError, match="writing .*no/such.csv"):
        r.to_csv(tmp_path / "no" / "such.csv")
    with pytest.raises(IsADirectoryError, match="writing"):
        r.to_csv(tmp_path)


def test_a_replan_path_no_spline_fits_is_a_value_error():
    # It used to fail the run when the plan took over (a failed Result);
    # the CLI refuses it as bad input, and so does the scenario, before any
    # simulate or sweep (test_scenario.py checks every way to build one).
    with pytest.raises(ValueError, match=r"reference.replan\[0\]: path points: .*a cusp"):
        wmr_mpc.Scenario.from_toml(
            'duration = 2.0\n[reference]\nkind = "circle"\n[[reference.replan]]\n'
            'at = 1.0\nkind = "path"\npoints = [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]\n'
            "[uncertainty.success]\nafter = 0.5\n"
        )
