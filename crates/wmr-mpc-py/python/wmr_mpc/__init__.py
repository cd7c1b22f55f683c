"""Model predictive tracking control of differential-drive wheeled mobile robots.

The Python face of the Rust library ``wmr-mpc`` (docs/python.md):

- :class:`Scenario`: a scenario file (``preset``, ``from_toml``, ``load``,
  ``to_toml``), every setting by attribute or dotted key.
- :func:`simulate`: one closed-loop run; its :class:`Result` holds the log
  (the columns of the CLI's ``log.csv``) and the metrics (``summary.json``).
- :class:`Controller`: the robot's control loop, odometry in, command out.
- :class:`Plant`: the simulated robot, stepped from Python.
- :class:`Reference`: a reference trajectory; :class:`Path` one through
  sampled points (a numpy array), timed or with a time law.
- :func:`sweep`: the Monte-Carlo sweep of ``wmr-mpc sweep``, locally or on Ray.
- ``wmr_mpc.gym.TrackingEnv``: a gymnasium environment on the plant.

Units are SI, angles radians, frames as ROS REP 103 (``base_link`` at the
axle midpoint, x forward, y left).
"""

from ._native import (
    CONTROLLERS,
    LOG_COLUMNS,
    MAX_RUNS,
    PRESETS,
    QP_STATUSES,
    SWEEP_METRICS,
    Controller,
    InternalError,
    Path,
    Plant,
    Reference,
    Result,
    Scenario,
    Section,
    SettingError,
    SweepResult,
    __version__,
    simulate,
)
from ._sweep import sweep

__all__ = [
    "CONTROLLERS",
    "LOG_COLUMNS",
    "MAX_RUNS",
    "PRESETS",
    "QP_STATUSES",
    "SWEEP_METRICS",
    "Controller",
    "InternalError",
    "Path",
    "Plant",
    "Reference",
    "Result",
    "Scenario",
    "Section",
    "SettingError",
    "SweepResult",
    "__version__",
    "simulate",
    "sweep",
]
