"""``sweep(executor="ray")`` on a Ray cluster started here, on 127.0.0.1
with two CPUs, and stopped at the end: the rows of the local sweep and of
the CLI's ``runs.csv``."""

from __future__ import annotations

import os

import pytest

import wmr_mpc
from conftest import require
from test_sweep import RUNS, SEED, check_equal, cli_sweep, scenario  # noqa: F401


@pytest.fixture(scope="module")
def ray_cluster():
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    ray = require("ray")
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        object_store_memory=80 * 1024**2,
        _node_ip_address="127.0.0.1",
        log_to_driver=False,
        configure_logging=False,
    )
    try:
        yield ray
    finally:
        ray.shutdown()


def test_ray_gives_the_local_and_cli_rows(ray_cluster, cli_sweep):  # noqa: F811
    assert ray_cluster.cluster_resources()["CPU"] == 2
    result = wmr_mpc.sweep(scenario(), RUNS, SEED, executor="ray")
    check_equal(result, cli_sweep, 2)
    local = wmr_mpc.sweep(scenario(), RUNS, SEED, workers=1)
    assert result.rows == local.rows
    # One worker: one batch at a time, the same rows.
    assert wmr_mpc.sweep(scenario(), RUNS, SEED, executor="ray", workers=1).rows == local.rows


def test_ray_tasks_take_toml_and_return_small_dicts(ray_cluster):
    from wmr_mpc._sweep import _run_batch

    task = ray_cluster.remote(_run_batch)
    rows = ray_cluster.get(task.remote(scenario().to_toml(), SEED, [3, 4], None))
    assert [r["run"] for r in rows] == [3, 4]
    assert all(isinstance(r, dict) and len(r) == len(rows[0]) for r in rows)
    # A scenario pickled into a task comes back equal.
    echo = ray_cluster.remote(lambda s: s)
    assert ray_cluster.get(echo.remote(scenario())) == scenario()
