"""A reference beyond the motor's reach: the reachable speed against the simulated plateau, the
warning before the run, and a verdict that tells an unreachable reference from a failed
start."""

import math
import warnings

import numpy as np
import pandas as pd
import pytest

import bldcsim
from bldcsim.analysis.reach import (
    ReachWarning,
    reachable_speed_rpm,
    warn_of_unreachable_references,
)
from bldcsim.analysis.verdict import (
    NOT_TRACKING,
    START_FAILED,
    held_stretches,
    judge,
    law_settling_time,
)
from bldcsim.build import controller_params
from bldcsim.control.protection import PROTECTION_NONE
from bldcsim.control.supervisor import RUNNING

BEYOND = 4500.0  # rpm: three times the paper motor's rated speed


def test_the_sensored_drive_levels_off_at_the_reachable_speed(run_sensored):
    with pytest.warns(ReachWarning, match="beyond the motor's reach at 300 V"):
        result = run_sensored(reference__speed_rpm=BEYOND)
    frame = result.frame
    for start, stop in ((0.4, 0.5), (0.9, 1.0)):  # before and after the 3 N·m load step
        plateau = frame.speed_rpm[(frame.t >= start) & (frame.t < stop)].mean()
        reach = reachable_speed_rpm(result.settings, 1.0, 0.5 * (start + stop))
        assert plateau == pytest.approx(reach, rel=0.05), (start, plateau, reach)
    assert result.status == NOT_TRACKING  # (the first stretch's: 3522 rpm without load)
    first = reachable_speed_rpm(result.settings, 1.0, 0.25)
    assert f"beyond the motor's reach: about +{first:.0f} rpm at 300 V" in result.reason


def test_the_reachable_speed_solves_the_voltage_limit():
    # Trapezoid (k_M = 2·ke), no supply resistance: k_M·ω + (R_loop + c·ω)·(T + B·ω)/k_M = V
    # with R_loop = 2·(R + R_on) and the overlap's c = (3/π)·p·L_s, a quadratic in ω.
    settings = bldcsim.load_config("paper", {"load.kind": "constant", "load.torque": 2.0,
                                             "inverter.on_resistance": 0.05,
                                             "motor.friction_torque": 0.0})
    m, v = settings.motor, settings.inverter.dc_voltage
    k_m, loop = 2.0 * m.ke, 2.0 * (m.resistance + 0.05)
    c = 3.0 / math.pi * m.poles / 2 * (m.inductance - m.mutual_inductance)

    def root(torque: float) -> float:  # the positive root, rpm
        a = c * m.damping / k_m
        b = k_m + (loop * m.damping + c * torque) / k_m
        return (-b + math.sqrt(b * b - 4 * a * (loop * torque / k_m - v))) / (2 * a) * 30 / math.pi

    assert reachable_speed_rpm(settings, 1.0, 0.0) == pytest.approx(root(2.0), rel=1e-9)
    # In reverse the constant load turns the rotor the other way: the motor brakes it.
    assert reachable_speed_rpm(settings, -1.0, 0.0) == pytest.approx(root(-2.0), rel=1e-9)
    locked = bldcsim.load_config("paper", {"load.kind": "locked"})
    assert reachable_speed_rpm(locked, 1.0, 0.0) == 0.0


def _frame(peak_rpm: float, duration_s: float = 2.0) -> pd.DataFrame:
    """A rotor that rises to ``peak_rpm`` and holds it, the drive running throughout."""
    t = np.arange(0.0, duration_s, 1e-3)
    speed = peak_rpm * (1.0 - np.exp(-t / 0.1))
    return pd.DataFrame({"t": t, "speed_rpm": speed, "speed_est_rpm": speed,
                         "mode": np.full(t.size, RUNNING),
                         "protection": np.full(t.size, PROTECTION_NONE)})


def test_a_rotor_that_runs_up_to_what_it_can_reach_has_not_failed_to_start():
    settings = bldcsim.load_config("paper", {"reference.speed_rpm": BEYOND,
                                             "simulation.duration": 2.0})
    reach = reachable_speed_rpm(settings, 1.0, 0.5)
    settling_s = law_settling_time(controller_params(settings), settings)
    verdict = judge(_frame(0.98 * reach), settings, False, settling_s)
    assert verdict.status == NOT_TRACKING
    assert f"about +{reach:.0f} rpm at 300 V" in verdict.reason
    # Below half the reference but above half the reach: still not a failed start.
    assert judge(_frame(0.6 * reach), settings, False, settling_s).status == NOT_TRACKING
    failed = judge(_frame(0.3 * reach), settings, False, settling_s)
    assert failed.status == START_FAILED and "the motor can reach about" in failed.reason


def test_only_a_reference_beyond_reach_is_warned_of():
    def warned(overrides: dict) -> list:
        settings = bldcsim.load_config("paper", overrides)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            warn_of_unreachable_references(settings, held_stretches(settings, 2.0))
        return [w for w in caught if issubclass(w.category, ReachWarning)]

    assert warned({}) == []
    assert warned({"reference.speed_rpm": 3400.0}) == []  # within 10 % of the 3522 rpm reach
    [beyond] = warned({"reference.speed_rpm": BEYOND})
    assert "+4500 rpm from t = 0 s is beyond the motor's reach" in str(beyond.message)
