"""A Monte-Carlo sweep on Ray: the same rows as the local sweep and as
`wmr-mpc sweep SCENARIO --runs RUNS --seed SEED`.

    python ray_sweep.py                      # a local Ray on this machine
    python ray_sweep.py ray://head:10001     # an existing cluster (Ray Client)
    RAY_ADDRESS=auto python ray_sweep.py     # on a node of a cluster started with `ray start`
"""

import os
import sys
import time

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
import ray

import wmr_mpc

if len(sys.argv) > 1 or os.environ.get("RAY_ADDRESS"):
    ray.init(address=sys.argv[1] if len(sys.argv) > 1 else None)
else:
    ray.init(num_cpus=2, include_dashboard=False, object_store_memory=80 * 1024**2)
print("cluster CPUs:", ray.cluster_resources()["CPU"])

s = wmr_mpc.Scenario.preset("paper-circle-robust")
s.duration = 20.0
start = time.perf_counter()
on_ray = wmr_mpc.sweep(s, runs=40, seed=1, executor="ray")
print(f"ray: {len(on_ray)} runs in {time.perf_counter() - start:.1f} s, "
      f"success rate {on_ray.summary['success_rate']:.3f}, worst run {on_ray.summary['worst_run']}")
local = wmr_mpc.sweep(s, runs=40, seed=1)
print("same rows as the local sweep:", on_ray.rows == local.rows)
on_ray.to_csv("runs.csv")   # the file `wmr-mpc sweep` writes
ray.shutdown()
