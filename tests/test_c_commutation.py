"""A commutation stage written in C (``control.commutation = "c"``), and the position it senses
itself (``control.position = "c"``): the firmware-style zero-crossing drive of
``examples/c/zero_crossing_stage.c`` against the compiled zero-crossing drive it mirrors."""

import math
from pathlib import Path

import numpy as np
import pytest

import bldcsim
from bldcsim.analysis.commutation import commutation_timing_errors
from bldcsim.build import controller_params
from bldcsim.config import ConfigError
from bldcsim.control.supervisor import OWN_START, RUNNING
from bldcsim.tuning.family import random_family

ZCD = Path(__file__).parents[1] / "examples" / "c" / "zero_crossing_stage.c"
ENTRY = '#include "bldcsim_controller.h"\nBLDCSIM_EXPORT_ABI\n'
C_DRIVE = {"control.sensorless": True, "control.position": "c", "control.commutation": "c",
           "control.c.source": str(ZCD)}
# The rated speed and half the rated torque as the load step; the EC 45 flat's 8 pole pairs
# need a 50 kHz PWM at its rated 5170 rpm (as the compiled zero-crossing drive does).
MOTORS = {
    "paper": (1500.0, 3.0, {"control.control_period": 5e-5}),
    "maxon_ec45_flat_24v": (5170.0, 0.0455, {"control.control_period": 2e-5,
                                             "load.time": 1.0, "simulation.duration": 1.5}),
}


def _c_drive(preset: str, sense: float, **more: object) -> bldcsim.Settings:
    rated_rpm, load_nm, overrides = MOTORS[preset]
    return bldcsim.load_config(preset, C_DRIVE | overrides | {
        "control.c.parameters": [sense], "reference.speed_rpm": sense * rated_rpm,
        "load.torque": sense * load_nm, "simulation.log_period": 1e-4} | more)


@pytest.mark.parametrize("sense", [1.0, -1.0])
@pytest.mark.parametrize("preset", list(MOTORS))
def test_the_c_zero_crossing_drive_starts_and_holds_rated_speed_through_the_load_step(
        preset, sense):
    settings = _c_drive(preset, sense)
    result = bldcsim.simulate(settings)
    assert result.status == "ok", result.reason
    rated_rpm = MOTORS[preset][0]
    assert result.metrics["final_speed_rpm"] == pytest.approx(sense * rated_rpm, rel=1e-3)
    frame = result.frame
    mode = frame["mode"].to_numpy()
    # The stage starts the motor itself, then reports its speed, which the speed loop runs on.
    assert mode[0] == OWN_START and mode[-1] == RUNNING
    handed = int(np.argmax(mode == RUNNING))
    assert np.all(np.isnan(frame.speed_est_rpm.to_numpy()[:handed]))
    assert np.all(mode[handed:] == RUNNING)
    late = frame[frame.t > settings.load.time + 0.2]
    np.testing.assert_allclose(late.speed_est_rpm, late.speed_rpm, rtol=2e-3)


def test_its_start_reads_the_parked_rotor_through_current_noise():
    # 0.1 A of current noise on the EC 45 flat is beside the 0.11 A of circulating current
    # that shows a still rotor: the stage low-passes the reading (read as it came, the rotor
    # never looked still and the start waited its 2 s).
    result = bldcsim.simulate(_c_drive("maxon_ec45_flat_24v", 1.0,
                                       **{"sensors.current_noise": 0.1}))
    assert result.status == "ok", result.reason
    mode = result.frame["mode"].to_numpy()
    assert result.frame.t.to_numpy()[np.argmax(mode == RUNNING)] < 0.2  # measured 0.092 s


def test_it_commutates_at_its_timer_as_the_compiled_zero_crossing_drive_does():
    # The paper motor at 1500 rpm under 3 N·m, complementary PWM on both, the inverter's legs
    # logged every 5 µs (0.045° at this speed): the C drive's commutation instants against
    # the compiled zero-crossing drive's.
    fine = {"simulation.duration": 1.4, "simulation.log_period": 5e-6,
            "simulation.max_record_mb": 400.0}
    c = bldcsim.simulate(_c_drive("paper", 1.0, **fine))
    compiled = bldcsim.simulate(bldcsim.load_config("paper", {
        "control.sensorless": True, "control.position": "zero_crossing",
        "control.commutation": "six_step", "control.pwm.frequency": 20e3,
        "control.control_period": 5e-5, "control.pwm.mode": "complementary"} | fine))
    errors = {}
    for name, result in (("c", c), ("compiled", compiled)):
        assert result.status == "ok", result.reason
        late = commutation_timing_errors(result.frame, 0.0, 1.2)
        assert late.size == pytest.approx(0.2 * 25 * 6, abs=1)
        errors[name] = math.sqrt(np.mean(late**2))
    # Each commutation is read at the first logged sample after it, so an exact one reads
    # uniformly within the log's 0.045°: RMS 0.026°. Both drives stay within that resolution.
    assert errors["c"] < 0.05 and errors["compiled"] < 0.05
    for result in (c, compiled):
        window = result.frame[result.frame.t > 1.2]
        assert window.speed_rpm.mean() == pytest.approx(1500.0, rel=1e-4)


