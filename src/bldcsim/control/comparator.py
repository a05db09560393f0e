"""Position source ``"comparator"``: an ESC firmware's zero-crossing detection on its
comparator front end, with its own commutation timer (Theory, "The comparator front end").

The front end (:mod:`bldcsim.model.comparator`) gives each terminal's comparator against the
virtual neutral; this source reads the floating phase's, as the firmware of the common
six-step ESC does. It keeps the firmware's *commutation interval* ``c``, one sector's time, and:

- **polling mode** (from the start and at low speed): at every control instant the comparator
  is read; a crossing is more than ``polling_reads`` reads of the level the EMF takes past
  zero (``polling_reads_start`` while fewer than 5 crossings have passed since the start),
  the count starting again after more than ``polling_reject_reads`` reads of the old level.
  ``c ← (t + 3c)/4`` with ``t`` the time since the last crossing; the commutation follows
  ``c/2 − advance`` later, at once while fewer than 5 crossings have passed. Polling does not
  blank.
- **interrupt mode** (once ``c < polling_until_interval``, or after more than
  ``polling_crossings`` crossings): the comparator's edge to that level is the crossing,
  unless it comes within ``blanking·c`` of the last crossing, or the level does not hold over
  the filter's re-reads (``filter_reads`` of ``filter_read_time`` each, by the mean interval;
  the crossing's time is the edge's plus the re-reads). A level reached before the blanking's
  end gives no edge of its own; with ``switching_edges`` the comparator's input rings at every
  switching of the inverter, as on a real board, and the first switching after the blanking
  where the comparator shows the level is the edge (a rotor that ran ahead is caught so);
  without, no crossing. At the commutation after a crossing,
  ``c ← (c + (t₁ + t₂)/2)/2``, ``t₁``, ``t₂`` the last two crossing intervals. Back to polling
  once the mean interval exceeds ``polling_from_interval``.
- the commutation comes ``c/2 − advance`` after the crossing (30° less the advance, at the
  speed ``c`` says): the source's angle runs from the sector's middle at the crossing at
  ``60°/c``, and the ESC stage, which adds its advance, commutates where that angle reaches the
  sector's border, within the PWM period (:func:`bldcsim.control.six_step.commutation_share`).
  Before the crossing the angle waits short of the middle; in interrupt mode the source arms
  the commutation timer for the period ahead (:mod:`bldcsim.control.timer`), which commutates
  on the edge itself within the period, and, once the crossing is seen, for the next sector's
  crossing after the stage's own commutation;
- no crossing ``timeout`` after the last one (or the last forced commutation): a commutation is
  forced, the drive returns to polling and counts the crossings from 0 again. A rotor at rest
  is started so: the stage drives one pair, and each timeout steps it on;
- **loss of synchronism**: once per electrical turn, with more than ``desync_after_crossings``
  crossings and a mean interval below ``desync_below_interval``, a mean interval changed by
  more than ``desync_change`` of itself since the last turn is a desync: counted (the
  ``desyncs`` signal), the drive back to polling, the crossings counted from 0, and the speed
  reported unknown (NaN) for that control instant, which the ESC stage takes as a restart;
- **stuck-rotor cut-out** (with ``stuck_timeouts``): more forced commutations since the count
  last started again than ``stuck_timeouts[0]`` at a throttle below ``stuck_throttle``,
  ``stuck_timeouts[1]`` at and above it, cut the drive: the source sets the timer's
  ``CUT_OUT``, the ESC stage opens every leg, and so it stays until the throttle is 0 (counted:
  the ``cut_outs`` signal). The count starts again at a throttle of 0 and after more
  crossings since the last timeout or restart than ``stuck_clear_crossings[0]`` below
  ``stuck_clear_throttle``, ``stuck_clear_crossings[1]`` at and above it. The source reads the
  throttle itself (:mod:`bldcsim.control.throttle_input`), as the firmware's main loop reads
  its input.

The mean interval is the mean of the intervals ``c`` held at the last six commutations. The
sector is the one whose pair the stage drove at the end of the last period, so a commutation
the stage made within it is seen at the next control instant. The source turns forward only, as
the ESC does. Left out of the firmware's behaviour: the longer filter during the first 100
crossings.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import ComparatorSettings, ConfigError, MotorSettings, Settings
from bldcsim.control import floating_phase as fp
from bldcsim.control.parts import Part, PositionEstimate, register
from bldcsim.control.throttle_input import held_throttle
from bldcsim.control.timer import (
    ARMED,
    CHAINED,
    COMMUTE_AT,
    CUT_OUT,
    DONE,
    EDGE_AT,
    FILTER,
    FIRED,
    arm,
    disarm,
)
from bldcsim.inlining import INLINE
from bldcsim.params import ComparatorFrontEnd
from bldcsim.signals import Signal
from bldcsim.state_layout import slots

WAIT_MARGIN = 1e-6  # rad: how far short of the middle the angle waits for the crossing
START_CROSSINGS = 5  # crossings since the start below which polling commutates at once
RING = 6  # commutations the mean interval is taken over
POLLING_RETURN = 1.25  # the default polling_from_interval per polling_until_interval

# The source's state: its times and intervals (the last RING slots, INTERVALS, the intervals c
# at the last commutations), and its sector, modes and counts (int64).
Floats, FLOAT_SLOTS = slots("Floats", __name__, """
CROSSING_TIME TIMER_START INTERVAL LAST_GAP THIS_GAP LAST_MEAN COMMUTED_AT INTERVALS
""", {"INTERVALS": RING})
Ints, INT_SLOTS = slots("Ints", __name__, """
SECTOR CROSSED UPDATE_DUE CROSSINGS POLLING GOOD_READS BAD_READS TIMEOUTS DESYNCS RESTART
COMMUTE_NOW THROTTLE_INDEX STUCK_TIMEOUTS CUT_OUT CUT_OUTS
""")


class ComparatorState(NamedTuple):
    """The source's state (:data:`Floats`, :data:`Ints`)."""

    floats: np.ndarray
    ints: np.ndarray  # int64


