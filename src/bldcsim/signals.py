"""The contract between the plant and the controller, and the recorded signals.

Neither side owns this module: the plant (:mod:`bldcsim.model`) hands the controller
:class:`Measurements`, the controller (:mod:`bldcsim.control`) writes what it reports into a
signal array indexed by :class:`Signal`, and the recorder logs both beside the plant's truth.

Recorded signals are named once, in :class:`Signal`: a member's name in lower case is the
record's column, in that order. The drive writes its signals in SI units (speeds in mechanical
rad/s); the record converts each to the unit its column name states (``_rpm``). Adding a signal
is a member here and the line that writes it.
"""

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit

RAD_S_TO_RPM = 30.0 / math.pi
RPM_TO_RAD_S = math.pi / 30.0
INV_SQRT3 = 1.0 / math.sqrt(3.0)

class EncoderReading(NamedTuple):
    """An encoder's reading."""

    angle_m: float  # mechanical rad in [0, 2π)


class HallReading(NamedTuple):
    """Three Hall sensors' reading."""

    code: int  # bits (H_a, H_b, H_c) as 4·H_a + 2·H_b + H_c
    edge_age: float  # s from the code's last change within the last control period to the
    # instant, as a capture timer stamps the edge; 0 if it did not change


class NoPositionReading(NamedTuple):
    """What a drive without a position sensor, or with one it may not read, gets: nothing."""


class ComparatorReading(NamedTuple):
    """The comparator front end's outputs (:mod:`bldcsim.model.comparator`): no position, each
    terminal's comparator against the virtual neutral."""

    levels: tuple  # 0 / 1 per phase a, b, c at the instant
    held: tuple  # s per phase: how long the comparator has held that level at the instant


class Measurements(NamedTuple):
    """One control instant's measurements: all a controller may know of the plant.

    ``position`` is an :class:`EncoderReading`, a :class:`HallReading` or, for a sensorless
    drive, a :class:`NoPositionReading`: a sensorless controller is handed no position field
    (the ESC's comparator source gets its comparators' :class:`ComparatorReading` there).
    """

    currents: tuple  # A, phases a, b, c
    terminal_voltages: tuple  # V to the DC negative rail, averaged over the last period
    dc_voltage: float  # V
    position: NamedTuple
    terminal_samples: tuple  # V to the DC negative rail at the instant itself: with a
    # centre-aligned PWM, the middle of an on-time (the same channels, the same noise); NaN
    # unless the position source asks for them (SensorParams.terminal_samples)


@njit(cache=True)
def clarke(x_a: float, x_b: float, x_c: float) -> tuple[float, float]:
    """Amplitude-invariant Clarke transform (Theory, "Units and conventions"): ``(x_α, x_β)``.

    ``x_α = (2/3)(x_a − x_b/2 − x_c/2)``, ``x_β = (x_b − x_c)/√3``. The paper's stationary "dq"
    axes are ``x_q = x_α`` and ``x_d = −x_β``.
    """
    return (2.0 * x_a - x_b - x_c) / 3.0, (x_b - x_c) * INV_SQRT3


