"""Speed law ``"mmras"``: modified model-reference adaptive speed control, MIT rule (paper §IV,
corrected).

Behind the DTC torque loop the speed loop sees ``ω = (T* − T_L)/(J·s + B)`` (the printed
eq. 5 is not that plant; Theory, "The PI speed law"). The reference model is

    G_m(s) = ω_n² / (s² + 2ζ·ω_n·s + ω_n²),   y_m = G_m[ω*],

the control law ``T* = θ₁·ω* − θ₂·e`` with ``e = ω̂ − y_m`` (eq. 7), optionally plus the load
estimate, saturated at the torque limit, and the MIT rule with the factor ``e`` the printed
eqs. (14)–(15) lack and with their signs corrected::

    dθ₁/dt = −γ₁·e·u_f/(1 + u_f²),   u_f = G_f[ω*]   (normalised)
    dθ₂/dt = +γ₂·e·G_f[e]

with the sensitivity filter ``G_f = p/(s + p)``, ``p = (B̂ + θ₂)/Ĵ`` (the closed loop's pole for
the error), θ₂ kept within bounds and adaptation frozen while T* saturates. Discretised at the
speed-loop period (semi-implicit Euler for the model, forward Euler for filters and gains).

Held at speed, the law is a PI on the error: ``kp = θ₂`` and ``ki = γ₁·ω*·u_f/(1 + u_f²)``,
at most γ₁. On a position sensor the speed it reads is late, on Hall sensors on average a
sector (:func:`~bldcsim.control.position.hall_speed_delay`), so θ₂ and γ₁ are bounded by the
gains of the critically damped PI whose bandwidth that delay allows
(:func:`measurement_bandwidth`).
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import ConfigError, MMRASSettings, MotorSettings, Settings
from bldcsim.control.parts import Part, register
from bldcsim.control.position import encoder_speed_delay, hall_speed_delay
from bldcsim.control.settling import second_order_settling_time
from bldcsim.inlining import INLINE
from bldcsim.signals import RPM_TO_RAD_S, Signal
from bldcsim.state_layout import slots

# The MMRAS state array: its gains, the reference model's speed and acceleration, and the
# filtered reference and error of the adaptation.
Mmras, MMRAS_STATE_SIZE = slots("Mmras", __name__, "THETA1 THETA2 MODEL_SPEED MODEL_ACCELERATION "
                                                 "REFERENCE_FILTERED ERROR_FILTERED")
# The model never asks for more than this share of the torque limit (Theory, "The MMRAS speed law").
MODEL_TORQUE_SHARE = 0.7
MODEL_LIMIT_TS = 0.5  # largest ω_n·Ts of the reference model
MIN_STEP_SHARE = 0.05  # the model is sized for at least this share of rated speed
# Phase the speed measurement's delay may cost at the error loop's crossover: with the 14° of
# the PI's zero a quarter of the crossover below it, about 45° of phase margin remain.
DELAY_PHASE = math.radians(30.0)


class MMRASParams(NamedTuple):
    """Model-reference adaptive speed controller (paper §IV; Theory, "The MMRAS speed law")."""

    natural_frequency: float  # rad/s, ω_n of the reference model
    damping: float  # ζ of the reference model
    gamma1: float  # adaptation gain of θ₁
    gamma2: float  # adaptation gain of θ₂
    theta1_initial: float  # N·m·s/rad
    theta2_initial: float  # N·m·s/rad
    theta2_min: float
    theta2_max: float
    load_feedforward: bool  # add the load-torque estimate to T*


def model_natural_frequency(inertia: float, torque_limit: float, speed_step: float) -> float:
    """ω_n of the critically damped model whose peak acceleration needs 70 % of the limit.

    A step of size ``A`` through ``ω_n²/(s + ω_n)²`` peaks in acceleration at ``A·ω_n/e``
    (at ``t = 1/ω_n``); ``J·A·ω_n/e = 0.7·T_max`` gives ω_n.
    """
    return math.e * MODEL_TORQUE_SHARE * torque_limit / (inertia * max(abs(speed_step), 1e-9))


def reference_step(settings: Settings) -> float:
    """The speed step the model is sized for, mechanical rad/s: the step of the reference, the
    largest change of a table."""
    r = settings.reference
    if r.kind == "table":
        table_speed = np.asarray(r.table_speed_rpm, dtype=np.float64) * RPM_TO_RAD_S
        return float(np.max(table_speed) - np.min(table_speed))
    return r.speed_rpm * RPM_TO_RAD_S - r.initial_speed_rpm * RPM_TO_RAD_S


def slowest_held_speed(settings: Settings) -> float:
    """The slowest non-zero speed the reference holds, mechanical rad/s; NaN if none.

    A step's or a ramp's initial speed counts only if it is held for a while (``time > 0``),
    each breakpoint of a table counts.
    """
    r = settings.reference
    if r.kind == "table":
        speeds = list(r.table_speed_rpm)
    else:
        speeds = [r.speed_rpm] + ([r.initial_speed_rpm] if r.time > 0.0 else [])
    held = [abs(v) for v in speeds if v != 0.0]
    return min(held) * RPM_TO_RAD_S if held else math.nan


def measurement_bandwidth(settings: Settings, nominal: MotorSettings) -> float:
    """The bandwidth ω_b of the speed loop that the speed measurement's delay allows, rad/s.

    The critically damped PI of bandwidth ω_b (``kp = 2ω_b·J − B``, ``ki = ω_b²·J``) crosses
    over near ``2ω_b``, where a measurement ``τ`` old costs ``2ω_b·τ`` of phase:
    ``ω_b = DELAY_PHASE/(2τ)``. ``τ`` is the position sensor's: the Hall speed's at the slowest
    speed the reference holds (7.2 ms at 1500 rpm on one pole pair and a 1 ms speed loop:
    36 rad/s), the encoder's one speed-loop period (262 rad/s at 1 ms). Infinite (no bound)
    for a sensorless source, whose speed observer the law's θ₂ does not see the delay of, and
    on Halls for a reference that holds no speed but zero.
    """
    c = settings.control
    if c.sensorless or c.position not in (None, "sensor"):
        return math.inf
    if settings.sensors.position == "encoder":
        return DELAY_PHASE / (2.0 * encoder_speed_delay(c.speed_period))
    speed = slowest_held_speed(settings)
    if math.isnan(speed):
        return math.inf
    return DELAY_PHASE / (2.0 * hall_speed_delay(nominal.poles / 2.0, speed, c.speed_period))


def build_mmras(settings: Settings, nominal: MotorSettings) -> MMRASParams:
    """MMRAS gains; the model's ω_n from the controller's J, the torque limit and the step;
    θ₂ and γ₁ no larger than the speed measurement allows (:func:`measurement_bandwidth`).

    Raises
    ------
    ConfigError
        If the given ω_n is too fast for the speed-loop period.
    """
    mm, c = settings.control.mmras, settings.control
    step = reference_step(settings)
    rated = nominal.rated_speed_rpm * RPM_TO_RAD_S
    limit = MODEL_LIMIT_TS / c.speed_period
    if mm.natural_frequency is not None and mm.natural_frequency > limit:
        raise ConfigError(
            f"control.mmras.natural_frequency: must be <= {limit:g} rad/s (0.5/speed_period: "
            f"the model is integrated at the speed-loop period; got {mm.natural_frequency:g})")
    # A small step would ask for a very fast model: size it for 5 % of rated speed at least.
    natural_frequency = mm.natural_frequency or min(
        model_natural_frequency(nominal.inertia, c.torque_limit,
                                max(abs(step), MIN_STEP_SHARE * rated)), limit)
    bandwidth = measurement_bandwidth(settings, nominal)
    theta2_max = max(min(mm.theta2_max, 2.0 * bandwidth * nominal.inertia - nominal.damping),
                     mm.theta2_min)
    return MMRASParams(
        natural_frequency=natural_frequency,
        damping=mm.damping,
        gamma1=min(mm.gamma1, bandwidth * bandwidth * nominal.inertia),
        gamma2=mm.gamma2,
        theta1_initial=mm.theta1_initial,
        theta2_initial=min(mm.theta2_initial, theta2_max),
        theta2_min=mm.theta2_min,
        theta2_max=theta2_max,
        load_feedforward=mm.load_feedforward,
    )


def new_mmras_state(params: MMRASParams, signals: np.ndarray) -> np.ndarray:
    """Initial gains, model at rest."""
    state = np.zeros(MMRAS_STATE_SIZE)
    state[Mmras.THETA1] = params.theta1_initial
    state[Mmras.THETA2] = params.theta2_initial
    _publish(state, signals)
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
    state[Mmras.THETA1] = mm.theta1_initial
    state[Mmras.THETA2] = mm.theta2_initial
    state[Mmras.MODEL_SPEED] = speed
    state[Mmras.MODEL_ACCELERATION] = 0.0
    state[Mmras.REFERENCE_FILTERED] = 0.0
    state[Mmras.ERROR_FILTERED] = 0.0


@njit(cache=True)
def mmras_step(state, speed_ref: float, speed_est: float, load_est: float, inertia: float,
               damping: float, torque_min: float, torque_max: float, mm: MMRASParams,
               period: float) -> float:
    """One speed-loop update; returns the torque reference, N·m."""
    error = speed_est - state[Mmras.MODEL_SPEED]
    torque = state[Mmras.THETA1] * speed_ref - state[Mmras.THETA2] * error
    if mm.load_feedforward:
        torque += load_est
    saturated = torque > torque_max or torque < torque_min
    torque = min(max(torque, torque_min), torque_max)
    # Sensitivity filter G_f = p/(s + p); p·Ts kept below 1 for the forward Euler step.
    weight = min((damping + state[Mmras.THETA2]) / inertia * period, 1.0)
    state[Mmras.REFERENCE_FILTERED] += weight * (speed_ref - state[Mmras.REFERENCE_FILTERED])
    state[Mmras.ERROR_FILTERED] += weight * (error - state[Mmras.ERROR_FILTERED])
    if not saturated:
        u_f = state[Mmras.REFERENCE_FILTERED]
        state[Mmras.THETA1] -= period * mm.gamma1 * error * u_f / (1.0 + u_f * u_f)
        theta2 = state[Mmras.THETA2] + period * mm.gamma2 * error * state[Mmras.ERROR_FILTERED]
        state[Mmras.THETA2] = min(max(theta2, mm.theta2_min), mm.theta2_max)
    # Reference model, critically damped unless told otherwise.
    wn = mm.natural_frequency
    state[Mmras.MODEL_ACCELERATION] += period * (
        wn * wn * (speed_ref - state[Mmras.MODEL_SPEED])
        - 2.0 * mm.damping * wn * state[Mmras.MODEL_ACCELERATION])
    state[Mmras.MODEL_SPEED] += period * state[Mmras.MODEL_ACCELERATION]
    return torque


@njit(cache=True, inline=INLINE)
def _publish(state, signals) -> None:
    """The model's speed and the gains, for the record."""
    signals[Signal.SPEED_MODEL_RPM] = state[Mmras.MODEL_SPEED]
    signals[Signal.MMRAS_THETA1] = state[Mmras.THETA1]
    signals[Signal.MMRAS_THETA2] = state[Mmras.THETA2]


@njit(cache=True, inline=INLINE)
def mmras_law_step(params, state, speed_ref, speed_est, load_est, inertia, damping,
                   torque_min, torque_max, period, signals) -> float:
    """One speed-loop update (:func:`mmras_step`); the torque reference, N·m."""
    torque = mmras_step(state, speed_ref, speed_est, load_est, inertia, damping, torque_min,
                        torque_max, params, period)
    _publish(state, signals)
    return torque


@njit(cache=True, inline=INLINE)
def mmras_law_reset(params, state, speed, signals) -> None:
    """Start afresh at ``speed`` (:func:`start_model`)."""
    start_model(state, speed, params)
    _publish(state, signals)


def mmras_settling_time(params: MMRASParams, inertia: float, damping: float,
                        tolerance_pct: float) -> float:
    """Settling time of the reference model the law makes the drive follow, s."""
    return second_order_settling_time(params.natural_frequency, params.damping, tolerance_pct)


MMRAS = register(Part(
    kind="speed_law", name="mmras", params_type=MMRASParams, build=build_mmras,
    new_state=new_mmras_state, functions={"step": mmras_law_step, "reset": mmras_law_reset},
    settling_time=mmras_settling_time,
    settings=MMRASSettings,
))
