"""What each metric key means to a reader: its unit and a plain-language name.

The unit follows from the key's suffix (:data:`SUFFIX_UNITS`: ``_pct`` %, ``_s`` s, ``_rpm``
rpm, ``_nm`` N·m, ``_hz`` Hz, ``_v`` V, ``_a`` A, ``_w`` W, ``_deg`` electrical degrees); the
name is :data:`METRIC_TITLES`'s. Every metric a run computes
(:data:`bldcsim.analysis.metrics.METRIC_NAMES`, the observer's and the power flow's, and
``log_period_s``) has both.
"""

from collections.abc import Mapping

SUFFIX_UNITS: Mapping[str, str] = {
    "pct": "%",
    "s": "s",
    "rpm": "rpm",
    "nm": "N·m",
    "hz": "Hz",
    "v": "V",
    "a": "A",
    "w": "W",
    "deg": "° electrical",
}
"""Unit of a metric, by the suffix after the last underscore of its key."""

METRIC_TITLES: Mapping[str, str] = {
    # The speed response (bldcsim.analysis.metrics).
    "overshoot_pct": "speed overshoot beyond the reference, share of the speed step",
    "rise_time_s": "rise time, 10 to 90 % of the speed step",
    "settling_time_s": "settling time into ±2 % of the speed step",
    "final_speed_rpm": "final speed, mean over the steady window",
    "steady_state_error_rpm": "final speed's distance from the reference",
    "load_dip_pct": "speed dip after the load step, share of the reference",
    "load_recovery_s": "recovery after the load step, back within ±0.5 % for good",
    "torque_ripple_pp_nm": "torque ripple, peak to peak over the steady window",
    "switching_frequency_hz": "switching frequency, hysteresis cycles per second",
    "simulated_time_s": "simulated time",
    "wall_time_s": "wall-clock time of the simulation (compiling included on a cold cache)",
    "log_period_s": "time between two recorded samples",
    # The estimation (bldcsim.analysis.observer_metrics).
    "emf_q_peak_v": "peak of the true back-EMF e_q",
    "emf_rms_error_pct": "RMS error of the estimated back-EMF, share of its peak",
    "emf_lag_deg": "mean lag of the estimated back-EMF behind the true one",
    "sector_mismatch_pct": "share of samples with a wrong estimated sector",
    "speed_est_rms_error_rpm": "RMS error of the speed estimate",
    "speed_est_peak_error_rpm": "largest speed-estimate error within 0.2 s of the load step",
    "inertia_error_pct": "error of the identified inertia J",
    "damping_error_pct": "error of the identified damping B",
    "inertia_drift_pct": "drift of the identified inertia after the load step, peak to peak",
    "torque_est_ripple_pp_nm": "ripple of the torque estimate, peak to peak",
    "torque_est_mean_error_nm": "mean error of the torque estimate",
    "load_torque_error_nm": "mean error of the load-torque estimate",
    "load_torque_settle_s": "time until the load-torque estimate stays within ±0.15 N·m",
    "startup_time_s": "start-up time, to the hand-over to the observer",
    # The power flow and the switching (bldcsim.analysis.power_metrics).
    "copper_loss_w": "copper loss in the windings",
    "inverter_loss_w": "inverter loss, conduction and switching",
    "efficiency_pct": "efficiency: load power over DC-link power",
    "pwm_frequency_hz": "switching frequency of one switch (the PWM carrier)",
    "current_ripple_pp_a": "phase current ripple within a control period, peak to peak",
    "pwm_torque_ripple_pp_nm": "torque ripple within a control period, peak to peak",
    "commutation_ripple_pp_nm": "torque ripple of the control periods' means, peak to peak",
}
"""Plain-language name of each metric key."""


def unit_of(metric: str) -> str:
    """The unit of a metric, from the suffix of its key ('' when the suffix names none)."""
    return SUFFIX_UNITS.get(metric.rsplit("_", 1)[-1], "")


def title_of(metric: str) -> str:
    """The plain-language name of a metric; an unknown key's words, as a fallback."""
    return METRIC_TITLES.get(metric, metric.replace("_", " "))
