"""Initial position detection: the rotor's angle at standstill from the inductance the magnet
saturates (Theory, "Initial position detection").

At rest there is no back-EMF to read, but the magnet's flux has already taken the iron part of
the way into saturation: a current whose field adds to the magnet's sees less inductance, so
its current rises faster, than one that opposes it (:mod:`bldcsim.model.saturation`, the
magnet's law). The detection applies the full link voltage in twelve (or six) directions
``α_k = k·30°`` (``k·60° + 30°``) of the stator, each for ``pulse_steps`` control periods
followed by ``wait_steps`` with every leg off (the current returns through the diodes), and
reads the current at the end of each pulse. Opposite directions follow one another, so that
the torque impulse of one pulse is taken back by the next and the rotor stays where it is.

A direction's reading is ``m_k = Σ_x l_x·i_x`` (``l_x`` its leg commands), scaled by
``L_eq/(2·L_s)``: the three-phase directions' path (``1.5·L_s``, ``1.5·R``) draws 4/3 of the
two-phase ones' current without saturation. The readings' fundamental over the directions,
``Σ_k m_k·exp(j·α_k)``, points along the magnet: the rotor's electrical angle is its angle plus
π (the magnet's axis lies at ``θ_e + π`` in the stator's frame of the EMF shapes: a current
along ``α`` parks the rotor at ``θ_e = α + π``). Its amplitude against the readings' mean is
the *contrast*; below :data:`MIN_CONTRAST` the readings do not show the magnet (a motor whose
iron does not saturate measurably) and the start-up falls back to the alignment.
"""

import math

import numpy as np
from numba import njit

MIN_CONTRAST = 2e-3
"""Fundamental of the readings against their mean below which the magnet is not seen."""

DIRECTION_LEGS = np.array([
    (1, -1, -1), (1, 0, -1), (1, 1, -1), (0, 1, -1), (-1, 1, -1), (-1, 1, 0),
    (-1, 1, 1), (-1, 0, 1), (-1, -1, 1), (0, -1, 1), (1, -1, 1), (1, -1, 0),
], dtype=np.int64)
"""Leg commands of the direction ``α_k = k·30°`` (phase A's axis at 0°, B's at 120°)."""

DIRECTION_STEP_RAD = math.pi / 6.0


@njit(cache=True)
def direction_of(pulse: int, directions: int) -> int:
    """The direction ``k`` of the ``pulse``-th pulse of a detection in ``directions`` (12:
    0, 6, 1, 7, …; 6: the two-phase ones 1, 7, 3, 9, 5, 11): each followed by its
    opposite."""
    first = pulse // 2 if directions == 12 else 2 * (pulse // 2) + 1
    return first + 6 * (pulse % 2)


@njit(cache=True)
def detection_legs(pulse: int, step: int, directions: int, pulse_steps: int, legs_out) -> None:
    """The legs at ``step`` of ``pulse``: its direction for ``pulse_steps`` periods, then off."""
    k = direction_of(pulse, directions)
    for x in range(3):
        legs_out[x] = DIRECTION_LEGS[k, x] if step < pulse_steps else 0


@njit(cache=True)
def reading(pulse: int, directions: int, currents) -> float:
    """The pulse's reading ``m_k`` (see the module), A-scaled, from the currents at its end."""
    k = direction_of(pulse, directions)
    total = 0.0
    active = 0
    for x in range(3):
        total += DIRECTION_LEGS[k, x] * currents[x]
        active += abs(DIRECTION_LEGS[k, x])
    return total * (0.75 if active == 3 else 1.0)


@njit(cache=True)
def rotor_angle(readings, directions: int) -> tuple[float, float]:
    """``(θ_e, contrast)``: the rotor's electrical angle (rad, in [0, 2π)) and the contrast
    from the readings of the pulses (in pulse order)."""
    real = imag = mean = 0.0
    for pulse in range(directions):
        alpha = direction_of(pulse, directions) * DIRECTION_STEP_RAD
        real += readings[pulse] * math.cos(alpha)
        imag += readings[pulse] * math.sin(alpha)
        mean += readings[pulse]
    if mean <= 0.0:
        return 0.0, 0.0
    contrast = 2.0 * math.hypot(real, imag) / mean
    angle = math.atan2(imag, real) + math.pi
    return angle % (2.0 * math.pi), contrast
