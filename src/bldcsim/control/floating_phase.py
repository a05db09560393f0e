"""Where each phase floats under six-step commutation, and what its terminal shows there.

In sector Θk (θ_e ∈ [150° + 60°·(k−1), 210° + 60°·(k−1))) the six-step stage drives the pair of
Table I's V(k+1) turning forward, V(k+4) backward; the third phase floats, and its EMF crosses zero
at the sector's middle (Theory, "The floating phase"). The tables below are computed from the EMF
shapes and Table I, not written out, so that they cannot disagree with the plant's.

With the floating phase ``x`` carrying no current, and the two conducting phases alike (same R
and L, opposite currents), the terminal voltages to the negative rail give

    v_x − (v_a + v_b + v_c)/3 = (2/3)·(e_x − (e_y + e_z)/2),

the *apparent EMF* of the virtual-neutral comparator (for the 120° trapezoid in that sector
``e_y + e_z = 0``, so it is ``(2/3)·e_x``; for a sine it is ``e_x``): its sign is the sign of
``e_x``, whatever the PWM does to the neutral.
"""

import math

import numpy as np
from numba import njit

from bldcsim.control.dtc import VECTOR_LEGS, switching_vector
from bldcsim.emf_shapes import phase_shapes, wrap_angle

SECTOR_WIDTH = math.pi / 3.0
SECTOR1_MIDDLE = math.pi  # the middle of Θ1, where phase a's EMF crosses zero


def sector_middle(sector: int) -> float:
    """Electrical angle of Θk's middle, rad."""
    return SECTOR1_MIDDLE + (sector - 1) * SECTOR_WIDTH


def _floating_phase(sector: int) -> int:
    """The phase that neither V(k+1) nor V(k+4) drives in Θk."""
    legs = VECTOR_LEGS[switching_vector(sector, True) - 1]
    return int(np.flatnonzero(legs == 0)[0])


def _crossing_slope(sector: int) -> float:
    """+1 if the floating phase's EMF rises through the sector's middle (in either sense)."""
    x = _floating_phase(sector)
    step = math.radians(1.0)
    before = phase_shapes(sector_middle(sector) - step, 0, math.pi / 6.0)[x]
    after = phase_shapes(sector_middle(sector) + step, 0, math.pi / 6.0)[x]
    return 1.0 if after > before else -1.0


def _legs_code(legs) -> int:
    """A number 0…26 for a pattern of three leg commands (+1, −1, 0)."""
    return int((legs[0] + 1) + 3 * (legs[1] + 1) + 9 * (legs[2] + 1))


def _sector_of_legs(forward: bool) -> np.ndarray:
    """Leg pattern code → the sector whose six-step pair it is in that sense (0: none)."""
    table = np.zeros(27, dtype=np.int64)
    for sector in range(1, 7):
        table[_legs_code(VECTOR_LEGS[switching_vector(sector, forward) - 1])] = sector
    return table


FLOATING_PHASE = np.array([-1] + [_floating_phase(k) for k in range(1, 7)], dtype=np.int64)
"""Sector 1…6 → the index (0 a, 1 b, 2 c) of its floating phase."""
CROSSING_SLOPE = np.array([0.0] + [_crossing_slope(k) for k in range(1, 7)])
"""Sector 1…6 → +1 where the floating phase's EMF rises through zero, −1 where it falls. The same
in either sense: ``e_x = Ke·ω·f(θ)`` changes at ``Ke·ω²·f′(θ)``, the sense of ω cancels."""
FORWARD_SECTOR_OF_LEGS = _sector_of_legs(True)
BACKWARD_SECTOR_OF_LEGS = _sector_of_legs(False)


@njit(cache=True)
def commanded_sector(legs, sense: float) -> int:
    """The sector whose six-step pair ``legs`` drive turning in ``sense`` (+1/−1); 0 if they
    are no such pair (all off, a leg chopped off in the PWM's off-time, another stage's vector)."""
    code = (legs[0] + 1) + 3 * (legs[1] + 1) + 9 * (legs[2] + 1)
    if sense > 0.0:
        return FORWARD_SECTOR_OF_LEGS[code]
    return BACKWARD_SECTOR_OF_LEGS[code]


@njit(cache=True)
def next_sector(sector: int, sense: float) -> int:
    """The sector after ``sector`` turning in ``sense``."""
    if sense > 0.0:
        return sector % 6 + 1
    return (sector + 4) % 6 + 1


@njit(cache=True)
def offset_from_middle(theta_e: float, sector: int, sense: float) -> float:
    """How far ``theta_e`` lies past Θk's middle in the sense of rotation, rad in [−π, π)."""
    return sense * (wrap_angle(theta_e - (SECTOR1_MIDDLE + (sector - 1) * SECTOR_WIDTH)
                               + math.pi) - math.pi)


@njit(cache=True)
def apparent_emf_shape(theta_e: float, floating: int, shape_kind: int,
                       half_ramp_rad: float) -> float:
    """``f_x − (f_y + f_z)/2`` at ``theta_e``: the unit shape the virtual-neutral comparator sees
    on the floating phase ``x`` (module docstring), times ``Ke·ω_m`` for its volts."""
    f = phase_shapes(theta_e, shape_kind, half_ramp_rad)
    return f[floating] - 0.5 * (f[0] + f[1] + f[2] - f[floating])
