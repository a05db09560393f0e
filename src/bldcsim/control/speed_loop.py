"""The drive's speed loop: the speed reference, the speed law within what the commutation stage
can produce, the shaft estimator fed once per speed period, and the signals every control period
writes (Theory, "The PI speed law", "Inertia and damping by RLS").

Its state (:class:`SpeedLoopState`, the layout below) is shared by the sensored drive
(:mod:`bldcsim.control.drive`) and the sensorless one (:mod:`bldcsim.control.sensorless_period`).
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.control.parts import shaft_estimates, shaft_update, speed_law_step
from bldcsim.emf_shapes import wrap_angle
from bldcsim.inlining import INLINE
from bldcsim.profiles import profile_value
from bldcsim.signals import Signal
from bldcsim.state_layout import slots

# The speed loop's state: its references, estimate and sums (Loop); its count of samples and
# whether the speed is known (LoopInts, int64).
Loop, LOOP_SLOTS = slots("Loop", __name__, "TORQUE_REF SPEED_REF SPEED_EST TORQUE_SUM SPEED_SUM "
                         "ANGLE_PREV ANGLE_PROGRESS")
LoopInts, LOOP_INT_SLOTS = slots("LoopInts", __name__, "SAMPLES SPEED_VALID")


class SpeedLoopState(NamedTuple):
    """The speed loop's state (:data:`Loop`, :data:`LoopInts`)."""

    floats: np.ndarray
    ints: np.ndarray  # int64


def new_speed_loop_state() -> SpeedLoopState:
    """Nothing summed, no speed known yet."""
    return SpeedLoopState(np.zeros(LOOP_SLOTS), np.zeros(LOOP_INT_SLOTS, dtype=np.int64))


@njit(cache=True, inline=INLINE)
def report(signals, vector, sector, theta_e, torque_est, loop_state, mode, protection
           ) -> None:
    """The signals every period writes."""
    loop = loop_state.floats
    signals[Signal.VECTOR] = vector
    signals[Signal.SECTOR_EST] = sector
    signals[Signal.THETA_E_EST] = wrap_angle(theta_e)
    signals[Signal.TORQUE_EST] = torque_est
    signals[Signal.TORQUE_REF] = loop[Loop.TORQUE_REF]
    signals[Signal.SPEED_REF_RPM] = loop[Loop.SPEED_REF]
    signals[Signal.SPEED_EST_RPM] = loop[Loop.SPEED_EST]
    signals[Signal.MODE] = mode
    signals[Signal.PROTECTION] = protection


@njit(cache=True, inline=INLINE)
def bounded_shaft_estimates(params, shaft_state) -> tuple[float, float, bool, float]:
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
def accumulate_for_shaft(k, params, loop_state, shaft_state, torque_est, speed_emf, theta_e, emf,
                         running: bool, locked: bool) -> None:
    """Average torque and EMF speed over each speed period, take the estimated angle's progress
    over it, then update the shaft estimator.

    The EMF speed ``|ê|/(Ke·|f_αβ|)`` is instantaneous and uses no estimate of J or B; the
    angle's progress gives the period's mean speed unscaled by Ke, as far as the angle is right
    (the first period of a run, or one that takes over from the go's fixed angle, is wrong: the
    estimator starts only once the observer has stayed locked for a while).
    """
    loop, counts = loop_state.floats, loop_state.ints
    loop[Loop.TORQUE_SUM] += torque_est
    loop[Loop.SPEED_SUM] += speed_emf
    counts[LoopInts.SAMPLES] += 1
    loop[Loop.ANGLE_PROGRESS] += wrap_angle(theta_e - loop[Loop.ANGLE_PREV] + math.pi) - math.pi
    loop[Loop.ANGLE_PREV] = theta_e
    if (k + 1) % params.speed_steps != 0:
        return
    if running:
        samples = counts[LoopInts.SAMPLES]
        speed_angle = loop[Loop.ANGLE_PROGRESS] / (params.motor.pole_pairs * samples
                                                   * params.control_period)
        shaft_update(params.shaft, shaft_state, loop[Loop.SPEED_SUM] / samples, speed_angle,
                     loop[Loop.TORQUE_SUM] / samples, loop[Loop.SPEED_REF], loop[Loop.SPEED_EST],
                     emf, locked)
    loop[Loop.TORQUE_SUM] = 0.0
    loop[Loop.SPEED_SUM] = 0.0
    counts[LoopInts.SAMPLES] = 0
    loop[Loop.ANGLE_PROGRESS] = 0.0


@njit(cache=True, inline=INLINE)
def speed_loop_step(t, params, tables, loop_state, law_state, active: bool, inertia: float,
                    damping: float, load: float, signals) -> None:
    """Speed reference at ``t`` and, when ``active``, the speed law's torque reference.

    The law works within what the commutation stage can produce: ``±`` the torque limit, or,
    for a stage that cannot brake, from 0 in the sense of the speed estimate (of the
    reference at standstill).
    """
    loop = loop_state.floats
    loop[Loop.SPEED_REF] = speed_reference(t, params, tables)
    if not active:
        return
    period = params.speed_steps * params.control_period
    limit = params.torque_limit
    low, high = -limit, limit
    if not params.commutation_brakes:
        speed = loop[Loop.SPEED_EST]
        if speed > 0.0 or (speed == 0.0 and loop[Loop.SPEED_REF] >= 0.0):
            low = 0.0
        else:
            high = 0.0
    loop[Loop.TORQUE_REF] = speed_law_step(params.speed_law, law_state, loop[Loop.SPEED_REF],
                                           loop[Loop.SPEED_EST], load, inertia, damping, low,
                                           high, period, signals)


@njit(cache=True, inline=INLINE)
def speed_reference(t, params, tables) -> float:
    """The speed reference at ``t``, mechanical rad/s."""
    ref = params.reference
    return profile_value(t, ref.kind, ref.initial_speed, ref.speed, ref.time,
                         ref.ramp_duration, tables.reference_time, tables.reference_speed)
