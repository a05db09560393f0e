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


def _identified_error(ratio: float, **extra) -> float:
    """The identified L̂_s's relative error at the end of a 0.4 s run."""
    frame = _run(ratio, **{"simulation.duration": 0.4, **extra}).frame
    assert frame.inductance_est.iloc[0] == NOMINAL_L  # the controller starts from its model
    return frame.inductance_est.iloc[-1] / (NOMINAL_L * ratio) - 1.0


@pytest.mark.parametrize("ratio", [0.7, 1.3])
def test_the_inductance_is_identified_from_a_wrong_start(ratio):
    assert abs(_identified_error(ratio)) < 1e-4  # within 0.01 % (measured 1e-6)


def test_with_current_noise_the_inductance_is_identified_within_0_23_percent():
    # 0.05 A of current noise, six seeds, the plant's L 30 % below and above the model's: the
    # worst of the twelve is 0.23 % off.
    errors = [_identified_error(ratio, **{"sensors.current_noise": 0.05, "sensors.seed": seed})
              for ratio in (0.7, 1.3) for seed in range(6)]
    assert max(abs(error) for error in errors) == pytest.approx(0.00225, abs=0.00006)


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
    # the load's 4 A also sees.
    result = bldcsim.simulate(bldcsim.load_config("paper", {
        "motor.saturation.kind": "current", "motor.saturation.knee_current": 5.0,
        "motor.saturation.saturated_inductance": 0.7 * NOMINAL_L,
        "control.speed_controller": "pi"}))
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    assert result.metrics["load_dip_pct"] <= 5.0


def test_a_knee_at_the_rated_current_is_identified_unsaturated_and_the_drive_holds():
    # L falling from the rated 3.75 A on, by 30 % at the alignment's 7.5 A. The identification
    # runs on into the second alignment step, whose last half leaves the parked rotor's current
    # to the zero state; the estimate ends at the unsaturated L (within 0.01 %), which the
    # running drive's 4 A sees. (It ended 8 % low, partly on the slope, when it ran over the
    # whole alignment at the full current, and the start failed.)
    result = bldcsim.simulate(bldcsim.load_config("paper", {
        "motor.saturation.kind": "current", "motor.saturation.knee_current": 3.75,
        "motor.saturation.saturated_inductance": 0.7 * NOMINAL_L,
        "control.speed_controller": "pi"}))
    assert abs(result.frame.inductance_est.iloc[-1] / NOMINAL_L - 1.0) < 1e-4
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
