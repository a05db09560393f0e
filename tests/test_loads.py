"""The load kinds (bldcsim.loads): each kind's torque law, the compiled choice among the kinds
equal to the Python one, the kinds' own settings, and the rule that a kind is one module."""

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from numba import njit

import bldcsim
from bldcsim import loads
from bldcsim.build import load_params
from bldcsim.cli import main
from bldcsim.config import ConfigError
from bldcsim.files import write_text_atomic
from bldcsim.scenarios import settings_to_toml

ROOT = Path(bldcsim.__file__).parent
RPM = math.pi / 30.0
TABLE = {"load.kind": "speed_table", "load.speed_table.speed_rpm": [0.0, 1000.0, 2000.0],
         "load.speed_table.torque": [0.0, 1.0, 3.0]}


def _params(overrides):
    return load_params(bldcsim.load_config("paper", overrides))


def test_each_kind_follows_its_law():
    step = _params({"load.kind": "step", "load.initial_torque": 0.5, "load.torque": 2.0,
                    "load.time": 0.3})
    assert loads.load_torque(0.299, 100.0, step) == 0.5
    assert loads.load_torque(0.3, 100.0, step) == 2.0
    ramp = _params({"load.kind": "ramp", "load.initial_torque": 1.0, "load.torque": 3.0,
                    "load.time": 0.2, "load.ramp_duration": 0.4})
    assert loads.load_torque(0.4, 0.0, ramp) == pytest.approx(2.0, rel=1e-12)
    table = _params({"load.kind": "table", "load.table_time": [0.0, 1.0],
                     "load.table_torque": [0.0, -4.0]})
    assert loads.load_torque(0.25, 0.0, table) == pytest.approx(-1.0, rel=1e-12)
    assert loads.load_torque(0.25, 0.0, _params({"load.kind": "none"})) == 0.0
    assert loads.load_torque(9.0, -50.0, _params({"load.kind": "constant",
                                                   "load.torque": 1.5})) == 1.5
    assert loads.load_torque(1.0, 10.0, _params({"load.kind": "locked"})) == 0.0
    # A fan's drag: its torque at its speed, with the square of the speed, against the motion.
    fan = _params({"load.kind": "fan", "load.torque": 2.0, "load.fan_speed_rpm": 1000.0})
    assert loads.load_torque(0.0, 1000.0 * RPM, fan) == pytest.approx(2.0, rel=1e-12)
    assert loads.load_torque(0.0, -500.0 * RPM, fan) == pytest.approx(-0.5, rel=1e-12)


def test_a_speed_table_interpolates_against_the_motion_and_holds_its_end():
    load = _params(TABLE)
    assert loads.load_torque(0.0, 500.0 * RPM, load) == pytest.approx(0.5, rel=1e-12)
    assert loads.load_torque(0.0, -1500.0 * RPM, load) == pytest.approx(-2.0, rel=1e-12)
    assert loads.load_torque(0.0, 5000.0 * RPM, load) == 3.0
    assert loads.load_torque(0.0, 0.0, load) == 0.0
    # A table from 1000 rpm falls linearly to nothing at a standstill.
    later = _params({**TABLE, "load.speed_table.speed_rpm": [1000.0, 2000.0],
                     "load.speed_table.torque": [1.0, 3.0]})
    assert loads.load_torque(0.0, -250.0 * RPM, later) == pytest.approx(-0.25, rel=1e-12)


@njit
def _compiled_torques(times, speeds, load):
    out = np.empty(times.shape[0])
    for j in range(times.shape[0]):
        out[j] = loads.load_torque(times[j], speeds[j], load)
    return out


@pytest.mark.parametrize("overrides", [
    {"load.kind": "step", "load.initial_torque": -0.5, "load.torque": 2.0, "load.time": 0.3},
    {"load.kind": "ramp", "load.time": 0.2, "load.ramp_duration": 0.4},
    {"load.kind": "table", "load.table_time": [0.0, 0.5, 1.0], "load.table_torque": [0, 2, -1]},
    {"load.kind": "fan", "load.torque": 2.0},
    {"load.kind": "none"},
    TABLE,
], ids=lambda overrides: overrides["load.kind"])
def test_the_compiled_choice_of_the_kind_gives_the_python_torque(overrides):
    # The loop's own route (the overload) against the kind's function called from Python.
    load = _params(overrides)
    times = np.linspace(0.0, 1.2, 25)
    speeds = np.linspace(-300.0, 300.0, 25)
    expected = [loads.find(overrides["load.kind"]).torque(t, w, load, load.own)
                for t, w in zip(times, speeds, strict=True)]
    np.testing.assert_array_equal(_compiled_torques(times, speeds, load), expected)
    assert np.ptp(expected) > 0.0 or overrides["load.kind"] == "none"


