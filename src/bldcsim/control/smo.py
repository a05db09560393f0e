"""Sliding-mode observer of the stationary-frame back-EMF (paper eq. 18; Theory, "The sliding-mode
observer").

Per axis (α shown, β alike), with the current error ``S = i − î``::

    dî/dt = (−R·i − ê + v)/L_s + k1·sat(S/Φ)
    dê/dt = k3·sat(S/Φ),   k3 < 0

(the printed eq. 18 has the opposite sign of the EMF gains). Inside the boundary layer the
error dynamics are ``s² + (k1/Φ)·s + |k3|/(L_s·Φ)``, so ``k1 = 2ζ·ω_o·Φ`` and
``|k3| = ω_o²·L_s·Φ`` place both poles at ``−ω_o`` for ζ = 1. Discretised by forward Euler at the
control period over the interval that just ended, whose average terminal voltage is measured.

The model's inductance ``L̂_s`` is identified from the measurements while ``identify`` is set
(the drive sets it during the alignment). A wrong ``L̂_s`` adds ``(L_s − L̂_s)·di/dt`` to ê:
under hysteresis switching and at every commutation that is a burst of tens of volts, and the
drive lost its speed with ``L̂_s`` 5 % off. Over one control period the phase equations give,
in the stationary frame, ``u = v̄ − R·ī = L_s·Δi/Tc + ē``; differenced from one period to the
next the slow EMF drops out, ``Δu = L_s·Δd``. ``L̂_s`` is its instrumental-variable estimate
``Σ Δu·z / Σ Δd·z`` with the instrument ``z = Δv̄``, the change of the measured voltage: current
noise in ``Δd`` does not correlate with it while the switching pattern is open-loop, as the
alignment's PWM is. (Running, the hysteresis decisions follow the noisy currents, and the same
estimate read 5–9 % low with 0.05 A of noise.) The gain ``k3`` follows ``L̂_s`` so that the
poles stay where the gains put them.
"""

import math

import numpy as np
from numba import njit

# Layout of the observer state array.
(I_ALPHA, I_BETA, E_ALPHA, E_BETA, I_ALPHA_PREV, I_BETA_PREV, PRIMED, INDUCTANCE, IV_NUM, IV_DEN,
 IV_PERIODS, V_ALPHA_MEAN, V_BETA_MEAN) = range(13)
SMO_STATE_SIZE = 13
IDENTIFY_MIN_PERIODS = 200
"""Periods the estimate of ``L̂_s`` needs before it replaces the nominal value."""
INSTRUMENT_TIME_S = 2e-3
"""Time constant of the voltage mean taken out of the instrument, s."""
INDUCTANCE_RANGE = (0.5, 2.0)
"""``L̂_s`` is kept within this range of the nominal ``L_s``."""


def observer_gains(bandwidth: float, damping: float, boundary_layer: float,
                   inductance_s: float) -> tuple[float, float]:
    """``(k1, k3)`` for observer bandwidth ω_o (rad/s), damping ζ and boundary layer Φ (A)."""
    return 2.0 * damping * bandwidth * boundary_layer, -bandwidth**2 * inductance_s * boundary_layer


def default_boundary_layer(dc_voltage: float, control_period: float, inductance_s: float,
                           emf_peak: float, bandwidth: float, damping: float) -> float:
    """Φ from the motor: above one period's current ripple and satisfying the reaching condition.

    The current changes by up to ``Vdc·Tc/L_s`` in one control period, so a narrower layer
    chatters. Sliding needs ``k1 > max|e_αβ|/L_s`` (Theory, "The sliding-mode observer"); with
    ``k1 = 2ζ·ω_o·Φ`` that is ``Φ > max|e_αβ|/(2ζ·ω_o·L_s)``, taken here with a 1.5 margin.
    """
    ripple = dc_voltage * control_period / inductance_s
    reaching = 1.5 * emf_peak / (2.0 * damping * bandwidth * inductance_s)
    return max(ripple, reaching)


def new_smo_state(inductance_s: float) -> np.ndarray:
    """Observer at rest: zero current and EMF estimates, no previous sample yet, the nominal
    inductance ``inductance_s`` (H)."""
    state = np.zeros(SMO_STATE_SIZE)
    state[INDUCTANCE] = inductance_s
    return state


@njit(cache=True)
def sat(x: float) -> float:
    """Saturation: ``x`` clipped to [−1, 1]."""
    return min(max(x, -1.0), 1.0)


