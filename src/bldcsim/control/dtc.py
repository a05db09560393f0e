"""Commutation stage ``"dtc"``: direct torque control, hysteresis comparator and Table I
(paper §III).

Bit order of the paper's 6-bit codes is ``(Sa+, Sa−, Sb+, Sb−, Sc+, Sc−)`` (Theory, "Direct torque
control"), so
every vector is a two-phase-on state. In sector Θk the torque-increasing vector is V(k+1) and
the torque-decreasing one V(k+4) = −V(k+1); there is no zero vector.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import MotorSettings, Settings
from bldcsim.control.motor_model import shape_kind
from bldcsim.control.parts import Part, register
from bldcsim.control.torque import torque_estimate
from bldcsim.emf_shapes import half_ramp_rad, wrap_angle
from bldcsim.inlining import INLINE

# Table I, V1…V6, in the bit order (Sa+, Sa−, Sb+, Sb−, Sc+, Sc−).
VECTOR_CODES = ("100001", "001001", "011000", "010010", "000110", "100100")


def legs_from_code(code: str) -> tuple[int, int, int]:
    """Leg commands (+1 upper on, −1 lower on, 0 off) of one 6-bit switching code.

    Raises
    ------
    ValueError
        If a code would turn on both switches of one leg (a shoot-through).
    """
    legs = []
    for leg in range(3):
        upper, lower = code[2 * leg] == "1", code[2 * leg + 1] == "1"
        if upper and lower:
            raise ValueError(f"code {code} shorts leg {'abc'[leg]}")
        legs.append(1 if upper else -1 if lower else 0)
    return tuple(legs)


VECTOR_LEGS = np.array([legs_from_code(code) for code in VECTOR_CODES], dtype=np.int64)


@njit(cache=True)
def sector_from_angle(theta_e: float) -> int:
    """Sector Θ1…Θ6 of the electrical rotor angle (Theory, "Direct torque control").

    Θ1 is θ_e ∈ [150°, 210°) — where ``e_b = +E`` and ``e_c = −E`` — and each next sector is
    60° further; equivalently Θk is where the EMF vector angle lies in [60°·k, 60°·(k+1)).
    """
    index = int(wrap_angle(theta_e - 5.0 * math.pi / 6.0) / (math.pi / 3.0))
    return min(index, 5) + 1


@njit(cache=True)
def switching_vector(sector: int, increase: bool) -> int:
    """Vector number 1…6 that Table I applies in ``sector`` (TI = V(k+1), TD = V(k+4))."""
    offset = 1 if increase else 4
    return (sector - 1 + offset) % 6 + 1


@njit(cache=True)
def torque_hysteresis(increasing: bool, torque_est: float, torque_ref: float, band: float) -> bool:
    """Two-level hysteresis comparator with memory: True means TI (increase torque)."""
    if torque_est < torque_ref - band:
        return True
    if torque_est > torque_ref + band:
        return False
    return increasing


class DTCParams(NamedTuple):
    """The hysteresis band and the motor model of the torque estimate (eq. 4)."""

    torque_band: float  # N·m, hysteresis half-band h
    ke: float  # nominal V·s/rad
    shape_kind: int
    half_ramp_rad: float


def build_dtc(settings: Settings, nominal: MotorSettings) -> DTCParams:
    """The band as set; the torque estimate from the controller's motor."""
    return DTCParams(settings.control.torque_band, nominal.ke, shape_kind(nominal),
                     half_ramp_rad(nominal.flat_top_deg))


def new_dtc_state(params: DTCParams, signals: np.ndarray) -> np.ndarray:
    """The comparator's memory at power-up: TI (1)."""
    return np.ones(1)


@njit(cache=True, inline=INLINE)
def dtc_step(params, state, theta_e, speed, meas, torque_ref, legs_out, later_legs_out,
             timer):
    """Torque estimate, hysteresis comparator and Table I; ``(vector, sector, T̂e, 1.0, 1.0,
    1.0)``: the vector is held for the whole period."""
    torque_est = torque_estimate(theta_e, meas.currents, params.ke, params.shape_kind,
                                 params.half_ramp_rad)
    increasing = torque_hysteresis(state[0] > 0.5, torque_est, torque_ref, params.torque_band)
    state[0] = 1.0 if increasing else 0.0
    sector = sector_from_angle(theta_e)
    vector = switching_vector(sector, increasing)
    for x in range(3):
        legs_out[x] = VECTOR_LEGS[vector - 1, x]
    return vector, sector, torque_est, 1.0, 1.0, 1.0


DTC = register(Part(
    kind="commutation", name="dtc", params_type=DTCParams, build=build_dtc,
    new_state=new_dtc_state, functions={"step": dtc_step},
))
