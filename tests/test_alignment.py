"""The alignment's zero state damps the swing about the parking angle: the paper's drive goes
from a rotor at rest from every angle, loaded or not, and never turns back once it goes."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.build import controller_params
from bldcsim.control import startup as su
from bldcsim.control.supervisor import GO, RUNNING
from bldcsim.control.supervisor_design import GO_REACH_MARGIN, START_TORQUE_SHARE, fixed_go_reach

ANGLES_DEG = [30.0 * k for k in range(12)]  # mechanical, as `bldcsim compare` tries them


def _after_the_alignment(preset: str, angle_deg: float, sense: float, load_nm: float,
                         duration_s: float) -> tuple[float, float]:
    """``(most electrical degrees turned against the reference after the go began, hand-over
    time [s])`` of a start from rest."""
    base = bldcsim.load_config(preset)
    return _after_the_go(bldcsim.simulate(bldcsim.load_config(preset, {
        "simulation.initial_angle_deg": angle_deg, "reference.kind": "step",
        "reference.time": 0.0, "reference.initial_speed_rpm": 0.0,
        "reference.speed_rpm": sense * base.motor.rated_speed_rpm, "load.kind": "constant",
        "load.torque": sense * load_nm, "simulation.duration": duration_s,
        "simulation.log_period": 1e-4})).frame, sense)


def _after_the_go(frame, sense: float) -> tuple[float, float]:
    """As :func:`_after_the_alignment`, of a run's record."""
    mode = frame["mode"].to_numpy()
    go = int(np.flatnonzero(mode == GO)[0])
    running = np.flatnonzero(mode == RUNNING)
    turned = sense * np.degrees(np.unwrap(frame.theta_e.to_numpy()[go:]))
    backwards = -min(float(np.min(turned - turned[0])), 0.0)
    return backwards, float(frame.t.iloc[running[0]]) if running.size else math.inf


@pytest.mark.parametrize("load_share", [0.0, 0.5], ids=["unloaded", "half-load"])
def test_the_paper_drive_goes_forward_from_every_angle(load_share):
    # Measured: at most 1.1° back unloaded (1.7° under half the load), every start handed
    # over by 0.357 s. With the active pair alone shorted six starts from 120° to 240° under
    # half the load were still swinging at up to 180 rpm against the go and never handed
    # over, and the unloaded ones turned up to 4.6° back.
    load = load_share * bldcsim.load_config("paper").load.torque
    runs = [_after_the_alignment("paper", angle, sense, load, 0.45)
            for angle in ANGLES_DEG for sense in (1.0, -1.0)]
    assert max(handover for _, handover in runs) < 0.4
    if load_share == 0.0:
        assert max(backwards for backwards, _ in runs) < 5.0


def test_the_light_four_pole_rotor_swings_far_less_at_the_go():
    # Measured: at most 28° back after the go began from 24 angles each way (367° with the
    # active pair alone shorted), hand-over within 20 ms.
    runs = [_after_the_alignment("maxon_ec4pole32_48v", (7.5 + 15.0 * k) / 2.0, sense, 0.0, 0.05)
            for k in range(24) for sense in (1.0, -1.0)]
    assert max(backwards for backwards, _ in runs) == pytest.approx(27.8, abs=0.6)
    assert max(handover for _, handover in runs) < 0.02


def test_the_ec45_flat_rotor_still_swings_at_the_go():
    # Its EMF damps too little against its stiffness, (Ke²/R)/(J·Ω) ≈ 0.2: measured at most
    # 149.6° back after the go began (hand-over by 0.21 s), which the running drive turns round.
    runs = [_after_the_alignment("maxon_ec45_flat_24v", (7.5 + 15.0 * k) / 8.0, sense, 0.0, 0.4)
            for k in range(24) for sense in (1.0, -1.0)]
    assert max(backwards for backwards, _ in runs) == pytest.approx(149.6, abs=0.6)
    assert max(handover for _, handover in runs) < 0.22


PRESETS = ["paper", "maxon_ec45_flat_24v", "maxon_ec4pole32_48v", "maxon_ec13_12v",
           "maxon_ecmax22_12v", "maxon_ec87_flat_uav_24v", "maxon_ec90_flat_48v",
           "faulhaber_3564b_48v", "am32_vimdrones_1404", "am32_vimdrones_nano_2216"]


