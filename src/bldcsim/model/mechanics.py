"""The shaft (paper eq. 3, signs corrected), with Coulomb friction; its load torque is
:mod:`bldcsim.loads`.

Theory, "The shaft" gives the equations.
"""

import math

from numba import njit


@njit(cache=True)
def shaft_acceleration(
    torque_em: float, torque_load: float, omega_m: float, inertia: float, damping: float
) -> float:
    """``dω/dt = (Te − T_L − B·ω) / J``, rad/s² (eq. 3 with its signs corrected)."""
    return (torque_em - torque_load - damping * omega_m) / inertia


@njit(cache=True)
def shaft_motion(omega_m: float, drive: float, duration: float, inertia: float, damping: float,
                 friction: float) -> tuple[float, float]:
    """The shaft over ``duration`` (s) under the constant torque ``drive = Te − T_L`` (N·m):
    ``(angle advanced, end speed)``, rad and rad/s.

    ``J·dω/dt = drive − B·ω − T_c·sign(ω)`` (eq. 3 with the Coulomb friction ``T_c``), taken at
    the start speed over the interval (second order in the angle, as the plant's pieces are
    short against ``J/B``). A turning shaft that the friction would carry through zero stops
    there; a shaft at rest stays at rest while ``|drive| ≤ T_c`` (static friction: no creep, no
    chatter) and breaks away, against ``T_c``, once it exceeds it.
    """
    if omega_m == 0.0:
        if abs(drive) <= friction:
            return 0.0, 0.0
        alpha = (drive - math.copysign(friction, drive)) / inertia
        return duration * (0.5 * duration * alpha), duration * alpha
    alpha = (drive - damping * omega_m - math.copysign(friction, omega_m)) / inertia
    end = omega_m + duration * alpha
    if friction > 0.0 and end * omega_m < 0.0:  # the friction stops it within the interval
        stop = -omega_m / alpha
        angle = 0.5 * omega_m * stop
        if abs(drive) <= friction:
            return angle, 0.0
        rest = duration - stop
        alpha = (drive - math.copysign(friction, drive)) / inertia
        return angle + rest * (0.5 * rest * alpha), rest * alpha
    return duration * (omega_m + 0.5 * duration * alpha), end