class Signal(IntEnum):
    """Every recorded signal; the comment says who writes it.

    ``plant``: the recorder, from the plant's truth. ``drive``: the controller (or, for the
    switch events and the latched protection, the engine) into the signal array, in SI units.
    """

    T = 0  # plant: s
    SPEED_RPM = 1  # plant
    SPEED_REF_RPM = 2  # drive: speed reference
    SPEED_EST_RPM = 3  # drive: the speed the speed law uses
    SPEED_EMF_RPM = 4  # drive: from |ê| (sensorless; NaN sensored)
    SPEED_MODEL_RPM = 5  # drive: the MMRAS reference model's output (NaN otherwise)
    TORQUE = 6  # plant: N·m
    TORQUE_EST = 7  # drive: N·m
    TORQUE_REF = 8  # drive: N·m
    LOAD_TORQUE = 9  # plant: N·m
    LOAD_TORQUE_EST = 10  # drive: N·m
    I_A = 11  # plant: A
    I_B = 12
    I_C = 13
    V_A = 14  # plant: V, terminal to the negative rail
    V_B = 15
    V_C = 16
    E_A = 17  # plant: V, phase back-EMF
    E_B = 18
    E_C = 19
    E_ALPHA = 20  # plant: V
    E_BETA = 21
    E_ALPHA_EST = 22  # drive: V (NaN sensored)
    E_BETA_EST = 23
    THETA_E = 24  # plant: electrical rad in [0, 2π)
    THETA_E_EST = 25  # drive: electrical rad in [0, 2π), the angle commutation uses
    SECTOR = 26  # plant: 1…6
    SECTOR_EST = 27  # drive: 1…6, 0 while aligning
    VECTOR = 28  # drive: 1…6, 0 for the zero state or legs off
    SWITCH_EVENTS = 29  # drive (engine): vector changes so far
    INERTIA_EST = 30  # drive: kg·m², identified (NaN until the identification runs)
    DAMPING_EST = 31  # drive: N·m·s/rad, identified (NaN until it runs)
    MMRAS_THETA1 = 32  # drive: MMRAS θ₁ (NaN otherwise)
    MMRAS_THETA2 = 33  # drive: MMRAS θ₂ (NaN otherwise)
    MODE = 34  # drive: the supervisor's mode (bldcsim.control.supervisor.Mode)
    PROTECTION = 35  # drive: the latched protection code (bldcsim.control.protection)
    V_DC = 36  # plant: V, the DC link
    I_DC = 37  # plant: A, mean positive-rail current from the sample to the next
    INDUCTANCE_EST = 38  # drive: H, the observer's L̂_s (NaN sensored)
    INVERTER_LOSS = 39  # plant: W, mean conduction and switching loss from the sample to the next
    TURN_ON_INTERVAL = 40  # plant: s, between the last two turn-ons of the switch last on
    I_CIRCULATING = 41  # plant: A, round a delta winding (0 for a star)
    LEGS = 42  # plant: the inverter's legs a, b, c at the sample, one decimal digit each (a
    # first): 2 the upper switch on, 0 the lower one on, 1 both off (e.g. 210: a to the upper
    # rail, b open, c to the lower rail)
    DESYNCS = 43  # drive: the losses of synchronism the position source has found itself so
    # far (the comparator source's; NaN for a source without)
    ANGLE_DETECTED = 44  # drive: electrical rad in [0, 2π), the rotor angle the initial position
    # detection found (NaN until one has, bldcsim.control.ipd)
    SYNC_LOSS = 45  # drive: what made the sensorless drive last see the synchronism lost, a
    # code of bldcsim.control.loss_of_sync.SYNC_LOSS_NAMES (0 until it has; NaN for a drive
    # without that supervision: a sensored one, the ESC's comparator source, see DESYNCS)
    CUT_OUTS = 46  # drive: the stuck-rotor cut-outs the position source has made so far (the
    # comparator source's; NaN for a source without)


COLUMNS = tuple(signal.name.lower() for signal in Signal)
INTEGER_COLUMNS = ("sector", "sector_est", "vector", "switch_events", "mode", "protection",
                   "legs")
PLANT_SIGNALS = (Signal.T, Signal.SPEED_RPM, Signal.TORQUE, Signal.LOAD_TORQUE, Signal.I_A,
                 Signal.I_B, Signal.I_C, Signal.V_A, Signal.V_B, Signal.V_C, Signal.E_A,
                 Signal.E_B, Signal.E_C, Signal.E_ALPHA, Signal.E_BETA, Signal.THETA_E,
                 Signal.SECTOR, Signal.V_DC, Signal.I_DC, Signal.INVERTER_LOSS,
                 Signal.TURN_ON_INTERVAL, Signal.I_CIRCULATING, Signal.LEGS)
DRIVE_SIGNALS = np.array([s for s in Signal if s not in PLANT_SIGNALS], dtype=np.int64)
RECORD_SCALE = np.array([RAD_S_TO_RPM if name.endswith("_rpm") else 1.0 for name in COLUMNS])
"""Factor from a signal's SI value to its column's unit."""


def new_signal_array() -> np.ndarray:
    """The drive's signal array at power-up: every signal NaN until written."""
    return np.full(len(Signal), np.nan)
