"""``Scenario``: presets, TOML, attribute and dotted-key access, and the
errors of bad scenarios, which must be the CLI's."""

from __future__ import annotations

import copy
import math
import pickle
import tomllib

import pytest

import wmr_mpc
from conftest import REPO


def test_every_preset_is_its_shipped_file():
    assert "paper-circle" in wmr_mpc.PRESETS
    for name in wmr_mpc.PRESETS:
        s = wmr_mpc.Scenario.preset(name)
        assert s == wmr_mpc.Scenario.load(REPO / "scenarios" / f"{name}.toml")
        assert s.name == name
    assert wmr_mpc.Scenario() == wmr_mpc.Scenario.preset("paper-circle")


def test_toml_round_trips_and_states_every_setting():
    s = wmr_mpc.Scenario.preset("fast-circle-wheel")
    text = s.to_toml()
    assert wmr_mpc.Scenario.from_toml(text) == s
    # Reading a setting gives the TOML's value, whichever way it is read.
    table = tomllib.loads(text)
    assert s.to_dict() == table
    assert s.controller.mpc.horizon == table["controller"]["mpc"]["horizon"]
    assert s["controller.mpc.horizon"] == s["controller"]["mpc"]["horizon"]
    assert s.get("plant.torque_limit") == table["plant"]["torque_limit"]
    assert s.controller.output_point.to_dict() == table["controller"]["output_point"]
    assert "horizon" in s.controller.mpc.keys()
    assert "controller.mpc.horizon" in s


def test_writes_are_validated_and_atomic():
    s = wmr_mpc.Scenario()
    s.controller.mpc.horizon = 12
    s["plant.substeps"] = 4
    s.duration = 3
    assert (s.controller.mpc.horizon, s.plant.substeps, s.duration) == (12, 4, 3.0)
    assert tomllib.loads(s.to_toml())["controller"]["mpc"]["horizon"] == 12
    before = s.copy()
    with pytest.raises(ValueError, match=r"controller\.mpc\.horizon = 0: must be"):
        s.controller.mpc.horizon = 0
    with pytest.raises(TypeError, match=r"controller\.mpc\.horizon: invalid type: floating point `2\.5`"):
        s.controller.mpc.horizon = 2.5
    with pytest.raises(TypeError, match=r"duration: invalid type: string"):
        s.duration = "long"
    with pytest.raises(ValueError, match=r"controller\.mpc\.horizn: no such setting \(settings in controller\.mpc: horizon, dt"):
        s.controller.mpc.horizn = 3
    with pytest.raises(ValueError, match=r"controller\.kind: unknown variant `pid`"):
        s.controller.kind = "pid"
    with pytest.raises(ValueError, match=r"initial\.x_c = NaN: must be finite"):
        s.initial.x_c = math.nan
    with pytest.raises(TypeError, match="not object"):
        s.duration = object()
    assert s == before


def test_update_changes_settings_that_must_change_together():
    s = wmr_mpc.Scenario()
    with pytest.raises(ValueError, match="plant.drive"):
        s.update({"plant.drive": "velocity"})
    # The output mode and its drive, together; the drive follows the output.
    s.update({"controller.output": "twist"})
    assert s.plant.drive == "velocity"
    s.update({"controller.output": "torque", "duration": 4.0})
    assert s.plant.drive == "torque" and s.duration == 4.0


def test_options_read_as_none_and_none_unsets():
    s = wmr_mpc.Scenario()
    assert s.plant.motor_lag is None and s.uncertainty.m_c is None
    assert s.get("plant.motor_lag", 0.0) == 0.0
    s.plant.motor_lag = 0.05
    s.uncertainty.m_c = {"uniform": [0.9, 1.1]}
    assert s.plant.motor_lag == 0.05 and s.uncertainty.m_c == {"uniform": [0.9, 1.1]}
    s.plant.motor_lag = None
    assert s.plant.motor_lag is None
    with pytest.raises(AttributeError, match="plant.motor_lagg: no such setting"):
        s.plant.motor_lagg
    with pytest.raises(KeyError, match="nope: no such setting"):
        s["nope"]


