"""Metrics of the sensorless estimation: EMF, position, speed, shaft parameters, start-up.

Computed from the recorded frame, comparing each estimate (``*_est`` columns) with the plant's
truth logged beside it. For a sensored run the estimate columns are NaN and so are these metrics,
except ``startup_time_s`` (0: no start-up). Errors are signed where the sign says something
(``inertia_error_pct``: estimate above truth is positive).
"""

import math

import numpy as np
import pandas as pd

from bldcsim.analysis.metrics import ScenarioTiming, steady_window, time_to_stay_within
from bldcsim.control.supervisor import RUNNING

OBSERVER_METRIC_NAMES: tuple[str, ...] = (
    "emf_q_peak_v",
    "emf_rms_error_pct",
    "emf_lag_deg",
    "sector_mismatch_pct",
    "speed_est_rms_error_rpm",
    "speed_est_peak_error_rpm",
    "inertia_error_pct",
    "damping_error_pct",
    "inertia_drift_pct",
    "torque_est_ripple_pp_nm",
    "torque_est_mean_error_nm",
    "load_torque_error_nm",
    "load_torque_settle_s",
    "startup_time_s",
)
"""Keys of the dictionary returned by :func:`observer_metrics`."""

LOAD_TORQUE_BAND_NM = 0.15
"""The load-torque estimate counts as settled within this band of the true load, N·m."""
LOAD_STEP_WINDOW_S = 0.2
"""The peak speed-estimate error is taken over this long after the load step, s."""


def observer_metrics(frame: pd.DataFrame, timing: ScenarioTiming, *, inertia: float,
                     damping: float) -> dict[str, float]:
    """Estimation metrics of one run.

    Parameters
    ----------
    frame
        Recorded run (columns of :data:`bldcsim.signals.COLUMNS`).
    timing
        Scenario timing.
    inertia, damping
        The plant's true J (kg·m²) and B (N·m·s/rad).

    Returns
    -------
    dict of str to float
        ``emf_q_peak_v``: peak of the true ``e_q = e_α`` over the steady window.
        ``emf_rms_error_pct``: RMS of ``|ê_αβ − e_αβ|`` over the steady window, in % of the
        peak ``|e_αβ|`` there. ``emf_lag_deg``: mean angle by which ê lags e, electrical
        degrees. ``sector_mismatch_pct``: share of steady samples whose estimated sector differs
        from the true one. ``speed_est_rms_error_rpm``: RMS speed-estimate error, steady window.
        ``speed_est_peak_error_rpm``: largest speed-estimate error within 0.2 s after the load
        step. ``inertia_error_pct``, ``damping_error_pct``: final estimate against the truth.
        ``load_torque_error_nm``: mean ``T̂_L − T_L`` over the steady window.
        ``load_torque_settle_s``: from the load step until ``T̂_L`` stays within ±0.15 N·m of
        the load. ``startup_time_s``: time of the hand-over to the observer.
    """
    t = frame["t"].to_numpy(dtype=float)
    steady = (t >= steady_window(frame, timing)[0]) & (frame["mode"].to_numpy() == RUNNING)
    # The columns as arrays, each taken over the window when a metric reads it (a frame's own
    # indexing and arithmetic cost more than the metrics; all at once, the window of a 600 s
    # run took 23 MB beside its 100 MB record).

    def window(name: str) -> np.ndarray:
        return frame[name].to_numpy()[steady]

    e_true = window("e_alpha") + 1j * window("e_beta")
    e_est = window("e_alpha_est") + 1j * window("e_beta_est")
    emf_peak = _max(np.abs(e_true))
    emf_rms_error = _rms(np.abs(e_est - e_true))
    emf_lag = _mean(np.angle(e_true * np.conj(e_est)))
    del e_true, e_est
    speed_error = frame["speed_est_rpm"].to_numpy() - frame["speed_rpm"].to_numpy()
    inertia_est = frame["inertia_est"].to_numpy()
    inertia_after = inertia_est[
        t >= (timing.load_step_time_s if timing.load_step_time_s is not None else math.inf)]
    torque_est = window("torque_est")
    metrics = {
        "emf_q_peak_v": _max(np.abs(window("e_alpha"))),
        "emf_rms_error_pct": 100.0 * _ratio(emf_rms_error, emf_peak),
        "emf_lag_deg": math.degrees(emf_lag) * _direction(window("speed_rpm")),
        "sector_mismatch_pct": 100.0 * _mean(
            (window("sector_est") != window("sector")).astype(float)),
        "speed_est_rms_error_rpm": _rms(speed_error[steady]),
        "speed_est_peak_error_rpm": _load_step_peak(t, speed_error, timing),
        "inertia_error_pct": 100.0 * (inertia_est[-1] / inertia - 1.0),
        "damping_error_pct": 100.0 * (frame["damping_est"].to_numpy()[-1] / damping - 1.0)
        if damping > 0.0 else math.nan,
        "inertia_drift_pct": 100.0 * (np.ptp(inertia_after) / inertia
                                      if inertia_after.size else math.nan),
        "torque_est_ripple_pp_nm": float(np.ptp(torque_est)) if torque_est.size else math.nan,
        "torque_est_mean_error_nm": _mean(torque_est - window("torque")),
        "load_torque_error_nm": _mean(window("load_torque_est") - window("load_torque")),
        "load_torque_settle_s": _load_settle(t, frame, timing),
        "startup_time_s": _startup_time(t, frame["mode"].to_numpy()),
    }
    return {name: float(metrics[name]) for name in OBSERVER_METRIC_NAMES}


def _direction(speed_rpm: np.ndarray) -> float:
    """+1 turning forward, −1 backward: a lag is counted against the rotation."""
    return 1.0 if speed_rpm.size and speed_rpm.mean() >= 0.0 else -1.0


def _ratio(numerator: float, denominator: float) -> float:
    """``numerator / denominator``; NaN where the denominator is zero (no EMF to compare)."""
    return numerator / denominator if denominator != 0.0 else math.nan


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2))) if values.size else math.nan


def _max(values: np.ndarray) -> float:
    return float(np.max(values)) if values.size else math.nan


def _mean(values: np.ndarray) -> float:
    return float(np.mean(values)) if values.size else math.nan


def _load_step_peak(t: np.ndarray, speed_error: np.ndarray, timing: ScenarioTiming) -> float:
    if timing.load_step_time_s is None:
        return math.nan
    start = timing.load_step_time_s
    inside = (t >= start) & (t < start + LOAD_STEP_WINDOW_S)
    return _max(np.abs(speed_error[inside]))


def _load_settle(t: np.ndarray, frame: pd.DataFrame, timing: ScenarioTiming) -> float:
    if timing.load_step_time_s is None:
        return math.nan
    after = t >= timing.load_step_time_s
    error = (frame["load_torque_est"].to_numpy() - frame["load_torque"].to_numpy())[after]
    if np.all(np.isnan(error)):
        return math.nan
    return time_to_stay_within(t[after], error, LOAD_TORQUE_BAND_NM) - timing.load_step_time_s


def _startup_time(t: np.ndarray, mode: np.ndarray) -> float:
    running = np.flatnonzero(mode == RUNNING)
    return float(t[running[0]]) if running.size else math.nan
