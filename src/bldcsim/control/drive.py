"""The drive's controller: one step per control period, sensored or sensorless.

:func:`controller_step` is a function of the measurements, the controller's own parameters and
tables and its own state only; it has no access to the plant (architecture: the controller sees
measurements only). Sensorless, it never reads the position sensor either.

The helpers take the state arrays and the parameters they use rather than the whole records:
compiled code reference-counts every array of a record handed on, and at every control period
that cost more than the arithmetic.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.control import emf_position as ep
from bldcsim.control import loss_of_sync as ls
from bldcsim.control import smo
from bldcsim.control import speed_observer as so
from bldcsim.control import startup as su
from bldcsim.control.clarke import clarke
from bldcsim.control.dtc import (
    VECTOR_LEGS,
    sector_from_angle,
    switching_vector,
    torque_hysteresis,
)
from bldcsim.control.mmras import (
    MODEL_SPEED,
    THETA1,
    THETA2,
    mmras_step,
    new_mmras_state,
    start_model,
)
from bldcsim.control.position import encoder_speed, hall_position, new_position_state
from bldcsim.control.protection import PROTECTION_NONE, open_all_legs
from bldcsim.control.rls import STARTED, new_rls_state, rls_estimates, rls_restart, rls_update
from bldcsim.control.speed_pi import pi_step
from bldcsim.model.backemf import phase_shapes
from bldcsim.model.sensors import Measurements
from bldcsim.params import (
    POSITION_ENCODER,
    POSITION_HALL,
    SPEED_MMRAS,
    ControllerParams,
    ControllerTables,
)
from bldcsim.profiles import profile_value

# Layout of the speed-loop state array.
INTEGRAL, TORQUE_REF, SPEED_REF, SPEED_EST, TORQUE_SUM, SPEED_SUM, SAMPLES, SPEED_VALID = (
    range(8))


class ControllerState(NamedTuple):
    """Mutable state of the controller, one small array per component."""

    increasing: np.ndarray  # (1,) hysteresis memory: 1 = TI, 0 = TD
    speed_loop: np.ndarray  # INTEGRAL … SPEED_VALID
    position: np.ndarray  # sensored position decoding, see bldcsim.control.position
    smo: np.ndarray  # see bldcsim.control.smo
    emf_position: np.ndarray  # see bldcsim.control.emf_position
    speed_observer: np.ndarray  # see bldcsim.control.speed_observer
    rls: np.ndarray  # see bldcsim.control.rls
    startup: np.ndarray  # see bldcsim.control.startup
    mmras: np.ndarray  # see bldcsim.control.mmras
    last_legs: np.ndarray  # (3,) int, legs commanded in the previous period
    loss_of_sync: np.ndarray  # see bldcsim.control.loss_of_sync


class ControllerOutputs(NamedTuple):
    """What the controller reports for the record (never fed back to the plant)."""

    vector: int  # 1…6, 0 for the zero state of the alignment PWM
    sector: int
    theta_e: float  # rad, the controller's angle
    torque_est: float  # N·m
    torque_ref: float  # N·m
    speed_ref: float  # mechanical rad/s
    speed_est: float  # mechanical rad/s, what the speed loop uses
    speed_emf: float  # mechanical rad/s, from |ê| (sensorless; NaN sensored)
    e_alpha: float  # V, estimated
    e_beta: float  # V, estimated
    inertia: float  # kg·m², identified by the RLS (NaN until it runs)
    damping: float  # N·m·s/rad, identified by the RLS (NaN until it runs)
    load_torque: float  # N·m, estimated
    mode: int  # start-up mode (startup.RUNNING once running, WAITING, TRIPPED)
    model_speed: float  # mechanical rad/s, the MMRAS reference model's output (NaN for PI)
    theta1: float  # MMRAS θ₁ (NaN for PI)
    theta2: float  # MMRAS θ₂ (NaN for PI)
    protection: int  # why the drive tripped (bldcsim.control.protection codes)
    inductance: float  # H, the observer's L̂_s (NaN sensored)


def new_controller_state(params: ControllerParams) -> ControllerState:
    """Controller state at power-up: TI, zero integrator, observers at rest."""
    return ControllerState(
        np.ones(1), np.zeros(8), new_position_state(),
        smo.new_smo_state(params.observer.inductance_s),
        ep.new_emf_position_state(), so.new_speed_observer_state(),
        new_rls_state(params.inertia, params.damping, params.torque_limit,
                      params.rls.output_noise),
        su.new_startup_state(), new_mmras_state(params.mmras), np.zeros(3, np.int64),
        ls.new_loss_of_sync_state(),
    )


@njit(cache=True, inline="always")
def controller_step(
    k: int, meas: Measurements, params: ControllerParams, tables: ControllerTables,
    state: ControllerState, legs_out
) -> ControllerOutputs:
    """Run the controller at control instant ``k`` and write the leg commands."""
    if params.sensorless:
        out = _sensorless_step(k, meas, params, tables, state, legs_out)
    else:
        out = _sensored_step(k, meas, params, tables, state, legs_out)
    last_legs = state.last_legs
    for x in range(3):
        last_legs[x] = legs_out[x]
    return out


@njit(cache=True, inline="always")
def _sensored_step(k, meas, params, tables, state, legs_out) -> ControllerOutputs:
    """Position and speed from the encoder or the Hall sensors, then the speed loop and DTC."""
    t = k * params.control_period
    p = params.pole_pairs
    loop, position, mmras = state.speed_loop, state.position, state.mmras
    speed_instant = k % params.speed_steps == 0
    if params.position_kind == POSITION_ENCODER:
        theta_e = p * meas.encoder_angle_m
        if speed_instant:
            period = params.speed_steps * params.control_period
            loop[SPEED_EST] = encoder_speed(position, meas.encoder_angle_m, period)
    elif params.position_kind == POSITION_HALL:
        theta_e, omega_e = hall_position(position, meas.hall_state, t)
        loop[SPEED_EST] = omega_e / p
    else:
        theta_e = math.nan
    if speed_instant:
        # The speed loop starts once a speed is known (with the encoder: at the second
        # speed instant), the reference model of the MMRAS from that speed.
        valid = not math.isnan(loop[SPEED_EST])
        if valid and loop[SPEED_VALID] == 0.0:
            loop[SPEED_VALID] = 1.0
            start_model(mmras, loop[SPEED_EST], params.mmras)
        _speed_loop(t, params, tables, loop, mmras, valid, params.inertia, params.damping,
                    0.0)
    vector, sector, torque_est = _dtc(theta_e, meas.currents, loop[TORQUE_REF], params,
                                      state.increasing, legs_out)
    model_speed, theta1, theta2 = _mmras_outputs(params.speed_controller, mmras)
    return ControllerOutputs(vector, sector, theta_e, torque_est, loop[TORQUE_REF],
                             loop[SPEED_REF], loop[SPEED_EST], math.nan, math.nan, math.nan,
                             math.nan, math.nan, math.nan, su.RUNNING, model_speed, theta1,
                             theta2, PROTECTION_NONE, math.nan)


@njit(cache=True, inline="always")
def _sensorless_step(k, meas, params, tables, state, legs_out) -> ControllerOutputs:
    """Observer, EMF position and speed, RLS and speed observer; start-up, then run.

    The start-up takes its direction from the speed reference now (:func:`su.follow_reference`);
    running, the drive hands back to it once it has braked below the hand-over speed for a
    reference that is below that speed or of the other sign. A loss of synchronism while
    running makes the drive coast, then catch the rotor or hand back (:func:`_after_coast`).
    """
    t = k * params.control_period
    tc = params.control_period
    obs = params.observer
    startup = params.startup
    loop, observer, startup_state = state.speed_loop, state.speed_observer, state.startup
    smo_state, mmras, sync = state.smo, state.mmras, state.loss_of_sync
    i_a, i_b, i_c = meas.currents
    i_alpha, i_beta = clarke(i_a, i_b, i_c)
    v_alpha, v_beta = _observer_voltage(meas, obs.voltage_from_switches, state.last_legs)
    aligning = (startup_state[su.MODE] == su.ALIGN_FIRST
                or startup_state[su.MODE] == su.ALIGN_SECOND)
    smo.smo_update(smo_state, i_alpha, i_beta, v_alpha, v_beta, obs, tc, aligning)
    e_alpha, e_beta = smo_state[smo.E_ALPHA], smo_state[smo.E_BETA]
    emf = smo.emf_magnitude(smo_state)
    sense = ep.turn_sense(state.emf_position, e_alpha, e_beta, tc)
    if startup_state[su.MODE] != su.RUNNING:
        su.follow_reference(startup_state, su.demanded_direction(
            _reference(t, params, tables), startup.handover_speed))
    mode = int(startup_state[su.MODE])
    direction = int(startup_state[su.DIRECTION])
    protection = _protection(startup_state, sync)  # of this period's mode, like the record's
    # e = Ke·ω·f(θ): turning backwards the EMF vector points opposite to f(θ). The sign comes
    # from the observed speed once running (low-passed against its noise), from the commanded
    # direction before.
    if mode == su.RUNNING:
        rotation = ep.rotation_sense(state.emf_position, observer[so.SPEED], direction, tc)
    else:
        rotation = float(direction)
    theta_emf = ep.emf_angle(rotation * e_alpha, rotation * e_beta, tables.psi_start,
                             tables.theta_of_psi)
    unit = ep.unit_emf_magnitude(theta_emf, params.shape_kind, params.half_ramp_rad)
    # Signed by the observer once running: the turning sense of a noisy ê flickers at low speed.
    speed_emf = (rotation if mode == su.RUNNING else sense) * emf / (params.ke * unit)
    # The observer's EMF lags by 2ζ/ω_o: put that back using the observed speed.
    theta_e = theta_emf + observer[so.SPEED] * params.pole_pairs * obs.lag_time
    inertia, damping, load = _shaft_estimates(params, state.rls, observer)
    if mode == su.RUNNING:
        if k % params.speed_steps == 0:
            _speed_loop(t, params, tables, loop, mmras, True, inertia, damping, load)
        vector, sector, torque_est = _dtc(theta_e, meas.currents, loop[TORQUE_REF], params,
                                          state.increasing, legs_out)
        so.relock_if_slipped(observer, theta_e, speed_emf, startup.handover_speed, tc)
        so.speed_observer_update(observer, theta_e, torque_est, params.pole_pairs, inertia,
                                 damping, obs.speed_pole, obs.speed_weight, tc)
        loop[SPEED_EST] = observer[so.SPEED]
        if (su.demanded_direction(loop[SPEED_REF], startup.handover_speed) != direction
                and abs(observer[so.SPEED]) < startup.handover_speed):
            _hand_back(loop, startup_state, observer, state.emf_position, state.rls)
        elif params.loss_of_sync.enabled and ls.sync_lost(
                sync, loop[TORQUE_REF], torque_est, observer[so.SPEED], observer[so.EMF_SPEED],
                params.torque_limit, startup.handover_speed,
                params.loss_of_sync.filter_weight, params.loss_of_sync.detection_steps):
            _lose_sync(loop, startup_state, observer, sync, params.loss_of_sync.retries,
                       legs_out)
            vector = 0
    elif mode == su.GO:
        loop[TORQUE_REF] = direction * startup.go_torque
        if k % params.speed_steps == 0:
            _speed_loop(t, params, tables, loop, mmras, False, inertia, damping, load)
        sector = su.GO_SECTOR
        vector, _, torque_est = _dtc(su.GO_ANGLE_RAD, meas.currents, loop[TORQUE_REF], params,
                                     state.increasing, legs_out)
        handover = su.ready_to_hand_over(startup_state, emf, sense, direction,
                                         startup.handover_emf, startup.handover_hold_steps, tc)
        if handover:
            so.start_speed_observer(observer, theta_e, speed_emf)
            loop[INTEGRAL] = 0.0
            start_model(mmras, speed_emf, params.mmras)
            ls.restart_detection(sync)
        su.advance_mode(startup_state, startup.first_steps, startup.second_steps, handover)
        su.supervise(startup_state, startup.timeout_steps, startup.retries)
    else:
        if mode == su.WAITING or mode == su.TRIPPED or mode == su.COASTING:
            open_all_legs(legs_out)
            vector = 0
            if mode == su.COASTING and ls.coast(sync, emf / (params.ke * unit),
                                                params.loss_of_sync.coast_steps, tc):
                _after_coast(params, tables, state, e_alpha, e_beta, sense)
        else:
            vector = su.alignment_legs(
                startup_state, direction, startup.pwm_steps, startup.pwm_on_steps,
                startup.ripple_steps if obs.identify_inductance else 0, legs_out)
            su.advance_mode(startup_state, startup.first_steps, startup.second_steps, False)
            su.supervise(startup_state, startup.timeout_steps, startup.retries)
        sector = 0
        torque_est = _torque_estimate(theta_emf, meas.currents, params)
        loop[TORQUE_REF] = 0.0
        if k % params.speed_steps == 0:
            _speed_loop(t, params, tables, loop, mmras, False, inertia, damping, load)
    running = mode == su.RUNNING
    _accumulate_for_rls(k, params, loop, state.rls, torque_est, speed_emf, emf, running,
                        running and so.is_locked(observer, direction))
    model_speed, theta1, theta2 = _mmras_outputs(params.speed_controller, mmras)
    identified = params.rls.enabled and state.rls[STARTED] > 0.0
    return ControllerOutputs(vector, sector, theta_e, torque_est, loop[TORQUE_REF],
                             loop[SPEED_REF], loop[SPEED_EST], speed_emf, e_alpha, e_beta,
                             inertia if identified else math.nan,
                             damping if identified else math.nan, load, mode, model_speed,
                             theta1, theta2, protection, smo.identified_inductance(smo_state))


@njit(cache=True, inline="always")
def _hand_back(loop, startup_state, observer, emf_position, rls_state) -> None:
    """From running back to the start-up, which begins again in the reference's direction.

    The speed observer is cleared (the record shows no estimate during a start-up, as at
    power-up), the sense of rotation is taken afresh at the next hand-over, and the RLS waits
    for the lock again; the hand-over itself restarts the observer, the PI integrator and the
    MMRAS (model, filters and gains).
    """
    su.hand_back(startup_state)
    so.start_speed_observer(observer, 0.0, 0.0)
    ep.restart_rotation_sense(emf_position)
    rls_restart(rls_state)
    loop[SPEED_EST] = 0.0


@njit(cache=True, inline="always")
def _protection(startup_state, sync) -> int:
    """The latched protection code: loss of synchronism, else the start-up supervision's (the
    drive's mode is ``TRIPPED`` for both)."""
    code = ls.protection(sync)
    return code if code != PROTECTION_NONE else su.protection(startup_state)


