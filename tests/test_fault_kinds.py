"""The fault kinds (bldcsim.fault_kinds): each writes its entry into the loop's fault record,
the earliest entry counting, and a kind is one module."""

import ast
import math
from pathlib import Path

import pytest

import bldcsim
from bldcsim import fault_kinds
from bldcsim.build import fault_params

ROOT = Path(bldcsim.__file__).parent


def _record(faults):
    return fault_params(bldcsim.load_config("paper", {"faults": faults}))


def test_each_kind_writes_its_channel_and_the_earliest_entry_counts():
    record = _record([
        {"kind": "open_switch", "time": 0.3, "leg": "b", "switch": "lower"},
        {"kind": "open_switch", "time": 0.2, "leg": "b", "switch": "lower"},
        {"kind": "open_phase", "time": 0.4, "phase": "c"},
        {"kind": "hall_stuck", "time": 0.5, "sensor": 2, "level": 1},
        {"kind": "hall_stuck", "time": 0.6, "sensor": 2, "level": 0},
        {"kind": "current_sensor_gain", "time": 0.7, "phase": "a", "value": 1.2},
        {"kind": "current_sensor_offset", "time": 0.8, "phase": "b", "value": -0.3},
        {"kind": "dc_voltage_sag", "time": 0.9, "voltage": 150.0, "duration": 0.05},
        {"kind": "dc_voltage_sag", "time": 1.1, "voltage": 100.0, "duration": 0.0},
    ])
    assert record.open_switch_time[1, 1] == 0.2
    assert math.isinf(record.open_switch_time[1, 0]) and math.isinf(record.open_switch_time[0, 1])
    assert list(record.open_phase_time) == [math.inf, math.inf, 0.4]
    assert (record.hall_stuck_time[1], record.hall_stuck_level[1]) == (0.5, 1.0)
    assert (record.current_gain_time[0], record.current_gain[0]) == (0.7, 1.2)
    assert list(record.current_gain[1:]) == [1.0, 1.0]
    assert (record.current_offset_time[1], record.current_offset[1]) == (0.8, -0.3)
    assert (record.sag_time, record.sag_voltage, record.sag_duration) == (0.9, 150.0, 0.05)


def test_no_fault_leaves_the_record_empty():
    record = _record([])
    assert math.isinf(record.sag_time) and all(math.isinf(t) for t in record.open_phase_time)


def test_a_kind_is_registered_from_its_module_of_the_package_only():
    with pytest.raises(ValueError, match="a fault kind is a module of bldcsim.fault_kinds"):
        fault_kinds.register(fault_kinds.FaultKind("short", "a short", ("phase",),
                                                   lambda fault, record: record))
    with pytest.raises(ValueError, match="registered twice"):
        fault_kinds.register(fault_kinds.find("open_phase"))


def _branches_on_the_fault_kind(node: ast.AST) -> bool:
    """``fault.kind == …``, ``entry.kind in …`` and the like."""
    if not isinstance(node, ast.Compare):
        return False
    return any(isinstance(side, ast.Attribute) and side.attr == "kind"
               and isinstance(side.value, ast.Name) and side.value.id in ("fault", "entry", "f")
               for side in (node.left, *node.comparators))


def test_no_module_outside_the_fault_kinds_branches_on_a_fault_kind():
    found = [f"{path.relative_to(ROOT)}:{node.lineno}" for path in ROOT.rglob("*.py")
             if path.parent.name != "fault_kinds"
             for node in ast.walk(ast.parse(path.read_text()))
             if _branches_on_the_fault_kind(node)]
    assert found == []
    assert _branches_on_the_fault_kind(ast.parse('fault.kind == "open_phase"').body[0].value)
