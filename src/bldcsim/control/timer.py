"""The commutation timer: an ESC's comparator edge, then its timer, commutate within the period.

An ESC's firmware takes the back-EMF crossing from its comparator's edge interrupt and arms a
hardware timer that commutates ``c/2 − advance`` later (:mod:`bldcsim.control.comparator`),
wherever that falls in the PWM period. The controller runs once a period, so it hands the
engine the timer armed for the period ahead, one float array shared by the position source and
the commutation stage:

- the source (waiting for a crossing) arms it: the comparator to watch (``PHASE``), the level
  its edge goes to (``LEVEL``), the time before which an edge does not count (``FROM``, the
  blanking) and how long the new level must hold (``FILTER``, the firmware's re-reads). A
  source that has seen its crossing and waits for the stage's own commutation within the
  period arms it for the next sector's crossing (``CHAINED``): on a fast rotor a PWM period
  may hold a commutation and the next crossing;
- the stage completes it: the time from the crossing to the commutation (``DELAY``) and the
  legs it drives once commutated (chained: into the sector after its own commutation), for
  the period's segment the commutation falls in and for every later one (``ROWS``: one row
  before the first of its edges, one after each); or it clears ``ARMED``;
- the engine (:mod:`bldcsim.engine`) watches the comparator through the period: an edge to
  ``LEVEL`` at ``t_e ≥ FROM`` fires the timer (a toggle back within ``FILTER`` clears the
  fire); so does a switching of the inverter at ``t_e ≥ FROM`` where the comparator shows
  ``LEVEL`` and its input rings at switchings (``RINGS``: a real board's comparator input
  rings at every switching edge, and the edge interrupt fires on the ring's last edge); at
  ``t_e + FILTER + DELAY``, within the period, it switches the legs to the row in force and the
  later edges to the rows after; it marks ``DONE`` and keeps ``EDGE_AT``;
- at the next control instant the source reads ``FIRED``, ``EDGE_AT`` and ``DONE``: the
  crossing, and whether the commutation was made. One that falls after the period's end is not
  carried over: the stage times it itself from the crossing.

A stage that predicts its commutation itself (the six-step stage on a source with
``timed_commutation``, :mod:`bldcsim.control.six_step`) arms nothing: it writes where in the
period it commutated (``COMMUTED_SHARE``, a share of the period; 0 at its start, also when it
did not commutate), from which the source takes the commutation's time at the next instant.

A stage that senses the position itself (the C stage, :mod:`bldcsim.control.c_commutation`)
leaves its estimate there for the ``c`` position source to report at the next instant
(``SENSED_ANGLE``, electrical rad; ``SENSED_SPEED``, mechanical rad/s; NaN: none yet).

A source that cuts the drive (the comparator's stuck-rotor cut-out,
:mod:`bldcsim.control.comparator`) sets ``CUT_OUT`` (1.0) for as long as the cut lasts; the ESC
stage then opens every leg.
"""

import math

import numpy as np
from numba import njit

from bldcsim.inlining import INLINE

(ARMED, PHASE, LEVEL, FROM, FILTER, DELAY, DONE, EDGE_AT, FIRED, COMMUTE_AT, RINGS, CHAINED,
 COMMUTED_SHARE, SENSED_ANGLE, SENSED_SPEED, CUT_OUT, ROWS) = range(17)
SEGMENTS = 4  # the period's segments: before its first PWM edge and after each of three
TIMER_SLOTS = ROWS + 3 * SEGMENTS


def new_timer() -> np.ndarray:
    """Unarmed, nothing done, nothing sensed."""
    timer = np.zeros(TIMER_SLOTS)
    timer[SENSED_ANGLE] = math.nan
    timer[SENSED_SPEED] = math.nan
    return timer


@njit(cache=True, inline=INLINE)
def arm(timer, phase: int, level: int, edge_from: float, hold: float, rings: bool,
        chained: bool) -> None:
    """The source's part: watch comparator ``phase`` for an edge to ``level`` from
    ``edge_from`` (s) on, held ``hold`` s; ``rings``: its input rings at every switching;
    ``chained``: for the sector after the stage's own commutation within the period."""
    timer[ARMED] = 1.0
    timer[CHAINED] = 1.0 if chained else 0.0
    timer[RINGS] = 1.0 if rings else 0.0
    timer[PHASE] = phase
    timer[LEVEL] = level
    timer[FROM] = edge_from
    timer[FILTER] = hold
    timer[DONE] = 0.0
    timer[FIRED] = 0.0


@njit(cache=True, inline=INLINE)
def disarm(timer) -> None:
    """Nothing to watch this period."""
    timer[ARMED] = 0.0
    timer[DONE] = 0.0
    timer[FIRED] = 0.0


@njit(cache=True, inline=INLINE)
def set_row(timer, segment: int, legs) -> None:
    """The stage's part: the legs once commutated, in ``segment`` of the period."""
    for x in range(3):
        timer[ROWS + 3 * segment + x] = legs[x]


@njit(cache=True, inline=INLINE)
def due(timer) -> float:
    """When the fired timer commutates, s (inf: not fired, or done)."""
    if timer[ARMED] > 0.0 and timer[FIRED] > 0.0 and timer[DONE] == 0.0:
        return timer[COMMUTE_AT]
    return math.inf


@njit(cache=True, inline=INLINE)
def commuted_legs(timer, segment: int, legs) -> None:
    """Into ``legs``: the stage's legs once commutated, in ``segment`` of the period."""
    for x in range(3):
        legs[x] = int(timer[ROWS + 3 * segment + x])