@njit(cache=True, inline="always")
def _lose_sync(loop, startup_state, observer, sync, retries: int, legs_out) -> None:
    """Open every leg: coast, or trip once ``retries`` restarts have been used up.

    The speed observer is cleared, as at a hand-back: its estimate was the wrong one.
    """
    open_all_legs(legs_out)
    if ls.react(sync, retries):
        su.begin_coast(startup_state)
    else:
        su.trip(startup_state)
    so.start_speed_observer(observer, 0.0, 0.0)
    loop[SPEED_EST] = 0.0


@njit(cache=True, inline="always")
def _after_coast(params, tables, state, e_alpha: float, e_beta: float, sense: float) -> None:
    """Catch the coasting rotor, or hand back to the start-up if it turns too slowly.

    With the legs off the currents are zero and the observer's EMF is the one of the floating
    terminals. Above the hand-over speed, and with a turning sense, the speed observer restarts
    from the EMF angle in that sense and the coast's low-passed EMF speed, and the speed law
    starts afresh as at a hand-over (PI integrator; MMRAS model, filters and gains); the RLS
    waits for the lock again.
    """
    speed = state.loss_of_sync[ls.CATCH_SPEED]
    if speed <= params.startup.handover_speed or sense == 0.0:
        _hand_back(state.speed_loop, state.startup, state.speed_observer, state.emf_position,
                   state.rls)
        return
    speed = sense * speed
    theta_e = ep.emf_angle(sense * e_alpha, sense * e_beta, tables.psi_start,
                           tables.theta_of_psi)
    theta_e += speed * params.pole_pairs * params.observer.lag_time
    so.start_speed_observer(state.speed_observer, theta_e, speed)
    ep.restart_rotation_sense(state.emf_position)
    rls_restart(state.rls)
    state.speed_loop[INTEGRAL] = 0.0
    state.speed_loop[SPEED_EST] = speed
    start_model(state.mmras, speed, params.mmras)
    ls.restart_detection(state.loss_of_sync)
    su.resume(state.startup)


