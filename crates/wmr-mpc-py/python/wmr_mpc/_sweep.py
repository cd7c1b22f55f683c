"""``wmr_mpc.sweep``: the Monte-Carlo sweep of ``wmr-mpc sweep`` on a choice
of executors.

Run ``i`` of a sweep draws everything it varies from ``(seed, i)`` alone
(the Rust library's ``wmr_mpc::sweep``), so the rows are the same whichever
executor runs them and however many workers it has:

- ``"local"`` (default): Rust threads in this process, the interpreter
  released (``workers`` threads, default one per core);
- ``"ray"``: Ray tasks on the cluster that ``ray.init`` connected to (a
  local one if none): each task takes the scenario as TOML text and a batch
  of run indices and returns the rows as small dicts;
- any ``concurrent.futures.Executor`` (a ``ProcessPoolExecutor``, say):
  the same batches through ``executor.submit``.
"""

from __future__ import annotations

import math
import time
from typing import Any

from . import _native
from ._native import Scenario, SweepResult

__all__ = ["sweep"]


def _batches(runs: int, parts: int) -> list[list[int]]:
    """The run indices ``0 .. runs`` in ``parts`` contiguous batches."""
    parts = max(1, min(parts, runs))
    size = math.ceil(runs / parts)
    return [list(range(a, min(a + size, runs))) for a in range(0, runs, size)]


def _run_batch(toml: str, seed: int, indices: list[int], controller: str | None) -> list[dict]:
    """What a worker runs: the rows of the runs ``indices``."""
    return _native._sweep_runs(toml, seed, indices, controller)


def _ray_sweep(toml: str, runs: int, seed: int, controller: str | None, workers: int | None):
    try:
        import ray
    except ImportError as e:
        raise ImportError('executor="ray" needs ray: pip install "wmr-mpc[ray]"') from e
    if not ray.is_initialized():
        ray.init()
    cpus = int(ray.cluster_resources().get("CPU", 1))
    jobs = workers or cpus
    task = ray.remote(num_cpus=1)(_run_batch)
    # Several batches per worker so that the load evens out.
    refs = [task.remote(toml, seed, b, controller) for b in _batches(runs, 4 * jobs)]
    rows = [row for batch in ray.get(refs) for row in batch]
    return rows, min(jobs, runs)


def _executor_sweep(executor: Any, toml: str, runs: int, seed: int, controller: str | None, workers: int | None):
    jobs = workers or getattr(executor, "_max_workers", None) or 1
    futures = [
        executor.submit(_run_batch, toml, seed, b, controller) for b in _batches(runs, 4 * jobs)
    ]
    rows = [row for f in futures for row in f.result()]
    return rows, min(jobs, runs)


def sweep(
    scenario: Scenario,
    runs: int,
    seed: int = 0,
    *,
    executor: Any = "local",
    workers: int | None = None,
    controller: str | None = None,
) -> SweepResult:
    """Runs ``runs`` runs of the Monte-Carlo sweep over ``scenario``'s
    ``[uncertainty]`` with ``seed``, as ``wmr-mpc sweep SCENARIO --runs RUNS
    --seed SEED`` does: ``result.rows`` are the rows of its ``runs.csv``,
    ``result.summary`` its ``summary.json`` (module docs for ``executor``).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a wmr_mpc.Scenario, not {type(scenario).__name__}")
    for name, value in (("runs", runs), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"{name} = {value!r}: must be an integer")
    # The bounds are checked here, not only by the native functions: an int
    # beyond 64 bits would reach them as an OverflowError.
    if seed < 0:
        raise ValueError(f"seed = {seed}: must be at least 0")
    if seed > 2**63 - 1:
        raise ValueError(f"seed = {seed}: must be at most 2^63 - 1")
    if not 1 <= runs <= _native.MAX_RUNS:
        raise ValueError(f"runs = {runs}: must be between 1 and {_native.MAX_RUNS}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers = {workers!r}: must be an integer >= 1")
    if workers is not None:
        # No more workers than runs are used (as for the CLI's --jobs).
        workers = min(workers, runs)
    if executor == "local":
        return _native._sweep_local(scenario, runs, seed, controller, workers)
    _native._sweep_check(scenario, runs, seed, controller)
    toml = scenario.to_toml()
    start = time.perf_counter()
    if executor == "ray":
        rows, jobs = _ray_sweep(toml, runs, seed, controller, workers)
    elif hasattr(executor, "submit"):
        rows, jobs = _executor_sweep(executor, toml, runs, seed, controller, workers)
    else:
        raise ValueError(
            f'executor = {executor!r}: must be "local", "ray" or a concurrent.futures.Executor'
        )
    wall = time.perf_counter() - start
    return SweepResult.from_rows(scenario, controller, seed, jobs, rows, wall)
