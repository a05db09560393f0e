"""Faults of the inverter's switches and the motor's leads: a switch that never conducts (its
diode still does), a broken phase lead (no current at all)."""

from bldcsim.fault_kinds.kind import PHASES, FaultKind, register


def _open_switch(fault, record):
    index = (PHASES[fault.leg], 0 if fault.switch == "upper" else 1)
    record.open_switch_time[index] = min(record.open_switch_time[index], fault.time)
    return record


def _open_phase(fault, record):
    x = PHASES[fault.phase]
    record.open_phase_time[x] = min(record.open_phase_time[x], fault.time)
    return record


OPEN_SWITCH = register(FaultKind(
    "open_switch",
    "the leg's `switch` never conducts again; its diode still does",
    ("leg", "switch"), _open_switch))
OPEN_PHASE = register(FaultKind(
    "open_phase",
    "the lead of `phase` breaks: no current, no diode conduction",
    ("phase",), _open_phase))
