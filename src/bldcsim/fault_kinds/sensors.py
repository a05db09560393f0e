"""Faults of the sensors: a Hall sensor stuck at a level, a current sensor's gain or offset."""

from bldcsim.fault_kinds.kind import PHASES, FaultKind, register


def _hall_stuck(fault, record):
    j = fault.sensor - 1
    if fault.time < record.hall_stuck_time[j]:
        record.hall_stuck_time[j], record.hall_stuck_level[j] = fault.time, fault.level
    return record


def _current_gain(fault, record):
    x = PHASES[fault.phase]
    if fault.time < record.current_gain_time[x]:
        record.current_gain_time[x], record.current_gain[x] = fault.time, fault.value
    return record


def _current_offset(fault, record):
    x = PHASES[fault.phase]
    if fault.time < record.current_offset_time[x]:
        record.current_offset_time[x], record.current_offset[x] = fault.time, fault.value
    return record


HALL_STUCK = register(FaultKind(
    "hall_stuck",
    "Hall sensor `sensor` (1, 2, 3) reads `level` (0 or 1)",
    ("sensor", "level"), _hall_stuck))
CURRENT_SENSOR_GAIN = register(FaultKind(
    "current_sensor_gain",
    "the measured current of `phase` is scaled by `value` (a factor)",
    ("phase", "value"), _current_gain))
CURRENT_SENSOR_OFFSET = register(FaultKind(
    "current_sensor_offset",
    "the measured current of `phase` is offset by `value` (A)",
    ("phase", "value"), _current_offset))
