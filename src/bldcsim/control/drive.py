"""The drive's controller: one step per control period, composed of its parts.

:func:`controller_step` is a function of the measurements, the controller's own parameters and
tables and its own state only; it has no access to the plant (Theory, "The controller sees only
measurements"). It runs the parts chosen by the settings (:mod:`bldcsim.control.parts`):
the position source, the speed law and the commutation stage. With a sensorless source the
drive also runs the start-up (:mod:`bldcsim.control.startup`) and watches for a loss of
synchronism (:mod:`bldcsim.control.loss_of_sync`), and its shaft estimator identifies J and B
for the speed law and the source's speed observer.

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
    position_catch,
    position_correct,
    position_estimate,
    position_locked,
    position_lost,
    position_start,
    position_stop,
    shaft_estimates,
    shaft_restart,
    shaft_update,
    speed_law_reset,
    speed_law_step,
)
from bldcsim.control.protection import PROTECTION_NONE, open_all_legs
from bldcsim.control.supervisor import (
    ALIGN_FIRST,
    ALIGN_SECOND,
    COASTING,
    DETECTING,
    GO,
    OWN_START,
    RUNNING,
    TRIPPED,
    WAITING,
    transition,
)
from bldcsim.control.timer import new_timer
from bldcsim.control.torque import torque_estimate
from bldcsim.emf_shapes import wrap_angle
from bldcsim.inlining import INLINE
from bldcsim.params import ControllerParams, ControllerTables
from bldcsim.profiles import profile_value
from bldcsim.signals import Measurements, Signal, new_signal_array

MAX_EDGES = 3  # edges a commutation stage may put within a control period

# Layout of the speed-loop state array.
(TORQUE_REF, SPEED_REF, SPEED_EST, TORQUE_SUM, SPEED_SUM, SAMPLES, SPEED_VALID, ANGLE_PREV,
 ANGLE_PROGRESS) = range(9)


class ControllerState(NamedTuple):
    """Mutable state of the controller: its parts' and its own."""

    commutation: Any  # the commutation stage's state
    position: Any  # the position source's state
    speed_law: Any  # the speed law's state
    speed_loop: np.ndarray  # TORQUE_REF … ANGLE_PROGRESS
    shaft: Any  # the shaft estimator's state
    startup: np.ndarray  # see bldcsim.control.startup
    loss_of_sync: np.ndarray  # see bldcsim.control.loss_of_sync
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
        np.zeros(9),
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
        return _sensorless_step(k, meas, params, tables, state, legs_out)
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
            return _sensorless_step(k, meas, params, tables, state, legs_out)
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
    loop, signals = state.speed_loop, state.signals
    estimate = position_estimate(params.position, tables, state.position, k, meas,
                                 state.last_legs, False, RUNNING, 1, signals, state.timer)
    loop[SPEED_EST] = estimate.speed
    if starts_itself and not estimate.valid:
        loop[SPEED_VALID] = 0.0
        loop[TORQUE_REF] = 0.0
    if k % params.speed_steps == 0:
        # The speed loop starts once a speed is known (with the encoder: at the second
        # speed instant), the speed law from that speed.
        valid = not math.isnan(loop[SPEED_EST])
        if valid and loop[SPEED_VALID] == 0.0:
            loop[SPEED_VALID] = 1.0
            speed_law_reset(params.speed_law, state.speed_law, loop[SPEED_EST], signals)
        _speed_loop(t, params, tables, loop, state.speed_law, valid, params.motor.inertia,
                    params.motor.damping, 0.0, signals)
    vector, sector, torque_est, first, second, third = commutation_step(
        params.commutation, state.commutation, estimate.theta_e, estimate.speed, meas,
        loop[TORQUE_REF], legs_out, state.later_legs, state.timer)
    if starts_itself:
        _follow_own_start(state.startup, estimate.valid)
    _report(signals, vector, sector, estimate.theta_e, torque_est, loop,
            int(state.startup[su.MODE]), PROTECTION_NONE)
    signals[Signal.SPEED_EMF_RPM] = math.nan
    signals[Signal.INERTIA_EST] = math.nan
    signals[Signal.DAMPING_EST] = math.nan
    signals[Signal.LOAD_TORQUE_EST] = math.nan
    return first, second, third


