"""Commutation stage ``"six_step"``: 120° conduction with a fixed-frequency PWM (Theory,
"Six-step commutation with PWM").

In each sector Θk of the (advanced) angle the stage drives the pair that motors in the sense
of rotation: Table I's V(k+1) turning forward, V(k+4) backward (the third phase floats; the
sense is the position source's speed's, the torque reference's at standstill). The pair's
current ``i = (i_up − i_down)/2`` is held at ``±T*/k_M``, positive motoring, ``k_M`` the pair's
mean torque per ampere over its sector (Theory, "The pair constant": ``2·Ke`` on flat tops of
at least 120°, the flat-top torque of two conducting phases; ``1.654·Ke`` for a sine), by a PI
whose output voltage sets the duty ``D = v*/Vdc``, saturated to [0, 1] with conditional
integration.

The stage runs once per PWM period and its control instant is the PWM period's centre, where a
centre-aligned PWM's current equals its period's mean: the period runs from one centre to the
next, on for ``D/2``, off, on again from ``1 − D/2``. In the off-time the chopped switch opens:

- ``high_side``: the upper switch of the pair chops, its lower one stays on;
- ``low_side``: the lower one chops, the upper one stays on;
- ``complementary``: the upper one chops and its leg's lower switch conducts in the off-time
  (synchronous rectification; the inverter's dead time separates the two).

Only ``complementary`` brakes: its pair sees ``D·Vdc`` whichever way the current flows, so a
duty below the EMF's share reverses the current and returns it to the DC link. In the other two
modes the off-time shorts the pair through a switch and a diode: a reversed current would be
driven by the EMF itself, in on- and off-time alike, and nothing but R would limit it (the
current reference of those modes is therefore never negative: the drive coasts instead of
braking).

On a source with ``timed_commutation`` (a position sensor, zero-crossing detection) the
commutation falls at its instant, as a drive's commutation timer makes it, not at the next
control instant: from the position source's angle and speed at the control instant the stage
predicts when the advanced angle reaches the next sector's border (:func:`commutation_share`)
and, if that is within the period, switches to the next pair there (an edge of its own beside
the PWM's two), and tells the source where in the period it did (the timer's
``COMMUTED_SHARE``, :mod:`bldcsim.control.timer`). The prediction assumes the speed holds over
the period. A source that holds its angle at its sector's end because an edge is overdue (the
Hall sensors of a slowing rotor) makes no prediction: that commutation waits for the edge, seen
at the next control instant. Once commutated ahead of the source the stage stays in the new
sector until the source reaches it. The other sources' drives commutate at the control
instants: the observer's, and the EMF's integral, which decides the commutation from each
instant's reading, as its firmware does at each sample.

Default gains cancel the pair's pole: ``Kp = 2·L_s·ω_c``, ``Ki = 2·R·ω_c`` with the bandwidth
``ω_c = 2π·f_pwm/20``, so that the loop is first order at ω_c, well below the PWM frequency.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import ConfigError, MotorSettings, Settings
from bldcsim.control.dtc import VECTOR_LEGS, sector_from_angle, switching_vector
from bldcsim.control.motor_model import inductance_s, pair_torque_constant, shape_kind
from bldcsim.control.parts import Part, controller_parts, find, register
from bldcsim.control.timer import COMMUTED_SHARE, ROWS, SEGMENTS
from bldcsim.control.torque import torque_estimate
from bldcsim.emf_shapes import half_ramp_rad, wrap_angle
from bldcsim.inlining import INLINE
from bldcsim.state_layout import slots

HIGH_SIDE, LOW_SIDE, COMPLEMENTARY = range(3)
MODES = {"high_side": HIGH_SIDE, "low_side": LOW_SIDE, "complementary": COMPLEMENTARY}
BANDWIDTH_PWM_SHARE = 1.0 / 20.0  # default ω_c / (2π·f_pwm)
# The state: the PI's integral (V); the sector commutated into ahead of the position source
# (0: none) and its sense (int64).
Floats, FLOAT_SLOTS = slots("Floats", __name__, "INTEGRAL")
Ints, INT_SLOTS = slots("Ints", __name__, "AHEAD_SECTOR AHEAD_SENSE")
CHOP, COMMUTATE = range(2)  # what an edge of a period does
SECTOR_RAD = math.pi / 3.0
SECTOR1_START_RAD = 5.0 * math.pi / 6.0  # where sector 1 begins (dtc.sector_from_angle)
HELD_ANGLE_RAD = 1e-5
"""An angle this close to its sector's end is held there by its source (an overdue edge)."""


