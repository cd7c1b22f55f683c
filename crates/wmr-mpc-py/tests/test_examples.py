"""The example scripts of docs/python.md run, and print what the page
quotes (the simulations are deterministic: the same numbers on every run).
The Ray example and the matplotlib one are left to the page's commands
(they need a cluster or matplotlib)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import REPO, require

EXAMPLES = REPO / "crates" / "wmr-mpc-py" / "examples"
PAGE = (REPO / "docs" / "python.md").read_text()


@pytest.mark.parametrize("script", ["own_loop.py", "path_numpy.py", "gym_env.py"])
def test_an_example_prints_what_the_page_quotes(script, tmp_path):
    if script == "gym_env.py":
        require("gymnasium")
    p = subprocess.run(
        [sys.executable, str(EXAMPLES / script)], capture_output=True, text=True, cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert lines
    block = "\n".join(lines)
    assert f"`python crates/wmr-mpc-py/examples/{script}` prints\n\n```\n{block}\n```" in PAGE
