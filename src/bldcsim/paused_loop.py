"""What a loop paused at a control instant shows: the measurements the controller reads there,
and the plant's truth beside them, in one array (:func:`look`), for the Gymnasium environment.

The entries, by index: the analogue samples the controller reads next (:data:`SAMPLED`, six:
currents, A, and terminal voltages, V), the DC link (V), the speed reference at the instant and
the drive's latest speed estimate (mechanical rad/s), the position sensor's reading
(:func:`bldcsim.model.sensors.reading_value`); then the truth: speed (rad/s), rotor angle
(mechanical rad), the three currents (A), the electromagnetic torque (N·m); the drive's mode
and its latched protection code.
"""

import numpy as np
from numba import njit

from bldcsim.engine import PROTECTION
from bldcsim.model.faults import active_faults
from bldcsim.model.machine import plant_outputs
from bldcsim.model.sensors import NO_FRONT_END, read_position, reading_value
from bldcsim.profiles import profile_value
from bldcsim.signals import Signal

SAMPLED = 0
V_DC = 6
SPEED_REF = 7
SPEED_EST = 8
POSITION = 9
SPEED = 10
THETA_M = 11
CURRENTS = 12
TORQUE = 15
MODE = 16
PROTECTION_CODE = 17
SIZE = 18


def new_view() -> np.ndarray:
    """An empty view for :func:`look`."""
    return np.full(SIZE, np.nan)


@njit(cache=True)
def look(step: int, loop, plant, sensors, faults, control, tables, period: float,
         out) -> None:
    """Fill ``out`` (:func:`new_view`) from the loop ``loop`` paused before control instant
    ``step`` (each control ``period`` s long)."""
    t = step * period
    active = active_faults(t, faults)
    p = loop.plant
    state = (p[0], p[1], p[2], p[3], p[4], p[5])
    for j in range(6):
        out[SAMPLED + j] = loop.sampled[j]
    out[V_DC] = loop.dc_link[0]
    ref = control.reference
    out[SPEED_REF] = profile_value(t, ref.kind, ref.initial_speed, ref.speed, ref.time,
                                   ref.ramp_duration, tables.reference_time,
                                   tables.reference_speed)
    signals = loop.controller.signals
    out[SPEED_EST] = signals[Signal.SPEED_EST_RPM]  # (the signal array holds SI values)
    out[POSITION] = reading_value(read_position(sensors.position, p[4],
                                                plant.motor.pole_pairs, active, 0.0,
                                                NO_FRONT_END))
    out[SPEED] = p[3]
    out[THETA_M] = p[4]
    for j in range(3):
        out[CURRENTS + j] = p[j]
    out[TORQUE] = plant_outputs(state, loop.legs, plant, loop.dc_link[0], active.phase_open)[0]
    out[MODE] = signals[Signal.MODE]
    out[PROTECTION_CODE] = loop.counters[PROTECTION]
