"""The drive's controller: one step per control period, composed of its parts.

:func:`controller_step` is a function of the measurements, the controller's own parameters and
tables and its own state only; it has no access to the plant (Theory, "The controller sees only
measurements"). It runs the parts chosen by the settings (:mod:`bldcsim.control.parts`):
the position source, the speed law and the commutation stage, with the speed loop
(:mod:`bldcsim.control.speed_loop`) between them. With a sensorless source the period is the
supervisor's (:mod:`bldcsim.control.sensorless_period`): the start-up, the running drive and its
watch for a loss of synchronism, each change of mode one of the transitions of
:mod:`bldcsim.control.supervisor`; the shaft estimator identifies J and B for the speed law and
the source's speed observer.

The helpers take the state arrays and the parameters they use rather than the whole records:
where the loop counts references (a part that may create arrays, :mod:`bldcsim.engine`), every
array of a record handed on is counted, and at every control period that cost more than the
arithmetic.
"""

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from bldcsim.control import loss_of_sync as ls
from bldcsim.control import startup as su
from bldcsim.control import supervisor as sv
from bldcsim.control.parts import (
    commutation_step,
    is_sensorless,
    part_of,
    part_of_record_type,
    position_estimate,
    speed_law_reset,
)
from bldcsim.control.protection import PROTECTION_NONE
from bldcsim.control.sensorless_period import sensorless_step
from bldcsim.control.speed_loop import (
    Loop,
    LoopInts,
    SpeedLoopState,
    new_speed_loop_state,
    report,
    speed_loop_step,
)
from bldcsim.control.supervisor import OWN_START, RUNNING, WAITING, transition
from bldcsim.control.timer import new_timer
from bldcsim.inlining import INLINE
from bldcsim.params import ControllerParams, ControllerTables
from bldcsim.signals import Measurements, Signal, new_signal_array

MAX_EDGES = 3  # edges a commutation stage may put within a control period


class ControllerState(NamedTuple):
    """Mutable state of the controller: its parts' and its own."""

    commutation: Any  # the commutation stage's state
    position: Any  # the position source's state
    speed_law: Any  # the speed law's state
    speed_loop: SpeedLoopState
    shaft: Any  # the shaft estimator's state
    startup: su.StartupState  # the start-up's and the supervisor's
    loss_of_sync: ls.LossOfSyncState
    last_legs: np.ndarray  # (3,) int, legs commanded for the end of the previous period (after
    # its last edge: a commutation within it included)
    later_legs: np.ndarray  # (MAX_EDGES, 3) int, legs from each of the commutation's edges on
    timer: np.ndarray  # the commutation timer (bldcsim.control.timer)
    signals: np.ndarray  # what the drive reports, indexed by bldcsim.signals.Signal


def new_controller_state(params: ControllerParams) -> ControllerState:
    """Controller state at power-up: every part at rest, the signals NaN until written; the
    supervisor waiting for a reference (sensorless), starting on its source (a source that
    starts the motor itself) or running (on a sensor)."""
    signals = new_signal_array()
    source = part_of(params.position)
    first_mode = (WAITING if source.sensorless
                  else OWN_START if source.front_end is not None else RUNNING)
    return ControllerState(
        part_of(params.commutation).new_state(params.commutation, signals),
        part_of(params.position).new_state(params.position, signals),
        part_of(params.speed_law).new_state(params.speed_law, signals),
        new_speed_loop_state(),
        part_of(params.shaft).new_state(params.shaft, signals),
        su.new_startup_state(params.startup.detect, first_mode), ls.new_loss_of_sync_state(),
        np.zeros(3, np.int64), np.zeros((MAX_EDGES, 3), np.int64), new_timer(), signals,
    )


@njit(cache=True, inline=INLINE)
def controller_step(
    k: int, meas: Measurements, params: ControllerParams, tables: ControllerTables,
    state: ControllerState, legs_out
) -> tuple[float, float, float]:
    """Run the controller at control instant ``k``; write the leg commands into ``legs_out``
    and the drive's signals into ``state.signals``.

    Returns
    -------
    (first_edge, second_edge, third_edge) : tuple of float
        The shares of the period from which the rows of ``state.later_legs`` apply (1.0: none).
    """
    edges = _period(k, meas, params, tables, state, legs_out)
    # The legs in force at the period's end: those of its last edge, if it has one.
    last = -1
    for j in range(MAX_EDGES):
        if edges[j] < 1.0:
            last = j
    last_legs = state.last_legs
    for x in range(3):
        last_legs[x] = legs_out[x] if last < 0 else state.later_legs[last, x]
    return edges


