"""Fixtures of the Python test suite: the CLI binary to compare against,
and a switch that turns missing optional dependencies into failures (CI
sets ``WMR_MPC_TEST_ALL=1`` so that no test is skipped unseen)."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


def require(module: str):
    """Imports an optional dependency; skips the test without it, unless
    ``WMR_MPC_TEST_ALL`` is set."""
    if os.environ.get("WMR_MPC_TEST_ALL"):
        return __import__(module)
    return pytest.importorskip(module)


@pytest.fixture(scope="session")
def cli() -> Path:
    """The ``wmr-mpc`` binary: ``$WMR_MPC_CLI``, else the release build of
    this repository, brought up to date with cargo."""
    given = os.environ.get("WMR_MPC_CLI")
    if given:
        return Path(given)
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail("set WMR_MPC_CLI to the wmr-mpc binary (cargo is not on PATH to build it)")
    subprocess.run(
        [cargo, "build", "--release", "--quiet", "-p", "wmr-mpc-cli"],
        cwd=REPO,
        check=True,
    )
    return REPO / "target" / "release" / "wmr-mpc"


class Cli:
    """Runs the CLI in a temporary folder."""

    def __init__(self, binary: Path, tmp: Path):
        self.binary = binary
        self.tmp = tmp

    def __call__(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        p = subprocess.run(
            [str(self.binary), *args], cwd=self.tmp, capture_output=True, text=True
        )
        if check and p.returncode != 0:
            raise AssertionError(f"wmr-mpc {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
        return p

    def run(self, scenario_path: Path, out: str = "run") -> Path:
        self("run", str(scenario_path), "--out", out, "--no-png")
        return self.tmp / out


@pytest.fixture
def run_cli(cli: Path, tmp_path: Path) -> Cli:
    return Cli(cli, tmp_path)


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def read_json(path: Path):
    return json.loads(Path(path).read_text())
