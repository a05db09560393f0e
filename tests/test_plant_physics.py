"""The plant against what physics demands, not against its own output (Theory, "The model")."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.control.dtc import VECTOR_LEGS

RPM = math.pi / 30.0
R, L_S, KE, J, B, VDC = 0.4, 0.013, 0.4, 0.004, 0.002, 300.0


def _energy_residual(frame, t0: float, t1: float, step: float) -> tuple[float, float]:
    """Electrical energy in at the terminals vs copper, magnetic, kinetic, damping, load.

    Uses only logged terminal voltages, currents, speed and load torque, sampled at every
    plant interval; currents are averaged over each (trapezoid) since the voltage is held.
    """
    window = frame[(frame.t >= t0) & (frame.t <= t1)]
    i = window[["i_a", "i_b", "i_c"]].to_numpy()
    v = window[["v_a", "v_b", "v_c"]].to_numpy()
    omega = window.speed_rpm.to_numpy() * RPM
    load = window.load_torque.to_numpy()
    i_mid = 0.5 * (i[:-1] + i[1:])
    omega_mid = 0.5 * (omega[:-1] + omega[1:])
    energy_in = step * np.sum(v[:-1] * i_mid)
    copper = step * R * np.sum(0.5 * (i[:-1] ** 2 + i[1:] ** 2))
    magnetic = 0.5 * L_S * (np.sum(i[-1] ** 2) - np.sum(i[0] ** 2))
    kinetic = 0.5 * J * (omega[-1] ** 2 - omega[0] ** 2)
    damping = step * B * np.sum(omega_mid**2)
    load_work = step * np.sum(load[:-1] * omega_mid)
    return energy_in, copper + magnetic + kinetic + damping + load_work


@pytest.mark.parametrize(
    "extra",
    [{}, {"inverter__diode_drop": 1.5, "inverter__dead_time": 2e-6}],
    ids=["ideal", "diode-drop-and-dead-time"],
)
def test_power_balance_over_many_commutations(run_sensored, extra):
    result = run_sensored(simulation__duration=0.25, simulation__log_period=1e-6, load__time=0.1,
                       **extra)
    frame = result.frame
    t0, t1 = 0.12, 0.25  # loaded, at speed: about 20 commutations
    sectors = frame[(frame.t >= t0) & (frame.t <= t1)].sector.to_numpy()
    assert np.count_nonzero(np.diff(sectors)) >= 15
    energy_in, energy_out = _energy_residual(frame, t0, t1, 1e-6)
    assert energy_in > 10.0
    assert abs(energy_in - energy_out) / energy_in < 0.01


def test_dead_time_and_diode_drop(run_sensored):
    frame = run_sensored(simulation__duration=0.05, simulation__log_period=1e-6,
                         inverter__dead_time=3e-6, inverter__diode_drop=1.5).frame
    legs = VECTOR_LEGS[frame.vector.to_numpy() - 1]  # what the controller commands
    reversals = 0
    for n, x in enumerate("abc"):
        v, i = frame[f"v_{x}"].to_numpy(), frame[f"i_{x}"].to_numpy()
        reversed_at = np.flatnonzero((legs[1:, n] * legs[:-1, n]) == -1) + 1
        for k in reversed_at:
            # Both switches off for the three dead-time samples (1 µs apart): a diode clamps the
            # phase, or, once its current has died out, the phase floats between the rails.
            clamped = (np.abs(v[k:k + 3] + 1.5) < 1e-9) | (np.abs(v[k:k + 3] - 301.5) < 1e-9)
            floating = (i[k:k + 3] == 0.0) & (v[k:k + 3] > 0.0) & (v[k:k + 3] < 300.0)
            assert np.all(clamped | floating)
            assert v[k + 3] in (0.0, 300.0)  # then the commanded switch conducts
        reversals += len(reversed_at)
    assert reversals > 20


def test_power_balance_during_acceleration(run_sensored):
    frame = run_sensored(simulation__duration=0.06, simulation__log_period=1e-6).frame
    energy_in, energy_out = _energy_residual(frame, 0.0, 0.06, 1e-6)
    assert abs(energy_in - energy_out) / energy_in < 0.01


def test_steady_state_current_and_torque_constant(run_sensored):
    result = run_sensored()
    steady = result.frame[result.frame.t > 0.8]
    omega = steady.speed_rpm.mean() * RPM
    expected_current = (3.0 + B * omega) / (2.0 * KE)  # T_L + B·ω = 2·Ke·I
    conducting = 0.5 * steady[["i_a", "i_b", "i_c"]].abs().sum(axis=1)
    assert conducting.mean() == pytest.approx(expected_current, rel=0.02)
    assert steady.torque.mean() == pytest.approx(2 * KE * conducting.mean(), rel=0.02)


def test_no_load_speed_matches_the_voltage_limit(run_sensored):
    # Six-step at full voltage: 2·Ke·ω + 2·R·I = Vdc with 2·Ke·I = B·ω (Theory, "What the
    # Table 2 motor shows").
    result = run_sensored(load__kind="none", reference__speed_rpm=6000.0,
                       control__torque_limit=200.0, simulation__duration=0.4)
    final = result.frame[result.frame.t > 0.35].speed_rpm.mean() * RPM
    theory = VDC / (2 * KE + 2 * R * B / (2 * KE))
    assert final == pytest.approx(theory, rel=0.02)


def test_floating_phase_follows_its_back_emf_and_freewheeling_ends_at_zero(run_sensored):
    frame = run_sensored(simulation__duration=0.3, simulation__log_period=1e-6,
                         load__time=0.1).frame
    steady = frame[frame.t > 0.15]
    checked = 0
    leg_off = VECTOR_LEGS[steady.vector.to_numpy() - 1] == 0  # (rows, phase)
    for n, (x, (j, k)) in enumerate(zip("abc", (("b", "c"), ("c", "a"), ("a", "b")), strict=True)):
        floating = steady[(steady[f"i_{x}"] == 0.0).to_numpy() & leg_off[:, n]]
        assert len(floating) > 1000
        # Zero current and zero di/dt: v_x = e_x + (v_j + v_k − e_j − e_k)/2, between the rails.
        expected = floating[f"e_{x}"] + 0.5 * (
            floating[f"v_{j}"] + floating[f"v_{k}"] - floating[f"e_{j}"] - floating[f"e_{k}"]
        )
        np.testing.assert_allclose(floating[f"v_{x}"], expected, atol=1e-9)
        assert floating[f"v_{x}"].between(0.0, VDC).all()
        # The EMF shows through: the floating terminal voltage is not just a rail.
        assert floating[f"v_{x}"].std() > 10.0
        checked += len(floating)
    assert checked > 0
    # Freewheeling through a diode ends at zero: a switched-off phase never reverses its current.
    for n, x in enumerate("abc"):
        current = steady[f"i_{x}"].to_numpy()
        off = leg_off[1:, n] & leg_off[:-1, n]
        reversals = np.count_nonzero(off & (np.sign(current[1:]) * np.sign(current[:-1]) < 0))
        freewheel_ends = np.count_nonzero(off & (current[1:] == 0.0) & (current[:-1] != 0.0))
        assert reversals == 0
        assert freewheel_ends >= 5


@pytest.mark.parametrize("saturation", [
    {},
    # L_s falling from 2.5 A to 5 mH at 5 A (tests/test_saturation.py's law), held over each
    # interval: its default intervals are 1 µs at the most.
    {"motor__saturation__kind": "current", "motor__saturation__knee_current": 2.5,
     "motor__saturation__saturated_inductance": 0.005},
], ids=["unsaturated", "saturated"])
def test_the_event_driven_plant_agrees_with_half_microsecond_intervals(run_sensored, saturation):
    # The default (intervals up to the 20 µs control period, cut at every event) against
    # intervals of at most 0.5 µs: final speed, RMS current and torque ripple under load.
    # Measured: 2e-6, 5e-5 and 0.8 % unsaturated; 3e-6, 1.5e-4 and 0.8 % saturated.
    coarse = run_sensored(simulation__duration=0.7, load__time=0.4, **saturation)
    fine = run_sensored(simulation__duration=0.7, load__time=0.4, simulation__step=0.5e-6,
                        **saturation)
    assert coarse.settings.simulation.step is None
    rms = [
        math.sqrt((r.frame[r.frame.t > 0.45][["i_a", "i_b", "i_c"]] ** 2).to_numpy().mean())
        for r in (coarse, fine)
    ]
    deviations = (
        abs(coarse.metrics["final_speed_rpm"] / fine.metrics["final_speed_rpm"] - 1.0),
        abs(rms[0] / rms[1] - 1.0),
        abs(coarse.metrics["torque_ripple_pp_nm"] / fine.metrics["torque_ripple_pp_nm"] - 1.0),
    )
    assert all(d < bound for d, bound in zip(deviations, (2e-4, 2e-3, 0.04), strict=True)), \
        deviations


def test_mutual_inductance_only_enters_as_l_minus_m(run_sensored):
    plain = run_sensored(simulation__duration=0.1)
    coupled = run_sensored(simulation__duration=0.1, motor__inductance=0.015,
                        motor__mutual_inductance=0.002)
    np.testing.assert_allclose(coupled.frame.i_a, plain.frame.i_a, atol=1e-9)


def test_sinusoidal_back_emf_drive_runs_to_speed(run_sensored):
    result = run_sensored(motor__backemf="sinusoidal", simulation__duration=0.4, load__kind="none")
    assert result.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=5.0)
    steady = result.frame[result.frame.t > 0.2]
    peak = steady.e_a.abs().max()
    assert peak == pytest.approx(KE * steady.speed_rpm.mean() * RPM, rel=0.01)


def test_the_rotor_angle_is_the_integral_of_its_speed_through_diode_chatter():
    # Six-step high-side PWM coasting at 1850 rpm: the freewheeling currents cross zero many
    # times in some intervals. Each interval must still cover its whole length (one cut short
    # after its allowed events once lost 10 % of the rotor's angle).
    settings = bldcsim.load_config("paper", {
        "control.sensorless": False, "sensors.position": "hall",
        "control.commutation": "six_step", "control.control_period": 5e-5,
        "load.kind": "none", "reference.speed_rpm": 1850.0, "simulation.duration": 0.3})
    frame = bldcsim.simulate(settings).frame
    late = frame[frame.t > 0.15]
    t = late.t.to_numpy()
    angle_m = np.unwrap(late.theta_e.to_numpy()) / (settings.motor.poles / 2)
    speed = late.speed_rpm.to_numpy() * np.pi / 30.0
    integral = np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))
    assert angle_m[-1] - angle_m[0] == pytest.approx(integral, rel=1e-4)
