"""Back-EMF shape functions of the phase windings, shared by the plant and the controller
(Theory, "Back-EMF shapes").

The phase EMF is ``e_x = Ke * omega_m * f(theta_e - shift_x)`` with shifts 0, 2π/3, −2π/3 for
phases a, b, c. ``f`` is either the trapezoid of the paper's Fig. 1 (flat top of adjustable width,
linear ramps between) or a sine, both of unit amplitude.

A delta winding (Theory, "A delta winding") is seen at its terminals through its equivalent
star: with
winding EMFs ``w_ab, w_bc, w_ca`` (the shape ``f`` each), the star's phase a has
``(w_ab − w_ca)/3``, and the zero-sequence part ``(w_ab + w_bc + w_ca)/3``, which no terminal
sees, drives a current round the delta. The delta's windings are placed 30° ahead so that the
star's phase a lies where a star winding's would, and both parts are scaled by the star
shape's peak, so that the equivalent star's shape has a unit peak like ``f``
(:func:`delta_peak`). The codes ``SHAPE_DELTA_*`` are these equivalent stars.
"""

import functools
import math

from numba import njit

from bldcsim.inlining import INLINE

TWO_PI = 2.0 * math.pi
TURNS_PER_RAD = 1.0 / TWO_PI  # (a product is several times faster than a division)
THIRD_TURN = 2.0 * math.pi / 3.0

SHAPE_TRAPEZOIDAL = 0
SHAPE_SINUSOIDAL = 1
SHAPE_DELTA = 2
"""Added to a shape's code: the equivalent star of a delta of windings of that shape."""
SHAPE_DELTA_TRAPEZOIDAL = SHAPE_DELTA + SHAPE_TRAPEZOIDAL
SHAPE_DELTA_SINUSOIDAL = SHAPE_DELTA + SHAPE_SINUSOIDAL
DELTA_SHIFT = math.pi / 6.0  # electrical rad the delta's windings lie ahead of the star's phases
PAIR_CONSTANT_SAMPLES = 7200  # angles over a period at which pair_constant averages


def shape_code(backemf: str, winding: str) -> int:
    """The code of a motor's shape: ``backemf`` ``"trapezoidal"`` | ``"sinusoidal"``, of a
    ``winding`` ``"star"`` | ``"delta"``."""
    return ((SHAPE_SINUSOIDAL if backemf == "sinusoidal" else SHAPE_TRAPEZOIDAL)
            + (SHAPE_DELTA if winding == "delta" else 0))


def half_ramp_rad(flat_top_deg: float) -> float:
    """Half the trapezoid's ramp width, electrical rad: ``(π − flat_top)/2``."""
    return math.radians(180.0 - flat_top_deg) / 2.0


@functools.cache
def pair_constant(shape_kind: int, half_ramp_rad: float) -> float:
    """Mean over a turn of ``max_x f_x − min_x f_x``: the line-to-line EMF of the pair that
    six-step conduction drives, per ``Ke·ω_m``, and so its torque per current, per ``Ke``
    (Theory, "The pair constant").

    2 for a trapezoid whose flat top is at least 120° (one phase on each flat in every sector),
    ``3√3/π`` = 1.654 for a sine (star or delta), 7/4 for a delta of 120° trapezoids. Computed
    once per shape (every datasheet motor's settings read it).
    """
    total = 0.0
    for j in range(PAIR_CONSTANT_SAMPLES):
        shapes = phase_shapes(TWO_PI * (j + 0.5) / PAIR_CONSTANT_SAMPLES, shape_kind,
                              half_ramp_rad)
        total += max(shapes) - min(shapes)
    return total / PAIR_CONSTANT_SAMPLES


@njit(cache=True)
def wrap_angle(theta: float) -> float:
    """Wrap an angle to [0, 2π)."""
    wrapped = theta - TWO_PI * math.floor(theta * TURNS_PER_RAD)  # much faster than % in numba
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


@njit(cache=True, inline=INLINE)
def _star_shapes(theta_e: float, shape_kind: int, half_ramp_rad: float):
    """``(f_a, f_b, f_c)`` of a star winding of the shape ``shape_kind`` (not a delta's)."""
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
def delta_peak(shape_kind: int, half_ramp_rad: float) -> float:
    """Peak of ``(f(x) − f(x + 2π/3))/3``, the equivalent star's phase shape of a delta of
    windings of the unit shape ``f``: ``1/√3`` for a sine; ``2/3`` for a trapezoid whose flat top
    is at least 60° (``h ≤ π/3``), ``(2/3)·(π/3)/h`` for a narrower one (its peak at ``x = 2π/3``
    is ``2·f(π/3)``)."""
    if shape_kind % SHAPE_DELTA == SHAPE_SINUSOIDAL:
        return 1.0 / math.sqrt(3.0)
    return 2.0 / 3.0 * min(1.0, math.pi / 3.0 / half_ramp_rad)


@njit(cache=True, inline=INLINE)
def phase_shapes(theta_e: float, shape_kind: int, half_ramp_rad: float):
    """``(f_a, f_b, f_c)`` at electrical angle ``theta_e`` (any value); of a delta
    (``SHAPE_DELTA_*``), its equivalent star's."""
    if shape_kind < SHAPE_DELTA:
        return _star_shapes(theta_e, shape_kind, half_ramp_rad)
    w_ab, w_bc, w_ca = _star_shapes(theta_e + DELTA_SHIFT, shape_kind - SHAPE_DELTA,
                                    half_ramp_rad)
    scale = 1.0 / (3.0 * delta_peak(shape_kind, half_ramp_rad))
    return (scale * (w_ab - w_ca), scale * (w_bc - w_ab), scale * (w_ca - w_bc))


@njit(cache=True)
def zero_sequence_shape(theta_e: float, shape_kind: int, half_ramp_rad: float) -> float:
    """A delta's zero-sequence EMF shape ``(w_ab + w_bc + w_ca)/3``, on the scale of
    :func:`phase_shapes` (both divided by :func:`delta_peak`: the windings' EMF constant is
    ``Ke/delta_peak``); 0 for a star (its zero sequence drives no current)."""
    if shape_kind < SHAPE_DELTA:
        return 0.0
    w_ab, w_bc, w_ca = _star_shapes(theta_e + DELTA_SHIFT, shape_kind - SHAPE_DELTA,
                                    half_ramp_rad)
    return (w_ab + w_bc + w_ca) / (3.0 * delta_peak(shape_kind, half_ramp_rad))


@njit(cache=True)
def angle_to_next_corner(theta_e: float, forward: bool, shape_kind: int,
                         half_ramp_rad: float) -> float:
    """Electrical angle (rad, > 0) from ``theta_e`` to the next corner of any phase's shape.

    Between corners every phase's EMF is linear in the angle, so an interval that ends at a
    corner sees each EMF change linearly. A trapezoid has corners at ``±h`` and ``π ± h`` of
    each phase (``h`` the half ramp), a sine has none (``inf``); a delta's are its windings'.
    ``forward``: the angle rises.
    """
    if shape_kind % SHAPE_DELTA == SHAPE_SINUSOIDAL:
        return math.inf
    if shape_kind >= SHAPE_DELTA:
        theta_e += DELTA_SHIFT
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
