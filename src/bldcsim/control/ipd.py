"""Initial position detection: the rotor's angle at standstill from the inductance the magnet
saturates (Theory, "Initial position detection").

At rest there is no back-EMF to read, but the magnet's flux has already taken the iron part of
the way into saturation: a current whose field adds to the magnet's sees less inductance, so
its current rises faster, than one that opposes it (:mod:`bldcsim.model.saturation`, the
magnet's law). The detection applies the full link voltage in twelve (or six) directions
``α_k = k·30°`` (``k·60° + 30°``) of the stator, each for ``pulse_steps`` control periods
followed by ``wait_steps`` with every leg off (the current returns through the diodes), and
reads the current at the end of each pulse. Opposite directions follow one another, so that
the torque impulse of one pulse is taken back by the next and the rotor stays where it is
(:func:`direction_of`).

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

from bldcsim.config import ConfigError, MotorSettings, Settings

MIN_CONTRAST = 2e-3
"""Fundamental of the readings against their mean below which the magnet is not seen."""

MAX_TURN_RAD = math.radians(0.25)
"""Electrical angle a whole detection may turn the rotor by, as :func:`estimated_turn` has it.
The rotor turns two to three times as far (the opposite pulse's current differs by the very
saturation it reads, so a small speed is left after each pair): below 1° electrical."""

WAIT_MARGIN_STEPS = 2
"""Control periods with the legs off after a pulse beyond its length."""

MAX_OVERSHOOT = 1.5
"""The longest control period a given ``startup.ipd_current`` allows, in its pulse's time."""

MAX_PULSE_SHARE = 0.9
"""The default pulse's current at most this share of what the link drives through a pair."""

PAIR_REMAINDERS = 1.0 / (2.0 * math.cos(math.radians(15.0)))
"""The sum of the pairs' remainders against one pair's largest, twelve directions (six: less;
:func:`direction_of`)."""

DIRECTION_LEGS = np.array([
    (1, -1, -1), (1, 0, -1), (1, 1, -1), (0, 1, -1), (-1, 1, -1), (-1, 1, 0),
    (-1, 1, 1), (-1, 0, 1), (-1, -1, 1), (0, -1, 1), (1, -1, 1), (1, -1, 0),
], dtype=np.int64)
"""Leg commands of the direction ``α_k = k·30°`` (phase A's axis at 0°, B's at 120°)."""

DIRECTION_STEP_RAD = math.pi / 6.0
MOST_DIRECTIONS = 12  # a detection pulses in twelve directions, or six


@njit(cache=True)
def direction_of(pulse: int, directions: int) -> int:
    """The direction ``k`` of the ``pulse``-th pulse of a detection in ``directions`` (12:
    0, 6, 7, 1, 2, 8, 9, 3, …; 6: the two-phase ones 1, 7, 9, 3, 5, 11).

    Each pulse is followed by its opposite, which takes its torque impulse back; what the rotor
    has turned in between stays. Every other pair begins with the opposite sense, so that those
    remainders, of alternating sign across neighbouring directions, mostly cancel: with twelve
    their sum is ``1/(2·cos 15°)`` of one pair's largest against ``1/(2·sin 15°)`` if every
    pair began along its direction; with six the pairs begin 120° apart and cancel to first
    order.
    """
    pair = pulse // 2
    first = pair if directions == 12 else 2 * pair + 1
    first += 6 * (pair % 2)
    return (first + 6 * (pulse % 2)) % 12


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


def pulse_time(settings: Settings, nominal: MotorSettings, current: float) -> float:
    """The time the full link takes to drive ``current`` (A) through a pair of phases of the
    controller's model, ``τ = −(L_s/R)·ln(1 − 2·R·I/V_dc)``, s (the saturated plant's current
    rises above it where the magnet helps, below where it opposes)."""
    r = nominal.resistance
    return -(nominal.inductance - nominal.mutual_inductance) / r * math.log1p(
        -2.0 * r * current / settings.inverter.dc_voltage)


def estimated_turn(settings: Settings, nominal: MotorSettings, steps: int) -> float:
    """Electrical rad a detection whose pulses last ``steps`` control periods turns the rotor,
    on the controller's model.

    A pulse of ``τ`` drives the pair's current to ``I = (V_dc/2R)·(1 − exp(−R·τ/L_s))`` and
    gives the rotor the impulse ``≈ 2·Ke·I·τ`` (its rise over ``τ`` and its return through the
    diodes over about as long, at up to ``2·Ke`` per ampere); its opposite, a pulse and a wait
    later, takes it back; in between the rotor turns ``p·(2·Ke·I·τ/J)·(2·τ + margin)``. The
    pairs' remainders add up to :data:`PAIR_REMAINDERS` of that.
    """
    tc = settings.control.control_period
    r = nominal.resistance
    pulse = steps * tc
    current = settings.inverter.dc_voltage / (2.0 * r) * -math.expm1(
        -r * pulse / (nominal.inductance - nominal.mutual_inductance))
    impulse = 2.0 * nominal.ke * current * pulse
    gap = (2 * steps + WAIT_MARGIN_STEPS) * tc
    return nominal.poles / 2.0 * impulse / nominal.inertia * gap * PAIR_REMAINDERS


def detection_pulse_steps(settings: Settings, nominal: MotorSettings,
                          align_current: float) -> int:
    """Control periods of a detection pulse: those that drive ``startup.ipd_current``, or the
    alignment current, through a pair of phases (:func:`pulse_time`, rounded up), the latter
    shortened until the detection turns the rotor no more than :data:`MAX_TURN_RAD`
    (:func:`estimated_turn`), down to one period.

    Raises
    ------
    ConfigError
        If the link cannot drive ``startup.ipd_current`` through a pair of phases, or the
        control period is longer than :data:`MAX_OVERSHOOT` times its pulse (it would overshoot
        the current by as much).
    """
    reach = settings.inverter.dc_voltage / (2.0 * nominal.resistance)
    given = settings.startup.ipd_current
    tc = settings.control.control_period
    if given is not None:
        if given >= reach:
            raise ConfigError(f"startup.ipd_current: the detection's pulse current {given:.4g} A "
                              f"is beyond what the link drives through a pair of phases, "
                              f"{reach:.4g} A")
        pulse = pulse_time(settings, nominal, given)
        if tc > MAX_OVERSHOOT * pulse:
            raise ConfigError(
                f"startup.ipd_current: the detection's pulses last {pulse:.3g} s, shorter than "
                f"control.control_period / {MAX_OVERSHOOT:g} ({tc:.3g} s / {MAX_OVERSHOOT:g}); "
                "shorten the control period or raise startup.ipd_current")
        return max(1, math.ceil(pulse / tc - 1e-9))
    current = min(align_current, MAX_PULSE_SHARE * reach)
    steps = max(1, math.ceil(pulse_time(settings, nominal, current) / tc - 1e-9))
    while steps > 1 and estimated_turn(settings, nominal, steps) > MAX_TURN_RAD:
        steps -= 1
    return steps
