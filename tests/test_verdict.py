"""Verdicts: a run says whether the drive did its job, from the plant's truth in the record."""

import math

import numpy as np
import pandas as pd
import pytest

import bldcsim
from bldcsim.analysis.verdict import (
    SETTLE_MARGIN_S,
    HeldStretch,
    held_stretches,
    judge,
    law_settling_time,
)
from bldcsim.build import check_buildable, controller_params, simulation_params
from bldcsim.config import ConfigError
from bldcsim.control.supervisor import RUNNING
from bldcsim.signals import COLUMNS


@pytest.mark.parametrize("controller", ["pi", "mmras"])
def test_the_paper_drive_is_ok(run_paper, run_sensored, controller):
    for run in (run_paper, run_sensored):
        result = run(control__speed_controller=controller)
        assert (result.status, result.reason) == ("ok", "")


@pytest.mark.parametrize(("controller", "after_handover_s", "after_load_step_s"),
                         [("pi", 0.22, 0.15), ("mmras", 0.36, 0.29)])
def test_the_paper_scenarios_settling_allowances(run_paper, controller, after_handover_s,
                                                 after_load_step_s):
    # J·|Δω|/T_max + t_law + 0.02 s: from the hand-over at 0.35 s (Δω from the speed there to
    # 1500 rpm), and from the load step (no Δω).
    result = run_paper(control__speed_controller=controller)
    settings, frame = result.settings, result.frame
    handover = result.metrics["startup_time_s"]
    assert handover == pytest.approx(0.35, abs=0.006)
    control = controller_params(settings)
    assert settings.verdict.speed_tolerance_pct == 1.0
    law = law_settling_time(control, settings)
    speed = frame.speed_rpm[frame.t >= handover].iloc[0] * math.pi / 30.0
    change = 1500.0 * math.pi / 30.0 - speed
    allowance = settings.motor.inertia * change / control.torque_limit + law + SETTLE_MARGIN_S
    assert allowance == pytest.approx(after_handover_s, abs=0.006)
    assert law + SETTLE_MARGIN_S == pytest.approx(after_load_step_s, abs=0.006)


@pytest.mark.parametrize("preset", ["maxon_ec45_flat_24v", "maxon_ec4pole32_48v"])
def test_the_other_presets_are_ok(preset):
    result = bldcsim.simulate(bldcsim.load_config(preset))
    assert (result.status, result.reason) == ("ok", "")


# The observer without its identification of L and without the loss-of-sync protection: the
# drives the verdict must call failed.
UNDEFENDED = {"observer__identify_inductance": False, "protection__loss_of_sync": False}


def test_a_drive_that_ends_far_from_its_reference_is_not_ok(run_paper):
    # The plant's L 20 % below the controller's: the rotor ends at about 1280 rpm.
    result = run_paper(motor__inductance=0.0104, control__motor__inductance=0.013,
                       **UNDEFENDED)
    assert result.metrics["final_speed_rpm"] < 1400.0
    assert result.status in ("start_failed", "not_tracking")
    assert "1500 rpm" in result.reason


def test_a_drive_that_runs_too_fast_is_not_tracking_and_says_what_the_controller_believed(
        run_paper):
    result = run_paper(motor__inductance=0.0156, control__motor__inductance=0.013,
                       **UNDEFENDED)
    assert result.status == "not_tracking"
    assert "against the reference 1500 rpm ± 1 %" in result.reason
    assert "the controller's estimate was" in result.reason
    # Judged from the hand-over's allowance on: from 0.583 s to the load step. Which sample
    # is worst, and its speeds, move with the run's smallest details (at 0.66–0.99 s, 1747–1807
    # rpm, the estimate 2013–2097 rpm, with the initial angle 0.001° or B 1e-6 off).
    assert "(judged from 0.583 s to 1 s)" in result.reason
    worst = float(result.reason.split(" rpm against")[0].rsplit(" ", 1)[1])
    estimate = float(result.reason.split("estimate was ")[1].split(" rpm")[0])
    assert 1700.0 < worst < 1850.0 and 1950.0 < estimate < 2150.0


def test_a_motor_that_never_starts_is_start_failed(run_paper):
    result = run_paper(motor__poles=400)
    assert result.status == "start_failed"
    assert result.reason.startswith("start-up supervision: no hand-over after the retries")


