"""How the three windings are connected: a star, or a delta with its current round the ring.

The plant's record holds a :class:`StarWinding` or a :class:`DeltaWinding`; their types select,
when the loop is compiled, the code of the current round a delta (:func:`ring_step`,
:func:`ring_torque`), so that a star's loop carries none of it. At the terminals a delta is its
equivalent star (:mod:`bldcsim.emf_shapes`); round the ring, ``3R·i₀ + L₀·di₀/dt = −e₀`` with
the windings' zero-sequence EMF ``e₀ = Ke·ω_m·h(θ_e)`` (3R the resistance of one winding, ``R``
the equivalent star's), and the ring current adds ``3·Ke·h·i₀`` to the torque
(:mod:`bldcsim.motors.delta`).
"""

import math
from typing import NamedTuple

from numba import njit, types
from numba.extending import overload

from bldcsim.emf_shapes import zero_sequence_shape
from bldcsim.inlining import INLINE


class StarWinding(NamedTuple):
    """A star: no path round the windings."""


class DeltaWinding(NamedTuple):
    """A delta and the inductance of the path round it."""

    zero_sequence_inductance: float  # H, L₀ (the windings' L + 2M)


def _is_delta(winding) -> bool:
    """Whether a winding record (or its compile-time type) is a delta's."""
    if isinstance(winding, types.Type):
        return (isinstance(winding, types.BaseNamedTuple)
                and winding.instance_class is DeltaWinding)
    return isinstance(winding, DeltaWinding)


@njit(cache=True)
def _delta_ring_step(winding, motor, current: float, theta_m: float, omega_m: float,
                     tau: float) -> tuple[float, float]:
    """The exact R–L step round the ring under ``−e₀`` at the piece's middle angle
    ``theta_m``, and the ring current's mean torque over it."""
    h = zero_sequence_shape(motor.pole_pairs * theta_m, motor.shape_kind, motor.half_ramp_rad)
    r_ring = 3.0 * motor.resistance
    decay = math.exp(-r_ring * tau / winding.zero_sequence_inductance)
    end = current * decay - motor.ke * omega_m * h / r_ring * (1.0 - decay)
    return end, 3.0 * motor.ke * h * 0.5 * (current + end)


@njit(cache=True)
def _delta_ring_torque(winding, motor, theta_m: float, current: float) -> float:
    """``3·Ke·h(θ_e)·i₀``, N·m."""
    return 3.0 * motor.ke * zero_sequence_shape(motor.pole_pairs * theta_m, motor.shape_kind,
                                                motor.half_ramp_rad) * current


def ring_step(winding, motor, current, theta_m, omega_m, tau):
    """``(i₀ at the end, mean torque)`` of the ring current over a piece of ``tau`` s whose
    middle angle is ``theta_m`` (mechanical rad): none for a star."""
    if _is_delta(winding):
        return _delta_ring_step(winding, motor, current, theta_m, omega_m, tau)
    return current, 0.0


@overload(ring_step, inline=INLINE)
def _ring_step(winding, motor, current, theta_m, omega_m, tau):
    if _is_delta(winding):
        def impl(winding, motor, current, theta_m, omega_m, tau):
            return _delta_ring_step(winding, motor, current, theta_m, omega_m, tau)
    else:
        def impl(winding, motor, current, theta_m, omega_m, tau):
            return current, 0.0
    return impl


def ring_torque(winding, motor, theta_m, current):
    """The ring current's torque at an instant, N·m: none for a star."""
    if _is_delta(winding):
        return _delta_ring_torque(winding, motor, theta_m, current)
    return 0.0


@overload(ring_torque, inline=INLINE)
def _ring_torque(winding, motor, theta_m, current):
    if _is_delta(winding):
        def impl(winding, motor, theta_m, current):
            return _delta_ring_torque(winding, motor, theta_m, current)
    else:
        def impl(winding, motor, theta_m, current):
            return 0.0
    return impl
