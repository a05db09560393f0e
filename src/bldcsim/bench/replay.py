"""Replay a bench capture: run a throttle drive under the captured command sequence and compare.

The scenario (a preset or TOML file whose ``control.speed_controller`` is ``"throttle"``) runs
from ``t = 0`` to the capture's end with ``[throttle]`` set to the captured commands. The
simulated drive's telemetry is read as the ESC reports its own (:func:`telemetry`), at the
capture's status instants, and both series go through the same metric code
(:mod:`bldcsim.bench.metrics`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from pydantic import ValidationError
from scipy.signal import lfilter

from bldcsim.bench.capture import Capture
from bldcsim.bench.metrics import (
    square_medians,
    square_mid,
    square_swings,
    steady_levels,
)
from bldcsim.config import ConfigError, Settings, validation_error
from bldcsim.results import Result

REPLAY_LOG_PERIOD_S = 1e-3
"""The simulated record's period: five samples per status sample of a 200 Hz telemetry."""
PREDICTION_STATUS_PERIOD_S = 5e-3
"""The telemetry period of a capture that has no status rows (a prediction)."""
VOLTAGE_FILTER_PERIOD_S = 1e-3
VOLTAGE_FILTER_KEEP = 7.0 / 8.0
"""The ESC filters its bus-voltage reading: ``v ← (7/8)·v + (1/8)·v_new`` every 1 ms."""


@dataclass(frozen=True)
class Replay:
    """A capture beside its simulation: both telemetry series and their metrics."""

    capture: Capture
    result: Result
    simulated: pd.DataFrame  # t, rpm, v_bus, i_bus at the capture's status instants
    summary: dict


def replay_settings(base: Settings, capture: Capture) -> Settings:
    """``base`` under the capture's throttle, over the capture's span, logged every 1 ms.

    Raises
    ------
    ConfigError
        If ``base`` is not a throttle drive.
    """
    if base.control.speed_controller != "throttle":
        raise ConfigError(f"--scenario: {base.name!r} is not a throttle drive (its "
                          f"control.speed_controller is {base.control.speed_controller!r}, "
                          "a replay needs 'throttle')")
    shortest = max(base.control.speed_period, REPLAY_LOG_PERIOD_S)
    if capture.end_time_s < shortest:
        raise ConfigError(f"{capture.source}: the capture spans {capture.end_time_s:g} s; a "
                          f"replay needs at least {shortest:g} s")
    raw = base.model_dump()
    raw["throttle"] = {"time": capture.commands["t"].tolist(),
                       "value": capture.commands["throttle"].tolist()}
    raw["simulation"] |= {"duration": capture.end_time_s, "log_period": REPLAY_LOG_PERIOD_S}
    return validated(raw)


def validated(raw: dict) -> Settings:
    """``Settings`` of ``raw``, a bad value one :class:`ConfigError`."""
    try:
        return Settings.model_validate(raw)
    except ValidationError as error:
        raise validation_error(error) from None


def telemetry(frame: pd.DataFrame, times: np.ndarray, poles: int) -> pd.DataFrame:
    """What the ESC would report of the simulated run at ``times``: the rpm as its telemetry
    quantises it (``floor(e_rpm/100)·100/(P/2)``, whole hundreds of electrical rpm), the bus
    voltage through its 1 kHz ``7/8`` filter, the bus current as simulated, and the drive's own
    counts of desyncs and stuck-rotor cut-outs (the last logged before each time; NaN for a
    drive that keeps none)."""
    t = frame["t"].to_numpy()
    grid = np.arange(0.0, t[-1] + VOLTAGE_FILTER_PERIOD_S, VOLTAGE_FILTER_PERIOD_S)
    v_grid = np.interp(grid, t, frame["v_dc"].to_numpy())
    a = 1.0 - VOLTAGE_FILTER_KEEP
    v_filtered, _ = lfilter([a], [1.0, -VOLTAGE_FILTER_KEEP], v_grid,
                            zi=[VOLTAGE_FILTER_KEEP * v_grid[0]])
    pairs = poles // 2
    last = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 1)
    erpm = np.interp(times, t, frame["speed_rpm"].to_numpy()) * pairs
    return pd.DataFrame({
        "t": times,
        "rpm": np.floor(erpm / 100.0) * 100.0 / pairs,
        "v_bus": np.interp(times, grid, v_filtered),
        "i_bus": np.interp(times, t, frame["i_dc"].to_numpy()),
        "desyncs": frame["desyncs"].to_numpy()[last],
        "cut_outs": frame["cut_outs"].to_numpy()[last],
    })


