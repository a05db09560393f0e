"""Speed law ``"pi"``: PI with torque limit and conditional-integration anti-windup (Theory,
"The PI speed law").

Default gains place both closed-loop poles of ``ω = (T* − T_L)/(J·s + B)`` at ``−ω_n`` for
ζ = 1: ``Kp = 2ζ·ω_n·J − B``, ``Ki = ω_n²·J``.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import MotorSettings, PISettings, Settings
from bldcsim.control.parts import Part, register
from bldcsim.control.settling import second_order_settling_time
from bldcsim.inlining import INLINE

INTEGRAL = 0  # the state array's only entry, N·m


class PIParams(NamedTuple):
    """The PI's gains."""

    kp: float  # N·m·s/rad
    ki: float  # N·m/rad
    anti_windup: bool


def pi_gains(bandwidth: float, damping_ratio: float, inertia: float, damping: float):
    """``(Kp, Ki)`` for a closed-loop natural frequency ``bandwidth`` (rad/s) and damping ratio."""
    return max(2.0 * damping_ratio * bandwidth * inertia - damping, 0.0), bandwidth**2 * inertia


@njit(cache=True)
def pi_step(
    integral: float, error: float, kp: float, ki: float, period: float, low: float,
    high: float, anti_windup: bool,
) -> tuple[float, float]:
    """One speed-loop update.

    Parameters
    ----------
    integral : float
        Integrator state, N·m.
    error : float
        ``ω* − ω̂``, rad/s.
    kp, ki : float
        Gains, N·m·s/rad and N·m/rad.
    period : float
        Speed-loop period, s.
    low, high : float
        The torque range, N·m: ``±`` the torque limit, or from 0 for a commutation stage that
        cannot brake.
    anti_windup : bool
        Conditional integration: the integrator is frozen while the output is saturated and the
        error would drive it further into saturation. Off, the integrator always integrates.

    Returns
    -------
    (torque_ref, integral) : tuple of float
    """
    unsaturated = kp * error + integral
    saturated_high = unsaturated > high and error > 0.0
    saturated_low = unsaturated < low and error < 0.0
    if not anti_windup or not (saturated_high or saturated_low):
        integral += ki * error * period
    torque_ref = min(max(kp * error + integral, low), high)
    return torque_ref, integral


def build_pi(settings: Settings, nominal: MotorSettings) -> PIParams:
    """Gains as given, or placed by :func:`pi_gains` on the controller's J and B."""
    c = settings.control
    kp, ki = pi_gains(c.pi.bandwidth, c.pi.damping, nominal.inertia, nominal.damping)
    return PIParams(kp=c.pi.kp if c.pi.kp is not None else kp,
                    ki=c.pi.ki if c.pi.ki is not None else ki,
                    anti_windup=c.anti_windup)


def new_pi_state(params: PIParams, signals: np.ndarray) -> np.ndarray:
    """An empty integrator."""
    return np.zeros(1)


@njit(cache=True, inline=INLINE)
def pi_law_step(params, state, speed_ref, speed_est, load_est, inertia, damping, torque_min,
                torque_max, period, signals) -> float:
    """One speed-loop update of the PI (:func:`pi_step`); the torque reference, N·m."""
    torque_ref, state[INTEGRAL] = pi_step(state[INTEGRAL], speed_ref - speed_est, params.kp,
                                          params.ki, period, torque_min, torque_max,
                                          params.anti_windup)
    return torque_ref


@njit(cache=True, inline=INLINE)
def pi_law_reset(params, state, speed, signals) -> None:
    """Start afresh: the integrator empty."""
    state[INTEGRAL] = 0.0


def pi_settling_time(params: PIParams, inertia: float, damping: float,
                     tolerance_pct: float) -> float:
    """Settling time of the PI's gains on the shaft ``(inertia, damping)``, s: a PI tuned for the
    nominal J is slower and less damped on a heavier rotor."""
    if params.ki <= 0.0:
        pole = (params.kp + damping) / inertia
        return math.log(100.0 / tolerance_pct) / pole
    natural = math.sqrt(params.ki / inertia)
    zeta = (params.kp + damping) / (2.0 * natural * inertia)
    return second_order_settling_time(natural, zeta, tolerance_pct)


PI = register(Part(
    kind="speed_law", name="pi", params_type=PIParams, build=build_pi, new_state=new_pi_state,
    functions={"step": pi_law_step, "reset": pi_law_reset}, settling_time=pi_settling_time,
    settings=PISettings,
))
