"""Your own control loop: a Controller fed odometry (base_link pose and wheel
speeds) each period, here from the simulated Plant; on a robot, from its
odometry topic, and the command goes to the drive."""

import numpy as np

import wmr_mpc

s = wmr_mpc.Scenario.preset("paper-circle")
s.duration = 10.0
controller = wmr_mpc.Controller(s)   # output = s.controller.output ("torque")
plant = wmr_mpc.Plant(s)
statuses, states = set(), []
for k in range(round(s.duration / controller.dt)):
    states.append(plant.state)                    # (x_c, y_c, phi, theta_r, theta_l, omega_r, omega_l)
    pose, wheel_speeds = plant.measure()          # (x, y, yaw), (omega_r, omega_l)
    torques = controller.compute(plant.t, pose, wheel_speeds)
    statuses.add(controller.last_step()["qp"]["status"])
    plant.step(torques)
error = np.hypot(*(plant.output_point - controller.reference.sample(plant.t)[0]))
print(f"after {plant.t:.1f} s: error {error:.2e} m, QP statuses {sorted(statuses)}")

# This loop is the simulator's: the same states, bit for bit.
log = wmr_mpc.simulate(s).log
columns = ["x_c", "y_c", "phi", "theta_r", "theta_l", "omega_r", "omega_l"]
print("equal to simulate:", np.array_equal(np.array(states), np.column_stack([log[c] for c in columns])))

# A velocity-controlled robot: the twist (v, w) for cmd_vel.
twist = wmr_mpc.Controller(s, output="twist")
v, w = twist.compute(0.0, (2.2, 0.0, np.pi / 2), (0.0, 0.0))
print(f"twist at t = 0: v = {v:.3f} m/s, w = {w:.3f} rad/s")