@njit(cache=True, inline="always")
def _observer_voltage(meas, from_switches: bool, last_legs) -> tuple[float, float]:
    """Stationary-frame voltage over the last period: measured, or from the switch states.

    Rebuilt from the switch states, a leg with both switches off is taken at the mid-point of
    the two conducting legs: the floating phase's voltage, which carries its EMF, is lost.
    """
    if not from_switches:
        v_a, v_b, v_c = meas.terminal_voltages
        return clarke(v_a, v_b, v_c)
    vdc = meas.dc_voltage
    legs = last_legs
    v_a, v_b, v_c = _switched(legs[0], vdc), _switched(legs[1], vdc), _switched(legs[2], vdc)
    on_count = (legs[0] != 0) + (legs[1] != 0) + (legs[2] != 0)
    middle = (v_a + v_b + v_c) / on_count if on_count > 0 else 0.5 * vdc  # off legs add 0
    if legs[0] == 0:
        v_a = middle
    if legs[1] == 0:
        v_b = middle
    if legs[2] == 0:
        v_c = middle
    return clarke(v_a, v_b, v_c)


@njit(cache=True, inline="always")
def _switched(leg: int, vdc: float) -> float:
    """Terminal voltage a conducting switch sets: Vdc for the upper, 0 for the lower (and 0
    for a leg that is off, filled in by the caller)."""
    return vdc if leg > 0 else 0.0