def test_a_kind_s_own_section_is_saved_and_reads_back_equal(tmp_path):
    settings = bldcsim.load_config("paper", TABLE)
    assert settings.load.speed_table.torque == [0.0, 1.0, 3.0]
    path = tmp_path / "config.toml"
    write_text_atomic(path, settings_to_toml(settings))
    assert "[load.speed_table]" in path.read_text()
    assert bldcsim.load_config(path) == settings


@pytest.mark.parametrize("overrides, message", [
    ({"load.kind": "speed_table"}, r"load\.speed_table\.speed_rpm: Field required .*"),
    ({**TABLE, "load.speed_table.torque": [0.0, 1.0]},
     r"load\.speed_table: torque must have as many entries as speed_rpm \(got 2 vs 3\)"),
    ({**TABLE, "load.speed_table.speed_rpm": [0.0, 1000.0, 1000.0]},
     r"load\.speed_table: speed_rpm must increase strictly from >= 0 .*"),
    ({**TABLE, "load.speed_table.torque": [0.0, -1.0, 3.0]},
     r"load\.speed_table: torque must be >= 0 .*"),
    ({**TABLE, "load.speed_table.torque": [0.2, 1.0, 3.0]},
     r"load\.speed_table: torque must be 0 at 0 rpm \(got 0\.2\): .*"),
    ({**TABLE, "load.speed_table.slope": 1.0}, r"load\.speed_table\.slope: unknown setting"),
    ({"load.pump": 1.0}, r"load\.pump: unknown setting"),
    ({"load.kind": "pump"}, r"load\.kind: must be 'none', .* or 'speed_table' \(got 'pump'\)"),
])
def test_a_wrong_load_setting_is_one_line_naming_it(overrides, message, capsys, tmp_path):
    with pytest.raises(ConfigError, match=f"^{message}$"):
        bldcsim.load_config("paper", overrides)
    sets = [arg for key, value in overrides.items()
            for arg in ("--set", f"{key}={value!r}".replace("'", '"'))]
    assert main(["run", "paper", "--out", str(tmp_path / "run"), *sets]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "load." in lines[0]
    assert not (tmp_path / "run").exists()


def test_a_kind_is_registered_from_its_module_of_the_package_only():
    outside = njit(lambda t, omega_m, load, own: 0.0)
    with pytest.raises(ValueError, match="a load kind is a module of bldcsim.loads"):
        loads.register(loads.LoadKind("pump", "a pump", outside))
    with pytest.raises(ValueError, match="registered twice"):
        loads.register(loads.find("fan"))
    assert loads.names()[:3] == ("none", "constant", "step")


def _branches_on_the_load_kind(node: ast.AST) -> bool:
    """``load.kind == …``, ``settings.load.kind in …`` and the like."""
    if not isinstance(node, ast.Compare):
        return False
    sides = [node.left, *node.comparators]
    return any(isinstance(side, ast.Attribute) and side.attr == "kind" and (
        isinstance(side.value, ast.Attribute) and side.value.attr == "load"
        or isinstance(side.value, ast.Name) and side.value.id in ("load", "ld"))
        for side in sides)


def test_no_module_outside_the_load_kinds_branches_on_a_load_kind():
    # What a kind means (locks the shaft, when it changes, its sign) is asked of the kind, so
    # that adding one is its module and its import in bldcsim/loads/__init__.py.
    found = []
    for path in ROOT.rglob("*.py"):
        if path.parent.name == "loads":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if _branches_on_the_load_kind(node):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert found == []


def test_the_rule_sees_a_branch_on_the_load_kind():
    assert _branches_on_the_load_kind(ast.parse('settings.load.kind == "fan"').body[0].value)
    assert _branches_on_the_load_kind(ast.parse('ld.kind in ("step", "ramp")').body[0].value)
    assert not _branches_on_the_load_kind(ast.parse('ref.kind == "table"').body[0].value)


def test_the_documented_speed_table_reads_as_its_text_says(tmp_path):
    text = (ROOT.parents[1] / "docs" / "adding-a-part.md").read_text()
    example = text.split('```toml\n[load]\nkind = "speed_table"')[1].split("```")[0]
    path = tmp_path / "mine.toml"
    path.write_text('[load]\nkind = "speed_table"' + example)
    load = load_params(bldcsim.load_config(path))
    assert loads.load_torque(0.0, 1500.0 * RPM, load) == pytest.approx(0.8, rel=1e-12)
    assert loads.load_torque(0.0, -500.0 * RPM, load) == pytest.approx(-0.2, rel=1e-12)
