"""Rotor position and speed from the estimated back-EMF (paper eq. 27 replaced; Theory,
"Position and speed from the EMF").

- Angle: the EMF vector's angle ``ψ = atan2(ê_β, ê_α) + π/2`` equals θ_e only for a sine; the
  trapezoid's EMF vector runs along a hexagon, where ψ is off by up to 1.12°, a sixth-harmonic
  ripple that a speed estimate would differentiate. ψ is therefore mapped back to θ_e through
  the inverse of ``ψ(θ_e)`` of the nominal shape, tabulated on a uniform ψ grid.
- Speed: ``|ê_αβ| = Ke·|ω_m|·|f_αβ(θ_e)|`` gives ``|ω_m|`` at every angle for any shape; its
  sign is the turning sense of ê (the sign of ``ê_prev × ê``, low-pass filtered).
- Sign: ``ê = Ke·ω_m·f(θ_e)`` is unchanged by ``(ω_m, θ_e) → (−ω_m, θ_e + π)``, so the angle
  needs the sense of rotation. Once running it is the sign of the speed estimate low-passed
  over 5 ms (:func:`rotation_sense`): taken from each sample of the estimate, which with 0.05 A
  of current noise swings by ±300 rpm just after the hand-over, one wrong sign turned the angle
  by 180° and the observer then locked onto the mirrored solution (1 seed in 12). Much slower
  (10 ms) and the drive no longer turns round a start-up that left the rotor going backwards.
"""

import functools
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.emf_shapes import TWO_PI, phase_shapes, wrap_angle
from bldcsim.signals import clarke
from bldcsim.state_layout import slots

# The EMF-position state: the filtered sense of turning, the last EMF vector and the filtered
# speed in floats (Emf), whether that filter has started in ints (EmfInts, int64).
Emf, EMF_FLOAT_SLOTS = slots("Emf", __name__, "TURN_SENSE E_ALPHA_PREV E_BETA_PREV SPEED_FILTERED")
EmfInts, EMF_INT_SLOTS = slots("EmfInts", __name__, "SPEED_FILTER_STARTED")


class EmfPositionState(NamedTuple):
    """The EMF-position state (:data:`Emf`, :data:`EmfInts`)."""

    floats: np.ndarray
    ints: np.ndarray
TURN_SENSE_TIME_CONSTANT_S = 2e-3
ROTATION_FILTER_TIME_CONSTANT_S = 5e-3
ANGLE_TABLE_SIZE = 3600


def new_emf_position_state() -> EmfPositionState:
    """No turning sense yet."""
    return EmfPositionState(np.zeros(EMF_FLOAT_SLOTS), np.zeros(EMF_INT_SLOTS, dtype=np.int64))


@njit(cache=True)
def unit_emf_magnitude(theta_e: float, shape_kind: int, half_ramp_rad: float) -> float:
    """``|f_αβ(θ_e)|`` of the unit phase shapes: 1 for a sine, 1.15…1.33 for the trapezoid."""
    f_a, f_b, f_c = phase_shapes(theta_e, shape_kind, half_ramp_rad)
    f_alpha, f_beta = clarke(f_a, f_b, f_c)
    return math.sqrt(f_alpha * f_alpha + f_beta * f_beta)  # (faster than hypot)


def angle_table(shape_kind: int, half_ramp_rad: float) -> tuple[float, np.ndarray]:
    """Inverse of the EMF vector angle ``ψ(θ_e)`` on a uniform ψ grid.

    Returns
    -------
    (psi_start, theta_of_psi) : (float, array)
        ``theta_of_psi[j]`` is θ_e at ``ψ = psi_start + j·2π/N``, unwrapped (may exceed 2π);
        a copy of the shape's table, which is computed once.

    Raises
    ------
    ValueError
        If ``ψ(θ_e)`` is not strictly increasing, so that the angle cannot be recovered.
    """
    psi_start, theta_of_psi = _shape_table(shape_kind, half_ramp_rad)
    return psi_start, theta_of_psi.copy()


