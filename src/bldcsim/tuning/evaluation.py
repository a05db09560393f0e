"""One evaluation of observer gains: two short closed-loop sensorless runs, two objectives.

The estimate drives the commutation in both runs, so gains that lose synchronism show it.

1. ``emf_error_pct``: ``emf_rms_error_pct`` of the noiseless run, the RMS of ``|ê_αβ − e_αβ|``
   over the steady window in % of the peak ``|e_αβ|``.
2. ``noise_sensitivity_v``: with current noise injected, the RMS of the change of ``ê_αβ``
   from one logged sample to the next, over the steady window while the observer commutates
   (``mode == 3``), V. Without noise it is the EMF's own rotation (≈ 0.25 V per 20 µs on the
   paper's motor); what the noise adds on top is the chatter a speed estimate inherits.

Runs in a worker process: it never raises. A run whose verdict is not ``ok`` (it diverged,
failed to start or did not hold its speed: :mod:`bldcsim.analysis.verdict`), or an exception,
gives :data:`PENALTY` for both objectives and a status and reason saying why.
"""

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from bldcsim.analysis.metrics import steady_window
from bldcsim.config import Settings
from bldcsim.control.supervisor import RUNNING
from bldcsim.results import Result
from bldcsim.simulation import scenario_timing, simulate
from bldcsim.tuning.execution import error_reason
from bldcsim.tuning.gains import ObserverGains
from bldcsim.tuning.values import with_values

DEFAULT_DURATION_S = 0.6
"""Simulated time of an evaluation run: on the paper's motor the sensorless start-up takes
about 0.35 s and the speed step 0.1 s; the steady window is the last 30 %."""

PENALTY = 1e6
"""Objective values of a failed evaluation."""

OBJECTIVE_NAMES = ("emf_error_pct", "noise_sensitivity_v")
"""The two objectives, both minimised."""

REPORTED_METRICS = ("final_speed_rpm", "speed_est_rms_error_rpm", "startup_time_s")
"""Metrics of the noiseless run kept with each evaluation."""


def evaluation_overrides(duration: float) -> dict[str, object]:
    """The short version of a scenario that evaluations run: sensorless, no load, ``duration``
    seconds (applied before the user's ``--set`` overrides)."""
    return {"control.sensorless": True, "load.kind": "none", "simulation.duration": duration}


@dataclass(frozen=True)
class GainsTask:
    """What a worker needs to evaluate one point.

    Attributes
    ----------
    settings : Settings
        The evaluation scenario (sensorless, short, noiseless); the gains are put into it.
    gains : ObserverGains
        The point to evaluate.
    current_noise : float
        Phase-current noise of the second run, A rms.
    """

    settings: Settings
    gains: ObserverGains
    current_noise: float


def evaluate_gains(task: GainsTask) -> dict[str, Any]:
    """Run both simulations of ``task`` and return its objectives, a few metrics and status.

    Returns
    -------
    dict
        ``status`` (``"ok"``, a run's verdict such as ``"not_tracking"`` or ``"diverged"``,
        ``"no-steady-state"`` or ``"error"``), ``reason`` (empty if ok), the
        :data:`OBJECTIVE_NAMES`, ``emf_error_noisy_pct`` (the EMF error of the noisy run), the
        :data:`REPORTED_METRICS` and ``wall_time_s``.
    """
    started = time.perf_counter()
    try:
        outcome = _evaluate(task)
    except Exception as error:  # a failed point is a result of the search, never fatal
        outcome = _failed("error", error_reason(error))
    outcome["wall_time_s"] = time.perf_counter() - started
    return outcome


def _evaluate(task: GainsTask) -> dict[str, Any]:
    settings = with_values(task.settings, task.gains.settings())
    noisy_settings = with_values(settings, {"sensors.current_noise": task.current_noise})
    results = []
    for label, run_settings in (("noiseless run", settings),
                                ("run with current noise", noisy_settings)):
        result = simulate(run_settings)
        failure = _failure(result)
        if failure is not None:
            return _failed(failure[0], f"{label}: {failure[1]}")
        results.append(result)
    clean, noisy = results
    objectives = (clean.metrics["emf_rms_error_pct"], emf_step_rms(noisy))
    if not all(math.isfinite(value) for value in objectives):
        return _failed("no-steady-state", "no steady samples with the observer commutating")
    return {
        "status": "ok",
        "reason": "",
        **dict(zip(OBJECTIVE_NAMES, objectives, strict=True)),
        "emf_error_noisy_pct": noisy.metrics["emf_rms_error_pct"],
        **{name: clean.metrics[name] for name in REPORTED_METRICS},
    }


def _failure(result: Result) -> tuple[str, str] | None:
    """``(status, reason)`` of a run whose verdict is not ok (the objectives mean something
    only at the operating point: a run that lost speed has a smaller EMF, so a smaller ê
    change), else None."""
    if result.status != "ok":
        return result.status, result.reason
    return None


def emf_step_rms(result: Result) -> float:
    """RMS of ``|ê_αβ[k+1] − ê_αβ[k]|`` over the steady window in ``mode == 3``, V (NaN if
    fewer than two such samples)."""
    frame = result.frame
    start, _ = steady_window(frame, scenario_timing(result.settings))
    inside = ((frame["t"] >= start) & (frame["mode"] == RUNNING)).to_numpy()
    emf = frame["e_alpha_est"].to_numpy() + 1j * frame["e_beta_est"].to_numpy()
    steps = np.abs(np.diff(emf))[inside[1:] & inside[:-1]]
    return float(np.sqrt(np.mean(steps**2))) if steps.size else math.nan


def _failed(status: str, reason: str) -> dict[str, Any]:
    return {"status": status, "reason": reason,
            **dict.fromkeys(OBJECTIVE_NAMES, PENALTY),
            "emf_error_noisy_pct": math.nan,
            **dict.fromkeys(REPORTED_METRICS, math.nan)}
