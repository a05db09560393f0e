"""The supervisor's design rules: the start-up's and the loss-of-sync detection's parameters,
derived from the controller's motor model and the drive's settings (Theory, "Start-up from
standstill"; "The drive's protections").

The start-up (:mod:`bldcsim.control.startup`) and the sensorless period under the supervisor
(:mod:`bldcsim.control.sensorless_period`) run on these numbers: the alignment's
duty, PWM and time from the motor's stiffness and damping about the parking angle, the go's
torque and ramp, a start from rest's acceleration and its test for a still rotor, the hand-over
level, the attempt's timeout, and the detection and coast times of a loss of synchronism.
"""

import math

import numpy as np

from bldcsim.config import ConfigError, MotorSettings, Settings
from bldcsim.control import loss_of_sync as ls
from bldcsim.control.ipd import WAIT_MARGIN_STEPS, detection_pulse_steps
from bldcsim.control.motor_model import rated_emf
from bldcsim.emf_shapes import half_ramp_rad
from bldcsim.loads import load_params, load_torque
from bldcsim.params import LossOfSyncParams, StartupParams
from bldcsim.signals import RPM_TO_RAD_S

ALIGN_CURRENT_SHARE = 0.75  # alignment current, share of the torque limit's current
ALIGN_SETTLING = 2.5  # alignment time in time constants of the rotor's slowest mode
STARTUP_TIMEOUT_FACTOR = 3.0  # default start-up timeout / expected alignment and go time
STILL_SWING_RAD = math.radians(5.0)  # a rotor swinging less than this (electrical) is still
STILL_CURRENT_SHARE = 0.5  # of the parking pair's steady current: no longer creeping
STILL_WAIT_SWINGS = 20.0  # periods of the swing a start from rest's timeout allows it to settle
START_TORQUE_SHARE = 0.5  # of the torque the go leaves over the load: a start from rest's
GO_LEAD_WORK = 1.5  # ∫ sin δ dδ from the go's 120° lead to alignment: its work / (T_go/p)
GO_REACH_MARGIN = 1.5  # the fixed go must reach this many times the hand-over speed
GO_RAMP_TOP = 2.0  # a ramped go stops accelerating at this many times the hand-over speed
ALIGN_RIPPLE_SHARE = 0.125  # identification ripple p-p, share of the alignment current
ALIGN_PWM_MIN_STEPS = 4
ALIGN_PWM_MAX_STEPS = 50


