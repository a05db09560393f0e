"""The sensorless drive's control period, as its supervisor runs it
(:mod:`bldcsim.control.supervisor`): the start-up (the detection or the alignment, then the
go), the running drive on its position source, and the supervision that hands back, coasts,
catches and trips (Theory, "Start-up from standstill", "The drive's protections").

Each change of mode is an event of the supervisor's table; the start-up's own steps are in
:mod:`bldcsim.control.startup`, the loss-of-sync detection in
:mod:`bldcsim.control.loss_of_sync`, the parameters of both in
:mod:`bldcsim.control.supervisor_design`.
"""

import math

from numba import njit

from bldcsim.control import loss_of_sync as ls
from bldcsim.control import startup as su
from bldcsim.control import supervisor as sv
from bldcsim.control.parts import (
    commutation_step,
    position_catch,
    position_correct,
    position_estimate,
    position_locked,
    position_lost,
    position_start,
    position_stop,
    shaft_estimates,
    shaft_restart,
    speed_law_reset,
)
from bldcsim.control.protection import PROTECTION_NONE, open_all_legs
from bldcsim.control.speed_loop import (
    Loop,
    accumulate_for_shaft,
    bounded_shaft_estimates,
    report,
    speed_loop_step,
    speed_reference,
)
from bldcsim.control.supervisor import (
    ALIGN_FIRST,
    ALIGN_SECOND,
    COASTING,
    DETECTING,
    GO,
    RUNNING,
    TRIPPED,
    WAITING,
    transition,
)
from bldcsim.control.torque import torque_estimate
from bldcsim.inlining import INLINE
from bldcsim.signals import Signal