def test_bad_setting_names_are_value_errors():
    # A bad name is bad input (ValueError) however it is used; a lookup
    # with [] is a KeyError as well, so mapping-style code still works.
    s = wmr_mpc.Scenario()
    for read in (lambda: s["nope"], lambda: s.get("robot.mc"), lambda: s.robot["mc"]):
        with pytest.raises(wmr_mpc.SettingError, match=r"^\w+\.?\w*: no such setting") as e:
            read()
        assert isinstance(e.value, ValueError) and isinstance(e.value, KeyError)
    # A value used as a table of settings, read or written.
    for bad in (lambda: s.get("duration.x"), lambda: s.set("duration.x", 1.0),
                lambda: s.update({"duration.x": 1.0})):
        with pytest.raises(ValueError, match="duration is a value, not a table of settings"):
            bad()
    assert s == wmr_mpc.Scenario()


def test_numpy_values_are_accepted():
    np = pytest.importorskip("numpy")
    s = wmr_mpc.Scenario()
    s.duration = np.float64(5.0)
    s.controller.mpc.horizon = np.int64(8)
    s.reference.center = np.array([1.0, 2.0])
    assert (s.duration, s.controller.mpc.horizon, s.reference.center) == (5.0, 8, [1.0, 2.0])


def test_from_dict_states_only_what_differs():
    s = wmr_mpc.Scenario.from_dict({"name": "mine", "controller": {"mpc": {"horizon": 9}}})
    assert s.name == "mine" and s.controller.mpc.horizon == 9
    assert s.robot.to_dict() == wmr_mpc.Scenario().robot.to_dict()
    with pytest.raises(ValueError, match=r"controller\.mpc: unknown field `horizn`"):
        wmr_mpc.Scenario.from_dict({"controller": {"mpc": {"horizn": 9}}})


def test_pickle_and_copy_go_through_toml():
    s = wmr_mpc.Scenario.preset("lemniscate")
    s.controller.mpc.horizon = 7
    for other in (pickle.loads(pickle.dumps(s)), copy.copy(s), copy.deepcopy(s), s.copy()):
        assert other == s and other is not s
    assert s.__reduce__()[1] == (s.to_toml(),)
    r = wmr_mpc.Reference(s)
    assert pickle.loads(pickle.dumps(r)).sample(1.3)[0].tolist() == r.sample(1.3)[0].tolist()