@njit(cache=True, inline=INLINE)
def _follow_own_start(startup_state, valid: bool) -> None:
    """A source that starts the motor itself runs once its estimate is valid and starts again
    once it is not."""
    starting = startup_state[su.MODE] == OWN_START
    if valid and starting:
        transition(startup_state, su.MODE, sv.OWN_ESTIMATE_VALID)
    elif not valid and not starting:
        transition(startup_state, su.MODE, sv.OWN_ESTIMATE_LOST)


@njit(cache=True, inline=INLINE)
def _sensorless_step(k, meas, params, tables, state, legs_out) -> tuple[float, float, float]:
    """Start-up, then run on the position source; hand back, coast and catch.

    The start-up takes its direction from the speed reference now (:func:`su.follow_reference`);
    running, the drive hands back to it once it has braked below the hand-over speed for a
    reference that is below that speed or of the other sign. A loss of synchronism while
    running makes the drive coast, then catch the rotor or hand back (:func:`_after_coast`).
    """
    t = k * params.control_period
    tc = params.control_period
    startup = params.startup
    loop, startup_state, signals = state.speed_loop, state.startup, state.signals
    sync = state.loss_of_sync
    # The source identifies the machine while the alignment's open-loop pattern drives it.
    aligning = (startup_state[su.MODE] == ALIGN_FIRST
                or startup_state[su.MODE] == ALIGN_SECOND)
    if startup_state[su.MODE] != RUNNING:
        su.follow_reference(startup_state, su.demanded_direction(
            _reference(t, params, tables), startup.handover_speed))
    mode = int(startup_state[su.MODE])
    direction = int(startup_state[su.DIRECTION])
    estimate = position_estimate(params.position, tables, state.position, k, meas,
                                 state.last_legs, aligning, mode, direction, signals,
                                 state.timer)
    theta_e = estimate.theta_e
    protection = _protection(startup_state, sync)  # of this period's mode, like the record's
    inertia, damping, _, scale = _shaft_estimates(params, state.shaft)
    load = estimate.load_torque
    first, second, third = 1.0, 1.0, 1.0
    if mode == RUNNING:
        if k % params.speed_steps == 0:
            _speed_loop(t, params, tables, loop, state.speed_law, True, inertia, damping, load,
                        signals)
        vector, sector, torque_est, first, second, third = commutation_step(
            params.commutation, state.commutation, theta_e, estimate.speed, meas,
            loop[TORQUE_REF], legs_out, state.later_legs, state.timer)
        speed, emf_speed = position_correct(params.position, state.position, estimate,
                                            torque_est, inertia, damping,
                                            startup.handover_speed)
        loop[SPEED_EST] = speed
        if (su.demanded_direction(loop[SPEED_REF], startup.handover_speed) != direction
                and abs(speed) < startup.handover_speed):
            _hand_back(params, state)
        elif params.loss_of_sync.enabled:
            inconsistent = ls.sync_lost(sync, loop[TORQUE_REF], torque_est, speed, emf_speed,
                                        params.torque_limit, startup.handover_speed,
                                        params.loss_of_sync.filter_weight,
                                        params.loss_of_sync.detection_steps)
            cause = position_lost(params.position, state.position)
            if cause == ls.SYNC_LOSS_NONE and inconsistent:
                cause = ls.SYNC_LOSS_ESTIMATES
            if cause != ls.SYNC_LOSS_NONE:
                _lose_sync(params, state, legs_out, cause)
                vector, first, second, third = 0, 1.0, 1.0, 1.0
    elif mode == GO:
        if startup.from_rest:
            vector, sector, torque_est, first, second, third, handover = _from_rest(
                meas, params, state, estimate, direction, legs_out)
        else:
            vector, sector, torque_est, first, second, third, handover = _go(
                meas, params, state, estimate, direction, legs_out)
        if k % params.speed_steps == 0:
            _speed_loop(t, params, tables, loop, state.speed_law, False, inertia, damping, load,
                        signals)
        if handover:
            speed = estimate.speed if startup.from_rest else estimate.speed_emf
            if not startup.from_rest:
                position_start(params.position, state.position, theta_e, speed)
            speed_law_reset(params.speed_law, state.speed_law, speed, signals)
            ls.restart_detection(sync)
        su.advance_mode(startup_state, startup.first_steps, startup.second_steps, handover)
        su.supervise(startup_state, startup.timeout_steps, startup.retries)
    else:
        if mode in (WAITING, TRIPPED, COASTING):
            open_all_legs(legs_out)
            vector = 0
            if mode == COASTING and ls.coast(sync, estimate.speed_emf_magnitude,
                                             params.loss_of_sync.coast_steps, tc):
                _after_coast(params, tables, state, estimate.sense)
        elif mode == DETECTING:
            su.detect(startup_state, meas.currents, startup.detection_directions,
                      startup.pulse_steps, startup.pulse_wait_steps, legs_out)
            if startup_state[su.DETECTED] != 0.0:
                signals[Signal.ANGLE_DETECTED] = startup_state[su.DETECTED_ANGLE]
            su.supervise(startup_state, startup.timeout_steps, startup.retries)
            vector = 0
        else:
            vector = su.alignment_legs(
                startup_state, direction, startup.pwm_steps, startup.pwm_on_steps,
                startup.ripple_steps, startup.second_steps, not startup.from_rest, legs_out)
            i_a, i_b, i_c = meas.currents
            still = mode != ALIGN_SECOND or not startup.from_rest or su.rotor_still(
                startup_state, estimate.speed_emf_magnitude, max(abs(i_a), abs(i_b), abs(i_c)),
                startup.still_speed, startup.still_current, startup.still_hold_steps, tc)
            su.advance_mode(startup_state, startup.first_steps, startup.second_steps, False,
                            still)
            su.supervise(startup_state, startup.timeout_steps, startup.retries)
        sector = 0
        # Off the running modes the torque is estimated on the source's angle (the smo's EMF
        # angle: its speed observer rests at zero then).
        motor = params.motor
        torque_est = torque_estimate(theta_e, meas.currents, motor.ke, motor.shape_kind,
                                     motor.half_ramp_rad)
        loop[TORQUE_REF] = 0.0
        if k % params.speed_steps == 0:
            _speed_loop(t, params, tables, loop, state.speed_law, False, inertia, damping, load,
                        signals)
    running = mode == RUNNING
    _accumulate_for_shaft(k, params, loop, state.shaft, torque_est, estimate.speed_emf,
                          theta_e, estimate.emf, running,
                          running and position_locked(params.position, state.position,
                                                      direction))
    # Identified as of the end of the period (this period's update may have started it), the
    # values the period ran with.
    identified = shaft_estimates(params.shaft, state.shaft)[2]
    _report(signals, vector, sector, theta_e, torque_est, loop, mode, protection)
    signals[Signal.SYNC_LOSS] = sync[ls.CAUSE]
    signals[Signal.INERTIA_EST] = scale * inertia if identified else math.nan
    signals[Signal.DAMPING_EST] = scale * damping if identified else math.nan
    signals[Signal.LOAD_TORQUE_EST] = load
    return first, second, third