def run_replay(base: Settings, capture: Capture,
               simulate: Callable[[Settings], Result] | None = None) -> Replay:
    """Simulate ``base`` under ``capture`` and compare (:func:`compare`)."""
    if simulate is None:
        from bldcsim.simulation import simulate
    settings = replay_settings(base, capture)
    result = simulate(settings)
    times = (capture.status["t"].to_numpy() if capture.measured
             else np.arange(0.0, capture.end_time_s, PREDICTION_STATUS_PERIOD_S))
    simulated = telemetry(result.frame, times, settings.motor.poles)
    return Replay(capture, result, simulated, compare(capture, simulated))


def compare(capture: Capture, simulated: pd.DataFrame) -> dict:
    """The metrics of the capture and of the simulated telemetry, side by side.

    Returns
    -------
    dict
        ``steady``: per level ``throttle``, ``real_rpm``, ``sim_rpm``, ``error_pct``;
        ``square``: per delta and direction ``delta``, ``direction``, ``real_ms``, ``sim_ms``;
        ``bus_peak_v``: ``real``, ``sim``; ``desyncs``: ``real`` (the ESC's own count over the
        capture), ``sim`` (the simulated ESC's own count over the same times; None for a drive
        on Hall sensors, which keeps none); ``cut_outs``: ``sim``, the simulated ESC's
        stuck-rotor cut-outs (None on Hall sensors, and for a telemetry that does not count
        them, such as another simulator's log compared in its place; a capture does not report
        its own). A capture without measurements has None for every ``real``.
    """
    commands, end = capture.commands, capture.end_time_s
    mid = capture.square_mid if capture.square_mid is not None else square_mid(commands)
    t_sim, rpm_sim = simulated["t"].to_numpy(), simulated["rpm"].to_numpy()
    sim_steady = steady_levels(commands, t_sim, rpm_sim, end)
    sim_square = square_medians(square_swings(commands, t_sim, rpm_sim, end, mid))
    real_steady: dict[float, float] = {}
    real_square: dict[tuple[float, str], float] = {}
    real_peak = real_desyncs = None
    if capture.measured:
        status = capture.status.dropna(subset=["rpm"])
        t, rpm = status["t"].to_numpy(), status["rpm"].to_numpy()
        real_steady = steady_levels(commands, t, rpm, end)
        real_square = square_medians(square_swings(commands, t, rpm, end, mid))
        volts = capture.status["v_bus"].dropna()
        real_peak = float(volts.max()) if len(volts) else None
        real_desyncs = _count(capture.status["desyncs"])
    steady = []
    for level in sorted(set(real_steady) | set(sim_steady)):
        real, sim = real_steady.get(level), sim_steady.get(level)
        error = 100.0 * (sim - real) / real if real and sim is not None else None
        steady.append({"throttle": level, "real_rpm": real, "sim_rpm": sim,
                       "error_pct": error})
    square = []
    for delta, direction in sorted(set(real_square) | set(sim_square)):
        real, sim = real_square.get((delta, direction)), sim_square.get((delta, direction))
        square.append({"delta": delta, "direction": direction,
                       "real_ms": None if real is None else 1e3 * real,
                       "sim_ms": None if sim is None else 1e3 * sim})
    sim_peak = float(simulated["v_bus"].max()) if len(simulated) else math.nan
    return {"steady": steady, "square": square,
            "bus_peak_v": {"real": real_peak, "sim": sim_peak},
            "desyncs": {"real": real_desyncs, "sim": _count(simulated["desyncs"])},
            "cut_outs": {"sim": (_count(simulated["cut_outs"]) if "cut_outs" in simulated
                                 else None)}}


def _count(cumulative: pd.Series) -> int | None:
    """The rise of a cumulative count over its known values (None without any)."""
    known = cumulative.dropna()
    return int(known.iloc[-1] - known.iloc[0]) if len(known) else None
