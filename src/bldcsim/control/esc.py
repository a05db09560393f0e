"""Commutation stage ``"esc"`` and speed law ``"throttle"``: a throttle-commanded six-step ESC.

The hobby ESC of drones, fans and tools has no speed loop: its input signal is a throttle,
which the firmware turns into the PWM duty of a six-step drive (Theory, "The six-step ESC").
``control.speed_controller = "throttle"`` chooses that drive; its commutation stage is
``"esc"``, and each needs the other. The throttle follows ``[throttle]`` (piecewise constant;
0 opens every leg, the motor coasts); the stage turns it into a duty, every PWM period, in this
order (``[control.esc]``, each step off by default):

1. **map**: ``d* = d_min + (1 − d_min)·min(u/u_full, 1)`` for a throttle ``u > 0``;
2. **start clamp**: for the first ``startup_commutations`` commutations since the throttle
   was last 0 (or since power-up), ``d*`` is held within ``[startup_duty, startup_duty_max]``;
3. **low-speed cap**: ``d* ≤ c(n_e)``, rising linearly from ``duty_cap_min`` at
   ``duty_cap_low_erpm`` to 1 at ``duty_cap_high_erpm`` of the electrical speed ``n_e``;
4. **current limiter**: ``d* ≤`` its ceiling, which every ``current_limit_period`` ``T``
   moves by ``−clip(K_p·T·e + K_d·(e − e_prev), ±rate·T)``, ``e = ī − I_limit`` the error of the
   mean of the last ``current_filter_samples`` readings of the bus current ``d·i_pair``
   (each the mean over one limiter period), within ``[d_min, 1]``;
5. **slew**: the duty moves toward ``d*`` by at most the slew limit times the PWM period: the
   start's while fewer than ``slew_startup_commutations`` commutations have passed or the duty
   is below ``slew_startup_duty``, the low-speed one below ``slew_high_speed_from_erpm``, the
   high-speed one above.

The advance is ``control.pwm.advance_deg``, or with ``auto_advance_deg`` a linear function of the
duty. The pair and its centre-aligned PWM period are the six-step stage's
(:mod:`bldcsim.control.six_step`, its ``control.pwm.mode``); the ESC turns forward only. The
stage counts its control periods itself (it runs every one of them), which gives the
throttle's time. It runs on its comparator front end (``control.position = "comparator"``,
:mod:`bldcsim.control.comparator`), whose timer the stage's prediction of the commutation
follows, or on a position sensor. A source whose speed turns unknown (NaN) after it was known
has lost the rotor and starts again (the comparator's desync): the start's count of
commutations begins again and the duty falls to at most half ``startup_duty``. A source that
cuts the drive (the comparator's stuck-rotor cut-out, :data:`bldcsim.control.timer.CUT_OUT`)
opens every leg, as a throttle of 0 does, until it lets the drive on again.

The parameter record holds the throttle profile's two arrays: the drive's own parts run with
numba's reference counting off, so arrays in a record cost nothing per period.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import ConfigError, EscSettings, MotorSettings, Settings
from bldcsim.control.floating_phase import next_sector
from bldcsim.control.motor_model import shape_kind
from bldcsim.control.parts import Part, register
from bldcsim.control.six_step import (
    COMPLEMENTARY,
    MODES,
    SECTOR_RAD,
    SixStepState,
    commutation_share,
    held_pair,
    new_six_step_state,
    pwm_period,
    pwm_rows,
)
from bldcsim.control.six_step import Ints as SixStepInts
from bldcsim.control.throttle_input import held_throttle
from bldcsim.control.timer import ARMED, CHAINED, CUT_OUT, DELAY, disarm
from bldcsim.control.torque import torque_estimate
from bldcsim.emf_shapes import half_ramp_rad
from bldcsim.inlining import INLINE
from bldcsim.state_layout import slots

ERPM_TO_RAD_S = 2.0 * math.pi / 60.0  # electrical rpm to electrical rad/s

# The stage's state: the six-step stage's (its commutation ahead of the source), the duty
# chain's real numbers and its counts (int64), and the current readings' ring.
Floats, FLOAT_SLOTS = slots("Floats", __name__, "DUTY CEILING LAST_ERROR BUS_CHARGE")
Ints, INT_SLOTS = slots("Ints", __name__, "STEPS THROTTLE_INDEX COMMUTATIONS LAST_SECTOR "
                        "BUS_SAMPLES READING_INDEX SPEED_KNOWN")


class EscState(NamedTuple):
    """The stage's state (:data:`Floats`, :data:`Ints`)."""

    six_step: SixStepState
    floats: np.ndarray
    ints: np.ndarray  # int64
    readings: np.ndarray  # A, the last current_filter_samples bus-current readings