class SixStepParams(NamedTuple):
    """The PWM, the current PI and the motor model of the torque estimate."""

    mode: int  # HIGH_SIDE, LOW_SIDE or COMPLEMENTARY
    advance_rad: float  # electrical rad added to the angle before the sector is taken
    kp: float  # V/A
    ki: float  # V/(A·s)
    dc_voltage: float  # V, nominal: the duty's scale
    period: float  # s, the PWM (and control) period
    pole_pairs: float  # nominal, for the electrical speed of the commutation's prediction
    timed_commutation: bool  # commutate at the predicted instant (the source's capability)
    ke: float  # nominal V·s/rad
    shape_kind: int
    half_ramp_rad: float
    torque_per_current: float  # N·m/A, k_M: the pair's mean torque per ampere


def build_six_step(settings: Settings, nominal: MotorSettings) -> SixStepParams:
    """The PWM from ``[control.pwm]``, the current PI from ``[control.current]`` or the motor.

    Raises
    ------
    ConfigError
        If the control period is not the PWM period.
    """
    c = settings.control
    pwm, current = c.pwm, c.current
    if not math.isclose(c.control_period * pwm.frequency, 1.0, rel_tol=1e-9):
        raise ConfigError(
            f"control.pwm.frequency: the six-step stage runs once per PWM period; set "
            f"control.control_period = 1/frequency = {1.0 / pwm.frequency:.6g} s (got "
            f"{c.control_period:g} s)")
    bandwidth = current.bandwidth or BANDWIDTH_PWM_SHARE * 2.0 * math.pi * pwm.frequency
    kp, ki = current_pi_gains(bandwidth, nominal)
    return SixStepParams(
        mode=MODES[pwm.mode],
        advance_rad=math.radians(pwm.advance_deg),
        kp=current.kp if current.kp is not None else kp,
        ki=current.ki if current.ki is not None else ki,
        dc_voltage=settings.inverter.dc_voltage,
        period=c.control_period,
        pole_pairs=nominal.poles // 2,
        timed_commutation=find("position", controller_parts(settings)["position"])
        .timed_commutation,
        ke=nominal.ke,
        shape_kind=shape_kind(nominal),
        half_ramp_rad=half_ramp_rad(nominal.flat_top_deg),
        torque_per_current=pair_torque_constant(nominal),
    )


def current_pi_gains(bandwidth: float, motor: MotorSettings) -> tuple[float, float]:
    """``(Kp [V/A], Ki [V/(A·s)])`` cancelling the pair's pole ``2R/(2L_s)``: the closed loop of
    the pair ``2R + 2L_s·s`` is then ``ω_c/(s + ω_c)``."""
    return 2.0 * inductance_s(motor) * bandwidth, 2.0 * motor.resistance * bandwidth


class SixStepState(NamedTuple):
    """The stage's state (:data:`Floats`, :data:`Ints`)."""

    floats: np.ndarray
    ints: np.ndarray  # int64


def new_six_step_state(params: SixStepParams | None = None,
                       signals: np.ndarray | None = None) -> SixStepState:
    """An empty integrator, no commutation ahead (the ESC's and the Python duty stage's too)."""
    return SixStepState(np.zeros(FLOAT_SLOTS), np.zeros(INT_SLOTS, dtype=np.int64))


@njit(cache=True, inline=INLINE)
def six_step(params, state, theta_e, speed, meas, torque_ref, legs_out, later_legs_out,
             timer):
    """The pair of the sector, the PI's duty, the centre-aligned period with the commutation at
    its predicted instant (module docstring)."""
    currents = meas.currents
    if speed > 0.0 or speed < 0.0:
        sense = 1.0 if speed > 0.0 else -1.0
    else:  # at standstill, or no speed known yet
        sense = 1.0 if torque_ref >= 0.0 else -1.0
    vector, sector, up, down, ahead = held_pair(state, theta_e, sense, params.advance_rad)
    motoring = sense * torque_ref
    if params.mode != COMPLEMENTARY:
        motoring = max(motoring, 0.0)
    duty = _duty(params, state, motoring / params.torque_per_current,
                 0.5 * (currents[up] - currents[down]))
    torque_est = torque_estimate(theta_e, currents, params.ke, params.shape_kind,
                                 params.half_ramp_rad)
    first, second, third = timed_pwm_period(params, state, theta_e, speed, sector, sense, duty,
                                            ahead, legs_out, later_legs_out, timer)
    return vector, sector, torque_est, first, second, third


