"""A reference from numpy: waypoints with a time law, and a timed trajectory."""

import numpy as np

import wmr_mpc

# Untimed waypoints (n, 2): the time law under the limits of [reference.limits].
waypoints = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.5], [5.5, 2.0], [6.0, 4.0]])
path = wmr_mpc.Path(waypoints, speed=0.8, acceleration=0.5, lateral_acceleration=0.5)
print(f"untimed: length {path.length:.3f} m, ends at t = {path.end_time:.2f} s, "
      f"top speed {path.profile(0.01)['speed'].max():.3f} m/s")

# A scenario following it (the robot's output point on the first waypoint).
s = wmr_mpc.Scenario()
s.update({"duration": 14.0, "initial.x_c": -0.2, "initial.y_c": 0.0, "initial.phi": 0.0})
s.reference = path
r = wmr_mpc.simulate(s)
print(f"simulate: rmse {r.metrics['rmse']:.4f} m, max error {r.metrics['max_error']:.4f} m")

# Timed (n, 3) rows [t, x, y]: followed at its times.
t = np.linspace(0.0, 10.0, 21)
timed = wmr_mpc.Path(np.column_stack([t, 0.5 * t, np.sin(0.5 * t)]))
position, velocity, _ = timed.sample(4.0)
print(f"timed: at t = 4 s position {np.round(position, 4)}, velocity {np.round(velocity, 4)}")

# A new plan for a running controller, from where it is.
controller = wmr_mpc.Controller(s)
controller.compute(0.0, (-0.2, 0.0, 0.0), (0.0, 0.0))
replan = wmr_mpc.Path([[0.0, 0.0], [1.0, 1.0], [1.0, 3.0]], start_time=0.05)
controller.set_reference(replan)
print("replanned command:", np.round(controller.compute(0.05, (-0.2, 0.0, 0.0), (0.0, 0.0)), 4))