class EscParams(NamedTuple):
    """The ESC's throttle-to-duty chain (module docstring), SI; speeds mechanical rad/s."""

    mode: int  # six_step.HIGH_SIDE, LOW_SIDE or COMPLEMENTARY
    period: float  # s, the PWM (and control) period
    pole_pairs: float  # nominal
    throttle_time: np.ndarray  # s, [throttle] time
    throttle_value: np.ndarray  # share, [throttle] value
    min_duty: float
    full_scale_throttle: float
    startup_duty: float
    startup_duty_max: float
    startup_commutations: int
    slew_startup: float  # share/s (inf: none)
    slew_startup_commutations: int
    slew_startup_duty: float
    slew_low_speed: float  # share/s (inf: none)
    slew_high_speed: float  # share/s (inf: none)
    slew_high_speed_from: float  # mechanical rad/s
    duty_cap_low: float  # mechanical rad/s (inf: no cap)
    duty_cap_high: float  # mechanical rad/s
    duty_cap_min: float
    advance_rad: float  # the fixed advance (without auto-advance)
    auto_advance: bool
    auto_advance_duty_low: float
    auto_advance_duty_high: float
    auto_advance_low_rad: float
    auto_advance_high_rad: float
    current_limit: float  # A (inf: no limiter)
    current_limit_kp: float  # share/(s·A)
    current_limit_kd: float  # share/A
    current_limit_rate: float  # share/s
    limiter_steps: int  # PWM periods per limiter update
    filter_samples: int
    ke: float  # nominal V·s/rad, for the torque estimate
    shape_kind: int
    half_ramp_rad: float


