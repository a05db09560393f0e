"""The throttle a throttle-commanded ESC reads at an instant, from its ``[throttle]`` profile
(piecewise constant: ``value[k]`` from ``time[k]`` on, 0 before ``time[0]``)."""

from numba import njit

from bldcsim.inlining import INLINE


@njit(cache=True, inline=INLINE)
def held_throttle(times, values, index: int, t: float) -> tuple[int, float]:
    """The throttle at ``t`` (s) and the index of its level, searching on from ``index`` (the
    last one found, −1 before the first): time only runs forward.

    Returns
    -------
    (int, float)
        The level's index (−1 before ``times[0]``) and the throttle, a share (0 before the
        first level).
    """
    while index + 1 < times.size and times[index + 1] <= t:
        index += 1
    return index, (values[index] if index >= 0 else 0.0)
