"""The cost of calling wmr-mpc from Python (issue 11's performance goals):

1. ``Controller.compute`` from Python against the Rust call
   (``Tracker::compute``) in a Rust loop, both over the same odometry
   sequence (the measured odometry of a 30 s paper-circle run, 600 calls),
   each pass from a reset controller, passes interleaved; per-call mean of
   each pass, the median and the fastest pass reported.
2. ``simulate`` of the paper circle (the whole call: scenario copy,
   controller and plant set-up, the closed loop, metrics) against the
   closed-loop time ``wall_time_s`` of ``wmr-mpc run``'s summary.json
   (the CLI's simulation time; writing files excluded), runs interleaved,
   the median and the fastest reported.

    python crates/wmr-mpc-py/bench/overhead.py [--passes 100] [--runs 30] [--cli target/release/wmr-mpc]

Not a test: the numbers depend on the machine and its load; compare the
two sides of each line, measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import wmr_mpc

REPO = Path(__file__).resolve().parents[3]


def odometry_sequence(s: wmr_mpc.Scenario) -> np.ndarray:
    """Rows [t, x, y, yaw, omega_r, omega_l] of a closed-loop run."""
    plant, controller = wmr_mpc.Plant(s), wmr_mpc.Controller(s)
    rows = []
    for _ in range(round(s.duration / s.controller.mpc.dt)):
        pose, wheels = plant.measure()
        rows.append([plant.t, *pose, *wheels])
        plant.step(controller.compute(plant.t, pose, wheels))
    return np.array(rows)


def python_pass(controller: wmr_mpc.Controller, ts, poses, wheels) -> float:
    """Mean ns per Controller.compute over the sequence."""
    controller.reset()
    compute = controller.compute
    start = time.perf_counter_ns()
    for t, pose, w in zip(ts, poses, wheels):
        compute(t, pose, w)
    return (time.perf_counter_ns() - start) / len(ts)


def report(lines, unit: str, scale: float, compare) -> None:
    """Prints the median and the fastest of each line's samples; lines after
    the first are compared with it by ``compare(median, fastest, first)``."""
    base = None
    for name, x in lines:
        m, f = statistics.median(x), min(x)
        extra = "" if base is None else compare(m, f, base)
        base = base or (m, f)
        print(f"  {name:40s} {m * scale:6.3f} {unit}, {f * scale:6.3f} {unit}{extra}")


def compute_overhead(passes: int) -> None:
    s = wmr_mpc.Scenario()
    odometry = odometry_sequence(s)
    ts = odometry[:, 0].tolist()
    arrays = (list(odometry[:, 1:4]), list(odometry[:, 4:6]))            # numpy arrays of shape (3,), (2,)
    tuples = ([tuple(p) for p in odometry[:, 1:4].tolist()], [tuple(w) for w in odometry[:, 4:6].tolist()])
    controller = wmr_mpc.Controller(s)
    rust, py_arrays, py_tuples = [], [], []
    for _ in range(passes):
        rust.extend(wmr_mpc._native._bench_compute(s, odometry, 1))
        py_arrays.append(python_pass(controller, ts, *arrays))
        py_tuples.append(python_pass(controller, ts, *tuples))
    print(f"Controller.compute, fl-mpc N = 20, paper circle, {len(ts)} calls per pass, "
          f"{passes} passes (mean per call; median and fastest pass):")
    report(
        [("Rust Tracker::compute:", rust),
         ("Python, pose/wheel speeds numpy arrays:", py_arrays),
         ("Python, pose/wheel speeds tuples:", py_tuples)],
        "us", 1e-3,
        lambda m, f, base: f"  (+{(m - base[0]) / 1e3:.3f} us, +{(f - base[1]) / 1e3:.3f} us)",
    )


def simulate_overhead(runs: int, cli: Path) -> None:
    s = wmr_mpc.Scenario.preset("paper-circle")
    python, inner, cli_times = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(runs):
            start = time.perf_counter()
            result = wmr_mpc.simulate(s)
            python.append(time.perf_counter() - start)
            inner.append(result.wall_time_s)
            out = Path(tmp) / f"run{i}"
            subprocess.run(
                [str(cli), "run", "paper-circle", "--out", str(out), "--no-png", "--no-mcap"],
                check=True, capture_output=True, cwd=tmp,
            )
            cli_times.append(json.loads((out / "summary.json").read_text())["wall_time_s"])
    print(f"simulate, paper circle 30 s (600 steps), {runs} runs (median and fastest):")
    report(
        [("wmr-mpc run, wall_time_s (closed loop):", cli_times),
         ("Python simulate(), the whole call:", python),
         ("Python simulate(), result.wall_time_s:", inner)],
        "ms", 1e3,
        lambda m, f, base: f"  ({m / base[0]:.3f}x, {f / base[1]:.3f}x the CLI)",
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--passes", type=int, default=100)
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--cli", type=Path, default=REPO / "target" / "release" / "wmr-mpc")
    args = ap.parse_args()
    compute_overhead(args.passes)
    simulate_overhead(args.runs, args.cli)


if __name__ == "__main__":
    main()