def build_esc(settings: Settings, nominal: MotorSettings) -> EscParams:
    """The chain from ``[control.esc]``, ``[control.pwm]`` and ``[throttle]``.

    Raises
    ------
    ConfigError
        If the speed law is not ``"throttle"``, the position source is not a sensor, the
        control period is not the PWM period or the limiter's period is not a whole number of
        PWM periods.
    """
    c = settings.control
    esc, pwm = c.esc, c.pwm
    if c.speed_controller != "throttle":
        raise ConfigError(f"control.commutation: 'esc' is throttle-commanded; set "
                          f"control.speed_controller = 'throttle' (got "
                          f"{c.speed_controller!r})")
    if c.position not in (None, "sensor", "comparator") or (c.sensorless
                                                             and c.position != "comparator"):
        raise ConfigError("control.commutation: 'esc' runs on its comparator front end "
                          "(control.position = 'comparator', control.sensorless = true) or "
                          "on a position sensor (control.position = 'sensor', "
                          "control.sensorless = false)")
    if not math.isclose(c.control_period * pwm.frequency, 1.0, rel_tol=1e-9):
        raise ConfigError(
            f"control.control_period: the ESC stage runs once per PWM period; leave it unset "
            f"or set 1/control.pwm.frequency = {1.0 / pwm.frequency:.6g} s (got "
            f"{c.control_period:g} s)")
    limiter_steps = max(round(esc.current_limit_period / c.control_period), 1)
    if esc.current_limit is not None and not math.isclose(
            limiter_steps * c.control_period, esc.current_limit_period, rel_tol=1e-6):
        raise ConfigError(
            f"control.esc.current_limit_period: must be a whole number of PWM periods "
            f"({c.control_period:.6g} s; got {esc.current_limit_period:g} s)")
    mechanical = ERPM_TO_RAD_S / (nominal.poles // 2)  # electrical rpm to mechanical rad/s
    advance = esc.auto_advance_deg or [pwm.advance_deg, pwm.advance_deg]
    return EscParams(
        mode=MODES[pwm.mode], period=c.control_period, pole_pairs=nominal.poles // 2,
        throttle_time=np.array(settings.throttle.time, dtype=np.float64),
        throttle_value=np.array(settings.throttle.value, dtype=np.float64),
        min_duty=esc.min_duty, full_scale_throttle=esc.full_scale_throttle,
        startup_duty=esc.startup_duty, startup_duty_max=esc.startup_duty_max,
        startup_commutations=esc.startup_commutations,
        slew_startup=esc.slew_startup or math.inf,
        slew_startup_commutations=esc.slew_startup_commutations,
        slew_startup_duty=esc.slew_startup_duty,
        slew_low_speed=esc.slew_low_speed or math.inf,
        slew_high_speed=esc.slew_high_speed or math.inf,
        slew_high_speed_from=esc.slew_high_speed_from_erpm * mechanical,
        duty_cap_low=(esc.duty_cap_low_erpm * mechanical if esc.duty_cap_low_erpm
                      else math.inf),
        duty_cap_high=(esc.duty_cap_high_erpm * mechanical if esc.duty_cap_high_erpm
                       else math.inf),
        duty_cap_min=esc.duty_cap_min,
        advance_rad=math.radians(pwm.advance_deg),
        auto_advance=esc.auto_advance_deg is not None,
        auto_advance_duty_low=esc.auto_advance_duty[0],
        auto_advance_duty_high=esc.auto_advance_duty[1],
        auto_advance_low_rad=math.radians(advance[0]),
        auto_advance_high_rad=math.radians(advance[1]),
        current_limit=esc.current_limit or math.inf,
        current_limit_kp=esc.current_limit_kp, current_limit_kd=esc.current_limit_kd,
        current_limit_rate=esc.current_limit_rate, limiter_steps=limiter_steps,
        filter_samples=esc.current_filter_samples,
        ke=nominal.ke, shape_kind=shape_kind(nominal),
        half_ramp_rad=half_ramp_rad(nominal.flat_top_deg),
    )


def new_esc_state(params: EscParams, signals: np.ndarray) -> EscState:
    """At power-up: no period run, the duty 0, the limiter's ceiling at full duty."""
    state = EscState(new_six_step_state(), np.zeros(FLOAT_SLOTS),
                     np.zeros(INT_SLOTS, dtype=np.int64), np.zeros(params.filter_samples))
    state.ints[Ints.THROTTLE_INDEX] = -1
    state.floats[Floats.CEILING] = 1.0
    return state


@njit(cache=True, inline=INLINE)
def esc_step(params, state, theta_e, speed, meas, torque_ref, legs_out, later_legs_out,
             timer):
    """One PWM period of the ESC (module docstring); ``(vector, sector, T̂e, edge, edge,
    edge)``, the commutation at its predicted instant (:mod:`bldcsim.control.six_step`).

    ``torque_ref`` is not used: the throttle law gives none.
    """
    t = state.ints[Ints.STEPS] * params.period
    state.ints[Ints.STEPS] += 1
    index, throttle = held_throttle(params.throttle_time, params.throttle_value,
                                    state.ints[Ints.THROTTLE_INDEX], t)
    state.ints[Ints.THROTTLE_INDEX] = index
    speed_m = speed if math.isfinite(speed) else 0.0
    if state.ints[Ints.SPEED_KNOWN] > 0 and not math.isfinite(speed):
        # The source lost the rotor and starts again: so does the start, from half the
        # start's least duty.
        state.ints[Ints.COMMUTATIONS] = 0
        state.floats[Floats.DUTY] = min(state.floats[Floats.DUTY], 0.5 * params.startup_duty)
    state.ints[Ints.SPEED_KNOWN] = 1 if math.isfinite(speed) else 0
    currents = meas.currents
    torque_est = torque_estimate(theta_e, currents, params.ke, params.shape_kind,
                                 params.half_ramp_rad)
    if throttle <= 0.0 or timer[CUT_OUT] > 0.0:
        # Stopped, or cut out by the source's stuck-rotor protection: every leg open, the
        # start begins again.
        disarm(timer)
        for x in range(3):
            legs_out[x] = 0
        state.floats[Floats.DUTY] = 0.0
        state.ints[Ints.COMMUTATIONS] = 0
        state.ints[Ints.LAST_SECTOR] = 0
        state.six_step.ints[SixStepInts.AHEAD_SECTOR] = 0  # none ahead of the source
        state.floats[Floats.BUS_CHARGE] = 0.0
        state.ints[Ints.BUS_SAMPLES] = 0
        return 0, 0, torque_est, 1.0, 1.0, 1.0
    duty = _duty(params, state, throttle, abs(speed_m))
    advance = params.advance_rad
    if params.auto_advance:
        advance = _auto_advance(params, duty)
    vector, sector, up, down, ahead = held_pair(state.six_step, theta_e, 1.0, advance)
    if sector != state.ints[Ints.LAST_SECTOR]:
        if state.ints[Ints.LAST_SECTOR] != 0:
            state.ints[Ints.COMMUTATIONS] += 1
        state.ints[Ints.LAST_SECTOR] = sector
    _limiter(params, state, duty * 0.5 * (currents[up] - currents[down]))
    omega_e = speed_m * params.pole_pairs
    share = 1.0
    if not ahead and not (timer[ARMED] > 0.0 and timer[CHAINED] == 0.0):
        share = commutation_share(theta_e, advance, 1.0, omega_e, params.period)
    if timer[ARMED] > 0.0:
        # The source waits for a crossing: the timer commutates (30° − advance)/ω after it,
        # from this sector or, chained, from the next one the stage commutates into itself.
        _complete_timer(params, timer, sector, duty, advance, omega_e, share)
    first, second, third = pwm_period(params.mode, state.six_step, sector, 1.0, duty, share,
                                      legs_out, later_legs_out)
    return vector, sector, torque_est, first, second, third


@njit(cache=True, inline=INLINE)
def _complete_timer(params, timer, sector: int, duty: float, advance: float,
                    omega_e: float, share: float) -> None:
    """The delay from the crossing to the commutation, and the legs it commutates to in each
    segment of the period (the PWM's edges and the stage's own commutation at ``share``);
    disarmed without a speed."""
    if not omega_e > 0.0:
        disarm(timer)
        return
    timer[DELAY] = max(0.5 * SECTOR_RAD - advance, 0.0) / omega_e
    after = next_sector(sector, 1.0)
    if timer[CHAINED] > 0.0:
        after = next_sector(after, 1.0)
    pwm_rows(params.mode, timer, after, 1.0, duty, share)


@njit(cache=True, inline=INLINE)
def _duty(params, state, throttle: float, speed: float) -> float:
    """Steps 1-5 of the module docstring: the period's duty in [0, 1]."""
    target = params.min_duty + (1.0 - params.min_duty) * min(
        throttle / params.full_scale_throttle, 1.0)
    if state.ints[Ints.COMMUTATIONS] < params.startup_commutations:
        target = min(max(target, params.startup_duty), params.startup_duty_max)
    if math.isfinite(params.duty_cap_high) and speed < params.duty_cap_high:
        share = (speed - params.duty_cap_low) / (params.duty_cap_high - params.duty_cap_low)
        cap = params.duty_cap_min + (1.0 - params.duty_cap_min) * min(max(share, 0.0), 1.0)
        target = min(target, cap)
    target = min(target, state.floats[Floats.CEILING])
    last = state.floats[Floats.DUTY]
    if (state.ints[Ints.COMMUTATIONS] < params.slew_startup_commutations
            or last < params.slew_startup_duty):
        rate = params.slew_startup
    elif speed < params.slew_high_speed_from:
        rate = params.slew_low_speed
    else:
        rate = params.slew_high_speed
    step = rate * params.period
    duty = min(max(target, last - step), last + step)
    duty = min(max(duty, 0.0), 1.0)
    state.floats[Floats.DUTY] = duty
    return duty


@njit(cache=True, inline=INLINE)
def _auto_advance(params, duty: float) -> float:
    """The advance, linear in the duty between its two points and held beyond them, rad."""
    share = (duty - params.auto_advance_duty_low) / (
        params.auto_advance_duty_high - params.auto_advance_duty_low)
    share = min(max(share, 0.0), 1.0)
    return params.auto_advance_low_rad + share * (
        params.auto_advance_high_rad - params.auto_advance_low_rad)


@njit(cache=True, inline=INLINE)
def _limiter(params, state, bus_current: float) -> None:
    """Accumulate the bus current; every ``limiter_steps`` periods move the ceiling (step 4)."""
    if not math.isfinite(params.current_limit):
        return
    state.floats[Floats.BUS_CHARGE] += bus_current
    state.ints[Ints.BUS_SAMPLES] += 1
    if state.ints[Ints.STEPS] % params.limiter_steps != 0:
        return
    reading = state.floats[Floats.BUS_CHARGE] / state.ints[Ints.BUS_SAMPLES]
    state.floats[Floats.BUS_CHARGE] = 0.0
    state.ints[Ints.BUS_SAMPLES] = 0
    state.readings[state.ints[Ints.READING_INDEX] % params.filter_samples] = reading
    state.ints[Ints.READING_INDEX] += 1
    count = min(state.ints[Ints.READING_INDEX], params.filter_samples)
    total = 0.0
    for j in range(count):
        total += state.readings[j]
    error = total / count - params.current_limit
    period = params.limiter_steps * params.period
    change = params.current_limit_kp * period * error + params.current_limit_kd * (
        error - state.floats[Floats.LAST_ERROR])
    bound = params.current_limit_rate * period
    state.floats[Floats.LAST_ERROR] = error
    ceiling = state.floats[Floats.CEILING] - min(max(change, -bound), bound)
    state.floats[Floats.CEILING] = min(max(ceiling, params.min_duty), 1.0)


def esc_brakes(params: EscParams) -> bool:
    """As the six-step stage: only ``complementary`` drives a torque against the rotation."""
    return params.mode == COMPLEMENTARY


ESC = register(Part(
    kind="commutation", name="esc", params_type=EscParams, build=build_esc,
    new_state=new_esc_state, functions={"step": esc_step}, brakes=esc_brakes,
    settings=EscSettings,
))


# --- the throttle law ----------------------------------------------------------------------

class ThrottleParams(NamedTuple):
    """The throttle law has nothing to set: the ESC stage reads the throttle itself (a record
    without fields, which the compiler tells from the other laws' by its type)."""


def build_throttle(settings: Settings, nominal: MotorSettings) -> ThrottleParams:
    """Raises :class:`ConfigError` unless the commutation stage is ``"esc"``."""
    if settings.control.commutation != "esc":
        raise ConfigError(f"control.speed_controller: 'throttle' drives the ESC stage; set "
                          f"control.commutation = 'esc' (got "
                          f"{settings.control.commutation!r})")
    return ThrottleParams()


def new_throttle_state(params: ThrottleParams, signals: np.ndarray) -> np.ndarray:
    """No state."""
    return np.zeros(1)


@njit(cache=True, inline=INLINE)
def throttle_law_step(params, state, speed_ref, speed_est, load_est, inertia, damping,
                      torque_min, torque_max, period, signals) -> float:
    """No speed loop: no torque reference (0)."""
    return 0.0


@njit(cache=True, inline=INLINE)
def throttle_law_reset(params, state, speed, signals) -> None:
    """Nothing to reset."""


def throttle_settling_time(params: ThrottleParams, inertia: float, damping: float,
                           tolerance_pct: float) -> float:
    """No closed loop, nothing to settle: 0 s (a throttle drive's reference is 0, which the
    verdict does not judge)."""
    return 0.0


def forward_while_throttled(settings: Settings) -> list[tuple[float, float, float]]:
    """The throttle's held levels above 0, ``(start, stop, +1)`` each (s): an ESC drives
    forward only, whatever its throttle."""
    times, values = settings.throttle.time, settings.throttle.value
    end = settings.simulation.duration
    stops = [min(stop, end) for stop in [*times[1:], end]]
    return [(start, stop, 1.0) for start, stop, value in zip(times, stops, values, strict=True)
            if value > 0.0 and start < stop]


THROTTLE = register(Part(
    kind="speed_law", name="throttle", params_type=ThrottleParams, build=build_throttle,
    new_state=new_throttle_state,
    functions={"step": throttle_law_step, "reset": throttle_law_reset},
    settling_time=throttle_settling_time, commanded_sense=forward_while_throttled,
))
