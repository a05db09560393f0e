"""Metrics of the drive's power flow and its switching: losses, efficiency, PWM, current ripple.

Computed from the recorded frame over the steady window of :func:`bldcsim.analysis.metrics.
steady_window`. The DC-link current and the inverter loss are recorded as exact means from one
sample to the next, so their window means are exact; the copper loss is the mean of
``R·Σ i²`` over the samples, which sees the current ripple only as finely as the log period.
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
        The plant's phase resistance R, Ω.
    control_period_s
        The control (PWM) period, s.

    Returns
    -------
    dict of str to float
        ``copper_loss_w``
            Mean ``R·(i_a² + i_b² + i_c²)``, W.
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
    """
    start, _ = steady_window(frame, timing)
    steady = frame[frame["t"] >= start]
    if len(steady) < 2:
        return {name: math.nan for name in POWER_METRIC_NAMES}
    currents = steady[["i_a", "i_b", "i_c"]].to_numpy(dtype=float)
    link_power = float(np.mean(steady["v_dc"].to_numpy() * steady["i_dc"].to_numpy()))
    shaft_power = float(np.mean(steady["load_torque"].to_numpy()
                                * steady["speed_rpm"].to_numpy() * math.pi / 30.0))
    t = steady["t"].to_numpy(dtype=float)
    intervals = steady["turn_on_interval"].to_numpy(dtype=float)
    intervals = intervals[np.isfinite(intervals)]
    return {
        "copper_loss_w": float(resistance_ohm * np.mean(np.sum(currents**2, axis=1))),
        "inverter_loss_w": float(steady["inverter_loss"].mean()),
        "efficiency_pct": 100.0 * shaft_power / link_power if link_power > 0.0 else math.nan,
        "pwm_frequency_hz": 1.0 / float(np.median(intervals)) if intervals.size else math.nan,
        "current_ripple_pp_a": _pwm_ripple(t, currents, control_period_s),
    }


def _pwm_ripple(t: np.ndarray, currents: np.ndarray, period: float) -> float:
    """Median peak-to-peak, over whole control periods, of each period's largest phase current."""
    index = np.floor(t / period + 1e-9).astype(np.int64)
    whole = (index > index[0]) & (index < index[-1])  # the first and last may be cut
    if not whole.any():
        return math.nan
    index, currents = index[whole], currents[whole]
    starts = np.flatnonzero(np.r_[True, np.diff(index) > 0])
    counts = np.diff(np.r_[starts, len(index)])
    if counts.min() < RIPPLE_MIN_SAMPLES:
        return math.nan
    ripples = []
    for first, count in zip(starts, counts, strict=True):
        block = currents[first:first + count]
        phase = int(np.argmax(np.abs(block.mean(axis=0))))
        ripples.append(float(np.ptp(block[:, phase])))
    return float(np.median(ripples))