@pytest.mark.parametrize("preset", PRESETS)
def test_every_preset_keeps_the_papers_fixed_go(preset):
    """The fixed vector brings each preset's rotor to 1.5 times its hand-over speed or more
    (the AM32 Nano 2216's 1.54 the closest), so none ramps its go."""
    settings = bldcsim.load_config(preset, {"control.sensorless": True})
    startup = controller_params(settings).startup
    reach = fixed_go_reach(settings.motor, startup.go_torque)
    assert reach >= GO_REACH_MARGIN * startup.handover_speed
    assert startup.go_acceleration == 0.0


def test_the_am32_nano_s_fixed_go_has_the_least_margin_of_the_presets():
    def margin(preset):
        startup = controller_params(bldcsim.load_config(preset, {"control.sensorless": True})
                                    ).startup
        return (fixed_go_reach(bldcsim.load_config(preset).motor, startup.go_torque)
                / startup.handover_speed)
    margins = {preset: margin(preset) for preset in PRESETS}
    assert min(margins, key=margins.get) == "am32_vimdrones_nano_2216"
    assert margins["am32_vimdrones_nano_2216"] == pytest.approx(1.54, abs=0.005)
    assert margins["maxon_ec45_flat_24v"] == pytest.approx(1.60, abs=0.005)


# The paper drive with a go of 5 % of its torque limit: the fixed vector brings the rotor to
# 1.1 times the hand-over speed at most, short of the margin, so the go's angle ramps.
WEAK_GO = {"startup.go_torque_fraction": 0.05, "load.kind": "none",
           "simulation.log_period": 1e-4}


def test_a_fixed_go_that_cannot_reach_the_hand_over_speed_ramps_its_angle():
    settings = bldcsim.load_config("paper", WEAK_GO)
    startup = controller_params(settings).startup
    reach = fixed_go_reach(settings.motor, startup.go_torque)
    assert reach == pytest.approx(1.10 * startup.handover_speed, abs=0.01 * reach)
    motor = settings.motor  # half the torque the go leaves over the friction, on the rotor
    spare = startup.go_torque - motor.damping * startup.handover_speed
    assert startup.go_acceleration == pytest.approx(
        START_TORQUE_SHARE * spare / motor.inertia * motor.poles / 2, rel=1e-9)


@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_the_ramped_go_starts_from_every_angle_and_hands_over(sense):
    """The rotor follows the ramped angle a load angle behind and hands over before the
    alignment and the ramp to the hand-over speed are over. Measured: every start ok, handed
    over by 0.61 s (0.36 s of alignment, 0.34 s of ramp), at most 18.5° back: the swing the
    alignment leaves, which a go of 0.4 N·m does not stop at once (the full go's 8 N·m
    leaves 1.1°, ``test_the_paper_drive_goes_forward_from_every_angle``)."""
    rated = bldcsim.load_config("paper").motor.rated_speed_rpm
    startup = controller_params(bldcsim.load_config("paper", WEAK_GO)).startup
    pole_pairs = bldcsim.load_config("paper").motor.poles / 2
    ramp_s = startup.handover_speed * pole_pairs / startup.go_acceleration
    assert ramp_s == pytest.approx(0.34, abs=0.005)
    for angle_deg in ANGLES_DEG:
        result = bldcsim.simulate(bldcsim.load_config("paper", WEAK_GO | {
            "reference.speed_rpm": sense * rated, "simulation.initial_angle_deg": angle_deg}))
        backwards, handover_s = _after_the_go(result.frame, sense)
        assert result.status == "ok", (angle_deg, result.reason)
        assert result.metrics["final_speed_rpm"] == pytest.approx(sense * rated, rel=0.01)
        assert backwards < 20.0, angle_deg
        assert handover_s < 0.36 + ramp_s, angle_deg


def test_the_ramped_go_angle_accelerates_then_holds_its_top_speed():
    state = su.new_startup_state(False)
    acceleration, top, period = 100.0, 50.0, 1e-3  # electrical rad/s², rad/s; s
    angles, speeds = [], []
    for steps in range(1001):
        state.ints[su.Ints.MODE_STEPS] = steps
        angle, speed = su.go_angle(state, -1, acceleration, top, period)
        angles.append(angle)
        speeds.append(speed)
    turned = np.unwrap(angles) - angles[0]
    assert speeds[250] == pytest.approx(25.0) and speeds[1000] == top
    assert turned[500] == pytest.approx(-0.5 * acceleration * 0.5**2)  # reverse: backwards
    assert turned[1000] == pytest.approx(-(0.5 * top * 0.5 + top * 0.5))
    assert su.go_angle(state, 1, 0.0, top, period) == (su.GO_ANGLE_RAD, 0.0)  # the fixed go