def _period(k, meas, params, tables, state, legs_out) -> tuple[float, float, float]:
    """The sensorless or the sensored period, by the position source (uncompiled runs)."""
    if is_sensorless(params.position):
        return sensorless_step(k, meas, params, tables, state, legs_out)
    starts_itself = part_of(params.position).front_end is not None
    return _sensored_step(k, meas, params, tables, state, legs_out, starts_itself)


@overload(_period, inline=INLINE)
def _period_compiled(k, meas, params, tables, state, legs_out):
    """Compiled, the choice is made once, from the position source's record type."""
    part = part_of_record_type(params.types[params.fields.index("position")])
    if part is None:
        return None
    if part.sensorless:
        def impl(k, meas, params, tables, state, legs_out):
            return sensorless_step(k, meas, params, tables, state, legs_out)
        return impl
    starts_itself = part.front_end is not None

    def impl_sensored(k, meas, params, tables, state, legs_out):
        return _sensored_step(k, meas, params, tables, state, legs_out, starts_itself)
    return impl_sensored


@njit(cache=True, inline=INLINE)
def _sensored_step(k, meas, params, tables, state, legs_out,
                   starts_itself) -> tuple[float, float, float]:
    """Position and speed from the sensor, then the speed loop and the commutation.

    A source with a front end of its own (``starts_itself``) starts the motor itself: until
    its estimate is valid (again, after a restart of its own) the record's mode is
    ``OWN_START``, not ``RUNNING``, the torque reference 0, and the speed law starts afresh
    from the speed it then gives."""
    t = k * params.control_period
    loop_state, signals = state.speed_loop, state.signals
    loop = loop_state.floats
    estimate = position_estimate(params.position, tables, state.position, k, meas,
                                 state.last_legs, False, RUNNING, 1, signals, state.timer)
    loop[Loop.SPEED_EST] = estimate.speed
    if starts_itself and not estimate.valid:
        loop_state.ints[LoopInts.SPEED_VALID] = 0
        loop[Loop.TORQUE_REF] = 0.0
    if k % params.speed_steps == 0:
        # The speed loop starts once a speed is known (with the encoder: at the second
        # speed instant), the speed law from that speed.
        valid = not math.isnan(loop[Loop.SPEED_EST])
        if valid and loop_state.ints[LoopInts.SPEED_VALID] == 0:
            loop_state.ints[LoopInts.SPEED_VALID] = 1
            speed_law_reset(params.speed_law, state.speed_law, loop[Loop.SPEED_EST], signals)
        speed_loop_step(t, params, tables, loop_state, state.speed_law, valid, params.motor.inertia,
                        params.motor.damping, 0.0, signals)
    vector, sector, torque_est, first, second, third = commutation_step(
        params.commutation, state.commutation, estimate.theta_e, estimate.speed, meas,
        loop[Loop.TORQUE_REF], legs_out, state.later_legs, state.timer)
    if starts_itself:
        _follow_own_start(state.startup, estimate.valid)
    report(signals, vector, sector, estimate.theta_e, torque_est, loop_state,
           state.startup.ints[su.Ints.MODE], PROTECTION_NONE)
    signals[Signal.SPEED_EMF_RPM] = math.nan
    signals[Signal.INERTIA_EST] = math.nan
    signals[Signal.DAMPING_EST] = math.nan
    signals[Signal.LOAD_TORQUE_EST] = math.nan
    return first, second, third


@njit(cache=True, inline=INLINE)
def _follow_own_start(startup_state, valid: bool) -> None:
    """A source that starts the motor itself runs once its estimate is valid and starts again
    once it is not."""
    starting = startup_state.ints[su.Ints.MODE] == OWN_START
    if valid and starting:
        transition(startup_state.ints, su.Ints.MODE, sv.OWN_ESTIMATE_VALID)
    elif not valid and not starting:
        transition(startup_state.ints, su.Ints.MODE, sv.OWN_ESTIMATE_LOST)


