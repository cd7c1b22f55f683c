"""A gymnasium environment on the simulated robot: learn or test a tracking
controller that sends wheel torques.

``TrackingEnv(scenario)`` runs the scenario's plant (its dynamics, torque
saturation, disturbances and sensor) on the scenario's reference; the agent
replaces the scenario's controller. Needs ``gymnasium`` (``pip install
"wmr-mpc[gym]"``). The environment is registered as ``wmr_mpc/Tracking-v0``.

**Action**: two numbers in ``[-1, 1]``, the wheel torques as fractions of
the plant's torque limit: ``tau = action * plant.torque_limit`` (N m),
``(right, left)``, held over one control period (``controller.mpc.dt``).

**Observation** (float32), from the sensor's odometry (noise and delay as
the scenario says), with ``p`` the output point, ``p*`` the reference and
``R`` the rotation of the robot's heading:

- ``[0:2]`` the tracking error ``R^T (p - p*(t))`` in the body frame (m),
  clipped to ``+-max_error``;
- ``[2]`` the heading error, the robot's yaw minus the direction of the
  reference's velocity, in ``[-pi, pi)`` (rad);
- ``[3:5]`` the wheel speeds ``(omega_r, omega_l)`` (rad/s), clipped to the
  plant's wheel-speed limit;
- ``[5:5 + 2 K]`` the preview: ``R^T (p*(t + k h_p) - p)`` for
  ``k = 1 .. K`` (``K = preview``, ``h_p = preview_dt``, default the control
  period), body frame (m), clipped to the reachable range.

**Reward** per step: ``-(|e|^2 + effort_weight |action|^2)`` with ``e`` the
true tracking error (m) and the action as given (so a perfect tracker with
no effort scores 0). **Termination**: the true error exceeds ``max_error``
or the plant's state stops being finite; the last reward then also holds
``-max_error^2 (1 + effort_weight)`` for every step left, so that ending an
episode early never pays. **Truncation**: at the scenario's ``duration``.

``reset(seed=...)`` seeds everything random: the sensor noise and the
offsets of the initial pose (``initial_offset_std``, default none).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - depends on the installation
    raise ImportError(
        'wmr_mpc.gym needs gymnasium: pip install "wmr-mpc[gym]"'
    ) from e

from . import Plant, Reference, Scenario

__all__ = ["TrackingEnv"]

_SEED_BOUND = 2**63 - 1


class TrackingEnv(gymnasium.Env):
    """Track the scenario's reference with wheel torques (module docs)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Scenario | str | None = None,
        *,
        preview: int = 5,
        preview_dt: float | None = None,
        max_error: float = 2.0,
        effort_weight: float = 0.01,
        initial_offset_std: tuple[float, float, float] = (0.0, 0.0, 0.0),
        render_mode: str | None = None,
    ) -> None:
        if scenario is None:
            scenario = Scenario()
        elif isinstance(scenario, str):
            scenario = Scenario.preset(scenario)
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a Scenario or a preset name, not {type(scenario).__name__}")
        if scenario.controller.output != "torque":
            raise ValueError(
                f'controller.output = "{scenario.controller.output}": TrackingEnv drives the '
                'wheels with torques (output = "torque")'
            )
        limit = scenario.plant.torque_limit
        if limit is None or not math.isfinite(limit):
            raise ValueError(
                f"plant.torque_limit = {limit}: TrackingEnv scales its actions by the torque "
                "limit, which must be finite"
            )
        if not (isinstance(preview, int) and preview >= 0):
            raise ValueError(f"preview = {preview!r}: must be an integer >= 0")
        if not (math.isfinite(max_error) and max_error > 0):
            raise ValueError(f"max_error = {max_error}: must be positive and finite")
        if not (math.isfinite(effort_weight) and effort_weight >= 0):
            raise ValueError(f"effort_weight = {effort_weight}: must be non-negative and finite")
        offsets = np.asarray(initial_offset_std, dtype=float)
        if offsets.shape != (3,) or not np.all(np.isfinite(offsets)) or np.any(offsets < 0):
            raise ValueError(
                f"initial_offset_std = {initial_offset_std!r}: must be 3 standard deviations "
                "(x, y, yaw) >= 0"
            )
        if render_mode is not None:
            raise ValueError(f"render_mode = {render_mode!r}: TrackingEnv does not render")
        self.render_mode = render_mode
        self.scenario = scenario.copy()
        self.dt = float(scenario.controller.mpc.dt)
        self.preview = preview
        self.preview_dt = self.dt if preview_dt is None else float(preview_dt)
        if not (math.isfinite(self.preview_dt) and self.preview_dt > 0):
            raise ValueError(f"preview_dt = {preview_dt}: must be positive and finite")
        self.max_error = float(max_error)
        self.effort_weight = float(effort_weight)
        self.initial_offset_std = offsets
        self.torque_limit = float(limit)
        self.steps = int(round(scenario.duration / self.dt))
        self._plant = Plant(self.scenario)
        self._reference = Reference(self.scenario)
        # The output point in base_link: (d + x_r, y_r) on the controller's model.
        self._point = np.array(
            [
                scenario.robot.d + scenario.controller.output_point.x_r,
                scenario.controller.output_point.y_r,
            ]
        )
        wheel_limit = scenario.plant.wheel_speed_limit
        self._wheel_bound = float(wheel_limit) if wheel_limit and math.isfinite(wheel_limit) else 1e3
        reach = self.max_error + self._max_reference_speed() * preview * self.preview_dt
        low = np.concatenate(
            [
                [-self.max_error, -self.max_error, -math.pi],
                [-self._wheel_bound] * 2,
                [-reach] * (2 * preview),
            ]
        ).astype(np.float32)
        self._low = low
        self.observation_space = spaces.Box(low=low, high=-low, dtype=np.float32)
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(2,), dtype=np.float32)
        self._k = 0

    def _max_reference_speed(self) -> float:
        t = np.arange(0.0, self.scenario.duration + self.preview * self.preview_dt + self.dt, self.dt)
        p = self._reference.positions(t)
        return float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) / self.dt) if len(t) > 1 else 0.0

    def _observe(self) -> np.ndarray:
        pose, wheel_speeds = self._plant.measure()
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        rot_t = np.array([[c, s], [-s, c]])  # world -> body
        p = np.array([x, y]) + np.array([c * self._point[0] - s * self._point[1], s * self._point[0] + c * self._point[1]])
        t = self._k * self.dt
        ref, vel, _ = self._reference.sample(t)
        error = np.clip(rot_t @ (p - ref), -self.max_error, self.max_error)
        heading = math.atan2(vel[1], vel[0]) if np.hypot(*vel) > 1e-9 else yaw
        heading_error = (yaw - heading + math.pi) % (2 * math.pi) - math.pi
        wheels = np.clip(wheel_speeds, -self._wheel_bound, self._wheel_bound)
        parts = [error, [heading_error], wheels]
        if self.preview:
            times = t + self.preview_dt * np.arange(1, self.preview + 1)
            ahead = (self._reference.positions(times) - p) @ rot_t.T
            parts.append(np.clip(ahead.ravel(), self._low[5:], -self._low[5:]))
        return np.concatenate(parts).astype(np.float32)

    def _true_error(self) -> float:
        ref, _, _ = self._reference.sample(self._k * self.dt)
        return float(np.hypot(*(self._plant.output_point - ref)))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Starts an episode at the scenario's initial state (plus the drawn
        offsets); ``seed`` seeds the offsets and the sensor noise."""
        super().reset(seed=seed)
        initial = Plant(self.scenario).state
        offset = self.np_random.normal(0.0, 1.0, size=3) * self.initial_offset_std
        initial[:3] += offset
        noise_seed = int(self.np_random.integers(0, _SEED_BOUND))
        self._plant.reset(initial, seed=noise_seed)
        self._k = 0
        return self._observe(), {"t": 0.0, "error": self._true_error()}

    def step(self, action):
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action = {action!r}: must be two finite numbers in [-1, 1]")
        a = np.clip(a, -1.0, 1.0)
        effort = self.effort_weight * float(a @ a)
        try:
            self._plant.step(a * self.torque_limit)
            finite = True
        except FloatingPointError:
            finite = False
        self._k += 1
        error = self._true_error() if finite else math.inf
        terminated = not (error <= self.max_error)
        truncated = self._k >= self.steps and not terminated
        reward = -(min(error, self.max_error) ** 2 + effort)
        if terminated:
            reward -= self.max_error**2 * (1.0 + self.effort_weight) * (self.steps - self._k)
        obs = self._observe() if finite else np.zeros(self.observation_space.shape, np.float32)
        info = {"t": self._k * self.dt, "error": error, "torque": self._plant.applied_torque}
        return obs, float(reward), terminated, truncated, info


gymnasium.register(id="wmr_mpc/Tracking-v0", entry_point="wmr_mpc.gym:TrackingEnv")