@njit(cache=True, inline="always")
def _shaft_estimates(params, rls_state, observer_state) -> tuple[float, float, float]:
    """``(Ĵ, B̂, T̂_L)``: RLS J and B once it runs (nominal before), observer's load torque.

    The RLS values are clipped to ``[J/4, 4·J]`` and ``[0, max(10·B, 0.1 s⁻¹·J)]`` of the
    nominal ones (the second term gives B room when the nominal B is 0): a transient of the
    estimator must not make the speed observer that uses them unstable.
    """
    load = observer_state[so.LOAD_TORQUE]
    if not (params.rls.enabled and rls_state[STARTED] > 0.0):
        return params.inertia, params.damping, load
    inertia, damping, _ = rls_estimates(rls_state)
    if not (math.isfinite(inertia) and math.isfinite(damping)):
        return params.inertia, params.damping, load
    inertia = min(max(inertia, 0.25 * params.inertia), 4.0 * params.inertia)
    damping = min(max(damping, 0.0), max(10.0 * params.damping, 0.1 * params.inertia))
    return inertia, damping, load


@njit(cache=True, inline="always")
def _accumulate_for_rls(k, params, loop, rls_state, torque_est, speed, emf, running: bool,
                        locked: bool) -> None:
    """Average torque and EMF speed over each speed period, then update the RLS.

    The EMF speed ``|ê|/(Ke·|f_αβ|)`` is instantaneous and uses no estimate of J or B.
    """
    loop[TORQUE_SUM] += torque_est
    loop[SPEED_SUM] += speed
    loop[SAMPLES] += 1.0
    if (k + 1) % params.speed_steps != 0:
        return
    if params.rls.enabled and running:
        rls_update(rls_state, loop[SPEED_SUM] / loop[SAMPLES],
                   loop[TORQUE_SUM] / loop[SAMPLES], loop[SPEED_REF], loop[SPEED_EST], emf,
                   locked, params.rls)
    loop[TORQUE_SUM] = 0.0
    loop[SPEED_SUM] = 0.0
    loop[SAMPLES] = 0.0