def test_a_run_too_short_to_settle_is_not_called_ok(run_sensored):
    result = run_sensored(simulation__duration=0.05)
    assert result.status == "not_tracking"
    assert "before the settling allowance" in result.reason


def test_the_tolerance_decides(run_sensored):
    # 3 N·m of load on the sensored PI: within 1 % after its allowance, not within 0.001 %.
    assert run_sensored().status == "ok"
    strict = run_sensored(verdict__speed_tolerance_pct=0.001)
    assert strict.status == "not_tracking"
    assert "± 0.001 %" in strict.reason


def test_held_stretches_split_at_reference_and_load_changes():
    settings = bldcsim.load_config("paper", {
        "reference.kind": "table", "reference.table_time": [0.0, 1.0, 1.2, 3.0],
        "reference.table_speed_rpm": [1500.0, 1500.0, -1500.0, -1500.0],
        "load.time": 2.0, "simulation.duration": 3.0})
    assert held_stretches(settings, 3.0) == [
        HeldStretch(0.0, 1.0, 1500.0, 1500.0),
        HeldStretch(1.2, 2.0, -1500.0, -3000.0),
        HeldStretch(2.0, 3.0, -1500.0, 0.0),
    ]


def test_a_log_period_longer_than_the_run_is_refused():
    with pytest.raises(ConfigError, match=r"^simulation\.log_period: must be <= simulation\."
                                          r"duration"):
        bldcsim.load_config("paper", {"simulation.log_period": 10})


def test_a_long_run_keeps_its_record_within_the_budget():
    settings = bldcsim.load_config("paper", {"simulation.duration": 100000})
    check_buildable(settings)
    sim = simulation_params(settings)
    assert sim.rows == math.ceil(100000 / sim.log_period - 1e-9)
    assert sim.rows * len(COLUMNS) * 8 <= settings.simulation.max_record_mb * 1e6
    factor = sim.log_period / 20e-6  # a whole multiple of the 20 µs log period
    assert factor > 1 and factor == pytest.approx(round(factor), abs=1e-9)


def test_a_record_budget_beyond_the_machine_is_refused():
    settings = bldcsim.load_config("paper", {"simulation.max_record_mb": 1e9})
    with pytest.raises(ConfigError, match=r"^simulation\.max_record_mb: .* half of this "
                                          "machine's memory"):
        check_buildable(settings)