class ComparatorParams(NamedTuple):
    """The firmware's detection and timing (module docstring), SI."""

    pole_pairs: float  # nominal
    control_period: float  # s
    blanking: float  # share of the interval
    filter_reads_low: float
    filter_reads_high: float
    filter_interval_low: float  # s
    filter_interval_high: float  # s
    filter_read_time: float  # s
    switching_edges: bool  # the comparator's input rings at every switching
    polling_reads: int
    polling_reads_start: int
    polling_reject_reads: int
    polling_until_interval: float  # s
    polling_from_interval: float  # s
    polling_crossings: int  # (−1: by the interval)
    timeout: float  # s
    desync_change: float  # share (inf: not watched)
    desync_below_interval: float  # s
    desync_after_crossings: int
    throttle_time: np.ndarray  # s, [throttle] time
    throttle_value: np.ndarray  # share, [throttle] value
    stuck_timeouts_low: int  # (−1: no cut-out)
    stuck_timeouts_high: int
    stuck_throttle: float  # share
    stuck_clear_low: int
    stuck_clear_high: int
    stuck_clear_throttle: float  # share


def build_comparator(settings: Settings, nominal: MotorSettings) -> ComparatorParams:
    """The firmware's settings from ``[control.comparator]``.

    Raises
    ------
    ConfigError
        If the commutation stage is not ``esc`` (the source's start and restart are the
        ESC's: it commutates a rotor at rest by its timeout and restarts the duty after a
        desync).
    """
    c = settings.control
    if c.commutation != "esc":
        raise ConfigError(
            f"control.position: the comparator source is the ESC's; set control.commutation = "
            f"'esc' (got {c.commutation!r})")
    cmp = c.comparator
    stuck = cmp.stuck_timeouts or [-1, -1]
    return ComparatorParams(
        pole_pairs=nominal.poles // 2, control_period=c.control_period,
        blanking=cmp.blanking,
        filter_reads_low=float(cmp.filter_reads[0]),
        filter_reads_high=float(cmp.filter_reads[1]),
        filter_interval_low=cmp.filter_intervals[0],
        filter_interval_high=cmp.filter_intervals[1],
        filter_read_time=cmp.filter_read_time, switching_edges=cmp.switching_edges,
        polling_reads=cmp.polling_reads, polling_reads_start=cmp.polling_reads_start,
        polling_reject_reads=cmp.polling_reject_reads,
        polling_until_interval=cmp.polling_until_interval,
        polling_from_interval=(POLLING_RETURN * cmp.polling_until_interval
                               if cmp.polling_from_interval is None
                               else cmp.polling_from_interval),
        polling_crossings=-1 if cmp.polling_crossings is None else cmp.polling_crossings,
        timeout=cmp.timeout,
        desync_change=math.inf if cmp.desync_change is None else cmp.desync_change,
        desync_below_interval=cmp.desync_below_interval,
        desync_after_crossings=cmp.desync_after_crossings,
        throttle_time=np.array(settings.throttle.time, dtype=np.float64),
        throttle_value=np.array(settings.throttle.value, dtype=np.float64),
        stuck_timeouts_low=stuck[0], stuck_timeouts_high=stuck[1],
        stuck_throttle=cmp.stuck_throttle,
        stuck_clear_low=cmp.stuck_clear_crossings[0],
        stuck_clear_high=cmp.stuck_clear_crossings[1],
        stuck_clear_throttle=cmp.stuck_clear_throttle,
    )