@functools.cache
def _shape_table(shape_kind: int, half_ramp_rad: float) -> tuple[float, np.ndarray]:
    """:func:`angle_table` of one shape (kept: every run of a sensorless drive reads it)."""
    theta = np.linspace(0.0, TWO_PI, 4 * ANGLE_TABLE_SIZE + 1)
    psi = np.unwrap(_shape_angles(theta, shape_kind, half_ramp_rad))
    if np.any(np.diff(psi) <= 0.0):
        raise ValueError("the EMF vector does not turn monotonically with the rotor angle")
    grid = psi[0] + np.arange(ANGLE_TABLE_SIZE + 1) * (TWO_PI / ANGLE_TABLE_SIZE)
    return float(psi[0]), np.interp(grid, psi, theta)


def identity_angle_table() -> tuple[float, np.ndarray]:
    """The table of a shape whose EMF vector angle is the rotor angle (a sine)."""
    return 0.0, np.linspace(0.0, TWO_PI, ANGLE_TABLE_SIZE + 1)


@njit(cache=True)
def _shape_angles(theta: np.ndarray, shape_kind: int, half_ramp_rad: float) -> np.ndarray:
    """``atan2(f_β, f_α) + π/2`` of the unit shapes at each angle of ``theta``."""
    psi = np.empty_like(theta)
    for j in range(theta.shape[0]):
        f_alpha, f_beta = clarke(*phase_shapes(theta[j], shape_kind, half_ramp_rad))
        psi[j] = math.atan2(f_beta, f_alpha) + 0.5 * math.pi
    return psi


@njit(cache=True)
def emf_angle(e_alpha: float, e_beta: float, psi_start: float, theta_of_psi) -> float:
    """Electrical rotor angle of an EMF vector, rad in [0, 2π) (see :func:`angle_table`)."""
    psi = wrap_angle(math.atan2(e_beta, e_alpha) + 0.5 * math.pi - psi_start)
    position = psi * (theta_of_psi.shape[0] - 1) / TWO_PI
    j = min(int(position), theta_of_psi.shape[0] - 2)
    fraction = position - j
    return wrap_angle(theta_of_psi[j] + fraction * (theta_of_psi[j + 1] - theta_of_psi[j]))


@njit(cache=True)
def rotation_sense(state, speed: float, direction: int, period: float) -> float:
    """Sense of rotation for the EMF angle, +1 or −1: the sign of the speed estimate ``speed``
    low-passed over :data:`ROTATION_FILTER_TIME_CONSTANT_S`, the commanded ``direction`` while
    that is zero. The filter starts on the first call (at the hand-over, see
    :func:`restart_rotation_sense`)."""
    f = state.floats
    if state.ints[EmfInts.SPEED_FILTER_STARTED] == 0:
        state.ints[EmfInts.SPEED_FILTER_STARTED] = 1
        f[Emf.SPEED_FILTERED] = speed
    weight = min(period / ROTATION_FILTER_TIME_CONSTANT_S, 1.0)
    f[Emf.SPEED_FILTERED] += weight * (speed - f[Emf.SPEED_FILTERED])
    if f[Emf.SPEED_FILTERED] == 0.0:
        return 1.0 if direction >= 0 else -1.0
    return 1.0 if f[Emf.SPEED_FILTERED] > 0.0 else -1.0


@njit(cache=True)
def restart_rotation_sense(state) -> None:
    """Let :func:`rotation_sense` start its filter afresh at the next call (the next hand-over)."""
    state.ints[EmfInts.SPEED_FILTER_STARTED] = 0


@njit(cache=True)
def turn_sense(state, e_alpha: float, e_beta: float, period: float) -> float:
    """Filtered sign of ``ê_prev × ê`` (+1 forward, −1 reverse, 0 unknown)."""
    f = state.floats
    cross = f[Emf.E_ALPHA_PREV] * e_beta - f[Emf.E_BETA_PREV] * e_alpha
    f[Emf.E_ALPHA_PREV] = e_alpha
    f[Emf.E_BETA_PREV] = e_beta
    weight = min(period / TURN_SENSE_TIME_CONSTANT_S, 1.0)
    f[Emf.TURN_SENSE] += weight * (np.sign(cross) - f[Emf.TURN_SENSE])
    return np.sign(f[Emf.TURN_SENSE])
