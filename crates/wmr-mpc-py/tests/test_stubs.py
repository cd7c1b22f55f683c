"""The type stubs (``_native.pyi``) cover the native module: every public
name and every public attribute of every class has an entry, and mypy's
``stubtest`` finds the stubs' signatures equal to the runtime's."""

from __future__ import annotations

import ast
import inspect
import subprocess
import sys
from pathlib import Path

import wmr_mpc
from conftest import require

PACKAGE = Path(wmr_mpc.__file__).parent
CRATE = Path(__file__).resolve().parents[1]


def stub_entries() -> dict[str, set[str]]:
    """The stub's top-level names, each class with the names it defines."""
    tree = ast.parse((PACKAGE / "_native.pyi").read_text())
    entries: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            entries[node.name] = {
                n.name if isinstance(n, ast.FunctionDef) else n.target.id
                for n in node.body
                if isinstance(n, (ast.FunctionDef, ast.AnnAssign))
            }
        elif isinstance(node, ast.FunctionDef):
            entries[node.name] = set()
        elif isinstance(node, ast.AnnAssign):
            entries[node.target.id] = set()
        elif isinstance(node, ast.Assign):
            entries.update({t.id: set() for t in node.targets if isinstance(t, ast.Name)})
    return entries


def test_every_public_name_has_a_stub_entry():
    entries = stub_entries()
    native = wmr_mpc._native
    names = {n for n in dir(native) if not (n.startswith("__") and n != "__version__")}
    assert names - set(entries) == set()
    assert set(wmr_mpc.__all__) - {"sweep"} <= set(entries)
    for name in names:
        cls = getattr(native, name)
        if not inspect.isclass(cls) or issubclass(cls, Exception):
            continue
        public = {a for a in vars(cls) if not a.startswith("_")}
        # Inherited entries (Path from Reference) count.
        stubbed = set().union(*(entries.get(b.__name__, set()) for b in cls.__mro__))
        assert public - stubbed == set(), name


def test_stubtest_finds_the_stubs_equal_to_the_runtime(tmp_path):
    require("mypy")
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy.stubtest",
            "wmr_mpc",
            "--allowlist",
            str(CRATE / "stubtest-allowlist.txt"),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stdout + p.stderr
