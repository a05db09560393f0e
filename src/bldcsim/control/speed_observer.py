"""Closed-loop speed and load-torque observer (Fig. 6; Theory, "The speed and load observer").

Driven by the EMF angle rather than by an EMF speed::

    e       = (θ_e,emf − θ̂_e)/p                      (mechanical rad, wrapped)
    dθ̂_e/dt = p·(ω̂ + l1·e)
    dω̂/dt   = (T̂e − T̂_L − B̂·ω̂)/Ĵ + l2·e
    dT̂_L/dt = −l3·e

with ``l1 = K·3·p_o``, ``l2 = 3·p_o²``, ``l3 = Ĵ·p_o³``: all three error poles at ``−p_o`` for
K = 1 (and B̂/Ĵ ≪ p_o); the error dynamics ``s³ + 3K·p_o·s² + 3p_o²·s + p_o³`` are unstable for
K < 1/9. With the torque estimate as feed-forward, ω̂ follows an acceleration without the lag of
a plain PLL, and locked to the angle its mean is free of the scale error of ``|ê|/Ke``. Open-
loop integration of the mechanical model would be unusable: a torque error ΔT gives a speed
error ΔT/B. The paper's weighting factor K scales the correction gain l1, not T̂_L, where any
K ≠ 1 would bias ω̂ by (1 − K)·T_L/B.

Wrapped, the angle error of an observer that runs at a wrong speed averages to zero, so it can
hold a false lock: after a hand-over with noisy currents ω̂ was seen at −1300 rpm with the rotor
at +220 rpm and the EMF angle right. :func:`relock_if_slipped` restarts it when it claims far
more speed than the EMF's own magnitude, which needs no wrapping, can carry. A smaller ``|ω̂|``
is left alone: passing through zero is how the drive corrects a wrong sense of rotation (a
start-up that left the rotor turning backwards).
"""

import numpy as np
from numba import njit

from bldcsim.control.position import wrap_to_pi
from bldcsim.emf_shapes import wrap_angle

# Layout of the speed-observer state array.
ANGLE_E, SPEED, LOAD_TORQUE, EMF_SPEED = range(4)
EMF_SPEED_TIME_CONSTANT_S = 2e-3  # low-pass of the EMF speed magnitude the lock is checked on
SLIP_TOLERANCE = 0.5  # relock once |ω̂| exceeds the EMF speed by more than this share of it
LOCK_TOLERANCE = 0.2  # locked: |ω̂| within this share of the EMF speed, in the commanded sense


def new_speed_observer_state() -> np.ndarray:
    """Observer at angle 0, standstill, no load."""
    return np.zeros(4)


@njit(cache=True)
def start_speed_observer(state, angle_e: float, speed: float) -> None:
    """Start from a measured angle and speed, with no load."""
    state[ANGLE_E] = angle_e
    state[SPEED] = speed
    state[LOAD_TORQUE] = 0.0
    state[EMF_SPEED] = abs(speed)


@njit(cache=True)
def relock_if_slipped(state, angle_e: float, speed_emf: float, floor_speed: float,
                      period: float) -> bool:
    """Restart the observer if ``|ω̂|`` has slipped far above the EMF speed; True if it did.

    Parameters
    ----------
    state : float array
        Observer state, updated in place.
    angle_e : float
        The EMF angle now, electrical rad.
    speed_emf : float
        ``|ê|/(Ke·|f_αβ|)`` signed by the sense of rotation, mechanical rad/s: noisy, but with
        no wrapping. A restart takes its low-passed magnitude and its sign.
    floor_speed : float
        Mechanical rad/s, the hand-over speed: below it the EMF speed is not trusted (nothing
        is restarted), and the tolerance is at least this.
    period : float
        Control period, s.
    """
    weight = min(period / EMF_SPEED_TIME_CONSTANT_S, 1.0)
    state[EMF_SPEED] += weight * (abs(speed_emf) - state[EMF_SPEED])
    magnitude = state[EMF_SPEED]
    if magnitude < floor_speed or abs(state[SPEED]) - magnitude <= max(
            SLIP_TOLERANCE * magnitude, floor_speed):
        return False
    state[ANGLE_E] = angle_e
    state[SPEED] = magnitude if speed_emf >= 0.0 else -magnitude
    state[LOAD_TORQUE] = 0.0
    return True


@njit(cache=True)
def is_locked(state, direction: int) -> bool:
    """True if ω̂ turns in ``direction`` and ``|ω̂|`` is within :data:`LOCK_TOLERANCE` of the
    low-passed EMF speed (kept by :func:`relock_if_slipped`)."""
    return (state[SPEED] * direction > 0.0
            and abs(abs(state[SPEED]) - state[EMF_SPEED]) <= LOCK_TOLERANCE * state[EMF_SPEED])


@njit(cache=True)
def speed_observer_update(state, angle_e: float, torque_est: float, pole_pairs: float,
                          inertia: float, damping: float, pole: float, weight: float,
                          period: float) -> None:
    """Advance θ̂_e, ω̂ and T̂_L by one period (forward Euler), in place."""
    error = wrap_to_pi(angle_e - state[ANGLE_E]) / pole_pairs
    speed = state[SPEED]
    acceleration = (torque_est - state[LOAD_TORQUE] - damping * speed) / inertia
    state[ANGLE_E] = wrap_angle(state[ANGLE_E]
                                + period * pole_pairs * (speed + weight * 3.0 * pole * error))
    state[SPEED] = speed + period * (acceleration + 3.0 * pole**2 * error)
    state[LOAD_TORQUE] -= period * inertia * pole**3 * error