def build_front_end(settings: Settings) -> ComparatorFrontEnd:
    """The front end the engine measures through, from ``[control.comparator]``."""
    cmp = settings.control.comparator
    return ComparatorFrontEnd(time_constant=cmp.time_constant, hysteresis=cmp.hysteresis,
                              noise=cmp.noise,
                              noise_time_constant=1.0 / (2.0 * math.pi * cmp.noise_bandwidth))


def new_comparator_state(params: ComparatorParams, signals: np.ndarray) -> ComparatorState:
    """At power-up: stopped, in polling mode, the interval at the timeout."""
    state = ComparatorState(np.zeros(FLOAT_SLOTS), np.zeros(INT_SLOTS, dtype=np.int64))
    state.ints[Ints.SECTOR] = 1
    _restart(params, state.floats, state.ints, 0.0)
    state.floats[Floats.LAST_MEAN] = params.timeout
    state.ints[Ints.THROTTLE_INDEX] = -1
    signals[Signal.DESYNCS] = 0.0
    signals[Signal.CUT_OUTS] = 0.0
    return state


@njit(cache=True, inline=INLINE)
def estimate(params, tables, state, k, meas, last_legs, aligning, mode, direction, signals,
             timer):
    """The crossing from the floating phase's comparator, then the angle and speed (module
    docstring)."""
    f, n = state.floats, state.ints
    t = k * params.control_period
    n[Ints.RESTART] = 0
    n[Ints.COMMUTE_NOW] = 0
    commanded = fp.commanded_sector(last_legs, 1.0)
    index, throttle = held_throttle(params.throttle_time, params.throttle_value,
                                    n[Ints.THROTTLE_INDEX], t)
    n[Ints.THROTTLE_INDEX] = index
    if timer[ARMED] > 0.0 and timer[FIRED] > 0.0:
        # The timer fired on the crossing's edge within the last period (chained: after the
        # stage's own commutation there); if it commutated there too, that is made.
        if timer[CHAINED] > 0.0:
            _commutated(params, f, n, fp.next_sector(n[Ints.SECTOR], 1.0), t)
        _interrupt_crossing(params, f, n, timer[EDGE_AT] + timer[FILTER])
        if timer[DONE] > 0.0:
            f[Floats.COMMUTED_AT] = timer[COMMUTE_AT]
    if commanded == 0:  # the legs are open (no throttle): the start begins again
        if last_legs[0] == 0 and last_legs[1] == 0 and last_legs[2] == 0:
            _restart(params, f, n, t)
    else:
        if commanded != n[Ints.SECTOR]:
            _commutated(params, f, n, commanded, t)
        if n[Ints.CROSSED] == 0:
            _look_for_crossing(params, f, n, meas.position, t)
        if n[Ints.CROSSED] == 0 and t - f[Floats.TIMER_START] > params.timeout:
            _force_commutation(params, f, n, t)
    _stuck_rotor(params, n, throttle)
    timer[CUT_OUT] = float(n[Ints.CUT_OUT])
    _arm(params, f, n, timer, commanded)
    signals[Signal.DESYNCS] = n[Ints.DESYNCS]
    signals[Signal.CUT_OUTS] = n[Ints.CUT_OUTS]
    return _estimate(params, f, n, t)


