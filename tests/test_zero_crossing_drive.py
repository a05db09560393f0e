"""The six-step drive on zero-crossing detection (its commutation timed, or at the EMF's
integral: the ``integration`` source), from standstill, on the three shipped motors."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.analysis.commutation import commutation_timing_errors
from bldcsim.build import controller_params
from bldcsim.control import floating_phase as fp
from bldcsim.control import supervisor as sv
from bldcsim.control import zero_crossing as zc

ZERO_CROSSING = {"control.sensorless": True, "control.position": "zero_crossing",
                 "control.commutation": "six_step"}


def _pwm(frequency_hz):
    return {"control.pwm.frequency": frequency_hz, "control.control_period": 1.0 / frequency_hz}


# The EC 45 flat has 8 pole pairs: at its rated 5170 rpm a 20 kHz period is 12° electrical of
# a 30° window, too coarse to commutate on; 50 kHz is 5°. The EC-4pole's high-side PWM cannot
# brake, so its speed overshoots the verdict's band by a hair at no load: complementary brakes.
MOTORS = {
    "paper": ({} | _pwm(20e3), 1500.0, 3.0),
    "maxon_ec45_flat_24v": (_pwm(50e3) | {"load.time": 1.0, "simulation.duration": 1.5},
                            5170.0, 0.0455),
    "maxon_ec4pole32_48v": (_pwm(20e3) | {"control.pwm.mode": "complementary"}, 5710.0, 0.167),
}


@pytest.mark.parametrize(("position", "reference"), [
    ("zero_crossing", "virtual_neutral"), ("integration", "virtual_neutral"),
    ("zero_crossing", "half_dc")])
@pytest.mark.parametrize("sense", [1.0, -1.0])
@pytest.mark.parametrize("preset", list(MOTORS))
def test_starts_and_holds_rated_speed_through_the_load_step(preset, sense, position, reference):
    overrides, rated_rpm, load_nm = MOTORS[preset]
    result = bldcsim.simulate(bldcsim.load_config(preset, ZERO_CROSSING | overrides | {
        "control.position": position, "observer.zero_crossing.reference": reference,
        "reference.speed_rpm": sense * rated_rpm, "load.torque": sense * load_nm,
        "simulation.log_period": 1e-4}))
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(sense * rated_rpm, rel=1e-3)


@pytest.mark.parametrize(("position", "reference", "rms_deg", "peak_deg"), [
    ("zero_crossing", "virtual_neutral", 0.026, 0.043),
    ("integration", "virtual_neutral", 0.273, 0.465),
    ("zero_crossing", "half_dc", 0.029, 0.047)])
def test_commutates_within_a_degree_of_the_ideal_angle_in_the_drive(position, reference,
                                                                    rms_deg, peak_deg):
    """Paper motor at 1500 rpm under the 3 N·m load: the true rotor angle at each commutation
    the inverter made (its legs logged every 5 µs, 0.045° at this speed; a complementary PWM,
    whose floating leg is open throughout) against the sector's border. Zero-crossing
    detection commutates at its timer's instant, 30° after the crossing, within the period:
    each commutation is read at the first sample after it, so an exact one reads within the
    log's 0.045° (RMS 0.026° if uniform), which is what it shows. The EMF's integral commutates
    at the first control instant past its threshold, up to a period late (0.45°)."""
    result = bldcsim.simulate(bldcsim.load_config("paper", ZERO_CROSSING | _pwm(20e3) | {
        "control.position": position, "observer.zero_crossing.reference": reference,
        "control.pwm.mode": "complementary", "simulation.duration": 1.4,
        "simulation.log_period": 5e-6, "simulation.max_record_mb": 400.0}))
    assert result.status == "ok", result.reason
    late = commutation_timing_errors(result.frame, 0.0, 1.2)  # settled after the load step
    assert late.size == pytest.approx(0.2 * 25 * 6, abs=1)  # 25 rev/s, 6 a turn
    period_deg = 360.0 * 25 / 20e3
    if position == "zero_crossing":
        assert np.abs(late).max() < 0.2 * period_deg
    else:
        assert np.all(late > -0.05) and np.all(late < period_deg + 0.05)
    assert math.sqrt(np.mean(late**2)) == pytest.approx(rms_deg, abs=0.0006)
    assert np.abs(late).max() == pytest.approx(peak_deg, abs=0.0006)


def test_the_zero_crossing_drive_commutates_at_its_timer_on_the_ec45_flat():
    # At its rated 5170 rpm on 8 pole pairs a 50 kHz period is 5° electrical: commutated at
    # the control instants the drive came 2.9° RMS late (up to 5°); its timer commutates
    # within the period, 30° after each crossing (the legs logged every 2 µs, 0.5°).
    result = bldcsim.simulate(bldcsim.load_config("maxon_ec45_flat_24v", ZERO_CROSSING | _pwm(
        50e3) | {"control.pwm.mode": "complementary", "load.time": 0.9,
                 "simulation.duration": 1.1, "simulation.log_period": 2e-6,
                 "simulation.max_record_mb": 400.0}))
    assert result.status == "ok", result.reason
    frame = result.frame
    late = commutation_timing_errors(frame, 0.0, 0.95)
    assert frame.speed_rpm[frame.t > 0.95].mean() == pytest.approx(5170.0, rel=1e-3)
    assert late.size == pytest.approx(0.15 * 5170 / 60 * 8 * 6, rel=0.02)
    assert math.sqrt(np.mean(late**2)) < 0.3
    assert np.abs(late).max() < 0.6


def test_the_emf_speed_is_read_at_the_sample_s_own_angle():
    # The floating phase's EMF over the shape expected at the sample's angle: taken at the
    # angle one period before, it read the EC 45 flat at 5170 rpm 16 % fast unloaded and 18 %
    # under the load (measured now: 0.8 % slow and 0.05 %).
    overrides = MOTORS["maxon_ec45_flat_24v"][0]
    result = bldcsim.simulate(bldcsim.load_config("maxon_ec45_flat_24v", ZERO_CROSSING | overrides
                                                  | {"simulation.log_period": 1e-4}))
    assert result.status == "ok", result.reason
    frame = result.frame
    for start, end in ((0.8, 1.0), (1.1, 1.5)):
        window = frame[(frame.t > start) & (frame.t < end)]
        assert window.speed_emf_rpm.mean() == pytest.approx(window.speed_rpm.mean(), rel=0.01)


@pytest.mark.parametrize("position", ["zero_crossing", "integration"])
def test_starts_from_every_angle_in_both_senses_under_half_load(position):
    for angle_deg in range(0, 360, 30):
        for sense in (1.0, -1.0):
            result = bldcsim.simulate(bldcsim.load_config("paper", ZERO_CROSSING | _pwm(20e3) | {
                "control.position": position,
                "simulation.initial_angle_deg": float(angle_deg),
                "reference.speed_rpm": sense * 1500.0, "load.kind": "constant",
                "load.torque": sense * 1.5, "simulation.duration": 1.2,
                "simulation.log_period": 1e-4}))
            assert result.status == "ok", (angle_deg, sense, result.reason)


def test_a_demagnetisation_outlasting_the_window_is_a_loss_of_sync():
    """The EC 45 flat with twice its inductance, accelerating at the full 7.5 A: the outgoing
    phase's diode clamps its terminal past the crossing, every sector's crossing is read only
    after it, and the drive trips on the loss of synchronism instead of running on a wrong
    angle. At 3.3 A the same drive holds."""
    def run(torque_limit, duration):
        return bldcsim.simulate(bldcsim.load_config(
            "maxon_ec45_flat_24v", ZERO_CROSSING | _pwm(50e3) | {
                "motor.inductance": 2 * 1.815e-4, "control.torque_limit": torque_limit,
                "protection.sync_retries": 0, "load.time": 2.0,
                "simulation.duration": duration, "simulation.log_period": 1e-4}))
    full = run(0.27, 1.4)
    assert full.status == "tripped"
    assert full.reason.startswith("loss of synchronism")
    gentle = run(0.12, 2.4)
    assert gentle.status == "ok", gentle.reason


@pytest.mark.parametrize("plant", [
    {"motor.inertia": 0.0024, "control.motor.inertia": 0.004},  # J x0.6, the model at nominal
    {"sensors.voltage_noise": 0.3},  # 0.3 V RMS on the terminal channels
])
@pytest.mark.parametrize("position", ["zero_crossing", "integration"])
def test_the_speed_loop_holds_with_a_lighter_rotor_and_with_voltage_noise(position, plant):
    # The speed the drive reports is the last crossing interval's mean. Run on with the
    # acceleration of the last two intervals (which times the commutation), it fed their
    # difference into the speed loop: with 0.6 of the nominal J or 0.3 V of noise the loop
    # limit-cycled through the torque limit (180-230 rpm and 45 rpm p-p, not_tracking).
    result = bldcsim.simulate(bldcsim.load_config("paper", ZERO_CROSSING | _pwm(20e3) | {
        "control.position": position} | plant))
    assert result.status == "ok", result.reason
    late = result.frame[result.frame.t > 1.2]
    assert late.speed_rpm.max() - late.speed_rpm.min() < 30.0


# Rated load on the maxon presets. The EC 45 flat's six-step drive needs a timing advance for
# its rated point: at full duty under the rated 91.1 mN·m it tops out at 5060 rpm without one
# (w_e*L/R = 1.7; examples/timing_advance.py), 2 % short of its rated 5170 rpm.
RATED = {
    "maxon_ec45_flat_24v": (_pwm(50e3) | {"control.pwm.advance_deg": 15.0, "load.time": 1.0,
                                          "simulation.duration": 1.5}, 0.0911),
    "maxon_ec4pole32_48v": (_pwm(20e3) | {"control.pwm.mode": "complementary"}, 0.334),
}


@pytest.mark.parametrize("sense", [1.0, -1.0])
@pytest.mark.parametrize("position", ["zero_crossing", "integration", "smo"])
@pytest.mark.parametrize("preset", list(RATED))
def test_the_six_step_methods_hold_rated_speed_through_a_rated_load_step(preset, position,
                                                                         sense):
    overrides, rated_nm = RATED[preset]
    rated_rpm = bldcsim.load_config(preset).motor.rated_speed_rpm
    result = bldcsim.simulate(bldcsim.load_config(preset, ZERO_CROSSING | overrides | {
        "control.position": position, "reference.speed_rpm": sense * rated_rpm,
        "load.torque": sense * rated_nm}))
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(sense * rated_rpm, rel=0.005)


def test_the_slowest_rotor_s_interval_on_the_paper_motor():
    """The figures the docs quote: no crossing in pattern for 0.13 s is a loss of sync, where
    ``desync_crossings`` timeouts at the slowest speed took 1.6 s."""
    params = controller_params(bldcsim.load_config("paper", ZERO_CROSSING | _pwm(20e3)))
    interval = fp.SECTOR_WIDTH / params.position.slowest_speed_e
    assert interval == pytest.approx(0.13, abs=0.005)
    assert (params.position.desync_crossings * zc.TIMEOUT_INTERVALS * interval
            == pytest.approx(1.6, abs=0.05))


# Half the preset's load at 10-30 % of its rated speed, run on the preset's six-step settings.
LOW_SPEED = {
    "paper": _pwm(20e3),
    "maxon_ec45_flat_24v": _pwm(50e3),
    "maxon_ec4pole32_48v": _pwm(20e3) | {"control.pwm.mode": "complementary"},
}


def _losses(frame) -> list[tuple[float, float]]:
    """(start, latency) of each stretch the running drive's angle is more than 90° electrical
    off the rotor's (its torque then has the wrong sign): how long until it stops running."""
    t, mode = frame.t.to_numpy(), frame["mode"].to_numpy()
    error = np.abs((frame.theta_e_est.to_numpy() - frame.theta_e.to_numpy() + math.pi)
                   % (2 * math.pi) - math.pi)
    lost = (mode == sv.RUNNING) & (error > math.pi / 2)
    losses, k = [], 0
    while k < len(t):
        if lost[k]:
            end = k + int(np.argmax(mode[k:] != sv.RUNNING)) if (mode[k:] != sv.RUNNING).any() \
                else len(t)
            losses.append((t[k], (t[end] if end < len(t) else math.inf) - t[k]))
            k = end
        k += 1
    return losses


