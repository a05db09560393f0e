"""Three leg duties as the legs' states over one PWM period: the duty plant FMU's modulation.

Each leg is switched centre-aligned and complementary: its lower switch on at the period's
start and end, its upper switch on for the duty's share of the period about its middle, and
each switch turned on ``dead_time`` after the other turned off (the leg open in between, its
diodes carrying the current the plant gives them). A duty of 0 holds the lower switch and one
of 1 the upper switch over the whole period.
"""

from itertools import pairwise

from bldcsim.model.inverter import LEG_LOWER, LEG_OFF, LEG_UPPER


def leg_changes(duty: float, period_s: float, dead_time_s: float) -> list[tuple[float, int]]:
    """The instants (s from the period's start) at which a leg of ``duty`` (in [0, 1]) changes
    and its state from each, the first at 0."""
    if duty <= 0.0:
        return [(0.0, LEG_LOWER)]
    if duty >= 1.0:
        return [(0.0, LEG_UPPER)]
    lower_off = 0.5 * (1.0 - duty) * period_s
    upper_off = 0.5 * (1.0 + duty) * period_s
    changes = [(0.0, LEG_LOWER), (lower_off, LEG_OFF)]
    if lower_off + dead_time_s < upper_off:
        changes += [(lower_off + dead_time_s, LEG_UPPER), (upper_off, LEG_OFF)]
    if upper_off + dead_time_s < period_s:
        changes.append((upper_off + dead_time_s, LEG_LOWER))
    return changes


def period_segments(duties: tuple[float, float, float], period_s: float, dead_time_s: float
                    ) -> list[tuple[float, float, tuple[int, int, int]]]:
    """The period cut where any leg changes: ``(start, duration, legs)`` each (s, s, the three
    legs' states), in time order, of durations > 0 that add up to ``period_s``."""
    changes = [leg_changes(duty, period_s, dead_time_s) for duty in duties]
    instants = sorted({t for leg in changes for t, _ in leg} | {period_s})
    segments = []
    for start, end in pairwise(instants):
        if end > start:
            legs = tuple(_state_at(leg, start) for leg in changes)
            segments.append((start, end - start, legs))
    return segments


def _state_at(changes: list[tuple[float, int]], t: float) -> int:
    """The state a leg of these changes has from ``t`` on."""
    return [state for instant, state in changes if instant <= t][-1]