@njit(cache=True, inline=INLINE)
def sensorless_step(k, meas, params, tables, state, legs_out) -> tuple[float, float, float]:
    """Start-up, then run on the position source; hand back, coast and catch.

    The start-up takes its direction from the speed reference now (:func:`su.follow_reference`);
    running, the drive hands back to it once it has braked below the hand-over speed for a
    reference that is below that speed or of the other sign. A loss of synchronism while
    running makes the drive coast, then catch the rotor or hand back (:func:`_after_coast`).
    """
    t = k * params.control_period
    tc = params.control_period
    startup = params.startup
    loop_state, startup_state, signals = state.speed_loop, state.startup, state.signals
    loop = loop_state.floats
    sync = state.loss_of_sync
    # The source identifies the machine while the alignment's open-loop pattern drives it.
    aligning = (startup_state.ints[su.Ints.MODE] == ALIGN_FIRST
                or startup_state.ints[su.Ints.MODE] == ALIGN_SECOND)
    if startup_state.ints[su.Ints.MODE] != RUNNING:
        su.follow_reference(startup_state, su.demanded_direction(
            speed_reference(t, params, tables), startup.handover_speed))
    mode = startup_state.ints[su.Ints.MODE]
    direction = startup_state.ints[su.Ints.DIRECTION]
    estimate = position_estimate(params.position, tables, state.position, k, meas,
                                 state.last_legs, aligning, mode, direction, signals,
                                 state.timer)
    theta_e = estimate.theta_e
    protection = _protection(startup_state, sync)  # of this period's mode, like the record's
    inertia, damping, _, scale = bounded_shaft_estimates(params, state.shaft)
    load = estimate.load_torque
    first, second, third = 1.0, 1.0, 1.0
    if mode == RUNNING:
        if k % params.speed_steps == 0:
            speed_loop_step(t, params, tables, loop_state, state.speed_law, True, inertia,
                            damping, load, signals)
        vector, sector, torque_est, first, second, third = commutation_step(
            params.commutation, state.commutation, theta_e, estimate.speed, meas,
            loop[Loop.TORQUE_REF], legs_out, state.later_legs, state.timer)
        speed, emf_speed = position_correct(params.position, state.position, estimate,
                                            torque_est, inertia, damping,
                                            startup.handover_speed)
        loop[Loop.SPEED_EST] = speed
        if (su.demanded_direction(loop[Loop.SPEED_REF], startup.handover_speed) != direction
                and abs(speed) < startup.handover_speed):
            _hand_back(params, state)
        elif params.loss_of_sync.enabled:
            inconsistent = ls.sync_lost(sync, loop[Loop.TORQUE_REF], torque_est, speed, emf_speed,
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
            speed_loop_step(t, params, tables, loop_state, state.speed_law, False, inertia,
                            damping, load, signals)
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
            if startup_state.ints[su.Ints.DETECTED] != 0:
                signals[Signal.ANGLE_DETECTED] = startup_state.floats[su.Floats.DETECTED_ANGLE]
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
        loop[Loop.TORQUE_REF] = 0.0
        if k % params.speed_steps == 0:
            speed_loop_step(t, params, tables, loop_state, state.speed_law, False, inertia,
                            damping, load, signals)
    running = mode == RUNNING
    accumulate_for_shaft(k, params, loop_state, state.shaft, torque_est, estimate.speed_emf,
                         theta_e, estimate.emf, running,
                         running and position_locked(params.position, state.position,
                                                     direction))
    # Identified as of the end of the period (this period's update may have started it), the
    # values the period ran with.
    identified = shaft_estimates(params.shaft, state.shaft)[2]
    report(signals, vector, sector, theta_e, torque_est, loop_state, mode, protection)
    signals[Signal.SYNC_LOSS] = sync.ints[ls.Ints.CAUSE]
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
    state.speed_loop.floats[Loop.TORQUE_REF] = direction * startup.go_torque
    angle, speed_e = su.go_angle(state.startup, direction, startup.go_acceleration,
                                 startup.go_top_speed, params.control_period)
    # The fixed go's sense is the commanded direction's (a speed of ±1 rad/s).
    speed = direction * max(speed_e / params.motor.pole_pairs, 1.0)
    vector, sector, torque_est, first, second, third = commutation_step(
        params.commutation, state.commutation, angle, speed, meas,
        state.speed_loop.floats[Loop.TORQUE_REF], legs_out, state.later_legs, state.timer)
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
    startup, startup_state = params.startup, state.startup
    loop = state.speed_loop.floats
    theta_e, speed = estimate.theta_e, estimate.speed
    if startup_state.ints[su.Ints.SOURCE_STARTED] == 0:
        startup_state.ints[su.Ints.SOURCE_STARTED] = 1
        position_start(params.position, state.position,
                       su.GO_ANGLE_RAD - direction * su.PARK_OFFSET_RAD + startup.park_shift,
                       0.0)
        theta_e, speed = su.GO_ANGLE_RAD, 0.0  # Θ1 this period
    loop[Loop.TORQUE_REF] = direction * startup.start_torque
    vector, sector, torque_est, first, second, third = commutation_step(
        params.commutation, state.commutation, theta_e, speed, meas, loop[Loop.TORQUE_REF],
        legs_out, state.later_legs, state.timer)
    handover = position_locked(params.position, state.position, direction)
    if position_lost(params.position, state.position):
        position_stop(params.position, state.position)
        su.retry(startup_state, startup.retries)
    return vector, sector, torque_est, first, second, third, handover


@njit(cache=True, inline=INLINE)
def _hand_back(params, state) -> None:
    """From running back to the start-up, which begins again in the reference's direction.

    The position source stops tracking (the record shows no estimate during a start-up, as at
    power-up) and the shaft estimator waits for the lock again; the hand-over itself restarts
    the source and the speed law.
    """
    transition(state.startup.ints, su.Ints.MODE, sv.HANDED_BACK)
    position_stop(params.position, state.position)
    shaft_restart(params.shaft, state.shaft)
    state.speed_loop.floats[Loop.SPEED_EST] = 0.0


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
        transition(state.startup.ints, su.Ints.MODE, sv.SYNC_LOST)
    else:
        transition(state.startup.ints, su.Ints.MODE, sv.SYNC_LOST_FOR_GOOD)
    position_stop(params.position, state.position)
    state.speed_loop.floats[Loop.SPEED_EST] = 0.0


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
    speed = state.loss_of_sync.floats[ls.Floats.CATCH_SPEED]
    if (speed <= params.startup.handover_speed or sense == 0.0
            or sense != state.startup.ints[su.Ints.DIRECTION]):
        _hand_back(params, state)
        return
    speed = sense * speed
    position_catch(params.position, tables, state.position, sense, speed)
    shaft_restart(params.shaft, state.shaft)
    state.speed_loop.floats[Loop.SPEED_EST] = speed
    speed_law_reset(params.speed_law, state.speed_law, speed, state.signals)
    ls.restart_detection(state.loss_of_sync)
    transition(state.startup.ints, su.Ints.MODE, sv.CAUGHT)
