"""Acceptance criteria of the paper's scenario (Validation, "The paper's figures"), judged on
recorded metrics.

The criteria are chosen by what a scenario is, not by its name: each one holds for the paper's
drive and depends on some of its settings (:data:`DRIVE_SETTINGS`, the motor, inverter,
reference and load of Table 2; the estimation criteria also on the sensorless drive and the
ideal sensors of §9). Where a scenario's setting differs from the paper preset's, the criterion
is not applicable (``n/a``, with the setting named), never PASS or FAIL. Each names the window
over which its metric is taken.
"""

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache

from bldcsim.analysis.report import Criterion
from bldcsim.config import Settings
from bldcsim.scenarios import load_config

EMF_Q_PEAK_V = 83.8  # (4/3)·Ke·ω at 1500 rpm (Theory, "What the Table 2 motor shows")

STEADY = "steady window: last 30 % of the time after the load step"
AT_END = "the estimate at the end of the run"
AFTER_LOAD = "from the load step"
LOAD_PEAK = "0.2 s after the load step"
STEP = "from the speed step to the load step"

DRIVE_SETTINGS = ("motor", "inverter.dc_voltage", "inverter.dead_time", "inverter.diode_drop",
                  "control.control_period", "control.torque_band", "control.torque_limit",
                  "reference", "load.kind", "load.torque", "load.initial_torque")
"""The paper drive's settings every criterion depends on (a section stands for all of it)."""
ESTIMATION_SETTINGS = DRIVE_SETTINGS + ("control.sensorless", "sensors.current_noise",
                                        "sensors.voltage_noise", "sensors.current_offset")
"""Those the estimation criteria depend on besides: sensorless, with §9's ideal sensors."""
RLS_SETTINGS = ESTIMATION_SETTINGS + ("observer.rls.enabled", "control.shaft_estimator")