def test_the_c_zero_crossing_drive_runs_motors_nobody_tuned_it_for():
    # Eight random motors (bldcsim.tuning.family, seed 7), each on its own scenario and PWM
    # period, forward, nothing tuned: measured 7 of 8 ok (motor 2 ends at its reference but
    # runs up slower than the verdict allows); the whole family is a benchmark
    # (benchmarks/bench_family_drives.py --methods c_zero_crossing).
    passed = 0
    for overrides in random_family(seed=7, count=8):
        base = bldcsim.load_config("paper", overrides)
        settings = bldcsim.load_config("paper", overrides | C_DRIVE | {
            "control.control_period": 1.0 / base.control.pwm.frequency,
            "simulation.log_period": 1e-3})
        result = bldcsim.simulate(settings)
        final = result.metrics["final_speed_rpm"]
        passed += result.status == "ok" and final == pytest.approx(
            overrides["reference.speed_rpm"], rel=0.01)
    assert passed >= 7


def _stage(tmp_path: Path, body: str, **overrides: object) -> bldcsim.Settings:
    """A C stage whose step is ``body`` (its state 8 bytes), on the paper preset."""
    source = tmp_path / "stage.c"
    source.write_text(
        ENTRY + "size_t bldcsim_state_size(void) { return 8; }\n"
        "int bldcsim_init(void *s, const bldcsim_config *c) { return 0; }\n"
        "int bldcsim_commutation_step(void *s, const bldcsim_commutation_inputs *in,\n"
        "                             bldcsim_commutation_outputs *out) {\n"
        "    for (int j = 0; j < 3; j++) out->edge_shares[j] = 1.0;\n"
        "    out->angle_e_rad = 0.0; out->speed_rad_s = 0.0; out->torque_estimate_nm = 0.0;\n"
        f"    {body}\n    return 0;\n}}\n")
    return bldcsim.load_config("paper", C_DRIVE | {
        "control.c.source": str(source), "simulation.duration": 0.01, **overrides})


@pytest.mark.parametrize("body, message", [
    ("out->legs[0] = 2.0;", "set a leg to a value other than -1, 0 or \\+1"),
    ("out->edge_shares[0] = 0.6; out->edge_shares[1] = 0.4;",
     "edge shares that are not in \\[0, 1\\] in increasing order"),
    ("return 3;", "bldcsim_commutation_step returned an error"),
])
def test_a_c_stage_s_bad_output_stops_the_run_naming_control_c(tmp_path, body, message):
    with pytest.raises(ConfigError, match="control.c: the commutation stage.*" + message):
        bldcsim.simulate(_stage(tmp_path, body))


def test_the_legs_and_edges_of_a_c_stage_reach_the_inverter(tmp_path):
    # A stage that drives vector 2 (b up, c down) for the first quarter of each period and
    # opens every leg after it: the record's legs at 1 µs show the pattern.
    settings = _stage(tmp_path, "out->legs[0] = 0; out->legs[1] = 1; out->legs[2] = -1;\n"
                      "    out->edge_shares[0] = 0.25;\n"
                      "    for (int x = 0; x < 3; x++) out->later_legs[0][x] = 0;",
                      **{"simulation.log_period": 1e-6, "control.control_period": 4e-5})
    frame = bldcsim.simulate(settings).frame
    legs = frame.legs.to_numpy()
    within = np.round(frame.t.to_numpy() / 1e-6).astype(int) % 40
    assert set(legs[(within >= 1) & (within <= 9)]) == {120}  # a open, b upper, c lower
    assert set(legs[(within >= 11) & (within <= 39)]) == {111}  # all open


@pytest.mark.parametrize("overrides, message", [
    ({"control.position": "smo"}, "control.position: the C commutation stage runs on"),
    ({"control.commutation": "six_step", "control.pwm.frequency": 20e3,
      "control.control_period": 5e-5}, "control.position: 'c' is the position the C"),
    ({"control.c.source": None}, "control.c.source: control.commutation = 'c' needs"),
])
def test_c_stage_settings_that_cannot_work_are_refused(overrides, message):
    settings = bldcsim.load_config("paper", C_DRIVE | overrides)
    with pytest.raises(ConfigError, match=message):
        controller_params(settings)


def test_a_library_without_the_stage_s_step_is_refused_in_one_line(tmp_path):
    source = tmp_path / "half.c"
    source.write_text(ENTRY + "size_t bldcsim_state_size(void) { return 8; }\n"
                      "int bldcsim_init(void *s, const bldcsim_config *c) { return 0; }\n")
    settings = bldcsim.load_config("paper", C_DRIVE | {"control.c.source": str(source)})
    with pytest.raises(ConfigError, match="control.c.source: .* lacks bldcsim_commutation_step "
                       "\\(a C commutation stage defines") as refused:
        controller_params(settings)
    assert "\n" not in str(refused.value)
