"""The initial position detection (``startup.method = "ipd"``) on a plant whose inductance sees
the magnet (``motor.saturation.kind = "magnet"``): the angle it finds from 24 rotor angles in
both senses, the rotor it leaves where it was, and a start that never turns the wrong way."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.config import ConfigError
from bldcsim.control.supervisor import ALIGN_FIRST, DETECTING, GO, RUNNING
from bldcsim.control.supervisor_design import ALIGN_CURRENT_SHARE
from bldcsim.tuning.family import random_family

SWING = 0.1  # the inductance on the magnet's axis 10 % below or above L − M far past the knee
ANGLES_DEG = [7.5 + 15.0 * k for k in range(24)]  # electrical, none on a detection's boundary
# preset: how long a run lasts to see the hand-over [s]
PRESETS = {"paper": 0.05, "maxon_ec45_flat_24v": 0.02, "maxon_ec4pole32_48v": 0.012}


def _settings(preset: str, angle_e_deg: float, sense: float, **overrides):
    base = bldcsim.load_config(preset)
    knee = ALIGN_CURRENT_SHARE * base.control.torque_limit / (2.0 * base.motor.ke)
    return bldcsim.load_config(preset, {
        "startup.method": "ipd",
        "motor.saturation": {"kind": "magnet", "knee_current": knee, "inductance_swing": SWING},
        "simulation.initial_angle_deg": angle_e_deg / (base.motor.poles // 2),
        "reference.speed_rpm": sense * base.motor.rated_speed_rpm,
        "simulation.duration": PRESETS[preset],
        "simulation.log_period": base.control.control_period} | overrides)


def _start(preset: str, angle_e_deg: float, sense: float) -> dict[str, float]:
    """The detection's error and the rotor's travel (electrical degrees), the hand-over time."""
    frame = bldcsim.simulate(_settings(preset, angle_e_deg, sense)).frame
    mode = frame["mode"].to_numpy()
    assert mode[0] == DETECTING
    go = int(np.flatnonzero(mode == GO)[0])
    running = np.flatnonzero(mode == RUNNING)
    travel = np.degrees(np.unwrap(frame.theta_e.to_numpy()))
    travel -= travel[0]
    detected = math.degrees(frame.angle_detected.iloc[go])
    return {
        "error": (detected - angle_e_deg + 180.0) % 360.0 - 180.0,
        "moved_detecting": abs(travel[go]),
        "backwards": -min(float(np.min(sense * travel)), 0.0),
        "handover_s": float(frame.t.iloc[running[0]]) if running.size else math.inf,
    }


def _align_handover_s(preset: str, angle_e_deg: float, sense: float) -> float:
    """The hand-over time of the alignment's start from the same rotor."""
    settings = _settings(preset, angle_e_deg, sense, **{
        "startup.method": "align", "simulation.duration": 1.0, "simulation.log_period": 1e-4})
    frame = bldcsim.simulate(settings).frame
    return float(frame.t.iloc[np.flatnonzero(frame["mode"].to_numpy() == RUNNING)[0]])


@pytest.mark.parametrize("preset", list(PRESETS))
def test_the_detection_finds_the_rotor_without_moving_it_and_the_start_never_turns_back(preset):
    # Measured: detection errors within 0.9° (paper), 0.7° (EC 45 flat), 2.1° (EC 4-pole);
    # the rotor moves at most 0.12°, 0.20°, 0.10° during the pulses and never more than that
    # against the reference; hand-over after 28–33 ms, 8 ms, 5 ms (the alignment's: 342–352,
    # 52–208, 17–22 ms).
    starts = [_start(preset, angle, sense) for angle in ANGLES_DEG for sense in (1.0, -1.0)]
    assert max(abs(s["error"]) for s in starts) < 5.0  # every half sector right (±15°)
    assert max(s["moved_detecting"] for s in starts) < 1.0
    assert max(s["backwards"] for s in starts) < 1.0
    # No later than the alignment's start (measured on two rotors each way).
    aligned = min(_align_handover_s(preset, angle, sense)
                  for angle in (ANGLES_DEG[0], ANGLES_DEG[13]) for sense in (1.0, -1.0))
    assert max(s["handover_s"] for s in starts) < aligned


@pytest.mark.parametrize("preset", list(PRESETS))
def test_six_two_phase_directions_find_the_rotor_as_well(preset):
    # Measured: within 1.05° (paper), 0.92° (EC 45 flat), 2.57° (EC 4-pole) from 24 angles.
    for angle in ANGLES_DEG:
        frame = bldcsim.simulate(_settings(preset, angle, 1.0,
                                           **{"startup.ipd_directions": 6})).frame
        go = int(np.flatnonzero(frame["mode"].to_numpy() == GO)[0])
        detected = math.degrees(frame.angle_detected.iloc[go])
        assert abs((detected - angle + 180.0) % 360.0 - 180.0) < 5.0


