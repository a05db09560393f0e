"""``bldcsim compare``: the sensorless methods on one plant, run alike and scored alike
(Theory, "Scoring the methods").

Each method is a sensorless position source on a commutation stage, set over the scenario
(:func:`methods`, from the registered sources): the paper's sliding-mode observer with its DTC
(``smo``) and with the six-step stage (``smo_six_step``), and the industry's zero-crossing and
integration sources on the six-step stage (at the scenario's ``control.pwm.frequency``).
Every method gets the same runs (:func:`compare_cases`):

- ``start``: from rest at :data:`START_ANGLES` rotor angles × both senses × unloaded and at half
  the scenario's load, a constant load, to the rated speed;
- ``steady``: at 10, 50 and 100 % of the rated speed under half the load, logged at every
  control instant, for the position error at commutation over the run's last
  :data:`STEADY_SHARE` (:mod:`bldcsim.analysis.commutation`);
- ``load_step``: the scenario itself (its reference and load step);
- ``speed_step``: unloaded, rated speed, half of it from 1.0 s, rated again from 1.5 s;
- ``lowest``: a constant reference at each of :data:`LOWEST_FRACTIONS` of the rated speed,
  unloaded and at half the load, for the scenario's duration and :data:`HOLD_S` more: held if
  the true speed stays within :data:`HOLD_BAND` of it over that last second (Theory, "Scoring
  the methods");
- ``robustness``: the robustness study's draws (:mod:`bldcsim.tuning.tolerances`, the
  controller's model pinned at the nominal motor), forward and reverse in turn: passed if the
  verdict is ok and the final speed within 1 % of the reference.

A worker runs one case and returns its figures (:func:`run_compare_case`), never its record (only
a thinned speed trace of the two step runs, for the report's figure); the scorecard
(:func:`scorecard`) is made from those figures alone.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from bldcsim.analysis.commutation import commutation_errors, desyncs
from bldcsim.config import PWM_PERIOD_STAGES, ConfigError, Settings
from bldcsim.control.parts import registered
from bldcsim.control.supervisor import RUNNING
from bldcsim.simulation import simulate
from bldcsim.tuning.execution import error_reason
from bldcsim.tuning.robustness import controller_pins, study_cases
from bldcsim.tuning.tolerances import draw, parse_tolerances
from bldcsim.tuning.values import with_values

START_ANGLES = 12
STEADY_FRACTIONS = (0.1, 0.5, 1.0)  # of the rated speed
TRACE_POINTS = 1500  # samples of a step run's speed trace a worker returns, for the figures
STEADY_SHARE = 0.4  # the share of a steady run its commutations are scored over
STEADY_DURATION_S = 1.5
SPEED_STEP_S = (1.0, 1.5, 2.0)  # half speed from, rated again from, end
STEP_RAMP_S = 0.01  # the speed steps' ramp (a table's times must increase)
LOWEST_FRACTIONS = (0.05, 0.1, 0.15, 0.2, 0.3, 0.5)  # of the rated speed
HOLD_S = 1.0
HOLD_BAND = 0.02
ROBUSTNESS_CASES = 40
SPEED_BAND = 0.01  # a robustness case's final speed, share of the reference


def methods() -> dict[str, tuple[str, str]]:
    """The methods ``compare`` knows, by name: (position source, commutation stage), from each
    registered sensorless source's ``compare_on`` (:class:`bldcsim.control.parts.Part`), in
    the order the sources were registered."""
    found: dict[str, tuple[str, str]] = {}
    for part in registered("position"):
        for k, stage in enumerate(part.compare_on):
            found[part.name if k == 0 else f"{part.name}_{stage}"] = (part.name, stage)
    return found


def method_overrides(settings: Settings, method: str) -> dict[str, object]:
    """The settings that make the scenario's drive run ``method`` (:func:`methods`): its source
    and stage, and for a stage that runs once per PWM period, the scenario's
    ``control.pwm.frequency`` and that period as the control period.

    Raises
    ------
    ConfigError
        If there is no such method.
    """
    known = methods()
    if method not in known:
        raise ConfigError(f"--methods: unknown method {method!r} (known: {', '.join(known)})")
    source, stage = known[method]
    overrides: dict[str, object] = {"control.sensorless": True, "control.position": source,
                                    "control.commutation": stage}
    if stage in PWM_PERIOD_STAGES:
        frequency = settings.control.pwm.frequency
        overrides |= {"control.pwm.frequency": frequency, "control.control_period": 1.0 / frequency}
    return overrides


@dataclass(frozen=True)
class CompareCase:
    """One run of the comparison: its method, kind, label and the values it sets."""

    method: str
    kind: str  # start, steady, load_step, speed_step
    label: str  # e.g. "30deg reverse loaded", "50%"
    values: dict[str, object]


def compare_cases(settings: Settings, methods: Sequence[str], start_angles: int = START_ANGLES,
                  robustness_cases: int = ROBUSTNESS_CASES, seed: int = 0
                  ) -> list[CompareCase]:
    """Every method's runs (module docstring); the robustness draws are the same for every
    method."""
    rated = settings.motor.rated_speed_rpm
    load = settings.load.torque
    tolerances = parse_tolerances([], settings)
    studied = study_cases(settings, draw(tolerances, robustness_cases, seed),
                          ["forward", "reverse"])
    draws = [case for case in studied  # forward and reverse in turn
             if case.direction == ("forward" if case.draw % 2 == 0 else "reverse")]
    pins = controller_pins(settings)
    cases = []
    for method in methods:
        base = method_overrides(settings, method)
        for k in range(start_angles):
            angle = 360.0 * k / start_angles
            for sense in (1.0, -1.0):
                for loaded in (False, True):
                    cases.append(CompareCase(method, "start", (
                        f"{angle:g}deg {'forward' if sense > 0 else 'reverse'} "
                        f"{'loaded' if loaded else 'unloaded'}"), base | {
                        "simulation.initial_angle_deg": angle,
                        "reference.kind": "step", "reference.time": 0.0,
                        "reference.initial_speed_rpm": 0.0, "reference.speed_rpm": sense * rated,
                        "load.kind": "constant",
                        "load.torque": sense * 0.5 * load if loaded else 0.0}))
        for fraction in STEADY_FRACTIONS:
            cases.append(CompareCase(method, "steady", f"{100 * fraction:g}%", base | {
                "reference.kind": "step", "reference.time": 0.0,
                "reference.initial_speed_rpm": 0.0, "reference.speed_rpm": fraction * rated,
                "load.kind": "constant", "load.torque": 0.5 * load,
                "simulation.duration": max(settings.simulation.duration, STEADY_DURATION_S),
                "simulation.log_period": _control_period(settings, base)}))
        cases.append(CompareCase(method, "load_step", "scenario", base | {
            "simulation.log_period": _control_period(settings, base)}))
        down, up, end = SPEED_STEP_S
        cases.append(CompareCase(method, "speed_step", "100-50-100%", base | {
            "reference.kind": "table",
            "reference.table_time": [0.0, down, down + STEP_RAMP_S, up, up + STEP_RAMP_S, end],
            "reference.table_speed_rpm": [rated, rated, 0.5 * rated, 0.5 * rated, rated, rated],
            "load.kind": "none", "simulation.duration": end,
            "simulation.log_period": _control_period(settings, base)}))
        for fraction in LOWEST_FRACTIONS:
            for loaded in (False, True):
                cases.append(CompareCase(method, "lowest", (
                    f"{100 * fraction:g}% {'loaded' if loaded else 'unloaded'}"), base | {
                    "reference.kind": "step", "reference.time": 0.0,
                    "reference.initial_speed_rpm": 0.0, "reference.speed_rpm": fraction * rated,
                    "load.kind": "constant", "load.torque": 0.5 * load if loaded else 0.0,
                    "simulation.duration": settings.simulation.duration + HOLD_S,
                    "simulation.log_period": 1e-3}))
        for case in draws:
            cases.append(CompareCase(method, "robustness",
                                     f"draw {case.draw} {case.direction}",
                                     base | pins | case.values))
    return cases


def _control_period(settings: Settings, overrides: dict[str, object]) -> float:
    return float(overrides.get("control.control_period", settings.control.control_period))


@dataclass(frozen=True)
class CompareTask:
    """One case for a worker."""

    settings: Settings
    case: CompareCase


def run_compare_case(task: CompareTask) -> dict[str, Any]:
    """Simulate one case (in a worker) and return its figures; never raises.

    Returns
    -------
    dict
        ``status``, ``reason``, the run's ``torque_ripple_pp_nm``, ``final_speed_rpm`` and
        ``sim_s_per_wall_s``, and for the logged kinds the commutation error's
        ``commutation_rms_deg`` and ``commutation_peak_deg`` over the scored share and the
        ``desyncs`` after the start-up.
    """
    started = time.perf_counter()
    record: dict[str, Any] = {"method": task.case.method, "kind": task.case.kind,
                              "label": task.case.label}
    try:
        settings = with_values(task.settings, task.case.values)
        result = simulate(settings)
    except Exception as error:  # a failed case is a result of the comparison, never fatal
        return record | {"status": "error", "reason": error_reason(error),
                         "wall_time_s": time.perf_counter() - started}
    m = result.metrics
    record |= {"status": result.status, "reason": result.reason,
               "final_speed_rpm": m["final_speed_rpm"],
               "torque_ripple_pp_nm": m["torque_ripple_pp_nm"],
               "sim_s_per_wall_s": m["simulated_time_s"] / max(m["wall_time_s"], 1e-9),
               "wall_time_s": time.perf_counter() - started}
    if task.case.kind == "lowest":
        frame = result.frame
        last = frame[frame.t >= settings.simulation.duration - HOLD_S]
        reference = last.speed_ref_rpm.to_numpy()
        record["held"] = bool(len(last) and np.all(
            np.abs(last.speed_rpm.to_numpy() - reference) <= HOLD_BAND * np.abs(reference)))
    elif task.case.kind == "robustness":
        target = settings.reference.speed_rpm
        record["passed"] = bool(result.status == "ok" and abs(m["final_speed_rpm"] - target)
                                <= SPEED_BAND * abs(target))
    elif task.case.kind != "start":
        frame = result.frame
        if task.case.kind in ("load_step", "speed_step"):
            every = max(1, len(frame) // TRACE_POINTS)
            record["trace"] = frame[["t", "speed_rpm", "speed_ref_rpm"]].iloc[::every]
        duration = settings.simulation.duration
        scored_from = (1.0 - STEADY_SHARE) * duration if task.case.kind == "steady" else 0.0
        errors = commutation_errors(frame, scored_from)
        running = frame.t[frame["mode"] == RUNNING]  # after the start-up's hand-over
        record |= {
            "commutation_rms_deg": float(np.sqrt(np.mean(errors**2))) if errors.size
            else np.nan,
            "commutation_peak_deg": float(np.abs(errors).max()) if errors.size else np.nan,
            "desyncs": desyncs(frame, float(running.iloc[0]) if len(running) else duration),
        }
    return record


def scorecard(runs: pd.DataFrame, methods: Sequence[str]) -> pd.DataFrame:
    """One row per method from its runs' figures (``runs``: the records of
    :func:`run_compare_case`)."""
    rows = []
    for method in methods:
        mine = runs[runs.method == method]
        starts = mine[mine.kind == "start"]
        row: dict[str, Any] = {
            "method": method,
            "starts_ok": int((starts.status == "ok").sum()),
            "starts": len(starts),
        }
        for fraction in STEADY_FRACTIONS:
            label = f"{100 * fraction:g}%"
            steady = mine[(mine.kind == "steady") & (mine.label == label)].iloc[0]
            ok = steady.status == "ok"
            row[f"commutation_rms_deg_{label}"] = steady.commutation_rms_deg if ok else np.nan
            row[f"commutation_peak_deg_{label}"] = steady.commutation_peak_deg if ok else np.nan
        for kind in ("load_step", "speed_step"):
            run = mine[mine.kind == kind].iloc[0]
            row[f"{kind}_status"] = run.status
            row[f"desyncs_{kind}"] = run.desyncs
        for loaded in ("unloaded", "loaded"):
            held = [100 * fraction for fraction in LOWEST_FRACTIONS
                    if bool(mine[(mine.kind == "lowest")
                                 & (mine.label == f"{100 * fraction:g}% {loaded}")]
                            .held.fillna(False).iloc[0])]
            row[f"lowest_speed_pct_{loaded}"] = min(held) if held else np.nan
        robustness = mine[mine.kind == "robustness"]
        row["robustness_pass_pct"] = (100.0 * robustness.passed.astype(bool).mean()
                                      if len(robustness) else np.nan)
        load_step = mine[mine.kind == "load_step"].iloc[0]
        row["torque_ripple_pp_nm"] = load_step.torque_ripple_pp_nm
        row["sim_s_per_wall_s"] = load_step.sim_s_per_wall_s
        failed = mine[(mine.status != "ok") & ~mine.kind.isin(["lowest", "robustness"])]
        row["failures"] = "; ".join(f"{r.kind} {r.label}: {r.status} ({r.reason})"
                                    for r in failed.itertuples())
        rows.append(row)
    return pd.DataFrame(rows)
