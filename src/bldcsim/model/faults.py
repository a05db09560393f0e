"""Injected faults ([[faults]] in the settings): what each does to the plant or its sensors.

Each fault acts from its ``time`` on, taken at the control instants (so to within one control
period). The plant's faults: an open switch never conducts (its freewheeling diode still
does), an open phase lead carries no current at all, a supply sag ramps the supply's voltage
down. The sensors' faults: a Hall sensor stuck at a level, a current sensor's gain or offset.
:class:`FaultParams` holds their activation times (inf: never) and values per switch, phase
and sensor; :func:`active_faults` says what acts at a given time.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.inlining import INLINE

NO_OPEN_PHASES = (False, False, False)
"""Every phase lead intact."""


class FaultParams(NamedTuple):
    """Activation times (s, inf: never) and values of the injected faults."""

    open_switch_time: np.ndarray  # (3, 2): leg a, b, c × upper, lower
    open_phase_time: np.ndarray  # (3,)
    hall_stuck_time: np.ndarray  # (3,) sensors 1, 2, 3 (H_a, H_b, H_c)
    hall_stuck_level: np.ndarray  # (3,) 0 or 1
    current_gain_time: np.ndarray  # (3,)
    current_gain: np.ndarray  # (3,) factor
    current_offset_time: np.ndarray  # (3,)
    current_offset: np.ndarray  # (3,) A
    sag_time: float  # s
    sag_voltage: float  # V, the supply's voltage at the end of the ramp
    sag_duration: float  # s


class ActiveFaults(NamedTuple):
    """What the injected faults do at one control instant (scalars, for the compiled loop)."""

    upper_open: tuple  # 3 bools: the leg's upper switch cannot conduct
    lower_open: tuple  # 3 bools
    phase_open: tuple  # 3 bools: the phase lead is broken
    hall_mask: int  # Hall bits (4·H_a + 2·H_b + H_c) forced ...
    hall_bits: int  # ... to these levels
    current_gain: tuple  # 3 floats
    current_offset: tuple  # 3 floats, A


def no_faults() -> FaultParams:
    """A fault record in which nothing ever happens."""
    never = np.full(3, math.inf)
    return FaultParams(np.full((3, 2), math.inf), never.copy(), never.copy(), np.zeros(3),
                       never.copy(), np.ones(3), never.copy(), np.zeros(3), math.inf, 0.0, 0.0)


@njit(cache=True)
def active_faults(t: float, faults: FaultParams) -> ActiveFaults:
    """The faults acting at time ``t`` (s)."""
    sw, ph = faults.open_switch_time, faults.open_phase_time
    hall_mask = 0
    hall_bits = 0
    for j in range(3):
        if t >= faults.hall_stuck_time[j]:
            bit = 4 >> j
            hall_mask |= bit
            if faults.hall_stuck_level[j] > 0.5:
                hall_bits |= bit
    gain = faults.current_gain
    offset = faults.current_offset
    gt, ot = faults.current_gain_time, faults.current_offset_time
    return ActiveFaults(
        (t >= sw[0, 0], t >= sw[1, 0], t >= sw[2, 0]),
        (t >= sw[0, 1], t >= sw[1, 1], t >= sw[2, 1]),
        (t >= ph[0], t >= ph[1], t >= ph[2]),
        hall_mask, hall_bits,
        (gain[0] if t >= gt[0] else 1.0, gain[1] if t >= gt[1] else 1.0,
         gain[2] if t >= gt[2] else 1.0),
        (offset[0] if t >= ot[0] else 0.0, offset[1] if t >= ot[1] else 0.0,
         offset[2] if t >= ot[2] else 0.0),
    )


@njit(cache=True)
def supply_voltage(t: float, nominal: float, faults: FaultParams) -> float:
    """The supply's voltage at ``t``: ``nominal``, ramped to the sag's voltage (V) from its
    time over its duration and held there."""
    if t < faults.sag_time:
        return nominal
    if faults.sag_duration > 0.0 and t < faults.sag_time + faults.sag_duration:
        share = (t - faults.sag_time) / faults.sag_duration
        return nominal + share * (faults.sag_voltage - nominal)
    return faults.sag_voltage


@njit(cache=True)
def faulty_legs(legs, active: ActiveFaults):
    """The leg states the inverter can apply: an open switch, or a broken phase, turns its
    leg's command off (the diodes still conduct; a broken phase's do not: see the plant)."""
    return (_applied(legs[0], active, 0), _applied(legs[1], active, 1),
            _applied(legs[2], active, 2))


@njit(cache=True, inline=INLINE)
def _applied(leg, active: ActiveFaults, x: int):
    """Leg ``x``'s command, or off if a fault keeps it from being applied."""
    if active.phase_open[x] or (leg > 0 and active.upper_open[x]) or (
            leg < 0 and active.lower_open[x]):
        return 0
    return leg
