"""Commutation stage ``"c"``: a commutation stage written in C, called from the compiled loop;
and position source ``"c"``: the position that stage senses itself.

``control.commutation = "c"`` takes the stage from the shared library of ``[control.c]``
(:mod:`bldcsim.c.parts`), which defines ``bldcsim_commutation_step``
(``bldcsim/include/bldcsim_controller.h``). Once every control period the loop writes the
stage's inputs into the part's state array (the position source's angle and speed, the
measured currents, the terminal voltages as period means and as samples at the instant, the
DC link, the torque reference) and calls the step by its address, with no Python in between.
The step gives the legs from the period's start and up to three edges within the period, each
with the legs from it on: its PWM and its commutation, timed within the period as firmware
times them.

With ``control.position = "c"`` the stage senses the position itself (a sensorless drive in
C, from the terminal voltages, that starts the motor itself: the drive runs no start-up for
it). It reports its angle and speed estimates, which the shared timer array
(:mod:`bldcsim.control.timer`, ``SENSED_ANGLE``, ``SENSED_SPEED``) hands to the ``c`` source;
the speed loop runs on that speed from the first period it is known. With
``control.position = "sensor"`` the stage is given the sensor's angle and speed.

The part's state is one float64 array: the inputs' slots, the outputs' slots, then the
controller's opaque state (:mod:`bldcsim.c.parts`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.c.calls import call_step
from bldcsim.c.library import COMMUTATION_ENTRY_POINTS
from bldcsim.c.parts import initialised_state, open_library
from bldcsim.config import ConfigError, CSettings, MotorSettings, Settings
from bldcsim.control.dtc import VECTOR_LEGS, sector_from_angle
from bldcsim.control.parts import Part, PositionEstimate, controller_parts, register
from bldcsim.control.timer import SENSED_ANGLE, SENSED_SPEED

INPUTS_SLOT = 0  # bldcsim_commutation_inputs: 13 doubles
(ANGLE_IN, SPEED_IN, CURRENTS_IN, MEANS_IN, SAMPLES_IN, DC_IN, TORQUE_REF_IN) = (
    0, 1, 2, 5, 8, 11, 12)
OUTPUTS_SLOT = 13  # bldcsim_commutation_outputs: 18 doubles
(LEGS_OUT, EDGES_OUT, LATER_LEGS_OUT, TORQUE_OUT, ANGLE_OUT, SPEED_OUT) = (0, 3, 6, 15, 16, 17)
STATE_SLOT = 32  # the controller's own state, 16-byte aligned
WHAT = "commutation stage"
SOURCES = ("c", "sensor")
"""The position sources a C stage runs on: its own sensing, or a position sensor."""


class CStageParams(NamedTuple):
    """The entry point's address and the controller's state after ``bldcsim_init``."""

    step_address: int
    initial_state: np.ndarray  # float64, the slots above then the controller's state


def build_c_stage(settings: Settings, nominal: MotorSettings) -> CStageParams:
    """Open the library and run its ``bldcsim_init``.

    Raises
    ------
    ConfigError
        If the position source is not one the stage runs on (:data:`SOURCES`), or the library
        is refused (:func:`bldcsim.c.parts.open_library`) or its ``bldcsim_init`` fails.
    """
    source = controller_parts(settings)["position"]
    if source not in SOURCES:
        raise ConfigError(
            f"control.position: the C commutation stage runs on the position it senses itself "
            f"('c') or on a position sensor ('sensor'), not on {source!r}")
    library = open_library(settings, "control.commutation", WHAT, COMMUTATION_ENTRY_POINTS)
    state = initialised_state(library, settings, nominal, STATE_SLOT, WHAT)
    return CStageParams(library.address("bldcsim_commutation_step"), state)


def new_c_stage_state(params: CStageParams, signals: np.ndarray) -> np.ndarray:
    """The state ``bldcsim_init`` left, copied for this run."""
    return params.initial_state.copy()


@njit(cache=True)
def c_stage_step(params, state, theta_e, speed, meas, torque_ref, legs_out, later_legs_out,
                 timer):
    """The C stage's period: its legs and edges, checked; its estimates into the timer;
    ``(vector, sector, T̂e, edge, edge, edge)``."""
    state[INPUTS_SLOT + ANGLE_IN] = theta_e
    state[INPUTS_SLOT + SPEED_IN] = speed
    for x in range(3):
        state[INPUTS_SLOT + CURRENTS_IN + x] = meas.currents[x]
        state[INPUTS_SLOT + MEANS_IN + x] = meas.terminal_voltages[x]
        state[INPUTS_SLOT + SAMPLES_IN + x] = meas.terminal_samples[x]
    state[INPUTS_SLOT + DC_IN] = meas.dc_voltage
    state[INPUTS_SLOT + TORQUE_REF_IN] = torque_ref
    status = call_step(params.step_address, state, STATE_SLOT, INPUTS_SLOT, OUTPUTS_SLOT)
    if status != 0:
        raise ConfigError("control.c: the commutation stage's bldcsim_commutation_step "
                          "returned an error (a code other than 0)")
    out = OUTPUTS_SLOT
    _legs(state, out + LEGS_OUT, legs_out)
    edges = (state[out + EDGES_OUT], state[out + EDGES_OUT + 1], state[out + EDGES_OUT + 2])
    before = 0.0
    for j in range(3):
        edge = edges[j]
        if not (before <= edge <= 1.0):
            raise ConfigError("control.c: the commutation stage gave edge shares that are not "
                              "in [0, 1] in increasing order (1: an edge not used)")
        before = edge
        if edge < 1.0:
            _legs(state, out + LATER_LEGS_OUT + 3 * j, later_legs_out[j])
    angle, sensed_speed = state[out + ANGLE_OUT], state[out + SPEED_OUT]
    timer[SENSED_ANGLE] = angle
    timer[SENSED_SPEED] = sensed_speed
    if math.isnan(angle):
        angle = theta_e
    sector = 0 if math.isnan(angle) else sector_from_angle(angle)
    return (_vector(legs_out), sector, state[out + TORQUE_OUT], edges[0], edges[1],
            edges[2])


@njit(cache=True)
def _legs(state, slot: int, legs) -> None:
    """The three legs at ``slot``, each −1, 0 or +1."""
    for x in range(3):
        value = state[slot + x]
        if not (value == -1.0 or value == 0.0 or value == 1.0):
            raise ConfigError("control.c: the commutation stage set a leg to a value other "
                              "than -1, 0 or +1")
        legs[x] = int(value)


@njit(cache=True)
def _vector(legs) -> int:
    """The two-phase voltage vector the legs apply (1 … 6), 0 if none."""
    for vector in range(1, 7):
        if (legs[0] == VECTOR_LEGS[vector - 1, 0] and legs[1] == VECTOR_LEGS[vector - 1, 1]
                and legs[2] == VECTOR_LEGS[vector - 1, 2]):
            return vector
    return 0


def always(settings: Settings) -> bool:
    """The C stage may read the terminals sampled at the instant, on any position source."""
    return True


C_STAGE = register(Part(
    kind="commutation", name="c", params_type=CStageParams, build=build_c_stage,
    new_state=new_c_stage_state, functions={"step": c_stage_step}, samples_terminals=always,
    settings=CSettings,
))


class CSensedParams(NamedTuple):
    """The ``c`` position source has no settings of its own."""

    unused: float


def build_c_sensed(settings: Settings, nominal: MotorSettings) -> CSensedParams:
    """Checked against the commutation stage.

    Raises
    ------
    ConfigError
        If the commutation stage is not the C one, the only one that senses the position.
    """
    if settings.control.commutation != "c":
        raise ConfigError(
            f"control.position: 'c' is the position the C commutation stage senses itself; "
            f"set control.commutation = 'c' (got {settings.control.commutation!r})")
    return CSensedParams(0.0)


def new_c_sensed_state(params: CSensedParams, signals: np.ndarray) -> np.ndarray:
    """Nothing to remember: the estimate is the stage's."""
    return np.zeros(1)


@njit(cache=True)
def c_sensed_estimate(params, tables, state, k, meas, last_legs, aligning, mode, direction,
                      signals, timer):
    """The angle and speed the C stage sensed in the last period (NaN: none yet)."""
    theta_e, speed = timer[SENSED_ANGLE], timer[SENSED_SPEED]
    valid = not (math.isnan(theta_e) or math.isnan(speed))
    sense = 0.0 if not valid or speed == 0.0 else math.copysign(1.0, speed)
    return PositionEstimate(theta_e, speed, sense, valid, math.nan, math.nan, math.nan,
                            math.nan)


def no_position_sensor(settings: Settings) -> None:
    """The C stage reads the terminals: the drive measures no position for it."""
    return None


C_SENSED = register(Part(
    kind="position", name="c", params_type=CSensedParams, build=build_c_sensed,
    new_state=new_c_sensed_state, functions={"estimate": c_sensed_estimate},
    front_end=no_position_sensor,
))