@njit(cache=True, inline=INLINE)
def _go(meas, params, state, estimate, direction, legs_out):
    """The paper's go: Θ1's torque vector at the go torque until the source sees the EMF (its
    angle ramped where the fixed vector cannot reach the hand-over speed, :func:`su.go_angle`).

    Returns
    -------
    (vector, sector, torque_est, first_edge, second_edge, third_edge, handover)
    """
    startup = params.startup
    state.speed_loop[TORQUE_REF] = direction * startup.go_torque
    angle, speed_e = su.go_angle(state.startup, direction, startup.go_acceleration,
                                 startup.go_top_speed, params.control_period)
    # The fixed go's sense is the commanded direction's (a speed of ±1 rad/s).
    speed = direction * max(speed_e / params.motor.pole_pairs, 1.0)
    vector, sector, torque_est, first, second, third = commutation_step(
        params.commutation, state.commutation, angle, speed, meas,
        state.speed_loop[TORQUE_REF], legs_out, state.later_legs, state.timer)
    handover = su.ready_to_hand_over(state.startup, estimate.emf, estimate.sense, direction,
                                     startup.handover_emf, startup.handover_hold_steps,
                                     params.control_period)
    return vector, sector, torque_est, first, second, third, handover


@njit(cache=True, inline=INLINE)
def _from_rest(meas, params, state, estimate, direction, legs_out):
    """The source started on the parked rotor commutates it at the start's torque until it is
    locked (:mod:`bldcsim.control.startup`); an attempt whose source sees the synchronism lost
    first has failed, and the start-up begins again (a retry, as after its timeout).

    Returns
    -------
    (vector, sector, torque_est, first_edge, second_edge, third_edge, handover)
    """
    startup, startup_state, loop = params.startup, state.startup, state.speed_loop
    theta_e, speed = estimate.theta_e, estimate.speed
    if startup_state[su.SOURCE_STARTED] == 0.0:
        startup_state[su.SOURCE_STARTED] = 1.0
        position_start(params.position, state.position,
                       su.GO_ANGLE_RAD - direction * su.PARK_OFFSET_RAD + startup.park_shift,
                       0.0)
        theta_e, speed = su.GO_ANGLE_RAD, 0.0  # Θ1 this period
    loop[TORQUE_REF] = direction * startup.start_torque
    vector, sector, torque_est, first, second, third = commutation_step(
        params.commutation, state.commutation, theta_e, speed, meas, loop[TORQUE_REF],
        legs_out, state.later_legs, state.timer)
    handover = position_locked(params.position, state.position, direction)
    if position_lost(params.position, state.position):
        position_stop(params.position, state.position)
        su.retry(startup_state, startup.retries)
    return vector, sector, torque_est, first, second, third, handover