def test_readings_that_do_not_show_the_magnet_fall_back_to_the_alignment():
    settings = _settings("paper", 100.0, 1.0, **{"motor.saturation": {"kind": "none"},
                                                 "simulation.duration": 0.03})
    frame = bldcsim.simulate(settings).frame
    mode = frame["mode"].to_numpy()
    detecting = np.flatnonzero(mode == DETECTING)
    assert detecting.size > 0
    assert mode[detecting[-1] + 1] == ALIGN_FIRST
    assert frame.angle_detected.isna().all()
    assert not np.any(mode == GO)


@pytest.mark.parametrize(("overrides", "message"), [
    ({"control.position": "zero_crossing", "control.commutation": "six_step",
      "control.control_period": 5e-5},
     "startup.method: 'ipd' goes from the detected angle"),
    ({"startup.ipd_current": 400.0}, "startup.ipd_current: the detection's pulse current 400 A "
     "is beyond what the link drives through a pair of phases, 375 A"),
    ({"startup.ipd_current": 0.1}, "startup.ipd_current: the detection's pulses last"),
    ({"startup.ipd_directions": 8}, "startup.ipd_directions: "),
])
def test_a_detection_that_cannot_work_is_refused_naming_the_setting(overrides, message):
    with pytest.raises(ConfigError) as error:
        bldcsim.simulate(bldcsim.load_config("paper", {"startup.method": "ipd"} | overrides))
    assert str(error.value).startswith(message)
    assert "\n" not in str(error.value)


def test_the_detection_finds_random_motors_without_moving_them():
    # Eight motors of a seeded family (2–16 poles, 12–300 V, L/R 0.1–10 ms), four rotor angles
    # each, the knee at the alignment current. Measured: within 1.31°, turned at most 0.20°.
    for overrides in random_family(seed=7, count=8):
        base = bldcsim.load_config("paper", overrides)
        knee = ALIGN_CURRENT_SHARE * base.control.torque_limit / (2.0 * base.motor.ke)
        pole_pairs = base.motor.poles // 2
        for angle in (7.5, 97.5, 232.5, 322.5):
            frame = bldcsim.simulate(bldcsim.load_config("paper", overrides | {
                "startup.method": "ipd", "load.torque": 0.0,
                "motor.saturation": {"kind": "magnet", "knee_current": knee,
                                     "inductance_swing": SWING},
                "simulation.initial_angle_deg": angle / pole_pairs,
                "simulation.duration": 0.1,
                "simulation.log_period": base.control.control_period})).frame
            go = int(np.flatnonzero(frame["mode"].to_numpy() == GO)[0])
            detected = math.degrees(frame.angle_detected.iloc[go])
            assert abs((detected - angle + 180.0) % 360.0 - 180.0) < 5.0, overrides
            turned = np.degrees(np.unwrap(frame.theta_e.to_numpy()[:go + 1]))
            assert abs(turned[-1] - turned[0]) < 1.0, overrides


@pytest.mark.parametrize("preset", list(PRESETS))
def test_the_detection_holds_with_the_controllers_model_off_the_plant(preset):
    # The plant's R 30 % low, L 30 % high, Ke 10 % high and J twice the controller's nominal
    # ones: the pulses are sized on the model, the angle read from ratios of the currents.
    # Measured from 8 angles: within 0.37°, 0.30°, 0.94°; turned at most 0.09°.
    nominal = bldcsim.load_config(preset).motor
    off = {"motor.resistance": 0.7 * nominal.resistance,
           "motor.inductance": 1.3 * nominal.inductance, "motor.ke": 1.1 * nominal.ke,
           "motor.inertia": 2.0 * nominal.inertia,
           "control.motor.resistance": nominal.resistance,
           "control.motor.inductance": nominal.inductance, "control.motor.ke": nominal.ke,
           "control.motor.inertia": nominal.inertia}
    for angle in ANGLES_DEG[::3]:
        frame = bldcsim.simulate(_settings(preset, angle, 1.0, **off)).frame
        go = int(np.flatnonzero(frame["mode"].to_numpy() == GO)[0])
        detected = math.degrees(frame.angle_detected.iloc[go])
        assert abs((detected - angle + 180.0) % 360.0 - 180.0) < 5.0
        turned = np.degrees(np.unwrap(frame.theta_e.to_numpy()[:go + 1]))
        assert abs(turned[-1] - turned[0]) < 1.0
