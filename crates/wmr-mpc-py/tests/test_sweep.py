"""``sweep``: the rows and summary of ``wmr-mpc sweep`` for every executor
and worker count, and the interpreter released while it runs."""

from __future__ import annotations

import math
import tomllib
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import pytest

import wmr_mpc
from conftest import read_csv, read_json
from test_simulate import overlaps

# Short runs, every kind of draw, noise and delay (the CLI's sweep test).
SCENARIO = """
name = "tiny"
duration = 1.5
[plant]
delay = 1
[plant.noise]
x = 0.01
phi = 0.01
omega = 0.05
[uncertainty]
m_c = { uniform = [0.7, 1.3] }
i_c = { normal = [1.0, 0.1] }
[uncertainty.initial]
phi = { uniform = [-0.05, 0.05] }
[uncertainty.success]
tube = 0.3
after = 1.0
"""
RUNS, SEED = 12, 5


def parse(cell: str):
    """A runs.csv cell as the dicts hold it."""
    if cell == "":
        return None
    if cell in ("true", "false"):
        return cell == "true"
    try:
        return int(cell)
    except ValueError:
        pass
    try:
        return float(cell)
    except ValueError:
        return cell


@pytest.fixture(scope="module")
def cli_sweep(cli, tmp_path_factory):
    """runs.csv, summary.json and worst.toml of ``wmr-mpc sweep``."""
    import subprocess

    tmp = tmp_path_factory.mktemp("cli-sweep")
    (tmp / "tiny.toml").write_text(SCENARIO)
    subprocess.run(
        [str(cli), "sweep", "tiny.toml", "--runs", str(RUNS), "--seed", str(SEED), "--jobs", "2", "--no-png", "--out", "sweep"],
        cwd=tmp,
        check=True,
        capture_output=True,
    )
    header, rows = read_csv(tmp / "sweep" / "runs.csv")
    return {
        "dir": tmp / "sweep",
        "header": header,
        "rows": [dict(zip(header, map(parse, r))) for r in rows],
        "summary": read_json(tmp / "sweep" / "summary.json"),
    }


def check_equal(result: wmr_mpc.SweepResult, cli_sweep, jobs: int):
    assert result.columns == cli_sweep["header"]
    assert len(result) == RUNS
    ours = result.rows
    assert [list(r) for r in ours] == [cli_sweep["header"]] * RUNS
    for a, b in zip(ours, cli_sweep["rows"]):
        for k in a:
            if isinstance(b[k], float) and isinstance(a[k], float):
                # Shortest round-trip text: the same number exactly.
                assert a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])), k
            else:
                assert a[k] == b[k] or float(a[k]) == float(b[k]), k
    summary, theirs = result.summary, cli_sweep["summary"]
    assert set(summary) == set(theirs)
    for k in summary:
        if k == "wall_time_s":
            assert summary[k] >= 0
        elif k == "jobs":
            assert summary[k] == jobs
        else:
            assert summary[k] == theirs[k], k


def scenario():
    return wmr_mpc.Scenario.from_toml(SCENARIO)


@pytest.mark.parametrize("workers", [1, 2])
def test_local_threads_give_the_cli_rows(workers, cli_sweep):
    check_equal(wmr_mpc.sweep(scenario(), RUNS, SEED, workers=workers), cli_sweep, workers)


def test_a_process_pool_gives_the_cli_rows(cli_sweep):
    with ProcessPoolExecutor(2) as pool:
        check_equal(wmr_mpc.sweep(scenario(), RUNS, SEED, executor=pool), cli_sweep, 2)
    with ThreadPoolExecutor(3) as pool:
        check_equal(wmr_mpc.sweep(scenario(), RUNS, SEED, executor=pool), cli_sweep, 3)


def test_files_are_the_clis(cli_sweep, tmp_path):
    result = wmr_mpc.sweep(scenario(), RUNS, SEED)
    result.to_csv(tmp_path / "runs.csv")
    assert (tmp_path / "runs.csv").read_text() == (cli_sweep["dir"] / "runs.csv").read_text()
    # worst.toml holds the worst run's scenario; run_scenario() is it.
    worst = tomllib.loads((cli_sweep["dir"] / "worst.toml").read_text())
    assert result.run_scenario().to_dict() == worst
    index = result.summary["worst_run"]
    again = wmr_mpc.simulate(result.run_scenario(index))
    assert again.metrics["rmse"] == result.rows[index]["rmse"]