@njit(cache=True, inline=INLINE)
def _stuck_rotor(params, n, throttle: float) -> None:
    """The stuck-rotor cut-out (module docstring): the count of timeouts started again, then
    the cut if it is over its limit; a throttle of 0 lets the drive on again."""
    if params.stuck_timeouts_high < 0:
        return
    if throttle <= 0.0:
        n[Ints.STUCK_TIMEOUTS] = 0
        n[Ints.CUT_OUT] = 0
        return
    clear = (params.stuck_clear_low if throttle < params.stuck_clear_throttle
             else params.stuck_clear_high)
    if n[Ints.CROSSINGS] > clear:
        n[Ints.STUCK_TIMEOUTS] = 0
    limit = (params.stuck_timeouts_low if throttle < params.stuck_throttle
             else params.stuck_timeouts_high)
    if n[Ints.CUT_OUT] == 0 and n[Ints.STUCK_TIMEOUTS] > limit:
        n[Ints.CUT_OUT] = 1
        n[Ints.CUT_OUTS] += 1


@njit(cache=True, inline=INLINE)
def _arm(params, f, n, timer, commanded: int) -> None:
    """In interrupt mode the timer watches over the period ahead for the edge of the crossing
    awaited, or, once that is seen, of the next sector's (after the stage's own commutation,
    at the latest half an interval after the crossing; :mod:`bldcsim.control.timer`);
    otherwise it is disarmed."""
    if commanded == 0 or n[Ints.POLLING] > 0 or n[Ints.COMMUTE_NOW] > 0:
        disarm(timer)
        return
    chained = n[Ints.CROSSED] > 0
    sector = n[Ints.SECTOR]
    edge_from = _edge_from(params, f)
    if chained:
        sector = fp.next_sector(sector, 1.0)
        edge_from = f[Floats.CROSSING_TIME] + max(params.blanking, 0.5) * f[Floats.INTERVAL]
    arm(timer, fp.FLOATING_PHASE[sector], 1 if fp.CROSSING_SLOPE[sector] > 0.0 else 0,
        edge_from, _filter_reads(params, _mean_interval(f)) * params.filter_read_time,
        params.switching_edges, chained)


@njit(cache=True, inline=INLINE)
def _edge_from(params, f) -> float:
    """The earliest instant an edge counts from: past the blanking, and after the commutation
    into this sector (where the outgoing phase's terminal jumped to a rail)."""
    return max(f[Floats.CROSSING_TIME] + params.blanking * f[Floats.INTERVAL],
               f[Floats.COMMUTED_AT])


