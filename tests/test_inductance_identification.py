"""The observer identifies its inductance at the alignment: the drive holds its speed however
far the controller's L is from the plant's (issue: L ±20 % broke it)."""

import numpy as np
import pytest

import bldcsim

NOMINAL_L = 0.013


def _run(ratio: float, **extra) -> bldcsim.Result:
    return bldcsim.simulate(bldcsim.load_config("paper", {
        "motor.inductance": NOMINAL_L * ratio, "control.motor.inductance": NOMINAL_L,
        "control.speed_controller": "pi", **extra}))


@pytest.mark.parametrize("ratio", [0.7, 1.3])
@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_the_inductance_is_identified_from_a_wrong_start(ratio, noise):
    frame = _run(ratio, **{"sensors.current_noise": noise, "simulation.duration": 0.4}).frame
    identified = frame.inductance_est.iloc[-1]
    assert frame.inductance_est.iloc[0] == NOMINAL_L  # the controller starts from its model
    assert identified == pytest.approx(NOMINAL_L * ratio, rel=0.002 if noise else 1e-4)


@pytest.mark.parametrize("ratio", np.round(np.arange(0.7, 1.301, 0.05), 2))
def test_any_inductance_mismatch_within_30_percent_holds_the_speed(ratio):
    result = _run(float(ratio))
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    assert result.metrics["emf_rms_error_pct"] <= 4.0


def test_without_the_identification_a_20_percent_mismatch_fails():
    result = _run(0.8, **{"observer.identify_inductance": False,
                          "protection.loss_of_sync": False})
    assert result.status != "ok"


def test_a_motor_saturating_above_its_load_current_holds_the_papers_speed_criteria():
    # L falls from 5 A on, by 30 % at 10 A: the alignment identifies the unsaturated L, which
    # the load's 4 A also sees. (A knee at the rated 3.75 A, 30 % down at 7.5 A, leaves L̂ 8 %
    # low, identified partly on the slope, and the drive fails: see the README's limitations.)
    result = bldcsim.simulate(bldcsim.load_config("paper", {
        "motor.saturation_current": 5.0,
        "motor.saturated_inductance": 0.7 * NOMINAL_L, "control.speed_controller": "pi"}))
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    assert result.metrics["load_dip_pct"] <= 5.0