def startup_params(settings: Settings, nominal: MotorSettings, from_rest: bool = False
                   ) -> StartupParams:
    """Alignment PWM and timing from the motor, hand-over level from its rated EMF, and for a
    crossing-based source (``from_rest``) the torque of its start.

    The alignment current defaults to 3/4 of the current of the torque limit; the duty that
    gives it is ``I·2R/Vdc``. About its parking angle the rotor sees the stiffness
    ``K = p·Ke·I·(slope of f)`` and, in voltage mode, the electrical damping
    ``B_e = (2·Ke)²/(2R)`` of the shorted pair; the alignment lasts ``ALIGN_SETTLING`` time
    constants of the slowest root of ``J·s² + (B + B_e)·s + K`` unless given. ``B_e`` holds
    while the pair's EMFs differ, away from the parking angle; at the angle itself it vanishes,
    so this time is about right for an over-damped rotor and short for a swinging one.

    A start from rest parks the rotor without the identification ripple (it identifies
    nothing) and waits, after the second alignment step, until the rotor's swing about the
    parking angle is below :data:`STILL_SWING_RAD`: its speed below ``Ω·STILL_SWING_RAD/p``,
    ``Ω = √(K/J)``, and the pair's current above :data:`STILL_CURRENT_SHARE` of the alignment
    duty's ``D·Vdc/(2R)`` (a creeping rotor's EMF holds it off), for half a period of the
    swing, ``π/Ω``; the load at t = 0 holds the rotor
    ``−T_L/(Ke·I·f′)`` (electrical) off the parking angle. It accelerates, unless told otherwise, at
    :data:`START_TORQUE_SHARE` of what the go torque leaves over the load at t = 0 and the
    friction at the hand-over speed, on the nominal J (:func:`start_acceleration`).

    An attempt times out, unless told otherwise, after ``STARTUP_TIMEOUT_FACTOR`` times the
    alignment time plus the time to the hand-over speed at the go torque (no load) and the
    hand-over hold (from rest: the hand-over crossings at the start's acceleration and
    :data:`STILL_WAIT_SWINGS` periods of the swing): 1.08 s for Table 2.

    An initial position detection (``startup.method = "ipd"``) pulses for
    :func:`~bldcsim.control.ipd.detection_pulse_steps`, each pulse followed by as long with the
    legs off plus :data:`~bldcsim.control.ipd.WAIT_MARGIN_STEPS`.

    Raises
    ------
    ConfigError
        If the timeout does not exceed the alignment time, so that no attempt could hand over,
        the go torque cannot start the load, or a detection is asked of a crossing source or
        cannot pulse (:func:`detection_pulse_steps`).
    """
    st, c = settings.startup, settings.control
    tc = c.control_period
    current = st.align_current or ALIGN_CURRENT_SHARE * c.torque_limit / (2.0 * nominal.ke)
    duty = min(current * 2.0 * nominal.resistance / settings.inverter.dc_voltage, 1.0)
    time_constant = (nominal.inductance - nominal.mutual_inductance) / nominal.resistance
    pwm_steps = max(ALIGN_PWM_MIN_STEPS,
                    min(ALIGN_PWM_MAX_STEPS, int(0.1 * time_constant / tc)))
    if nominal.backemf == "sinusoidal":
        slope = math.sqrt(3.0)
    else:
        slope = 1.0 / half_ramp_rad(nominal.flat_top_deg)
    stiffness = nominal.poles / 2.0 * nominal.ke * current * slope
    damping = nominal.damping + (2.0 * nominal.ke) ** 2 / (2.0 * nominal.resistance)
    roots = np.roots([nominal.inertia, damping, stiffness])
    align_time = st.align_time or ALIGN_SETTLING / float(np.min(np.abs(roots.real)))
    align_steps = max(2, int(round(align_time / tc)))
    pwm_on_steps = max(1, int(round(duty * pwm_steps)))
    handover_speed = st.handover_emf_fraction * nominal.rated_speed_rpm * RPM_TO_RAD_S
    go_torque = st.go_torque_fraction * c.torque_limit
    pole_pairs = nominal.poles / 2.0
    swing_frequency = math.sqrt(stiffness / nominal.inertia)  # rad/s, about the parking angle
    start_torque, park_shift = 0.0, 0.0
    if from_rest:
        # The load at the start holds the parked rotor off the parking angle, within its ramp.
        park_shift = -_starting_load(settings, 0.0) / (nominal.ke * current * slope)
        park_shift = min(max(park_shift, -math.pi / 6.0), math.pi / 6.0)
        acceleration, start_torque = start_acceleration(settings, nominal, handover_speed,
                                                        go_torque)
        # From rest at the start of Θ1 to the last of the hand-over crossings.
        angle = (st.handover_crossings - 0.5) * math.pi / 3.0 / pole_pairs
        # and the wait for the swing about the parking angle to die out
        go_time = (math.sqrt(2.0 * angle / acceleration)
                   + STILL_WAIT_SWINGS * 2.0 * math.pi / swing_frequency)
        go_acceleration = 0.0
    elif fixed_go_reach(nominal, go_torque) >= GO_REACH_MARGIN * handover_speed:
        go_time = nominal.inertia * handover_speed / go_torque + st.handover_hold_time
        go_acceleration = 0.0
    else:  # the fixed vector cannot bring the rotor to the hand-over speed: ramp its angle
        acceleration, _ = start_acceleration(settings, nominal, handover_speed, go_torque)
        go_time = handover_speed / acceleration + st.handover_hold_time
        go_acceleration = acceleration * pole_pairs
    if from_rest and st.method == "ipd":
        raise ConfigError(
            f"startup.method: 'ipd' goes from the detected angle on the go's torque until the "
            f"source sees the EMF; the crossing source {settings.control.position!r} starts "
            "from a parked rotor only; set startup.method = 'align'")
    pulse_steps = detection_pulse_steps(settings, nominal, current) if st.method == "ipd" else 1
    timeout = st.timeout or STARTUP_TIMEOUT_FACTOR * (align_steps * tc + go_time)
    if timeout <= align_steps * tc:
        raise ConfigError(
            f"startup.timeout: must exceed the alignment time ({align_steps * tc:.4g} s; got "
            f"{timeout:g})")
    return StartupParams(
        first_steps=max(1, align_steps // 3),
        second_steps=max(1, align_steps - align_steps // 3),
        pwm_steps=pwm_steps,
        pwm_on_steps=pwm_on_steps,
        ripple_steps=(ripple_steps(settings, nominal, current)
                      if settings.observer.identify_inductance and not from_rest else 0),
        handover_emf=st.handover_emf_fraction * rated_emf(nominal),
        handover_speed=handover_speed,
        handover_hold_steps=max(1, int(round(st.handover_hold_time / tc))),
        go_torque=go_torque,
        go_acceleration=go_acceleration,
        go_top_speed=GO_RAMP_TOP * handover_speed * pole_pairs,
        from_rest=from_rest,
        start_torque=start_torque,
        park_shift=park_shift,
        still_speed=swing_frequency * STILL_SWING_RAD / pole_pairs,
        still_current=STILL_CURRENT_SHARE * pwm_on_steps / pwm_steps
        * settings.inverter.dc_voltage / (2.0 * nominal.resistance),
        still_hold_steps=max(1, int(round(math.pi / swing_frequency / tc))),
        timeout_steps=max(1, int(round(timeout / tc))),
        retries=st.retries,
        detect=st.method == "ipd",
        detection_directions=st.ipd_directions,
        pulse_steps=pulse_steps,
        pulse_wait_steps=pulse_steps + WAIT_MARGIN_STEPS,
    )


def fixed_go_reach(nominal: MotorSettings, go_torque: float) -> float:
    """The fastest the paper's go, a fixed vector at the go torque, turns the parked rotor,
    mechanical rad/s: its work from the 120° lead to alignment, ``1.5·T_go/p`` (a sinusoidal
    torque-angle curve, :data:`GO_LEAD_WORK`), all kinetic, ``√(2·1.5·T_go/(p·J))``."""
    return math.sqrt(2.0 * GO_LEAD_WORK * go_torque / (nominal.poles / 2.0 * nominal.inertia))


def start_acceleration(settings: Settings, nominal: MotorSettings, end_speed: float,
                       go_torque: float) -> tuple[float, float]:
    """``(α [mechanical rad/s²], T [N·m])``: a start from rest's acceleration and the torque
    it needs.

    Unless ``startup.acceleration_rpm_per_s`` gives α, it is :data:`START_TORQUE_SHARE`
    of ``(T_go − T_L − B·ω_h)/J``, with the load at t = 0 (a fan's at the hand-over speed
    ``ω_h``); the torque is ``J·α + T_L + B·ω_h``.

    Raises
    ------
    ConfigError
        If the go torque does not exceed what the load and the friction take.
    """
    st = settings.startup
    load = _starting_load(settings, end_speed)
    spare = go_torque - load - nominal.damping * end_speed
    if st.acceleration_rpm_per_s is not None:
        acceleration = st.acceleration_rpm_per_s * RPM_TO_RAD_S
    elif spare > 0.0:
        acceleration = START_TORQUE_SHARE * spare / nominal.inertia
    else:
        raise ConfigError(
            f"startup.go_torque_fraction: the go torque {go_torque:.4g} N·m does not exceed the "
            f"load at the start and the friction ({go_torque - spare:.4g} N·m), so the motor "
            "cannot be started")
    return acceleration, nominal.inertia * acceleration + go_torque - spare


def _starting_load(settings: Settings, speed: float) -> float:
    """The load torque at t = 0 at the speed ``|speed|`` (mechanical rad/s; a fan's drag
    brakes the start in either sense), N·m."""
    load = load_params(settings.load, settings.motor.rated_speed_rpm)
    return load_torque(0.0, abs(speed), load)


def ripple_steps(settings: Settings, nominal: MotorSettings, align_current: float) -> int:
    """Control periods the alignment holds each half of its identification ripple.

    A vector held for ``m`` periods moves the current by ``m·Vdc·Tc/(2·L_s)``; the ripple is
    made as large as :data:`ALIGN_RIPPLE_SHARE` of the alignment current allows (the longer
    the hold, the less current noise the inductance estimate takes from its end points), but
    at least one period.
    """
    tc = settings.control.control_period
    step = settings.inverter.dc_voltage * tc / (
        2.0 * (nominal.inductance - nominal.mutual_inductance))
    return max(1, int(ALIGN_RIPPLE_SHARE * align_current / step))


def loss_of_sync_params(settings: Settings, nominal: MotorSettings) -> LossOfSyncParams:
    """Detection times from the speed observer's pole, coast time from the motor.

    The detection's low-pass and its default time are multiples of ``1/p_o``
    (:mod:`bldcsim.control.loss_of_sync`). The coast lasts until the torque limit's current
    ``I = T_max/(2·Ke)`` has died out against the DC link (``2·L_s·I/Vdc``) and the catch
    filter has settled on the floating terminals' EMF.
    """
    pr, c = settings.protection, settings.control
    tc = c.control_period
    pole = settings.observer.speed_pole
    detection_time = pr.sync_detection_time or ls.DETECTION_POLE_TIMES / pole
    current = c.torque_limit / (2.0 * nominal.ke)
    decay_time = (2.0 * (nominal.inductance - nominal.mutual_inductance) * current
                  / settings.inverter.dc_voltage)
    coast_time = decay_time + ls.CATCH_FILTER_SETTLING * ls.CATCH_FILTER_TIME_CONSTANT_S
    return LossOfSyncParams(
        enabled=pr.loss_of_sync,
        detection_steps=max(1, int(round(detection_time / tc))),
        filter_weight=min(tc * pole / ls.FILTER_POLE_TIMES, 1.0),
        coast_steps=max(1, int(round(coast_time / tc))),
        retries=pr.sync_retries,
    )