@njit(cache=True)
def smo_update(state, i_alpha: float, i_beta: float, v_alpha: float, v_beta: float,
               obs, period: float, identify: bool) -> None:
    """Advance the observer over the control period that just ended.

    Parameters
    ----------
    state : float array
        Observer state (see the layout constants), updated in place.
    i_alpha, i_beta : float
        Currents measured now, A.
    v_alpha, v_beta : float
        Mean stationary-frame voltage over the period that just ended, V.
    obs : SMOParams
        The position source's parameters (:class:`bldcsim.control.smo_source.SMOParams`).
    period : float
        Control period Tc, s.
    identify : bool
        Identify ``L̂_s`` from this period (the switching pattern is open-loop).
    """
    if state[PRIMED] == 0.0:
        state[I_ALPHA] = state[I_ALPHA_PREV] = i_alpha
        state[I_BETA] = state[I_BETA_PREV] = i_beta
        state[PRIMED] = 1.0
        return
    i_a_prev, i_b_prev = state[I_ALPHA_PREV], state[I_BETA_PREV]
    if obs.identify_inductance:
        _identify_inductance(state, i_alpha, i_beta, v_alpha, v_beta, obs, period, identify)
    s_alpha = sat((i_a_prev - state[I_ALPHA]) / obs.boundary_layer)
    s_beta = sat((i_b_prev - state[I_BETA]) / obs.boundary_layer)
    r, l_s = obs.resistance, state[INDUCTANCE]
    k3 = obs.k3 * l_s / obs.inductance_s
    state[I_ALPHA] += period * ((-r * i_a_prev - state[E_ALPHA] + v_alpha) / l_s
                                + obs.k1 * s_alpha)
    state[I_BETA] += period * ((-r * i_b_prev - state[E_BETA] + v_beta) / l_s + obs.k1 * s_beta)
    state[E_ALPHA] += period * k3 * s_alpha
    state[E_BETA] += period * k3 * s_beta
    state[I_ALPHA_PREV] = i_alpha
    state[I_BETA_PREV] = i_beta


@njit(cache=True)
def _identify_inductance(state, i_alpha: float, i_beta: float, v_alpha: float, v_beta: float,
                         obs, period: float, identify: bool) -> None:
    """One period of the instrumental-variable estimate of ``L̂_s`` (module documentation).

    The instrument is the measured voltage less its mean over :data:`INSTRUMENT_TIME_S`: the
    PWM's pattern, without the slow EMF of a rotor that swings into its parking angle. The sums
    grow only while ``identify`` holds; ``L̂_s`` follows them once they hold
    :data:`IDENTIFY_MIN_PERIODS` periods.
    """
    i_a_prev, i_b_prev = state[I_ALPHA_PREV], state[I_BETA_PREV]
    weight = min(period / INSTRUMENT_TIME_S, 1.0)
    state[V_ALPHA_MEAN] += weight * (v_alpha - state[V_ALPHA_MEAN])
    state[V_BETA_MEAN] += weight * (v_beta - state[V_BETA_MEAN])
    if not identify:
        return
    z_a, z_b = v_alpha - state[V_ALPHA_MEAN], v_beta - state[V_BETA_MEAN]
    u_a = v_alpha - obs.resistance * 0.5 * (i_alpha + i_a_prev)
    u_b = v_beta - obs.resistance * 0.5 * (i_beta + i_b_prev)
    d_a = (i_alpha - i_a_prev) / period
    d_b = (i_beta - i_b_prev) / period
    state[IV_NUM] += u_a * z_a + u_b * z_b
    state[IV_DEN] += d_a * z_a + d_b * z_b
    state[IV_PERIODS] += 1.0
    if state[IV_PERIODS] >= IDENTIFY_MIN_PERIODS and state[IV_DEN] > 0.0:
        low, high = INDUCTANCE_RANGE
        state[INDUCTANCE] = min(max(state[IV_NUM] / state[IV_DEN], low * obs.inductance_s),
                                high * obs.inductance_s)


@njit(cache=True)
def identified_inductance(state) -> float:
    """``L̂_s``, H: the nominal value until the identification has enough data."""
    return state[INDUCTANCE]


@njit(cache=True)
def emf_magnitude(state) -> float:
    """``|ê_αβ|``, V."""
    return math.sqrt(state[E_ALPHA] ** 2 + state[E_BETA] ** 2)  # (faster than hypot)