@dataclass(frozen=True)
class Limit:
    """A metric must lie in ``[low, high]`` over ``window``, for the drive of ``settings``."""

    name: str
    metric: str
    window: str
    low: float = -math.inf
    high: float = math.inf
    settings: tuple[str, ...] = DRIVE_SETTINGS

    def text(self) -> str:
        """The limit as a person reads it."""
        if math.isinf(self.low):
            return f"<= {self.high:g}"
        if math.isinf(self.high):
            return f">= {self.low:g}"
        return f"{self.low:g} … {self.high:g}"

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies within the limit (NaN does not)."""
        return not math.isnan(value) and self.low <= value <= self.high

    def judge(self, case: str, metrics: Mapping[str, float], scenario: Settings) -> Criterion:
        """Evaluate this limit on one case's metrics (NaN fails; n/a off the paper's drive)."""
        value = float(metrics.get(self.metric, math.nan))
        differs = _first_difference(scenario, self.settings)
        if differs:
            return Criterion(case, self.name, self.metric, self.text(), None, value,
                             window=f"n/a: {differs} differs from the paper's")
        return Criterion(case, self.name, self.metric, self.text(), self.contains(value), value,
                         window=self.window)


# Every case of the paper's scenario, sensored or sensorless.
DRIVE_LIMITS = (
    Limit("Fig. 12: final speed 1500 ± 3 rpm", "final_speed_rpm", STEADY, 1497.0, 1503.0),
    Limit("Fig. 12: load dip", "load_dip_pct", AFTER_LOAD, high=5.0),
    Limit("torque ripple p-p", "torque_ripple_pp_nm", STEADY, high=1.0),
)
# The sensorless estimates (Validation, "The paper's figures").
ESTIMATION_LIMITS = (
    Limit("Figs 8–9: e_q peak 83.8 V ± 3 %", "emf_q_peak_v", STEADY, 0.97 * EMF_Q_PEAK_V,
          1.03 * EMF_Q_PEAK_V, ESTIMATION_SETTINGS),
    Limit("Figs 8–9: EMF error, % of peak", "emf_rms_error_pct", STEADY, high=4.0,
          settings=ESTIMATION_SETTINGS),
    Limit("Figs 8–9: EMF lag, electrical degrees", "emf_lag_deg", STEADY, -3.0, 3.0,
          ESTIMATION_SETTINGS),
    Limit("Figs 8–9: sector mismatch", "sector_mismatch_pct", STEADY, high=5.0,
          settings=ESTIMATION_SETTINGS),
    Limit("Fig. 10: inertia error", "inertia_error_pct", AT_END, -5.0, 5.0, RLS_SETTINGS),
    Limit("Fig. 10: damping error", "damping_error_pct", AT_END, -35.0, 35.0, RLS_SETTINGS),
    Limit("Fig. 10: inertia drift after the load step", "inertia_drift_pct", AFTER_LOAD,
          high=1.0, settings=RLS_SETTINGS),
    Limit("Fig. 11: load estimate within ±0.15 N·m after", "load_torque_settle_s", AFTER_LOAD,
          high=0.1, settings=ESTIMATION_SETTINGS),
    Limit("Fig. 11: estimated torque ripple p-p", "torque_est_ripple_pp_nm", STEADY, high=1.0,
          settings=ESTIMATION_SETTINGS),
    Limit("Fig. 11: estimated torque mean error", "torque_est_mean_error_nm", STEADY, -0.05,
          0.05, ESTIMATION_SETTINGS),
    Limit("Fig. 12: speed-estimate error, steady RMS", "speed_est_rms_error_rpm", STEADY,
          high=2.0, settings=ESTIMATION_SETTINGS),
    Limit("Fig. 12: speed-estimate error, peak at the load step", "speed_est_peak_error_rpm",
          LOAD_PEAK, high=15.0, settings=ESTIMATION_SETTINGS),
)
MMRAS_LIMITS = (Limit("Fig. 12: MMRAS overshoot", "overshoot_pct", STEP, high=0.5),)


def paper_criteria(metrics: Mapping[str, Mapping[str, float]], scenario: Settings
                   ) -> list[Criterion]:
    """Judge every case against the paper's criteria; with both controllers, compare overshoots.

    A case named ``pi`` or ``mmras`` is the scenario run with that speed controller. Empty
    when no criterion applies to the scenario.
    """
    criteria = []
    for case, values in metrics.items():
        limits = DRIVE_LIMITS + ESTIMATION_LIMITS
        if case == "mmras":
            limits += MMRAS_LIMITS
        criteria += [limit.judge(case, values, scenario) for limit in limits]
    if {"pi", "mmras"} <= set(metrics):
        pi, mmras = metrics["pi"]["overshoot_pct"], metrics["mmras"]["overshoot_pct"]
        differs = _first_difference(scenario, DRIVE_SETTINGS)
        criteria.append(Criterion(
            "pi vs mmras", "Fig. 12: PI overshoots more than MMRAS", "overshoot_pct",
            f"> MMRAS ({mmras:.3g} %)", None if differs else pi > mmras, pi,
            window=f"n/a: {differs} differs from the paper's" if differs else STEP))
    return criteria if any(c.passed is not None for c in criteria) else []


def _first_difference(scenario: Settings, paths: tuple[str, ...]) -> str:
    """The first setting under ``paths`` whose value differs from the paper preset's, or ''."""
    mine, paper = _flat(scenario.model_dump()), _paper_settings()
    for path in paths:
        for key in sorted(k for k in paper if k == path or k.startswith(path + ".")):
            if mine.get(key) != paper[key]:
                return key
    return ""


@cache
def _paper_settings() -> dict[str, object]:
    return _flat(load_config("paper").model_dump())


def _flat(tree: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    """``{"a.b": value}`` from nested mappings."""
    flat: dict[str, object] = {}
    for key, value in tree.items():
        if isinstance(value, Mapping):
            flat.update(_flat(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat
