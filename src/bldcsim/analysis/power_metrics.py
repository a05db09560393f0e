"""Metrics of the drive's power flow and its switching: losses, efficiency, PWM, current ripple.

Computed from the recorded frame over the steady window of :func:`bldcsim.analysis.metrics.
steady_window`. The DC-link current and the inverter loss are recorded as exact means from one
sample to the next, so their window means are exact; the copper loss is the mean of
``R·Σ i²`` over the samples (and ``3·(3R)·i₀²`` round a delta winding), which sees the current
ripple only as finely as the log period.
"""

import math

import numpy as np
import pandas as pd

from bldcsim.analysis.metrics import ScenarioTiming, steady_window

POWER_METRIC_NAMES: tuple[str, ...] = (
    "copper_loss_w",
    "inverter_loss_w",
    "efficiency_pct",
    "pwm_frequency_hz",
    "current_ripple_pp_a",
    "pwm_torque_ripple_pp_nm",
    "commutation_ripple_pp_nm",
)
"""Keys of the dictionary returned by :func:`power_metrics`."""

RIPPLE_MIN_SAMPLES = 4
"""Samples a control period needs for its current ripple to be measured."""


def power_metrics(frame: pd.DataFrame, timing: ScenarioTiming, *, resistance_ohm: float,
                  control_period_s: float) -> dict[str, float]:
    """The power and switching metrics of a run, over its steady window.

    Parameters
    ----------
    frame
        Recorded run.
    timing
        Scenario timing (for the steady window).
    resistance_ohm
        The plant's phase resistance R, Ω (of a delta, its equivalent star's).
    control_period_s
        The control (PWM) period, s.

    Returns
    -------
    dict of str to float
        ``copper_loss_w``
            Mean ``R·(i_a² + i_b² + i_c²) + 9R·i₀²`` (``i₀`` round a delta winding, whose
            windings' resistance is ``3R``), W.
        ``inverter_loss_w``
            Mean conduction (``R_on·i²`` in the switches, ``V_d·|i|`` in the diodes) and
            switching loss, W.
        ``efficiency_pct``
            Shaft power delivered to the load (``T_L·ω``) over the power drawn from the DC link
            (``v_dc·i_dc``), %; NaN when the link delivers none.
        ``pwm_frequency_hz``
            The inverse of the median interval between two turn-ons of one switch (the
            recorded ``turn_on_interval``): a six-step PWM's carrier, the periods at full duty
            after a commutation left out; a switch's typical switching frequency under DTC.
        ``current_ripple_pp_a``
            Median over the control periods of the peak-to-peak of the phase current largest in
            the period (the conducting pair's), A; NaN when a period holds fewer than
            :data:`RIPPLE_MIN_SAMPLES` samples (log more finely to measure it).
        ``pwm_torque_ripple_pp_nm``
            Median over the control periods of the torque's peak-to-peak within a period: the
            ripple of the PWM (or of the hysteresis), N·m; NaN like ``current_ripple_pp_a``.
        ``commutation_ripple_pp_nm``
            Peak-to-peak of the torque's mean over each control period: the ripple left once
            the PWM's is averaged out, the commutations' dips and the EMF's shape, N·m; NaN
            like ``current_ripple_pp_a``, and unless every period holds as many samples (a
            log period that divides the control period).
    """
    start, _ = steady_window(frame, timing)
    first = int(np.searchsorted(frame["t"].to_numpy(), start))  # t rises

    def steady(name: str) -> np.ndarray:
        """A column over the steady window (the frame's own slicing costs more)."""
        return frame[name].to_numpy(dtype=float)[first:]

    t = steady("t")
    if t.size < 2:
        return {name: math.nan for name in POWER_METRIC_NAMES}
    currents = np.column_stack([steady("i_a"), steady("i_b"), steady("i_c")])
    link_power = float(np.mean(steady("v_dc") * steady("i_dc")))
    shaft_power = float(np.mean(steady("load_torque") * steady("speed_rpm") * math.pi / 30.0))
    periods = _periods(t, control_period_s)
    torque = steady("torque")
    intervals = steady("turn_on_interval")
    intervals = intervals[np.isfinite(intervals)]
    return {
        "copper_loss_w": float(resistance_ohm * np.mean(
            np.sum(currents**2, axis=1) + 9.0 * steady("i_circulating")**2)),
        "inverter_loss_w": float(np.mean(steady("inverter_loss"))),
        "efficiency_pct": 100.0 * shaft_power / link_power if link_power > 0.0 else math.nan,
        "pwm_frequency_hz": 1.0 / float(np.median(intervals)) if intervals.size else math.nan,
        "current_ripple_pp_a": _pair_current_ripple(periods, currents),
        "pwm_torque_ripple_pp_nm": (math.nan if periods is None else float(np.median(
            [np.ptp(torque[first:first + count]) for first, count in periods]))),
        "commutation_ripple_pp_nm": (math.nan if periods is None or len(
            {count for _, count in periods}) > 1 else float(np.ptp(
                [torque[first:first + count].mean() for first, count in periods]))),
    }


def _periods(t: np.ndarray, period: float) -> list[tuple[int, int]] | None:
    """The whole control periods among the samples, as (first sample, count); None if there
    are none or one holds fewer than :data:`RIPPLE_MIN_SAMPLES` samples."""
    index = np.floor(t / period + 1e-9).astype(np.int64)
    whole = np.flatnonzero((index > index[0]) & (index < index[-1]))  # first, last: cut
    if whole.size == 0:
        return None
    starts = whole[np.flatnonzero(np.r_[True, np.diff(index[whole]) > 0])]
    counts = np.diff(np.r_[starts, whole[-1] + 1])
    if counts.min() < RIPPLE_MIN_SAMPLES:
        return None
    return list(zip(starts.tolist(), counts.tolist(), strict=True))


def _pair_current_ripple(periods: list[tuple[int, int]] | None, currents: np.ndarray) -> float:
    """Median peak-to-peak, over the periods, of each period's largest phase current."""
    if periods is None:
        return math.nan
    ripples = []
    for first, count in periods:
        block = currents[first:first + count]
        phase = int(np.argmax(np.abs(block.mean(axis=0))))
        ripples.append(float(np.ptp(block[:, phase])))
    return float(np.median(ripples))
