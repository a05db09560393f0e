"""Back-EMF shape functions of the phase windings (paper-notes §2), shared by the plant and the
controller.

The phase EMF is ``e_x = Ke * omega_m * f(theta_e - shift_x)`` with shifts 0, 2π/3, −2π/3 for
phases a, b, c. ``f`` is either the trapezoid of the paper's Fig. 1 (flat top of adjustable width,
linear ramps between) or a sine, both of unit amplitude.
"""

import math

from numba import njit

TWO_PI = 2.0 * math.pi
THIRD_TURN = 2.0 * math.pi / 3.0

SHAPE_TRAPEZOIDAL = 0
SHAPE_SINUSOIDAL = 1


@njit(cache=True)
def wrap_angle(theta: float) -> float:
    """Wrap an angle to [0, 2π)."""
    wrapped = theta - TWO_PI * math.floor(theta / TWO_PI)  # much faster than % in numba
    if wrapped >= TWO_PI or wrapped < 0.0:  # rounding at the edges
        wrapped = 0.0
    return wrapped


@njit(cache=True)
def trapezoid(theta: float, half_ramp_rad: float) -> float:
    """Unit trapezoid with zero crossings at 0 and π.

    Parameters
    ----------
    theta : float
        Electrical angle, rad, already wrapped to [0, 2π).
    half_ramp_rad : float
        Half the ramp width, rad: ``(π − flat_top) / 2``; π/6 for the 120° flat top,
        π/2 for a triangle. Must be > 0.
    """
    if theta < half_ramp_rad:
        return theta / half_ramp_rad
    if theta < math.pi - half_ramp_rad:
        return 1.0
    if theta < math.pi + half_ramp_rad:
        return (math.pi - theta) / half_ramp_rad
    if theta < TWO_PI - half_ramp_rad:
        return -1.0
    return (theta - TWO_PI) / half_ramp_rad


@njit(cache=True)
def shape(theta: float, shape_kind: int, half_ramp_rad: float) -> float:
    """Unit back-EMF shape ``f(theta)`` of the selected kind; ``theta`` wrapped to [0, 2π)."""
    if shape_kind == SHAPE_SINUSOIDAL:
        return math.sin(theta)
    return trapezoid(theta, half_ramp_rad)


@njit(cache=True)
def phase_shapes(theta_e: float, shape_kind: int, half_ramp_rad: float):
    """``(f_a, f_b, f_c)`` at electrical angle ``theta_e`` (any value)."""
    theta_a = wrap_angle(theta_e)
    theta_b = theta_a - THIRD_TURN
    if theta_b < 0.0:
        theta_b += TWO_PI
    theta_c = theta_a + THIRD_TURN
    if theta_c >= TWO_PI:
        theta_c -= TWO_PI
    return (
        shape(theta_a, shape_kind, half_ramp_rad),
        shape(theta_b, shape_kind, half_ramp_rad),
        shape(theta_c, shape_kind, half_ramp_rad),
    )


@njit(cache=True)
def angle_to_next_corner(theta_e: float, forward: bool, shape_kind: int,
                         half_ramp_rad: float) -> float:
    """Electrical angle (rad, > 0) from ``theta_e`` to the next corner of any phase's shape.

    Between corners every phase's EMF is linear in the angle, so an interval that ends at a
    corner sees each EMF change linearly. A trapezoid has corners at ``±h`` and ``π ± h`` of
    each phase (``h`` the half ramp), a sine has none (``inf``). ``forward``: the angle rises.
    """
    if shape_kind == SHAPE_SINUSOIDAL:
        return math.inf
    nearest = math.inf
    for shift in (0.0, THIRD_TURN, -THIRD_TURN):
        theta = wrap_angle(theta_e - shift)
        if not forward:
            theta = wrap_angle(-theta)  # backwards, the corners mirror about 0
        for corner in (half_ramp_rad, math.pi - half_ramp_rad, math.pi + half_ramp_rad,
                       TWO_PI - half_ramp_rad, TWO_PI + half_ramp_rad):
            gap = corner - theta
            if gap > 1e-12:  # the corners are in rising order: the first ahead is the next
                nearest = min(nearest, gap)
                break
    return nearest
