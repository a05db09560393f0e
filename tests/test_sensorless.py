"""The sensorless drive: the paper's figures, start-up, noise, other motors.

The paper's figures are judged as Validation, "The paper's figures" lists them.
"""

import numpy as np
import pytest

import bldcsim

SENSORLESS = {"control__sensorless": True}  # the preset default, said explicitly


@pytest.fixture(scope="module")
def paper_sensorless(run_paper):
    return run_paper(**SENSORLESS)


def test_paper_preset_sensorless_meets_the_papers_figures(paper_sensorless):
    m = paper_sensorless.metrics
    assert m["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    assert m["emf_rms_error_pct"] <= 4.0
    assert 0.0 <= m["emf_lag_deg"] <= 3.0
    assert m["sector_mismatch_pct"] <= 5.0
    assert m["speed_est_rms_error_rpm"] <= 2.0
    assert m["speed_est_peak_error_rpm"] <= 15.0
    assert abs(m["inertia_error_pct"]) <= 5.0
    assert abs(m["damping_error_pct"]) <= 35.0
    assert m["load_torque_settle_s"] <= 0.1
    assert abs(m["load_torque_error_nm"]) <= 0.15
    assert m["torque_ripple_pp_nm"] <= 1.0
    assert m["load_dip_pct"] <= 5.0


@pytest.mark.parametrize(("controller", "damping_error_pct"), [("pi", 1.40), ("mmras", -2.65)])
def test_the_identified_damping_ends_within_three_percent(run_paper, controller,
                                                          damping_error_pct):
    # B·ω is 0.31 N·m at the rated speed, a tenth of the load: weakly identifiable, yet B̂
    # ends 1.4 % high (PI) and 2.7 % low (MMRAS) on the paper scenario.
    m = run_paper(**SENSORLESS, control__speed_controller=controller).metrics
    assert m["damping_error_pct"] == pytest.approx(damping_error_pct, abs=0.06)


def test_inertia_estimate_does_not_drift_after_the_load_step(paper_sensorless):
    frame = paper_sensorless.frame
    after = frame[frame.t > 1.0].inertia_est
    assert after.max() - after.min() < 1e-12


@pytest.mark.parametrize("direction", [1, -1], ids=["forward", "reverse"])
@pytest.mark.parametrize("angle_deg", range(0, 360, 30))
def test_start_up_from_every_angle(run_paper, direction, angle_deg):
    result = run_paper(**SENSORLESS, simulation__initial_angle_deg=float(angle_deg),
                       reference__speed_rpm=direction * 1500.0, load__kind="none",
                       simulation__duration=0.8)
    m = result.metrics
    assert m["startup_time_s"] < 0.6
    assert m["final_speed_rpm"] == pytest.approx(direction * 1500.0, abs=3.0)
    running = result.frame[result.frame["mode"] == 3]
    assert np.all(np.sign(running.speed_rpm.iloc[50:]) == direction)  # never turned backwards


@pytest.mark.parametrize("controller", ["pi", "mmras"])
@pytest.mark.parametrize("seed", [0, 1, 2, 4])
def test_current_noise(run_paper, seed, controller):
    # Seed 4 with the MMRAS: RLS updates that started before the speed observer had locked,
    # in the noisy speed just after the hand-over, left Ĵ at −54 %.
    m = run_paper(**SENSORLESS, sensors__current_noise=0.05, sensors__seed=seed,
                  control__speed_controller=controller).metrics
    assert m["emf_rms_error_pct"] <= 6.0
    assert abs(m["inertia_error_pct"]) <= 20.0
    assert m["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)


@pytest.mark.parametrize("observer_damping", [1.0, 0.5])
def test_current_noise_leaves_the_inertia_frozen_through_the_load_step(run_paper,
                                                                       observer_damping):
    # A less damped observer passes more noise into the speed estimate (17 rpm RMS at ζ = 0.5
    # against 12 at the default ζ = 1, both beyond the 1 % settling band): the settling test
    # must still freeze J and B, or the load step is taken up by them (Ĵ at its clip, +300 %).
    result = run_paper(**SENSORLESS, sensors__current_noise=0.05,
                       observer__damping=observer_damping)
    assert abs(result.metrics["inertia_error_pct"]) <= 20.0
    after = result.frame[result.frame.t > 1.0].inertia_est
    assert after.max() - after.min() < 1e-12


def test_switch_state_voltages_are_measurably_worse(run_paper):
    measured = run_paper(**SENSORLESS, simulation__duration=0.45, load__kind="none").metrics
    rebuilt = run_paper(**SENSORLESS, simulation__duration=0.45, load__kind="none",
                        observer__voltage_source="switch_states").metrics
    assert (rebuilt["emf_rms_error_pct"] > 3.0 * measured["emf_rms_error_pct"]
            or abs(rebuilt["final_speed_rpm"] - 1500.0) > 30.0)


def test_the_position_sensor_is_invisible_to_the_sensorless_controller(run_paper):
    encoder = run_paper(**SENSORLESS, simulation__duration=0.45, sensors__position="encoder")
    hall = run_paper(**SENSORLESS, simulation__duration=0.45, sensors__position="hall")
    none = run_paper(**SENSORLESS, simulation__duration=0.45, sensors__position="none")
    for other in (hall, none):
        np.testing.assert_array_equal(encoder.frame.i_a.to_numpy(), other.frame.i_a.to_numpy())
        np.testing.assert_array_equal(encoder.frame.speed_rpm.to_numpy(),
                                      other.frame.speed_rpm.to_numpy())


def test_controller_model_can_differ_from_the_plant(run_paper):
    told = run_paper(**SENSORLESS, motor__inertia=0.002, control__motor__inertia=0.004)
    m = told.metrics
    assert m["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    # The RLS finds the plant's 0.002, not the 0.004 the controller was told.
    assert abs(m["inertia_error_pct"]) <= 10.0


@pytest.mark.parametrize("ke_factor", [0.9, 1.1])
def test_the_inertia_estimate_does_not_take_a_wrong_ke_for_a_wrong_j(run_paper, ke_factor):
    # The EMF speed reads Ke/Ke_nominal times the speed and the torque estimate that much less
    # than the torque: an RLS on the two found J*(Ke_nominal/Ke)^2, 23 % high and 18 % low at
    # Ke -/+10 %. Scaled back by the EMF speed against the angle's progress, it finds J.
    ke = 0.4
    told = run_paper(**SENSORLESS, motor__ke=ke_factor * ke, control__motor__ke=ke)
    assert bldcsim.load_config("paper").motor.ke == ke  # Table 2
    assert told.status == "ok", told.reason
    assert abs(told.metrics["inertia_error_pct"]) <= 1.0  # measured 0.01 % and 0.03 %


@pytest.mark.parametrize(("r_factor", "error_pct"), [(0.7, 3.46), (1.3, -1.34)],
                         ids=["R-30", "R+30"])
def test_the_inertia_estimate_does_not_take_a_wrong_resistance_for_a_wrong_j(r_factor,
                                                                              error_pct):
    # On the EC 45 flat the observer's EMF takes up 30 % of R times the current, 11 % of the
    # rated EMF at three times the rated current: an RLS blind to that bias found Ĵ 50 % low
    # at R -30 % and 15 % high at +30 % (now 3.5 % high and 1.3 % low).
    base = bldcsim.load_config("maxon_ec45_flat_24v").motor
    result = bldcsim.simulate(bldcsim.load_config("maxon_ec45_flat_24v", {
        "motor.resistance": r_factor * base.resistance,
        "control.motor.resistance": base.resistance}))
    assert result.status == "ok", result.reason
    assert result.metrics["inertia_error_pct"] == pytest.approx(error_pct, abs=0.06)


def test_a_light_rotors_inertia_is_found_from_its_first_transient():
    # The EC-4pole 32 at half its inertia: the filters warm up for one time constant, so the
    # fit sees the transient after the hand-over (+5.7 % with three, +0.4 % now).
    base = bldcsim.load_config("maxon_ec4pole32_48v").motor
    result = bldcsim.simulate(bldcsim.load_config("maxon_ec4pole32_48v", {
        "motor.inertia": 0.5 * base.inertia, "control.motor.inertia": base.inertia}))
    assert result.status == "ok", result.reason
    assert result.metrics["inertia_error_pct"] == pytest.approx(0.41, abs=0.06)


MOTORS = ["maxon_ec45_flat_24v", "maxon_ec4pole32_48v"]
MISMATCH = [{}, {"control.motor.resistance": 1.3}, {"control.motor.resistance": 0.7},
            {"control.motor.inductance": 1.2}, {"control.motor.inductance": 0.8}]


@pytest.mark.parametrize("mismatch", MISMATCH, ids=["nominal", "R+30", "R-30", "L+20", "L-20"])
@pytest.mark.parametrize("direction", [1, -1], ids=["forward", "reverse"])
@pytest.mark.parametrize("preset", MOTORS)
def test_other_motors_start_and_hold_rated_speed(preset, direction, mismatch):
    base = bldcsim.load_config(preset)
    overrides = {"reference.speed_rpm": direction * base.motor.rated_speed_rpm,
                 "load.torque": direction * base.load.torque}
    for key, factor in mismatch.items():
        overrides[key] = factor * getattr(base.motor, key.rsplit(".", 1)[1])
    m = bldcsim.simulate(bldcsim.load_config(preset, overrides)).metrics
    rated = direction * base.motor.rated_speed_rpm
    assert m["final_speed_rpm"] == pytest.approx(rated, rel=0.005)
    assert m["startup_time_s"] < 0.3


@pytest.mark.parametrize("observer_damping", [1.0, 0.5])
def test_noisy_hand_over_reaches_speed_for_every_seed(run_paper, observer_damping):
    # With the sign of rotation taken from each sample of the speed estimate, and no relock of
    # a slipped observer, seed 4 at the default gains (and 3 seeds at ζ = 0.5) ended near
    # standstill or turning backwards.
    finals = [run_paper(**SENSORLESS, sensors__current_noise=0.05, sensors__seed=seed,
                        observer__damping=observer_damping, load__kind="none",
                        simulation__duration=0.8).metrics["final_speed_rpm"]
              for seed in range(12)]
    assert np.allclose(finals, 1500.0, atol=3.0), finals