@njit(cache=True, inline=INLINE)
def _estimate(params, f, n, t: float) -> PositionEstimate:
    """The angle: waiting short of the middle, running on from the crossing at ``60°/c``, or in
    the next sector for a commutation now; the speed ``60°/c`` (NaN at a restart)."""
    sector = n[Ints.SECTOR]
    middle = _middle(sector)
    omega_e = fp.SECTOR_WIDTH / f[Floats.INTERVAL]
    if n[Ints.COMMUTE_NOW] > 0:
        theta_e = _middle(fp.next_sector(sector, 1.0)) - WAIT_MARGIN
    elif n[Ints.CROSSED] > 0:
        theta_e = middle + min(omega_e * (t - f[Floats.CROSSING_TIME]), 0.99 * fp.SECTOR_WIDTH)
    else:
        theta_e = middle - WAIT_MARGIN
    speed = math.nan if n[Ints.RESTART] > 0 else omega_e / params.pole_pairs
    return PositionEstimate(theta_e, speed, 1.0, True, math.nan, math.nan, math.nan,
                            math.nan)


@njit(cache=True, inline=INLINE)
def _middle(sector: int) -> float:
    """Electrical angle of Θk's middle, rad."""
    return fp.SECTOR1_MIDDLE + (sector - 1) * fp.SECTOR_WIDTH


@njit(cache=True, inline=INLINE)
def _look_for_crossing(params, f, n, reading, t: float) -> None:
    """Polling: count the reads; interrupt: the edge past the blanking and the filter."""
    sector = n[Ints.SECTOR]
    floating = fp.FLOATING_PHASE[sector]
    expected = 1 if fp.CROSSING_SLOPE[sector] > 0.0 else 0
    level = reading.levels[floating]
    if n[Ints.POLLING] > 0:
        if level == expected:
            n[Ints.GOOD_READS] += 1
        else:
            n[Ints.BAD_READS] += 1
            if n[Ints.BAD_READS] > params.polling_reject_reads:
                n[Ints.GOOD_READS] = 0
        needed = (params.polling_reads_start if n[Ints.CROSSINGS] < START_CROSSINGS
                  else params.polling_reads)
        if n[Ints.GOOD_READS] > needed:
            _polling_crossing(params, f, n, t)
        return
    held = reading.held[floating]
    edge = t - held
    filter_time = _filter_reads(params, _mean_interval(f)) * params.filter_read_time
    if level == expected and edge > _edge_from(params, f) and held >= filter_time:
        _interrupt_crossing(params, f, n, edge + filter_time)


@njit(cache=True, inline=INLINE)
def _filter_reads(params, mean_interval: float) -> float:
    """The filter's re-reads at the mean interval: linear between its two points, held
    beyond, whole."""
    share = (mean_interval - params.filter_interval_low) / (
        params.filter_interval_high - params.filter_interval_low)
    share = min(max(share, 0.0), 1.0)
    return float(round(params.filter_reads_low
                       + share * (params.filter_reads_high - params.filter_reads_low)))


@njit(cache=True, inline=INLINE)
def _polling_crossing(params, f, n, t: float) -> None:
    """A crossing found by polling at ``t``: the interval's running mean, then the wait, or a
    commutation at once early in the start."""
    _crossed_at(f, n, t)
    if n[Ints.CROSSINGS] < START_CROSSINGS:
        n[Ints.COMMUTE_NOW] = 1
    n[Ints.CROSSINGS] += 1
    if params.polling_crossings >= 0:
        if n[Ints.CROSSINGS] > params.polling_crossings:
            n[Ints.POLLING] = 0
    elif f[Floats.INTERVAL] < params.polling_until_interval:
        n[Ints.POLLING] = 0


@njit(cache=True, inline=INLINE)
def _interrupt_crossing(params, f, n, t_crossing: float) -> None:
    """A crossing seen at its edge: the last two crossing intervals, the wait armed."""
    f[Floats.LAST_GAP] = f[Floats.THIS_GAP]
    f[Floats.THIS_GAP] = t_crossing - f[Floats.TIMER_START]
    f[Floats.TIMER_START] = t_crossing
    f[Floats.CROSSING_TIME] = t_crossing
    n[Ints.CROSSED] = 1
    n[Ints.UPDATE_DUE] = 1
    n[Ints.CROSSINGS] += 1


