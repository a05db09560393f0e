"""The controller's torque estimate from the measured currents (paper eq. 4)."""

from numba import njit

from bldcsim.emf_shapes import phase_shapes
from bldcsim.inlining import INLINE


@njit(cache=True, inline=INLINE)
def torque_estimate(theta_e: float, currents, ke: float, shape_kind: int,
                    half_ramp_rad: float) -> float:
    """``T̂e = Ke·Σ f_x(θ̂_e)·i_x`` (eq. 4 in the shape-function form, all three currents), N·m."""
    f_a, f_b, f_c = phase_shapes(theta_e, shape_kind, half_ramp_rad)
    return ke * (f_a * currents[0] + f_b * currents[1] + f_c * currents[2])