def test_bad_arguments():
    s = scenario()
    with pytest.raises(ValueError, match="runs = 0: must be between 1 and 1000000"):
        wmr_mpc.sweep(s, 0)
    with pytest.raises(ValueError, match="runs = 1000001: must be between 1 and 1000000"):
        wmr_mpc.sweep(s, wmr_mpc.MAX_RUNS + 1, executor="ray")
    with pytest.raises(ValueError, match=r"seed = 9223372036854775808: must be at most 2\^63 - 1"):
        wmr_mpc.sweep(s, 1, 2**63)
    with pytest.raises(TypeError, match="runs = 2.5: must be an integer"):
        wmr_mpc.sweep(s, 2.5)
    # Ints beyond 64 bits: a ValueError naming the value, not an OverflowError.
    with pytest.raises(ValueError, match="runs = 18446744073709551616: must be between 1 and 1000000"):
        wmr_mpc.sweep(s, 2**64)
    with pytest.raises(ValueError, match=r"seed = 18446744073709551616: must be at most 2\^63 - 1"):
        wmr_mpc.sweep(s, 1, 2**64)
    assert len(wmr_mpc.sweep(s, 2, workers=2**64)) == 2
    result = wmr_mpc.sweep(s, 2)
    for index in (-1, 2, 2**70):
        with pytest.raises(ValueError, match=rf"index = {index}: the sweep has runs 0 to 1$"):
            result.run_scenario(index)
    with pytest.raises(TypeError):
        result.run_scenario("0")
    with pytest.raises(ValueError, match="workers = 0"):
        wmr_mpc.sweep(s, 2, workers=0)
    with pytest.raises(ValueError, match='executor = .dask.: must be "local", "ray"'):
        wmr_mpc.sweep(s, 2, executor="dask")
    with pytest.raises(ValueError, match="controller = pid: is not a controller"):
        wmr_mpc.sweep(s, 2, controller="pid")
    short = scenario()
    short.duration = 0.5
    with pytest.raises(ValueError, match=r"uncertainty.success.after = 1: must be shorter than the duration 0.5 s"):
        wmr_mpc.sweep(short, 2)


def test_a_path_no_spline_fits_is_refused():
    # Points that pass validation but no spline fits: a ValueError, not a
    # sweep of failed runs; the scenario refuses them, so that no sweep (on
    # any executor) or run starts with them.
    with pytest.raises(ValueError, match="a cusp"):
        wmr_mpc.Scenario.from_toml(
            SCENARIO + '[reference]\nkind = "path"\npoints = [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]\n'
        )


def test_a_failed_run_is_a_row_with_its_reason(run_cli, tmp_path):
    # Every run on the fallback input (the CLI's test): failed rows.
    text = (
        'name = "fallback"\nduration = 3.0\n[controller.mpc]\nsolver = "clarabel"\nq_pos = 1e300\n'
        "[uncertainty.success]\nafter = 1.0\ntube = 10.0\n"
    )
    (tmp_path / "f.toml").write_text(text)
    # Every run failed: the CLI writes its folder and exits with code 1.
    assert run_cli("sweep", "f.toml", "--runs", "2", "--no-png", "--out", "sw", check=False).returncode == 1
    result = wmr_mpc.sweep(wmr_mpc.Scenario.from_toml(text), 2)
    header, rows = read_csv(tmp_path / "sw" / "runs.csv")
    for ours, theirs in zip(result.rows, rows):
        assert ours["completed"] is False and ours["success"] is False
        assert ours["failure"] == theirs[header.index("failure")]
        assert "fallback input was applied" in ours["failure"]
    assert result.summary["failures"] == read_json(tmp_path / "sw" / "summary.json")["failures"]


def test_sweep_releases_the_interpreter():
    s = wmr_mpc.Scenario.preset("paper-circle-robust")
    s.duration = 20.0
    turns = overlaps(lambda: wmr_mpc.sweep(s, 64, workers=1), 0.03)
    assert turns > 100, turns