@njit(cache=True, inline="always")
def _speed_loop(t, params, tables, loop, mmras, active: bool, inertia: float, damping: float,
                load: float) -> None:
    """Speed reference at ``t`` and, when ``active``, the PI or MMRAS torque reference."""
    loop[SPEED_REF] = _reference(t, params, tables)
    if not active:
        return
    period = params.speed_steps * params.control_period
    if params.speed_controller == SPEED_MMRAS:
        loop[TORQUE_REF] = mmras_step(mmras, loop[SPEED_REF], loop[SPEED_EST], load,
                                      inertia, damping, params.torque_limit, params.mmras,
                                      period)
    else:
        loop[TORQUE_REF], loop[INTEGRAL] = pi_step(
            loop[INTEGRAL], loop[SPEED_REF] - loop[SPEED_EST], params.kp, params.ki, period,
            params.torque_limit, params.anti_windup)


@njit(cache=True, inline="always")
def _reference(t, params, tables) -> float:
    """The speed reference at ``t``, mechanical rad/s."""
    ref = params.reference
    return profile_value(t, ref.kind, ref.initial_speed, ref.speed, ref.time,
                         ref.ramp_duration, tables.reference_time, tables.reference_speed)


@njit(cache=True, inline="always")
def _mmras_outputs(speed_controller: int, mmras):
    """Reference-model speed, θ₁ and θ₂ for the record (NaN with the PI)."""
    if speed_controller != SPEED_MMRAS:
        return math.nan, math.nan, math.nan
    return mmras[MODEL_SPEED], mmras[THETA1], mmras[THETA2]


@njit(cache=True, inline="always")
def _torque_estimate(theta_e, currents, params) -> float:
    """``T̂e = Ke·Σ f_x(θ̂_e)·i_x`` (eq. 4 in the shape-function form, all three currents)."""
    f_a, f_b, f_c = phase_shapes(theta_e, params.shape_kind, params.half_ramp_rad)
    return params.ke * (f_a * currents[0] + f_b * currents[1] + f_c * currents[2])


@njit(cache=True, inline="always")
def _dtc(theta_e, currents, torque_ref, params, increasing_state, legs_out):
    """Torque estimate, hysteresis comparator and Table I; returns (vector, sector, T̂e)."""
    torque_est = _torque_estimate(theta_e, currents, params)
    increasing = torque_hysteresis(increasing_state[0] > 0.5, torque_est, torque_ref,
                                   params.torque_band)
    increasing_state[0] = 1.0 if increasing else 0.0
    sector = sector_from_angle(theta_e)
    vector = switching_vector(sector, increasing)
    for x in range(3):
        legs_out[x] = VECTOR_LEGS[vector - 1, x]
    return vector, sector, torque_est
