"""Time profiles shared by the speed reference and the load: step, ramp, piecewise-linear table."""

from itertools import pairwise

import numpy as np
from numba import njit

PROFILE_STEP = 0
PROFILE_RAMP = 1
PROFILE_TABLE = 2


@njit(cache=True)
def profile_value(
    t: float,
    kind: int,
    initial: float,
    final: float,
    start_time: float,
    ramp_duration: float,
    table_time: np.ndarray,
    table_value: np.ndarray,
) -> float:
    """Value of a step, ramp or table profile at time ``t``.

    A step jumps from ``initial`` to ``final`` at ``start_time``; a ramp goes linearly from
    ``initial`` at ``start_time`` to ``final`` at ``start_time + ramp_duration``; a table is
    interpolated linearly and held constant outside its time range.
    """
    if kind == PROFILE_TABLE:
        return interpolate(t, table_time, table_value)
    if t < start_time:
        return initial
    if kind == PROFILE_RAMP and t < start_time + ramp_duration:
        return initial + (final - initial) * (t - start_time) / ramp_duration
    return final


@njit(cache=True)
def interpolate(t: float, times: np.ndarray, values: np.ndarray) -> float:
    """Piecewise-linear lookup held constant outside the table.

    Written out rather than ``np.interp``: merely having ``np.interp`` on the path of the
    load evaluation made every call about 50 ns slower in numba.
    """
    if t <= times[0]:
        return values[0]
    last = times.shape[0] - 1
    if t >= times[last]:
        return values[last]
    j = 1
    while times[j] < t:
        j += 1
    fraction = (t - times[j - 1]) / (times[j] - times[j - 1])
    return values[j - 1] + fraction * (values[j] - values[j - 1])


def sloped_segments(times: list[float], values: list[float]) -> list[tuple[float, float]]:
    """The segments ``(t0, t1)`` of a piecewise-linear table along which its value changes."""
    points = list(zip(times, values, strict=True))
    return [(t0, t1) for (t0, v0), (t1, v1) in pairwise(points) if v0 != v1]