@njit(cache=True, inline=INLINE)
def _force_commutation(params, f, n, t: float) -> None:
    """No crossing within the timeout: commutate now, back to polling, counting afresh (the
    forced commutation counts as the first crossing)."""
    n[Ints.TIMEOUTS] += 1
    n[Ints.STUCK_TIMEOUTS] += 1
    n[Ints.POLLING] = 1
    _crossed_at(f, n, t)
    n[Ints.COMMUTE_NOW] = 1
    n[Ints.CROSSINGS] = 1


@njit(cache=True, inline=INLINE)
def _crossed_at(f, n, t: float) -> None:
    """A crossing taken at ``t`` without an edge (polling, or a timeout): the interval's running
    mean ``c ← (t + 3c)/4``, the timer started there, the read counts reset."""
    f[Floats.THIS_GAP] = t - f[Floats.TIMER_START]
    f[Floats.INTERVAL] = (f[Floats.THIS_GAP] + 3.0 * f[Floats.INTERVAL]) / 4.0
    f[Floats.TIMER_START] = t
    f[Floats.CROSSING_TIME] = t
    n[Ints.CROSSED] = 1
    n[Ints.GOOD_READS] = 0
    n[Ints.BAD_READS] = 0


@njit(cache=True, inline=INLINE)
def _commutated(params, f, n, sector: int, t: float) -> None:
    """The stage drove the next pair: the interval's update after an interrupt-mode crossing,
    the mean interval, the mode, and once per electrical turn the desync watch."""
    if n[Ints.UPDATE_DUE] > 0:
        f[Floats.INTERVAL] = (f[Floats.INTERVAL]
                              + 0.5 * (f[Floats.LAST_GAP] + f[Floats.THIS_GAP])) / 2.0
        n[Ints.UPDATE_DUE] = 0
    n[Ints.SECTOR] = sector
    n[Ints.CROSSED] = 0
    n[Ints.GOOD_READS] = 0
    # Made at an instant or within the last period; the timer's own time where it made it.
    f[Floats.COMMUTED_AT] = max(f[Floats.COMMUTED_AT], t - params.control_period)
    f[Floats.INTERVALS + sector - 1] = f[Floats.INTERVAL]
    mean = _mean_interval(f)
    if (n[Ints.POLLING] == 0 and params.polling_crossings < 0
            and mean > params.polling_from_interval):
        n[Ints.POLLING] = 1
    if sector != 1:
        return
    if (n[Ints.CROSSINGS] > params.desync_after_crossings
            and mean < params.desync_below_interval
            and abs(mean - f[Floats.LAST_MEAN]) > params.desync_change * mean):
        n[Ints.DESYNCS] += 1
        n[Ints.CROSSINGS] = 0
        n[Ints.POLLING] = 1
        n[Ints.RESTART] = 1
    f[Floats.LAST_MEAN] = mean


@njit(cache=True, inline=INLINE)
def _mean_interval(f) -> float:
    """The mean of the intervals at the last six commutations, s."""
    total = 0.0
    for j in range(RING):
        total += f[Floats.INTERVALS + j]
    return total / RING


@njit(cache=True, inline=INLINE)
def _restart(params, f, n, t: float) -> None:
    """Stopped: polling, no crossing yet, the interval at the timeout."""
    n[Ints.POLLING] = 1
    n[Ints.CROSSINGS] = 0
    n[Ints.CROSSED] = 0
    n[Ints.GOOD_READS] = 0
    n[Ints.BAD_READS] = 0
    n[Ints.UPDATE_DUE] = 0
    f[Floats.INTERVAL] = params.timeout
    f[Floats.TIMER_START] = t
    f[Floats.CROSSING_TIME] = t
    for j in range(RING):
        f[Floats.INTERVALS + j] = params.timeout


COMPARATOR = register(Part(
    kind="position", name="comparator", params_type=ComparatorParams,
    build=build_comparator, new_state=new_comparator_state,
    functions={"estimate": estimate}, front_end=build_front_end,
    settings=ComparatorSettings,
))