@pytest.mark.parametrize("position", ["zero_crossing", "integration"])
@pytest.mark.parametrize("preset", list(LOW_SPEED))
def test_a_rotor_lost_under_load_at_low_speed_is_seen_by_the_drive(preset, position):
    """At 10-30 % of rated under half the load the paper motor and the EC-4pole stall and turn
    back (the six-step drive cannot brake the start-up's overshoot, and at zero torque the load
    wins). Every stretch with the drive's angle more than 90° off the rotor's ends within
    0.2 s: the drive coasts or trips, saying why; the EC 45 flat holds its rotor throughout."""
    settings = bldcsim.load_config(preset)
    rated, load = settings.motor.rated_speed_rpm, settings.load.torque
    losses, detections = [], 0
    for fraction in (0.1, 0.2, 0.3):
        for sense in (1.0, -1.0):
            result = bldcsim.simulate(bldcsim.load_config(preset, ZERO_CROSSING | LOW_SPEED[
                preset] | {
                "control.position": position, "reference.kind": "step", "reference.time": 0.0,
                "reference.initial_speed_rpm": 0.0, "reference.speed_rpm": sense * fraction * rated,
                "load.kind": "constant", "load.torque": sense * 0.5 * load,
                "simulation.duration": settings.simulation.duration + 1.0,
                "simulation.log_period": 1e-4}))
            frame = result.frame
            losses_of = _losses(frame)
            losses += losses_of
            mode = frame["mode"].to_numpy()
            left = np.flatnonzero((mode[:-1] == sv.RUNNING)
                                  & np.isin(mode[1:], (sv.COASTING, sv.TRIPPED))) + 1
            detections += len(left)
            assert (frame.sync_loss.to_numpy()[left] != 0).all()  # each with its reason
            if result.status == "tripped":
                assert "the last loss: " in result.reason, result.reason
            assert all(latency < 0.2 for _, latency in losses_of), (fraction, sense, losses_of)
    if preset == "maxon_ec45_flat_24v":
        assert losses == [] and detections == 0
    else:
        assert losses and detections >= len(losses)