@pytest.mark.parametrize("controller", ["pi", "mmras"])
def test_a_sparser_record_gives_the_same_metrics(run_paper, controller):
    full = run_paper(control__speed_controller=controller)
    sparse = run_paper(control__speed_controller=controller, simulation__max_record_mb=1.0)
    factor = math.ceil(75_000 / (1e6 // (8 * len(COLUMNS))))  # 1.5 s at 20 µs into 1 MB
    assert factor > 20
    assert sparse.metrics["log_period_s"] == pytest.approx(factor * 20e-6)
    assert sparse.status == full.status == "ok"
    close = {"final_speed_rpm": 0.02, "overshoot_pct": 0.005, "load_dip_pct": 0.01,
             "rise_time_s": 1e-4, "settling_time_s": 1e-3, "switching_frequency_hz": 20.0,
             "emf_rms_error_pct": 0.05, "inertia_error_pct": 1e-9,
             "load_torque_settle_s": 5e-3}
    # (The EMF error's RMS from 330 samples instead of 7500 differs by 0.5 % of it. T̂_L's
    # error at a commutation 16 ms after the load step peaks at 0.144 N·m against the 0.15 N·m
    # band: a sample taken on that peak or not moves the settle time by the 4 ms to it.)
    for name, tolerance in close.items():
        assert sparse.metrics[name] == pytest.approx(full.metrics[name], abs=tolerance), name
    # A peak-to-peak or a peak of samples sees fewer extremes: the ripple 6 % less at 22–24
    # times fewer samples; the speed estimate's peak error (MMRAS) 0.85 % less at 29 times.
    assert sparse.metrics["torque_ripple_pp_nm"] == pytest.approx(
        full.metrics["torque_ripple_pp_nm"], rel=0.1)
    assert sparse.metrics["speed_est_peak_error_rpm"] == pytest.approx(
        full.metrics["speed_est_peak_error_rpm"], rel=0.01)


def test_the_locked_shaft_stays_at_rest_and_the_start_fails(run_paper):
    # Three attempts of 1.04 s each (startup.timeout derived, two retries), then the trip.
    result = run_paper(load__kind="locked", inverter__current_limit=20.0,
                       simulation__duration=4.0)
    frame = result.frame
    assert np.all(frame.speed_rpm == 0.0)
    assert frame[["i_a", "i_b", "i_c"]].abs().to_numpy().max() <= 1.1 * 20.0
    assert result.status == "start_failed"  # after the start-up supervision's retries
    assert result.reason.startswith("start-up supervision: no hand-over after the retries")
    assert frame.protection.iloc[-1] == 2


def test_the_cycle_by_cycle_limit_holds_the_current(run_paper):
    result = run_paper(load__kind="locked", inverter__current_limit=6.0)
    peak = result.frame[["i_a", "i_b", "i_c"]].abs().to_numpy().max()
    # Reached, and held: the plant stops where the comparator trips, within the interval.
    assert peak == pytest.approx(6.0, rel=1e-6)


def test_an_over_current_trip_latches_and_opens_the_legs(run_paper):
    result = run_paper(protection__trip_current=5.0)
    assert result.status == "tripped"
    assert "protection.trip_current" in result.reason
    frame = result.frame
    tripped = frame.t[frame.protection > 0].iloc[0]
    assert float(result.reason.rsplit("t = ", 1)[1].split()[0]) == pytest.approx(tripped,
                                                                                  abs=1e-4)
    later = frame[frame.t > tripped + 0.1]
    assert later[["i_a", "i_b", "i_c"]].abs().to_numpy().max() < 1e-6  # nothing conducts
    assert (frame.protection.iloc[-1]) == 1


def _throttled(speeds_rpm, times_s, throttle_time, throttle_value):
    """A throttle drive's settings and a record of the given true speeds."""
    settings = bldcsim.load_config("am32_vimdrones_nano_2216", {
        "throttle.time": throttle_time, "throttle.value": throttle_value,
        "simulation.duration": float(times_s[-1]) + 1e-3})
    frame = pd.DataFrame({column: np.zeros(len(times_s)) for column in COLUMNS})
    frame["t"], frame["speed_rpm"] = times_s, speeds_rpm
    frame["mode"] = RUNNING
    return settings, frame


@pytest.mark.parametrize(("speeds", "status", "reason"), [
    (lambda t: 900.0 * (t > 0.3), "ok", ""),
    (lambda t: -122.0 * (t > 0.3), "start_failed",
     "the rotor turned the wrong way: -122.0 rpm on average from t = 1.05 s to 2 s, where the "
     "drive turns it forward (from t = 0.1 s)"),
    (lambda t: 0.0 * t, "start_failed", "the rotor never turned the way the drive turns it"),
    # The guide's threshold: 0.5 % of the rated speed (the Nano's 7000 rpm: 35 rpm).
    (lambda t: 34.9 * (t > 0.3), "start_failed", "the rotor never turned"),
    (lambda t: 35.1 * (t > 0.3), "ok", ""),
    (lambda t: np.where(t < 2.0, 900.0, -300.0), "not_tracking",
     "the rotor turned the wrong way: -300.0 rpm on average from t = 2.5 s to 3 s"),
])
def test_a_throttle_drive_is_judged_on_the_sense_it_drives(speeds, status, reason):
    # The throttle commands no speed, so no stretch is judged on its speed; an ESC drives
    # forward, and the second half of each held level above 0 must turn the rotor so.
    t = np.arange(0.0, 3.0, 1e-3)
    settings, frame = _throttled(speeds(t), t, [0.1, 2.0], [0.2, 0.3])
    verdict = judge(frame, settings, diverged=False, settling_s=0.0)
    assert verdict.status == status
    assert verdict.reason.startswith(reason)


def test_a_throttle_level_of_zero_commands_no_sense():
    t = np.arange(0.0, 3.0, 1e-3)
    settings, frame = _throttled(np.where(t < 2.0, 900.0, -30.0), t, [0.1, 2.0], [0.2, 0.0])
    assert judge(frame, settings, diverged=False, settling_s=0.0).status == "ok"


def test_a_locked_rotor_under_throttle_never_turned():
    result = bldcsim.simulate(bldcsim.load_config("am32_vimdrones_1404", {
        "load.kind": "locked", "throttle.time": [0.0], "throttle.value": [0.2],
        "simulation.duration": 0.3}))
    assert np.all(result.frame.speed_rpm == 0.0)
    assert result.status == "start_failed"
    assert result.reason.startswith("the rotor never turned the way the drive turns it")