# Bad scenario files: the message is the CLI's, word for word.
BAD_FILES = {
    "syntax": "duration = \n",
    "unknown-key": "[controller.mpc]\nhorizn = 3\n",
    "wrong-type": "[controller.mpc]\nhorizon = \"ten\"\n",
    "out-of-range": "[robot]\nm_c = -1.0\n",
    "inconsistent": "duration = 0.01\n",
    "unknown-controller": "[controller]\nkind = \"pid\"\n",
    "singular-point": "[controller.output_point]\nx_r = -0.3\n",
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_files_give_the_cli_message(case, run_cli, tmp_path):
    path = tmp_path / f"{case}.toml"
    path.write_text(BAD_FILES[case])
    p = run_cli("run", path.name, "--out", "out", check=False)
    assert p.returncode == 2
    cli_message = p.stderr.strip().removeprefix("error: ")
    with pytest.raises((ValueError, TypeError)) as e:
        wmr_mpc.Scenario.load(tmp_path / path.name)
    # Run from the same folder, the CLI names the file as we do.
    assert str(e.value).replace(str(tmp_path) + "/", "") == cli_message
    if case == "wrong-type":
        assert e.type is TypeError
    else:
        assert e.type is ValueError
    # from_toml gives the library's part of the message.
    with pytest.raises(e.type) as e2:
        wmr_mpc.Scenario.from_toml(BAD_FILES[case])
    assert cli_message.endswith(str(e2.value))


def test_missing_file_and_unknown_preset():
    with pytest.raises(FileNotFoundError, match="cannot read scenario file nope.toml"):
        wmr_mpc.Scenario.load("nope.toml")
    with pytest.raises(ValueError, match="scenario = nope: is not a built-in scenario"):
        wmr_mpc.Scenario.preset("nope")


def test_a_missing_path_file_is_a_file_not_found_error(tmp_path, run_cli):
    # The path file of the reference and of a replan: the OSError of its
    # cause, with the CLI's message (which names the setting and the file).
    cases = {
        "reference": '[reference]\nkind = "path"\nfile = "nope.csv"\n',
        "replan": 'duration = 2.0\n[reference]\nkind = "circle"\n[[reference.replan]]\n'
        'at = 1.0\nkind = "path"\nfile = "nope.csv"\n',
    }
    for name, text in cases.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        p = run_cli("run", path.name, "--out", "out", check=False)
        assert p.returncode == 2
        with pytest.raises(FileNotFoundError) as e:
            wmr_mpc.Scenario.load(path)
        assert str(e.value).replace(str(tmp_path) + "/", "") == p.stderr.strip().removeprefix("error: ")
        assert "nope.csv: No such file" in str(e.value)
    (tmp_path / "reference.toml").write_text(cases["reference"].replace("nope.csv", "adir"))
    (tmp_path / "adir").mkdir()
    with pytest.raises(IsADirectoryError, match='reference.file = "adir": cannot read .*adir'):
        wmr_mpc.Scenario.load(tmp_path / "reference.toml")
    # A path file that reads but is not UTF-8 is bad input, as a scenario file.
    (tmp_path / "reference.toml").write_text(cases["reference"].replace("nope.csv", "bin.csv"))
    (tmp_path / "bin.csv").write_bytes(b"x,y\n\xff,1\n")
    with pytest.raises(ValueError, match="bin.csv: stream did not contain valid UTF-8") as e:
        wmr_mpc.Scenario.load(tmp_path / "reference.toml")
    assert e.type is ValueError


CUSP_POINTS = "[[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]"
REPLAN = 'duration = 2.0\n[reference]\nkind = "circle"\n[[reference.replan]]\nat = 1.0\nkind = "path"\n'


def test_a_path_no_spline_fits_is_refused_where_the_scenario_is_built(run_cli, tmp_path):
    # Points that pass validation but that no spline fits (a cusp), of the
    # reference or of a replan, inline or from a file: refused by load,
    # from_toml, from_dict and a write, as the CLI refuses the file (they
    # were refused only when simulate or sweep started).
    (tmp_path / "cusp.csv").write_text("x,y\n0,0\n1,0\n0,0\n")
    files = {
        "reference": '[reference]\nkind = "path"\nfile = "cusp.csv"\n',
        "replan": REPLAN + 'file = "cusp.csv"\n',
    }
    for name, text in files.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        p = run_cli("run", path.name, "--out", "out", check=False)
        assert p.returncode == 2 and "a cusp" in p.stderr
        with pytest.raises(ValueError, match=f"invalid scenario {path}: .*a cusp") as e:
            wmr_mpc.Scenario.load(path)
        assert e.type is ValueError
        # The CLI's message, which names the file and its rows as its other
        # CSV errors do (from 1 after the header, and the lines).
        assert str(e.value).replace(str(tmp_path) + "/", "") == p.stderr.strip().removeprefix("error: ")
        assert "cusp.csv, rows 2 and 3 (lines 3 and 4) = (1, 0) and (0, 0)" in str(e.value)
    inline = '[reference]\nkind = "path"\npoints = ' + CUSP_POINTS + "\n"
    replan = REPLAN + "points = " + CUSP_POINTS + "\n"
    with pytest.raises(ValueError, match=r"^path points: .*\(a cusp\) between points 1 and 2"):
        wmr_mpc.Scenario.from_toml(inline)
    with pytest.raises(ValueError, match=r"^reference.replan\[0\]: path points: .*a cusp"):
        wmr_mpc.Scenario.from_toml(replan)
    for text in (inline, replan):
        with pytest.raises(ValueError, match="a cusp"):
            wmr_mpc.Scenario.from_dict(tomllib.loads(text))
    # A write is refused and changes nothing.
    s = wmr_mpc.Scenario()
    before = s.to_toml()
    points = tomllib.loads(inline)["reference"]["points"]
    writes = [
        lambda: setattr(s, "reference", {"kind": "path", "points": points}),
        lambda: s.set("reference", {"kind": "path", "points": points}),
        lambda: s.update({"reference": {"kind": "path", "points": points}}),
        lambda: s.update(
            {"duration": 2.0, "reference.replan": [{"at": 1.0, "kind": "path", "points": points}]}
        ),
    ]
    for write in writes:
        with pytest.raises(ValueError, match="a cusp"):
            write()
        assert s.to_toml() == before


def test_a_file_that_is_not_text_is_a_value_error(tmp_path):
    # It reads: the problem is its content (bad input), not the file system.
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe duration = 1.0\n")
    with pytest.raises(ValueError, match="binary.toml: stream did not contain valid UTF-8"):
        wmr_mpc.Scenario.load(path)
    # A folder is a file-system problem: the OSError of its cause.
    with pytest.raises(IsADirectoryError, match="cannot read scenario file"):
        wmr_mpc.Scenario.load(tmp_path)
