"""Fit plant values of a throttle drive to a capture's steady sweep, and nothing else.

The procedure: the capture's steady levels (:func:`bldcsim.bench.metrics.steady_levels`) are
the data; the scenario runs the capture's command sequence with every hold shortened to
``hold_s`` (the metric reads the last 60 % of each hold, which must be steady by then); the
residual of a level is ``sim/real − 1`` of its steady speed, and, where the capture reports the
bus current, ``(sim − real)/I_scale`` of its mean bus current over the same window, with
``I_scale`` the largest real one (so that speed and current weigh alike). The chosen settings
are scaled by factors ``exp(x)`` that :func:`scipy.optimize.least_squares` finds from ``x = 0``
(the scenario's own values).

The square waves and other dynamic captures are never used: they test what the fitted model
predicts.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from bldcsim.bench.capture import Capture
from bldcsim.bench.metrics import STEADY_HOLD_MIN_S, steady_levels
from bldcsim.bench.replay import telemetry, validated
from bldcsim.config import ConfigError, Settings
from bldcsim.results import Result
from bldcsim.scenarios import set_dotted

FIT_LOG_PERIOD_S = 1e-3
JACOBIAN_STEP = 0.05
"""The finite-difference step of the fit's Jacobian, in the log of each factor (5 %)."""


@dataclass(frozen=True)
class SteadyFit:
    """The fitted values and how well the sweep is met."""

    values: dict[str, float]  # dotted setting to its fitted value
    start: dict[str, float]  # the scenario's own values
    levels: list[float]  # throttle levels fitted
    real_rpm: list[float]
    sim_rpm: list[float]
    evaluations: int

    @property
    def error_pct(self) -> list[float]:
        return [100.0 * (s / r - 1.0) for s, r in zip(self.sim_rpm, self.real_rpm, strict=True)]


def _get(settings: Settings, path: str) -> float:
    value = settings
    for key in path.split("."):
        value = getattr(value, key)
    if not isinstance(value, float | int) or value <= 0.0:
        raise ConfigError(f"{path}: a fitted setting must be a positive number (got {value!r})")
    return float(value)


def shortened_commands(commands: pd.DataFrame, end_s: float,
                       hold_s: float) -> tuple[pd.DataFrame, float]:
    """The command sequence with every hold of a steady level cut to ``hold_s`` (s) if longer."""
    t = commands["t"].to_numpy(float)
    lengths = np.diff(np.append(t, end_s))
    kept = np.where(lengths >= STEADY_HOLD_MIN_S, np.minimum(lengths, hold_s), lengths)
    start = t[0] if t.size else 0.0
    times = start + np.concatenate(([0.0], np.cumsum(kept[:-1])))
    return (pd.DataFrame({"t": times, "throttle": commands["throttle"].to_numpy(float)}),
            float(start + kept.sum()))


def fit_steady(base: Settings, capture: Capture, parameters: Sequence[str],
               hold_s: float = 1.0, bound: float = 1.0, currents: bool = True,
               simulate: Callable[[Settings], Result] | None = None) -> SteadyFit:
    """Fit ``parameters`` (dotted settings, each positive) of ``base`` to the capture's steady
    sweep (module docstring); each may move by a factor within ``exp(±bound)``. ``currents``
    false leaves the capture's bus current out (a reading known to be wrong).

    Raises
    ------
    ConfigError
        If the capture has no steady level, or a fitted setting is not a positive number.
    """
    if simulate is None:
        from bldcsim.simulation import simulate
    status = capture.status.dropna(subset=["rpm"])
    real = steady_levels(capture.commands, status["t"].to_numpy(), status["rpm"].to_numpy(),
                         capture.end_time_s)
    if not real:
        raise ConfigError(f"{capture.source}: no steady level (a hold of at least "
                          f"{STEADY_HOLD_MIN_S:g} s) to fit to")
    amps = status["i_bus"].to_numpy()
    real_current = (steady_levels(capture.commands, status["t"].to_numpy(), amps,
                                  capture.end_time_s, positive=False)
                    if currents and np.isfinite(amps).any() and np.nanmax(amps) > 0.0 else {})
    commands, end = shortened_commands(capture.commands, capture.end_time_s, hold_s)
    levels = sorted(real)
    start = {path: _get(base, path) for path in parameters}
    raw = base.model_dump()
    raw["throttle"] = {"time": commands["t"].tolist(), "value": commands["throttle"].tolist()}
    raw["simulation"] |= {"duration": end, "log_period": FIT_LOG_PERIOD_S}
    scale = max(real_current.values(), default=1.0)
    evaluations = 0
    speeds_at: dict[bytes, dict[float, float]] = {}

    def residual(x: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += 1
        trial = copy.deepcopy(raw)
        for path, factor in zip(parameters, np.exp(x), strict=True):
            set_dotted(trial, path, start[path] * factor)
        settings = validated(trial)
        frame = simulate(settings).frame
        times = np.arange(0.0, end, 0.005)
        sim = telemetry(frame, times, settings.motor.poles)
        speeds = steady_levels(commands, times, sim["rpm"].to_numpy(), end, min_hold_s=0.0)
        speeds_at[x.tobytes()] = speeds
        errors = [speeds.get(level, 0.0) / real[level] - 1.0 for level in levels]
        if real_current:
            drawn = steady_levels(commands, times, sim["i_bus"].to_numpy(), end,
                                  min_hold_s=0.0, positive=False)
            errors += [(drawn.get(level, 0.0) - real_current[level]) / scale
                       for level in levels if level in real_current]
        return np.array(errors)

    cache: dict[bytes, np.ndarray] = {}

    def evaluated(x: np.ndarray) -> np.ndarray:
        key = np.asarray(x, float).tobytes()
        if key not in cache:
            cache[key] = residual(np.asarray(x, float))
        return cache[key]

    def jacobian(x: np.ndarray) -> np.ndarray:
        # Forward differences over JACOBIAN_STEP in log space: a simulated steady speed is
        # not smooth at a fine scale (a commutation pattern can change between nearby
        # values), and with scipy's own finite differences the fit did not leave its start.
        base_residual = evaluated(x)
        columns = []
        for j in range(len(x)):
            shifted = np.array(x, float)
            shifted[j] += JACOBIAN_STEP
            columns.append((evaluated(shifted) - base_residual) / JACOBIAN_STEP)
        return np.array(columns).T

    solution = least_squares(evaluated, np.zeros(len(parameters)), jac=jacobian,
                             bounds=(-bound, bound), max_nfev=12)
    evaluated(solution.x)  # the speeds of the solution itself
    last = speeds_at[np.asarray(solution.x, float).tobytes()]
    values = {path: start[path] * math.exp(x)
              for path, x in zip(parameters, solution.x, strict=True)}
    return SteadyFit(values, start, levels, [real[level] for level in levels],
                     [last.get(level, math.nan) for level in levels], evaluations)
