"""The steady-sweep fit: known plant values recovered from a wrong start, on a model whose
steady speed is known in closed form."""

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

import bldcsim
from bldcsim.bench.capture import Capture
from bldcsim.bench.fit import fit_steady, shortened_commands

V_BUS = 12.0


def _steady_speed_rad_s(duty: float, ke: float, drag: float) -> float:
    """``duty·V = 2·ke·ω`` less nothing, against a drag ``k·ω²`` carried by ``2·ke·i`` with
    ``R = 0``: the speed only depends on ke; the current ``k·ω²/(2·ke)`` on both."""
    return duty * V_BUS / (2.0 * ke)


def _toy_simulate(settings):
    """A stand-in for ``bldcsim.simulate``: each held throttle's steady speed and current, at
    once (no dynamics), logged every millisecond."""
    ke, drag = settings.motor.ke, settings.load.torque
    t = np.arange(0.0, settings.simulation.duration, 1e-3)
    times, values = settings.throttle.time, settings.throttle.value
    index = np.searchsorted(times, t, side="right") - 1
    throttle = np.where(index >= 0, np.asarray(values)[np.maximum(index, 0)], 0.0)
    omega = np.array([_steady_speed_rad_s(u, ke, drag) for u in throttle])
    current = drag * omega**2 / (2.0 * ke)
    frame = pd.DataFrame({"t": t, "speed_rpm": omega * 30.0 / math.pi,
                          "v_dc": np.full_like(t, V_BUS), "i_dc": current,
                          "desyncs": np.full_like(t, np.nan),
                          "cut_outs": np.full_like(t, np.nan)})
    return SimpleNamespace(frame=frame)


def _capture(ke: float, drag: float, poles: int) -> Capture:
    """A sweep of 4 s holds measured on the toy model with ``ke`` and ``drag``."""
    levels = [0.1, 0.2, 0.3, 0.4, 0.3, 0.2, 0.1]
    commands = pd.DataFrame({"t": 1.0 + 4.0 * np.arange(len(levels)), "throttle": levels})
    truth = bldcsim.load_config("am32_vimdrones_1404").model_dump()
    truth["motor"]["ke"], truth["load"]["torque"] = ke, drag
    truth["throttle"] = {"time": commands["t"].tolist(), "value": levels}
    truth["simulation"]["duration"] = 1.0 + 4.0 * len(levels)
    frame = _toy_simulate(bldcsim.Settings.model_validate(truth)).frame
    pairs = poles // 2
    status = pd.DataFrame({"t": frame.t, "rpm": np.floor(frame.speed_rpm * pairs / 100) * 100
                           / pairs, "v_bus": frame.v_dc, "i_bus": frame.i_dc,
                           "desyncs": np.nan})
    return Capture(commands, status, None, "toy")


def test_the_fit_finds_ke_and_the_drag_from_a_wrong_start():
    base = bldcsim.load_config("am32_vimdrones_1404")
    true_ke, true_drag = 1.2 * base.motor.ke, 0.7 * base.load.torque
    capture = _capture(true_ke, true_drag, base.motor.poles)
    fit = fit_steady(base, capture, ("motor.ke", "load.torque"), hold_s=0.5,
                     simulate=_toy_simulate)
    assert fit.start["motor.ke"] == base.motor.ke  # the wrong start: 20 % and 30 % off
    assert fit.values["motor.ke"] == pytest.approx(true_ke, rel=0.01)
    assert fit.values["load.torque"] == pytest.approx(true_drag, rel=0.03)
    assert max(abs(e) for e in fit.error_pct) < 0.6  # the telemetry's 14 rpm steps
    assert fit.levels == [0.1, 0.2, 0.3, 0.4]


def test_without_currents_the_drag_is_not_fitted_on_a_model_blind_to_it():
    base = bldcsim.load_config("am32_vimdrones_1404")
    capture = _capture(1.1 * base.motor.ke, 0.5 * base.load.torque, base.motor.poles)
    fit = fit_steady(base, capture, ("motor.ke",), hold_s=0.5, currents=False,
                     simulate=_toy_simulate)
    assert fit.values["motor.ke"] == pytest.approx(1.1 * base.motor.ke, rel=0.01)


def test_the_fit_shortens_only_the_steady_holds():
    commands = pd.DataFrame({"t": [1.0, 5.0, 5.5, 9.5], "throttle": [0.1, 0.2, 0.3, 0.0]})
    short, end = shortened_commands(commands, 11.5, 1.0)
    assert short["t"].tolist() == [1.0, 2.0, 2.5, 3.5]  # the 0.5 s hold is kept
    assert end == pytest.approx(4.5)  # the last hold (2 s at zero) is cut to 1 s too