@njit(cache=True, inline=INLINE)
def _report(signals, vector, sector, theta_e, torque_est, loop, mode, protection) -> None:
    """The signals every period writes."""
    signals[Signal.VECTOR] = vector
    signals[Signal.SECTOR_EST] = sector
    signals[Signal.THETA_E_EST] = wrap_angle(theta_e)
    signals[Signal.TORQUE_EST] = torque_est
    signals[Signal.TORQUE_REF] = loop[TORQUE_REF]
    signals[Signal.SPEED_REF_RPM] = loop[SPEED_REF]
    signals[Signal.SPEED_EST_RPM] = loop[SPEED_EST]
    signals[Signal.MODE] = mode
    signals[Signal.PROTECTION] = protection


@njit(cache=True, inline=INLINE)
def _hand_back(params, state) -> None:
    """From running back to the start-up, which begins again in the reference's direction.

    The position source stops tracking (the record shows no estimate during a start-up, as at
    power-up) and the shaft estimator waits for the lock again; the hand-over itself restarts
    the source and the speed law.
    """
    transition(state.startup, su.MODE, sv.HANDED_BACK)
    position_stop(params.position, state.position)
    shaft_restart(params.shaft, state.shaft)
    state.speed_loop[SPEED_EST] = 0.0


@njit(cache=True, inline=INLINE)
def _protection(startup_state, sync) -> int:
    """The latched protection code: loss of synchronism, else the start-up supervision's (the
    drive's mode is ``TRIPPED`` for both)."""
    code = ls.protection(sync)
    return code if code != PROTECTION_NONE else su.protection(startup_state)


@njit(cache=True, inline=INLINE)
def _lose_sync(params, state, legs_out, cause: int) -> None:
    """Open every leg: coast, or trip once the retries have been used up; ``cause`` is what saw
    the loss (a ``loss_of_sync.SYNC_LOSS_*`` code, recorded).

    The position source stops tracking, as at a hand-back: its estimate was the wrong one.
    """
    open_all_legs(legs_out)
    if ls.react(state.loss_of_sync, params.loss_of_sync.retries, cause):
        transition(state.startup, su.MODE, sv.SYNC_LOST)
    else:
        transition(state.startup, su.MODE, sv.SYNC_LOST_FOR_GOOD)
    position_stop(params.position, state.position)
    state.speed_loop[SPEED_EST] = 0.0


@njit(cache=True, inline=INLINE)
def _after_coast(params, tables, state, sense: float) -> None:
    """Catch the coasting rotor, or hand back to the start-up if it turns too slowly or
    against the demanded direction.

    With the legs off the currents are zero and the source sees the EMF of the floating
    terminals. Above the hand-over speed, and turning in the demanded direction, the source
    restarts from that EMF in that sense at the coast's low-passed EMF speed, and the speed law
    starts afresh as at a hand-over; the shaft estimator waits for the lock again. A rotor
    turning the other way (a load that overhauls the drive) is not run on in its sense: the
    start-up, whose alignment brakes it, begins again.
    """
    speed = state.loss_of_sync[ls.CATCH_SPEED]
    if (speed <= params.startup.handover_speed or sense == 0.0
            or sense != state.startup[su.DIRECTION]):
        _hand_back(params, state)
        return
    speed = sense * speed
    position_catch(params.position, tables, state.position, sense, speed)
    shaft_restart(params.shaft, state.shaft)
    state.speed_loop[SPEED_EST] = speed
    speed_law_reset(params.speed_law, state.speed_law, speed, state.signals)
    ls.restart_detection(state.loss_of_sync)
    transition(state.startup, su.MODE, sv.CAUGHT)


