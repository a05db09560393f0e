"""The bench metrics of a throttle-commanded drive, the same for a capture and a simulation.

They are AM32's calibration metrics (the ESC project whose bench captures bldcsim is checked
against), computed on a series of telemetry samples ``t``, ``rpm``, ``v_bus``:

- **steady**: for each commanded level held at least :data:`STEADY_HOLD_MIN_S`, the mean rpm
  of the samples in the last 60 % of each hold (``t0 + 0.4·(t1 − t0) < t < t1``, rpm > 0),
  pooling every hold of that level (the up and the down leg of a sweep);
- **square**: for each swing symmetric about the square wave's mid throttle
  (``|(new + old)/2 − mid| ≤`` :data:`SQUARE_MID_TOLERANCE`; its delta is half the step), the
  baseline ``b`` (mean rpm over the :data:`SQUARE_MEAN_S` before the command) and the final
  ``f`` (mean over the last :data:`SQUARE_MEAN_S` before the next command); swings with
  ``|f − b| <`` :data:`SQUARE_MIN_CHANGE_RPM` are dropped. Its time is the 10–90 % time, from
  the first sample at or past ``b + 0.1·(f − b)`` to the first at or past ``b + 0.9·(f − b)``,
  without interpolation. A swing with a sample below ``min(b, f) − 0.8·|f − b| − 500`` rpm is a
  desync and not timed. The result is the median per delta and direction;
- **bus peak**: the highest bus voltage reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

STEADY_HOLD_MIN_S = 2.0
"""A hold shorter than this is a step of a dynamic profile, not a steady level, s."""
STEADY_SKIP_SHARE = 0.4
"""The share of a hold left out at its start (the transient)."""
SQUARE_MID_TOLERANCE = 0.005
SQUARE_MEAN_S = 0.3
SQUARE_MIN_CHANGE_RPM = 100.0
DESYNC_SHARE = 0.8
DESYNC_MARGIN_RPM = 500.0
MID_MIN_REPEATS = 3
"""A capture that does not name its square wave's mid takes the level commanded most often, if
it is commanded at least this often and more often than any other."""


@dataclass(frozen=True)
class Hold:
    """One commanded level, from its command ``start_s`` to the next ``end_s``."""

    throttle: float
    previous: float
    start_s: float
    end_s: float


def holds(commands: pd.DataFrame, end_s: float) -> list[Hold]:
    """The holds of a command sequence (``t``, ``throttle``), the last one ending at ``end_s``."""
    t = commands["t"].to_numpy(float)
    value = commands["throttle"].to_numpy(float)
    ends = np.append(t[1:], max(end_s, t[-1]))
    previous = np.insert(value[:-1], 0, 0.0)
    return [Hold(float(v), float(p), float(a), float(b))
            for v, p, a, b in zip(value, previous, t, ends, strict=True)]


def steady_levels(commands: pd.DataFrame, t: np.ndarray, rpm: np.ndarray, end_s: float,
                  min_hold_s: float = STEADY_HOLD_MIN_S,
                  positive: bool = True) -> dict[float, float]:
    """Level (throttle) to its steady mean rpm (module docstring) over the holds of at least
    ``min_hold_s``; levels with no sample left out. ``positive`` false keeps the samples at or
    below zero too (for a series that is not a speed, a bus current)."""
    pooled: dict[float, list[np.ndarray]] = {}
    for hold in holds(commands, end_s):
        if hold.throttle <= 0.0 or hold.end_s - hold.start_s < min_hold_s:
            continue
        begin = hold.start_s + STEADY_SKIP_SHARE * (hold.end_s - hold.start_s)
        keep = (t > begin) & (t < hold.end_s) & ((rpm > 0.0) if positive else np.isfinite(rpm))
        pooled.setdefault(round(hold.throttle, 4), []).append(rpm[keep])
    means = {}
    for level, parts in sorted(pooled.items()):
        values = np.concatenate(parts)
        if values.size:
            means[level] = float(values.mean())
    return means


@dataclass(frozen=True)
class Swing:
    """One timed (or desynced) swing of a square wave."""

    delta: float
    direction: str  # "up" or "down"
    start_s: float
    time_s: float  # 10-90 %; NaN for a desync
    desync: bool


def square_mid(commands: pd.DataFrame) -> float | None:
    """The level commanded most often, if it stands out (:data:`MID_MIN_REPEATS`)."""
    counts = commands["throttle"].round(4).value_counts()
    if counts.empty or counts.iloc[0] < MID_MIN_REPEATS:
        return None
    if len(counts) > 1 and counts.iloc[1] == counts.iloc[0]:
        return None
    return float(counts.index[0])


def square_swings(commands: pd.DataFrame, t: np.ndarray, rpm: np.ndarray, end_s: float,
                  mid: float | None) -> list[Swing]:
    """Every swing symmetric about ``mid`` with its 10-90 % time (module docstring)."""
    if mid is None:
        return []
    swings = []
    for hold in holds(commands, end_s):
        if hold.throttle == hold.previous or abs(
                0.5 * (hold.throttle + hold.previous) - mid) > SQUARE_MID_TOLERANCE:
            continue
        before = (t >= hold.start_s - SQUARE_MEAN_S) & (t < hold.start_s)
        final = (t >= hold.end_s - SQUARE_MEAN_S) & (t < hold.end_s)
        if not before.any() or not final.any():
            continue
        base, last = float(rpm[before].mean()), float(rpm[final].mean())
        change = last - base
        if abs(change) < SQUARE_MIN_CHANGE_RPM:
            continue
        inside = (t >= hold.start_s) & (t < hold.end_s)
        times, values = t[inside], rpm[inside]
        floor = min(base, last) - DESYNC_SHARE * abs(change) - DESYNC_MARGIN_RPM
        desync = bool((values < floor).any())
        sign = 1.0 if change > 0.0 else -1.0
        progress = sign * (values - base) / abs(change)
        time = np.nan
        if not desync:
            at_10, at_90 = np.flatnonzero(progress >= 0.1), np.flatnonzero(progress >= 0.9)
            if at_10.size and at_90.size:
                time = float(times[at_90[0]] - times[at_10[0]])
        swings.append(Swing(round(0.5 * abs(hold.throttle - hold.previous), 4),
                            "up" if change > 0.0 else "down", hold.start_s, time, desync))
    return swings


def square_medians(swings: list[Swing]) -> dict[tuple[float, str], float]:
    """``(delta, direction)`` to the median 10-90 % time (s) of its timed swings."""
    groups: dict[tuple[float, str], list[float]] = {}
    for swing in swings:
        if not swing.desync and np.isfinite(swing.time_s):
            groups.setdefault((swing.delta, swing.direction), []).append(swing.time_s)
    return {key: float(np.median(values)) for key, values in sorted(groups.items())}
