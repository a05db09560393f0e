"""The alignment's zero state damps the swing about the parking angle: the paper's drive goes
from a rotor at rest from every angle, loaded or not, and never turns back once it goes."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.signals import GO, RUNNING

ANGLES_DEG = [30.0 * k for k in range(12)]  # mechanical, as `bldcsim compare` tries them


def _after_the_alignment(preset: str, angle_deg: float, sense: float, load_nm: float,
                         duration_s: float) -> tuple[float, float]:
    """``(most electrical degrees turned against the reference after the go began, hand-over
    time [s])`` of a start from rest."""
    base = bldcsim.load_config(preset)
    frame = bldcsim.simulate(bldcsim.load_config(preset, {
        "simulation.initial_angle_deg": angle_deg, "reference.kind": "step",
        "reference.time": 0.0, "reference.initial_speed_rpm": 0.0,
        "reference.speed_rpm": sense * base.motor.rated_speed_rpm, "load.kind": "constant",
        "load.torque": sense * load_nm, "simulation.duration": duration_s,
        "simulation.log_period": 1e-4})).frame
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