@njit(cache=True, inline=INLINE)
def _shaft_estimates(params, shaft_state) -> tuple[float, float, bool, float]:
    """``(Ĵ, B̂, identified, scale)``: the shaft estimator's J and B of the drive's model once
    identified (the nominal ones before), and the scale that makes them the motor's own.

    Its values are clipped to ``[J/4, 4·J]`` and ``[0, max(10·B, 0.1 s⁻¹·J)]`` of the nominal
    ones (the second term gives B room when the nominal B is 0): a transient of the estimator
    must not make the speed observer that uses them unstable.
    """
    nominal = params.motor
    inertia, damping, identified, scale = shaft_estimates(params.shaft, shaft_state)
    if not identified:
        return nominal.inertia, nominal.damping, False, 1.0
    if not (math.isfinite(inertia) and math.isfinite(damping)):
        return nominal.inertia, nominal.damping, True, 1.0
    inertia = min(max(inertia, 0.25 * nominal.inertia), 4.0 * nominal.inertia)
    damping = min(max(damping, 0.0), max(10.0 * nominal.damping, 0.1 * nominal.inertia))
    return inertia, damping, True, scale


@njit(cache=True, inline=INLINE)
def _accumulate_for_shaft(k, params, loop, shaft_state, torque_est, speed_emf, theta_e, emf,
                          running: bool, locked: bool) -> None:
    """Average torque and EMF speed over each speed period, take the estimated angle's progress
    over it, then update the shaft estimator.

    The EMF speed ``|ê|/(Ke·|f_αβ|)`` is instantaneous and uses no estimate of J or B; the
    angle's progress gives the period's mean speed unscaled by Ke, as far as the angle is right
    (the first period of a run, or one that takes over from the go's fixed angle, is wrong: the
    estimator starts only once the observer has stayed locked for a while).
    """
    loop[TORQUE_SUM] += torque_est
    loop[SPEED_SUM] += speed_emf
    loop[SAMPLES] += 1.0
    loop[ANGLE_PROGRESS] += wrap_angle(theta_e - loop[ANGLE_PREV] + math.pi) - math.pi
    loop[ANGLE_PREV] = theta_e
    if (k + 1) % params.speed_steps != 0:
        return
    if running:
        speed_angle = loop[ANGLE_PROGRESS] / (params.motor.pole_pairs * loop[SAMPLES]
                                              * params.control_period)
        shaft_update(params.shaft, shaft_state, loop[SPEED_SUM] / loop[SAMPLES], speed_angle,
                     loop[TORQUE_SUM] / loop[SAMPLES], loop[SPEED_REF], loop[SPEED_EST], emf,
                     locked)
    loop[TORQUE_SUM] = 0.0
    loop[SPEED_SUM] = 0.0
    loop[SAMPLES] = 0.0
    loop[ANGLE_PROGRESS] = 0.0


@njit(cache=True, inline=INLINE)
def _speed_loop(t, params, tables, loop, law_state, active: bool, inertia: float,
                damping: float, load: float, signals) -> None:
    """Speed reference at ``t`` and, when ``active``, the speed law's torque reference.

    The law works within what the commutation stage can produce: ``±`` the torque limit, or,
    for a stage that cannot brake, from 0 in the sense of the speed estimate (of the
    reference at standstill).
    """
    loop[SPEED_REF] = _reference(t, params, tables)
    if not active:
        return
    period = params.speed_steps * params.control_period
    limit = params.torque_limit
    low, high = -limit, limit
    if not params.commutation_brakes:
        speed = loop[SPEED_EST]
        if speed > 0.0 or (speed == 0.0 and loop[SPEED_REF] >= 0.0):
            low = 0.0
        else:
            high = 0.0
    loop[TORQUE_REF] = speed_law_step(params.speed_law, law_state, loop[SPEED_REF],
                                      loop[SPEED_EST], load, inertia, damping, low, high,
                                      period, signals)


@njit(cache=True, inline=INLINE)
def _reference(t, params, tables) -> float:
    """The speed reference at ``t``, mechanical rad/s."""
    ref = params.reference
    return profile_value(t, ref.kind, ref.initial_speed, ref.speed, ref.time,
                         ref.ramp_duration, tables.reference_time, tables.reference_speed)