@njit(cache=True, inline=INLINE)
def timed_pwm_period(params, state, theta_e: float, speed: float, sector: int, sense: float,
                     duty: float, ahead: bool, legs_out, later_legs_out,
                     timer) -> tuple[float, float, float]:
    """:func:`pwm_period` of ``duty`` on ``sector``'s pair, commutated at the instant
    :func:`commutation_share` predicts (on a source with ``timed_commutation``, unless already
    ahead of it), which the timer's ``COMMUTED_SHARE`` then holds for the source."""
    share = 1.0
    if params.timed_commutation and not ahead:
        share = commutation_share(theta_e, params.advance_rad, sense,
                                  speed * params.pole_pairs, params.period)
    edges = pwm_period(params.mode, state, sector, sense, duty, share, legs_out,
                       later_legs_out)
    timer[COMMUTED_SHARE] = share if share < 1.0 else 0.0
    return edges


@njit(cache=True, inline=INLINE)
def conducting_pair(theta_e: float, sense: float,
                    advance_rad: float) -> tuple[int, int, int, int]:
    """``(vector, sector, up, down)``: the vector that motors in ``sense`` (+1 forward, −1
    backward) in the sector of the angle advanced by ``advance_rad``, and its phases fed from
    the upper and the lower rail."""
    sector = sector_from_angle(theta_e + sense * advance_rad)
    vector, up, down = sector_pair(sector, sense)
    return vector, sector, up, down


@njit(cache=True, inline=INLINE)
def sector_pair(sector: int, sense: float) -> tuple[int, int, int]:
    """``(vector, up, down)`` that motors in ``sense`` in ``sector``."""
    vector = switching_vector(sector, sense > 0.0)
    up, down = 0, 0
    for x in range(3):
        leg = VECTOR_LEGS[vector - 1, x]
        if leg > 0:
            up = x
        elif leg < 0:
            down = x
    return vector, up, down


@njit(cache=True, inline=INLINE)
def held_pair(state, theta_e: float, sense: float,
              advance_rad: float) -> tuple[int, int, int, int, bool]:
    """:func:`conducting_pair`, except that a commutation made ahead of the position source
    (at its predicted instant, :func:`commutation_share`) is kept until the source's angle
    reaches that sector too: the drive does not step back a sector on a rotor that came late.

    Returns
    -------
    (vector, sector, up, down, ahead) : tuple
        ``ahead``: the sector is the one commutated into ahead of the source.
    """
    vector, sector, up, down = conducting_pair(theta_e, sense, advance_rad)
    ahead = state.ints[Ints.AHEAD_SECTOR]
    if ahead == 0:
        return vector, sector, up, down, False
    if sense == state.ints[Ints.AHEAD_SENSE] and ahead == _next_sector(sector, sense):
        vector, up, down = sector_pair(ahead, sense)
        return vector, ahead, up, down, True
    state.ints[Ints.AHEAD_SECTOR] = 0  # the source has caught up (or the rotor turned back)
    return vector, sector, up, down, False


@njit(cache=True, inline=INLINE)
def _next_sector(sector: int, sense: float) -> int:
    """The sector after ``sector`` turning in ``sense``."""
    return sector % 6 + 1 if sense > 0.0 else (sector + 4) % 6 + 1


@njit(cache=True, inline=INLINE)
def commutation_share(theta_e: float, advance_rad: float, sense: float, omega_e: float,
                      period: float) -> float:
    """The share of the control period at which the angle ``theta_e`` advanced by
    ``advance_rad`` reaches the next sector's border turning at ``omega_e`` (electrical rad/s)
    in ``sense``; 1.0 if not within the period, with no speed, or while the source's own angle
    rests within :data:`HELD_ANGLE_RAD` of its sector's end (a position source holding its
    angle there for an edge that is overdue: a slowing rotor is not commutated before its
    edge, whatever the advance)."""
    if not (omega_e * sense > 0.0):
        return 1.0
    if _to_border(theta_e, sense) <= HELD_ANGLE_RAD:
        return 1.0
    share = _to_border(theta_e + sense * advance_rad, sense) / (abs(omega_e) * period)
    return share if share < 1.0 else 1.0


@njit(cache=True, inline=INLINE)
def _to_border(theta_e: float, sense: float) -> float:
    """The angle from ``theta_e`` to its sector's border ahead in ``sense``, rad."""
    within = wrap_angle(theta_e - SECTOR1_START_RAD) % SECTOR_RAD
    return SECTOR_RAD - within if sense > 0.0 else within


