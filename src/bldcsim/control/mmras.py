"""Modified model-reference adaptive speed controller, MIT rule (paper §IV, corrected).

Behind the DTC torque loop the speed loop sees ``ω = (T* − T_L)/(J·s + B)`` (paper-notes §6;
the printed eq. 5 is not that plant). The reference model is

    G_m(s) = ω_n² / (s² + 2ζ·ω_n·s + ω_n²),   y_m = G_m[ω*],

the control law ``T* = θ₁·ω* − θ₂·e`` with ``e = ω̂ − y_m`` (eq. 7), optionally plus the load
estimate, saturated at the torque limit, and the MIT rule with the factor ``e`` the printed
eqs. (14)–(15) lack and with their signs corrected::

    dθ₁/dt = −γ₁·e·u_f/(1 + u_f²),   u_f = G_f[ω*]   (normalised)
    dθ₂/dt = +γ₂·e·G_f[e]

with the sensitivity filter ``G_f = p/(s + p)``, ``p = (B̂ + θ₂)/Ĵ`` (the closed loop's pole for
the error), θ₂ kept within bounds and adaptation frozen while T* saturates. Discretised at the
speed-loop period (semi-implicit Euler for the model, forward Euler for filters and gains).
"""

import math

import numpy as np
from numba import njit

from bldcsim.params import MMRASParams

# Layout of the MMRAS state array.
THETA1, THETA2, MODEL_SPEED, MODEL_ACCELERATION, REFERENCE_FILTERED, ERROR_FILTERED = range(6)
MMRAS_STATE_SIZE = 6
# The model never asks for more than this share of the torque limit (paper-notes §6: 5.8 of 8).
MODEL_TORQUE_SHARE = 0.7


def model_natural_frequency(inertia: float, torque_limit: float, speed_step: float) -> float:
    """ω_n of the critically damped model whose peak acceleration needs 70 % of the limit.

    A step of size ``A`` through ``ω_n²/(s + ω_n)²`` peaks in acceleration at ``A·ω_n/e``
    (at ``t = 1/ω_n``); ``J·A·ω_n/e = 0.7·T_max`` gives ω_n.
    """
    return math.e * MODEL_TORQUE_SHARE * torque_limit / (inertia * max(abs(speed_step), 1e-9))


def new_mmras_state(params: MMRASParams) -> np.ndarray:
    """Initial gains, model at rest."""
    state = np.zeros(MMRAS_STATE_SIZE)
    state[THETA1] = params.theta1_initial
    state[THETA2] = params.theta2_initial
    return state


@njit(cache=True)
def start_model(state, speed: float, mm: MMRASParams) -> None:
    """Start the speed law afresh (at each hand-over): the reference model at the present
    speed, at rest, the sensitivity filters empty and the gains at their initial values.

    Learnt gains are not carried over a hand-back to the start-up: θ₁ holds ``B + T_L/ω*``,
    which changes with the direction, and a reference that fell to zero had passed ``u_f``
    through the ~1 rad/s where the normalised θ₁ law is most sensitive (θ₁ went from 0.002 to
    −0.37 N·m·s/rad, enough to brake at the torque limit when 1500 rpm was asked again).
    """
    state[THETA1] = mm.theta1_initial
    state[THETA2] = mm.theta2_initial
    state[MODEL_SPEED] = speed
    state[MODEL_ACCELERATION] = 0.0
    state[REFERENCE_FILTERED] = 0.0
    state[ERROR_FILTERED] = 0.0


@njit(cache=True)
def mmras_step(state, speed_ref: float, speed_est: float, load_est: float, inertia: float,
               damping: float, torque_limit: float, mm: MMRASParams, period: float) -> float:
    """One speed-loop update; returns the torque reference, N·m."""
    error = speed_est - state[MODEL_SPEED]
    torque = state[THETA1] * speed_ref - state[THETA2] * error
    if mm.load_feedforward:
        torque += load_est
    saturated = abs(torque) > torque_limit
    torque = min(max(torque, -torque_limit), torque_limit)
    # Sensitivity filter G_f = p/(s + p); p·Ts kept below 1 for the forward Euler step.
    weight = min((damping + state[THETA2]) / inertia * period, 1.0)
    state[REFERENCE_FILTERED] += weight * (speed_ref - state[REFERENCE_FILTERED])
    state[ERROR_FILTERED] += weight * (error - state[ERROR_FILTERED])
    if not saturated:
        u_f = state[REFERENCE_FILTERED]
        state[THETA1] -= period * mm.gamma1 * error * u_f / (1.0 + u_f * u_f)
        theta2 = state[THETA2] + period * mm.gamma2 * error * state[ERROR_FILTERED]
        state[THETA2] = min(max(theta2, mm.theta2_min), mm.theta2_max)
    # Reference model, critically damped unless told otherwise.
    wn = mm.natural_frequency
    state[MODEL_ACCELERATION] += period * (wn * wn * (speed_ref - state[MODEL_SPEED])
                                           - 2.0 * mm.damping * wn
                                           * state[MODEL_ACCELERATION])
    state[MODEL_SPEED] += period * state[MODEL_ACCELERATION]
    return torque
