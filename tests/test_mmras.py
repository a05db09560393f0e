"""The paper's comparison: PI against the MMRAS speed controller (paper §IV).

Theory, "The MMRAS speed law" gives its equations.
"""

import numpy as np
import pytest

import bldcsim
from bldcsim.control.mmras import MODEL_TORQUE_SHARE, build_mmras
from bldcsim.control.position import hall_speed_delay
from bldcsim.scenarios import load_config

HALLS = {"control.sensorless": False, "sensors.position": "hall",
         "control.speed_controller": "mmras"}


@pytest.fixture(scope="module")
def both(run_paper):
    return {case: run_paper(control__speed_controller=case) for case in ("pi", "mmras")}


def test_mmras_does_not_overshoot_and_pi_does(both):
    mmras, pi = both["mmras"].metrics, both["pi"].metrics
    assert mmras["overshoot_pct"] <= 0.5
    assert pi["overshoot_pct"] > mmras["overshoot_pct"]


@pytest.mark.parametrize("case", ["pi", "mmras"])
def test_both_hold_speed_through_the_load_step(both, case):
    m = both[case].metrics
    assert m["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    assert m["load_dip_pct"] <= 5.0


def test_adaptive_gains_stay_bounded_and_settle(both):
    frame = both["mmras"].frame
    running = frame[frame["mode"] == 3]
    theta1, theta2 = running.mmras_theta1.to_numpy(), running.mmras_theta2.to_numpy()
    assert np.all(np.isfinite(theta1)) and np.all(np.isfinite(theta2))
    assert np.all((theta2 >= 0.0) & (theta2 <= 3.0))
    last = running[running.t > running.t.iloc[-1] - 0.2]
    assert np.ptp(last.mmras_theta1) < 0.02 * abs(last.mmras_theta1.mean())
    assert np.ptp(last.mmras_theta2) < 0.02 * abs(last.mmras_theta2.mean())
    # θ₁ settles where θ₁·ω* carries the load and the friction: (T_L + B·ω)/ω.
    omega = 1500.0 * np.pi / 30.0
    assert last.mmras_theta1.mean() == pytest.approx((3.0 + 0.002 * omega) / omega, rel=0.05)


@pytest.mark.parametrize("plant_inertia", [0.008, 0.002], ids=["J x2", "J x0.5"])
def test_mmras_is_robust_to_a_wrong_inertia(run_paper, plant_inertia):
    m = run_paper(control__speed_controller="mmras", motor__inertia=plant_inertia,
                  control__motor__inertia=0.004).metrics
    assert m["overshoot_pct"] <= 1.0
    assert m["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)


def test_reference_model_never_asks_for_more_than_the_torque_limit():
    settings = load_config("paper")
    wn = build_mmras(settings, settings.motor).natural_frequency
    speed_step = 1500.0 * np.pi / 30.0
    t = np.linspace(0.0, 1.0, 20001)
    acceleration = speed_step * wn**2 * t * np.exp(-wn * t)  # critically damped step response
    peak_torque = settings.motor.inertia * acceleration.max()
    assert peak_torque == pytest.approx(MODEL_TORQUE_SHARE * settings.control.torque_limit,
                                        rel=1e-3)
    assert 20.0 < wn < 30.0  # about 24 rad/s for Table 2 (User guide, "Derived defaults")


def _phase_margin_deg(kp: float, ki: float, inertia: float, damping: float,
                      delay: float) -> float:
    """Phase margin of the PI ``kp + ki/s`` on ``1/(J·s + B)`` behind a delay, degrees."""
    w = np.logspace(0.0, 4.0, 40001)
    s = 1j * w
    loop = (kp * s + ki) / (inertia * s * s + damping * s) * np.exp(-s * delay)
    crossover = np.argmax(np.abs(loop) < 1.0)
    return 180.0 + np.degrees(np.unwrap(np.angle(loop))[crossover])


def test_hall_gains_leave_the_speed_loop_a_phase_margin():
    # Held at speed the MMRAS is a PI on the error, kp = θ₂, ki = γ₁; the Hall speed is a
    # sector old. The paper's gains (θ₂ from 1.0 up to 3.0, γ₁ = 30) leave that loop none.
    settings = load_config("paper", HALLS)
    m = settings.motor
    delay = hall_speed_delay(m.poles / 2.0, 1500.0 * np.pi / 30.0, settings.control.speed_period)
    mm = build_mmras(settings, m)
    assert _phase_margin_deg(mm.theta2_max, mm.gamma1, m.inertia, m.damping, delay) > 40.0
    assert mm.theta2_initial <= mm.theta2_max
    paper = settings.control.mmras
    assert _phase_margin_deg(paper.theta2_initial, paper.gamma1, m.inertia, m.damping,
                             delay) < 0.0
    # The encoder's speed is one 1 ms speed period old: the paper's θ₂ = 1.0 is within bounds.
    encoder = build_mmras(load_config("paper", {**HALLS, "sensors.position": "encoder"}), m)
    assert encoder.theta2_initial == paper.theta2_initial and encoder.gamma1 == paper.gamma1
    assert _phase_margin_deg(encoder.theta2_max, encoder.gamma1, m.inertia, m.damping,
                             settings.control.speed_period) > 40.0


def test_mmras_on_hall_sensors_holds_its_speed(run_sensored):
    # Unbounded, it limit-cycled between the torque limits (1450 rpm, 14.8 N·m ripple).
    result = run_sensored(control__speed_controller="mmras", sensors__position="hall",
                          simulation__duration=0.8)
    assert result.status == "ok", result.reason
    frame = result.frame
    unloaded = frame[(frame.t > 0.3) & (frame.t < 0.5)].speed_rpm
    loaded = frame[frame.t > 0.7].speed_rpm
    for speed in (unloaded, loaded):
        assert np.abs(speed - 1500.0).max() < 15.0  # within 1 %
    assert result.metrics["torque_ripple_pp_nm"] < 1.0


def test_mmras_on_a_small_motor_s_encoder_holds_its_speed():
    # θ₂ = 1.0 N·m·s/rad on a 1.35e-5 kg·m² rotor is a loop of 7e4 rad/s behind a 1 ms speed:
    # unbounded, it ended 1.8 % slow (not_tracking).
    result = bldcsim.simulate(load_config("maxon_ec45_flat_24v", {
        "control.sensorless": False, "sensors.position": "encoder",
        "control.speed_controller": "mmras"}))
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(5170.0, rel=0.002)
