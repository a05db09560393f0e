"""The drive's supervisor as a state machine: its modes, the events that move it, and the one
table of transitions (Theory, "Start-up from standstill"; User guide, "Verdicts and
protections").

A sensorless drive starts in :attr:`Mode.WAITING`, legs off, until its speed reference demands a
direction; it then starts the motor (the initial position detection or the two alignment steps,
then the go), hands over to the running drive, and supervises it: a loss of synchronism makes it
coast and catch the rotor, a reference it cannot follow in its direction hands it back to the
start-up, a start-up that fails too often trips it. A drive on a position source that starts
the motor itself (a C stage) knows :attr:`Mode.OWN_START` and :attr:`Mode.RUNNING` only; the
ESC's comparator source, whose estimate is valid from the start (its polling start is its
own), runs in :attr:`Mode.RUNNING` throughout.

Every change of mode is one :class:`Event` and goes through :func:`transition`, which looks the
new mode up in :data:`TABLE` (built from :data:`TRANSITIONS`, the only place the machine is
written down); an event the present mode has no transition for is a programming error and
raises. The record's ``mode`` column holds the mode of each control period.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import njit


class _Described(IntEnum):
    """An integer enumeration whose members say what they are (``.meaning``)."""

    def __new__(cls, value: int, meaning: str):
        member = int.__new__(cls, value)
        member._value_ = value
        member.meaning = meaning
        return member


class Mode(_Described):
    """The drive's modes, as the record's ``mode`` column holds them."""

    ALIGN_FIRST = 0, "the first alignment step"
    ALIGN_SECOND = 1, "the second alignment step (for a crossing source: until the rotor is still)"
    GO = 2, "the go: the start-up's torque commutated until the source takes over"
    RUNNING = 3, "the running drive on its position source"
    WAITING = 4, "legs off, waiting for a reference the drive can follow"
    TRIPPED = 5, "legs off for good; the protection code says why"
    COASTING = 6, "legs off after a loss of synchronism, until the rotor is caught"
    DETECTING = 7, "the initial position detection's pulses, before the go"
    OWN_START = 8, "a source that starts the motor itself, before its estimate is valid"


class Event(_Described):
    """What moves the supervisor from one mode to another."""

    ALIGN = 0, "a start-up begins (a direction demanded, a retry): the alignment"
    DETECT = 1, "a start-up begins with the initial position detection allowed (the first)"
    REFERENCE_GONE = 2, "the reference fell below the hand-over speed during the start-up"
    FIRST_STEP_DONE = 3, "the first alignment step's time is over"
    PARKED = 4, "the second step's time is over and the rotor is still"
    DETECTED = 5, "the detection's readings show the magnet: go from its angle"
    NOT_DETECTED = 6, "they do not: align instead"
    HANDED_OVER = 7, "the source has taken over from the go"
    GAVE_UP = 8, ("an attempt failed (its timeout, or its source saw the synchronism lost) "
                  "with the retries used up")
    HANDED_BACK = 9, ("slower than the hand-over speed for a reference the drive cannot follow "
                      "in its direction (or caught too slow): the start-up begins again")
    SYNC_LOST = 10, "a loss of synchronism while running: coast"
    SYNC_LOST_FOR_GOOD = 11, "a loss of synchronism with the restarts used up"
    CAUGHT = 12, "the coasting rotor turns fast enough in the demanded sense: run on"
    OWN_ESTIMATE_VALID = 13, "a source that starts itself has a valid estimate"
    OWN_ESTIMATE_LOST = 14, "that source has lost its estimate and starts again"


STARTING_MODES = (Mode.ALIGN_FIRST, Mode.ALIGN_SECOND, Mode.GO, Mode.DETECTING)
"""The start-up's modes: a new demand, a retry or a failure may end each of them."""

TRANSITIONS: tuple[tuple[Mode, Event, Mode], ...] = (
    (Mode.WAITING, Event.ALIGN, Mode.ALIGN_FIRST),
    (Mode.WAITING, Event.DETECT, Mode.DETECTING),
    *((mode, Event.ALIGN, Mode.ALIGN_FIRST) for mode in STARTING_MODES),
    (Mode.DETECTING, Event.DETECT, Mode.DETECTING),  # begun again before it has read
    *((mode, Event.REFERENCE_GONE, Mode.WAITING) for mode in STARTING_MODES),
    *((mode, Event.GAVE_UP, Mode.TRIPPED) for mode in STARTING_MODES),
    (Mode.ALIGN_FIRST, Event.FIRST_STEP_DONE, Mode.ALIGN_SECOND),
    (Mode.ALIGN_SECOND, Event.PARKED, Mode.GO),
    (Mode.DETECTING, Event.DETECTED, Mode.GO),
    (Mode.DETECTING, Event.NOT_DETECTED, Mode.ALIGN_FIRST),
    (Mode.GO, Event.HANDED_OVER, Mode.RUNNING),
    (Mode.RUNNING, Event.HANDED_BACK, Mode.WAITING),
    (Mode.RUNNING, Event.SYNC_LOST, Mode.COASTING),
    (Mode.RUNNING, Event.SYNC_LOST_FOR_GOOD, Mode.TRIPPED),
    (Mode.COASTING, Event.CAUGHT, Mode.RUNNING),
    (Mode.COASTING, Event.HANDED_BACK, Mode.WAITING),
    (Mode.OWN_START, Event.OWN_ESTIMATE_VALID, Mode.RUNNING),
    (Mode.RUNNING, Event.OWN_ESTIMATE_LOST, Mode.OWN_START),
)
"""Every transition of the supervisor, ``(from, event, to)``; :attr:`Mode.TRIPPED` has none."""


def _table(transitions) -> np.ndarray:
    table = np.full((len(Mode), len(Event)), -1, np.int64)
    for before, event, after in transitions:
        if table[before, event] >= 0:
            raise ValueError(f"two transitions from {before.name} on {event.name}")
        table[before, event] = after
    return table


TABLE = _table(TRANSITIONS)
"""``TABLE[mode, event]``: the mode ``event`` leads to from ``mode``; −1: no such transition."""

# The modes and events as plain integers, for compiled code: numba takes no int() of an
# IntEnum member and stores none in a float array (the record's mode column).
(ALIGN_FIRST, ALIGN_SECOND, GO, RUNNING, WAITING, TRIPPED, COASTING, DETECTING,
 OWN_START) = (int(mode) for mode in Mode)
(ALIGN, DETECT, REFERENCE_GONE, FIRST_STEP_DONE, PARKED, DETECTED, NOT_DETECTED, HANDED_OVER,
 GAVE_UP, HANDED_BACK, SYNC_LOST, SYNC_LOST_FOR_GOOD, CAUGHT, OWN_ESTIMATE_VALID,
 OWN_ESTIMATE_LOST) = (int(event) for event in Event)
STARTING = tuple(int(mode) for mode in STARTING_MODES)


@njit(cache=True)
def next_mode(mode: int, event: int) -> int:
    """The mode ``event`` leads to from ``mode`` (:data:`TABLE`).

    Raises
    ------
    ValueError
        If ``mode`` has no transition on ``event``.
    """
    after = TABLE[mode, event]
    if after < 0:
        raise ValueError("the supervisor has no transition for this event in this mode")
    return after


@njit(cache=True)
def transition(state, slot: int, event: int) -> None:
    """Move the mode held in ``state[slot]`` on ``event`` (:func:`next_mode`)."""
    state[slot] = next_mode(int(state[slot]), event)