@njit(cache=True, inline=INLINE)
def pwm_period(mode: int, state, sector: int, sense: float, duty: float,
               commutation: float, legs_out, later_legs_out) -> tuple[float, float, float]:
    """The centre-aligned period of ``duty`` (in [0, 1]) on the pair of ``sector``, commutated
    to the next sector's pair at the share ``commutation`` (1.0: none): the legs for its start
    into ``legs_out``, those from each later edge on into the rows of ``later_legs_out``; the
    three edges, shares of the period in order (1.0: none). A commutation made is remembered
    for :func:`held_pair`."""
    pwm_on = duty > 0.0
    edges, kinds = _period_edges(duty, commutation)
    _pair_legs(mode, sector, sense, pwm_on, legs_out)
    for j in range(3):
        if edges[j] >= 1.0:
            break
        if kinds[j] == CHOP:
            pwm_on = not pwm_on
        else:
            sector = _next_sector(sector, sense)
            state.ints[Ints.AHEAD_SECTOR] = sector
            state.ints[Ints.AHEAD_SENSE] = int(sense)
        _pair_legs(mode, sector, sense, pwm_on, later_legs_out[j])
    return edges


@njit(cache=True, inline=INLINE)
def pwm_rows(mode: int, timer, sector: int, sense: float, duty: float,
             commutation: float) -> None:
    """Into the commutation timer's rows (:mod:`bldcsim.control.timer`): the legs of
    ``sector``'s pair in each segment of :func:`pwm_period`'s period of ``duty`` commutated at
    the share ``commutation`` (on or off as the PWM is there)."""
    edges, kinds = _period_edges(duty, commutation)
    on = duty > 0.0
    _pair_legs(mode, sector, sense, on, timer[ROWS:ROWS + 3])
    for j in range(SEGMENTS - 1):
        if edges[j] < 1.0 and kinds[j] == CHOP:
            on = not on
        row = ROWS + 3 * (j + 1)
        _pair_legs(mode, sector, sense, on, timer[row:row + 3])


@njit(cache=True, inline=INLINE)
def _period_edges(duty: float, commutation: float) -> tuple:
    """A centre-aligned period's edges of ``duty`` (off, then on again about its middle) and
    its commutation at the share ``commutation``, in order, with their kinds (1.0: none)."""
    chopping = 0.0 < duty < 1.0
    off_edge = 0.5 * duty if chopping else 1.0
    on_edge = 1.0 - 0.5 * duty if chopping else 1.0
    if commutation < off_edge:
        return (commutation, off_edge, on_edge), (COMMUTATE, CHOP, CHOP)
    if commutation < on_edge:
        return (off_edge, commutation, on_edge), (CHOP, COMMUTATE, CHOP)
    return (off_edge, on_edge, commutation), (CHOP, CHOP, COMMUTATE)


@njit(cache=True, inline=INLINE)
def _pair_legs(mode: int, sector: int, sense: float, on: bool, legs) -> None:
    """The legs of the pair of ``sector`` in ``sense``, in its on- or its off-time."""
    vector, up, down = sector_pair(sector, sense)
    for x in range(3):
        legs[x] = VECTOR_LEGS[vector - 1, x]
    if on:
        return
    if mode == HIGH_SIDE:
        legs[up] = 0
    elif mode == LOW_SIDE:
        legs[down] = 0
    else:
        legs[up] = -1


@njit(cache=True, inline=INLINE)
def _duty(params, state, current_ref: float, current: float) -> float:
    """PI on the pair's current; the duty in [0, 1], integrating only while unsaturated or
    while the error drives the output back inside."""
    error = current_ref - current
    voltage = params.kp * error + state.floats[Floats.INTEGRAL]
    duty = voltage / params.dc_voltage
    if (duty < 1.0 or error < 0.0) and (duty > 0.0 or error > 0.0):
        state.floats[Floats.INTEGRAL] += params.ki * error * params.period
    return min(max(duty, 0.0), 1.0)


def brakes(params: SixStepParams) -> bool:
    """Only ``complementary`` can drive a torque against the rotation (module docstring)."""
    return params.mode == COMPLEMENTARY


SIX_STEP = register(Part(
    kind="commutation", name="six_step", params_type=SixStepParams, build=build_six_step,
    new_state=new_six_step_state, functions={"step": six_step}, brakes=brakes,
))
