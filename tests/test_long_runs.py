"""A run's precision does not fall with the angle the rotor has turned.

A drive started many whole mechanical turns on is the same drive as one started at zero: its
plant keeps its angle within a turn, so nothing it computes from the angle loses precision. A
rotor turned 2^20 rad (about an hour at 3000 rpm) is the start here; an unwrapped angle there
carries rounding errors of 1e-10 rad, against which the plant's events (the corners of the EMF)
are located to 1e-12 rad.
"""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.model.machine import plant_interval
from bldcsim.scenarios import load_config
from bldcsim.simulation import CompiledRun

TURNS = round(2.0**20 / (2.0 * math.pi))  # whole mechanical turns: the same rotor position

DRIVES = {
    "sensorless DTC": ("paper", {"simulation.duration": 0.6}),
    "sensored DTC": ("paper", {"control.sensorless": False, "simulation.duration": 0.3}),
    "six-step zero crossing": ("paper", {
        "control.sensorless": True, "control.position": "zero_crossing",
        "control.commutation": "six_step", "control.pwm.frequency": 20e3,
        "control.control_period": 5e-5, "simulation.duration": 0.6}),
}


def _run(preset: str, overrides: dict, angle_deg: float) -> bldcsim.Result:
    return bldcsim.simulate(load_config(preset, overrides
                                        | {"simulation.initial_angle_deg": angle_deg}))


@pytest.mark.parametrize("drive", DRIVES)
def test_a_drive_started_many_turns_on_runs_as_one_started_at_zero(drive):
    preset, overrides = DRIVES[drive]
    at_zero = _run(preset, overrides, 0.0).frame
    turned = _run(preset, overrides, 360.0 * TURNS).frame
    assert len(turned) == len(at_zero)
    speed_gap = np.max(np.abs(turned["speed_rpm"] - at_zero["speed_rpm"]))
    assert speed_gap < 0.05, f"{drive}: the speeds part by {speed_gap:.3g} rpm"
    for phase in "abc":
        current_gap = np.max(np.abs(turned[f"i_{phase}"] - at_zero[f"i_{phase}"]))
        assert current_gap < 1e-3, f"{drive}: i_{phase} parts by {current_gap:.3g} A"


def test_the_plant_keeps_its_angle_within_a_turn():
    run = CompiledRun(load_config("paper", {"control.sensorless": False,
                                            "simulation.initial_angle_deg": 360.0 * TURNS}))
    assert 0.0 <= run.loop.plant[4] < 2.0 * math.pi
    state = (1.0, -1.0, 0.0, 500.0, 2.0 * math.pi - 1e-3, 0.0)  # just short of a whole turn
    step = plant_interval(state, (1, -1, 0), run.plant, 0.0, 2e-5, 300.0, (False, False, False))
    theta = step.state[4]
    assert 0.0 <= theta < 2.0 * math.pi
    assert theta == pytest.approx(500.0 * 2e-5 - 1e-3, abs=1e-6)  # turned on past zero


def test_samples_due_at_a_control_instant_are_taken_there_late_in_a_run():
    # Past 128 s, n·log_period and k·Tc round 2.8e-14 s apart: a sample due at a control
    # instant was then taken either just before the controller's step or just after it.
    period = 20e-6
    result = bldcsim.simulate(load_config("paper", {
        "control.sensorless": False, "simulation.duration": 130.0,
        "simulation.log_period": 101 * period}))
    t = result.frame["t"].to_numpy()
    late = t > 128.0
    assert late.sum() > 500
    steps = np.round(t[late] / period)
    assert np.array_equal(t[late], steps * period)  # each at its control instant, k·Tc
    assert np.all(np.diff(steps) == 101)
