"""The paper's circle: simulate, print the metrics, plot the path and the error."""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import wmr_mpc

result = wmr_mpc.simulate(wmr_mpc.Scenario.preset("paper-circle"))
m = result.metrics
print(f"steps {len(result)}, rmse {m['rmse']:.4f} m, settling {m['settling_time']:.2f} s, "
      f"peak torque {m['peak_torque']:.2f} N m, qp {m['qp_status']}")

log = result.log
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
ax1.plot(log["x_ref"], log["y_ref"], "k--", label="reference")
ax1.plot(log["x_p"], log["y_p"], label="output point")
ax1.set_aspect("equal")
ax1.set_xlabel("x (m)")
ax1.set_ylabel("y (m)")
ax1.legend()
ax2.semilogy(log["t"], log["error"])
ax2.set_xlabel("t (s)")
ax2.set_ylabel("tracking error (m)")
out = sys.argv[1] if len(sys.argv) > 1 else "paper-circle.png"
fig.savefig(out, dpi=100)
print(f"wrote {out}")
