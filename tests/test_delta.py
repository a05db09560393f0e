"""A delta winding: its equivalent star at the terminals and the current round the delta
(Theory, "A delta winding"), against what must hold, not against the plant's own output."""

import math
import warnings

import numpy as np
import pytest

import bldcsim
from bldcsim.characteristic import characteristic
from bldcsim.config import ConfigError
from bldcsim.emf_shapes import (
    SHAPE_DELTA_SINUSOIDAL,
    SHAPE_DELTA_TRAPEZOIDAL,
    half_ramp_rad,
    pair_constant,
    phase_shapes,
    zero_sequence_shape,
)
from bldcsim.motors.delta import circulating_current_rms, circulating_torque
from bldcsim.tuning.values import with_values

RPM = math.pi / 30.0
HALF_RAMP = half_ramp_rad(120.0)
ANGLES = np.linspace(0.0, 2.0 * math.pi, 1441)
EC45_FLAT = {"terminal_resistance": 0.942, "terminal_inductance": 0.363e-3,
             "speed_constant_rpm_per_v": 265.0, "torque_constant": 0.0360,
             "rotor_inertia": 1.35e-5, "pole_pairs": 8, "nominal_voltage": 24.0,
             "no_load_speed_rpm": 6250.0, "no_load_current": 0.238}


def _ec45_flat(**motor):
    """The EC 45 flat preset's motor as plain [motor] fields, with ``motor`` over them."""
    m = bldcsim.load_config("maxon_ec45_flat_24v").motor
    fields = {name: getattr(m, name) for name in (
        "poles", "resistance", "inductance", "ke", "inertia", "damping", "friction_torque",
        "rated_speed_rpm")}
    return bldcsim.load_config("maxon_ec45_flat_24v",
                               {"motor": {"datasheet": None, **fields, **motor}})


def test_the_equivalent_star_of_a_delta_of_120_degree_trapezoids():
    star = np.array([phase_shapes(a, SHAPE_DELTA_TRAPEZOIDAL, HALF_RAMP) for a in ANGLES])
    zero = np.array([zero_sequence_shape(a, SHAPE_DELTA_TRAPEZOIDAL, HALF_RAMP) for a in ANGLES])
    # The terminals see a star of 60°-flat trapezoids (the difference of two 120° ones) with
    # a unit peak and phase a's flat top centred at 90°, as a star winding's is.
    assert np.abs(star.sum(axis=1)).max() < 1e-12
    assert star[:, 0].max() == pytest.approx(1.0)
    flat = ANGLES[np.isclose(star[:, 0], 1.0)]
    assert math.degrees(flat.min()) == pytest.approx(60.0, abs=0.3)
    assert math.degrees(flat.max()) == pytest.approx(120.0, abs=0.3)
    # The zero sequence is a triangle at three times the electrical frequency, half the
    # star's peak: the winding's 1/3 over the star's 2/3.
    assert zero.max() == pytest.approx(0.5) and zero.min() == pytest.approx(-0.5)
    spectrum = np.abs(np.fft.rfft(zero[:-1]))
    assert np.argmax(spectrum) == 3
    # Six-step drives the pair with the largest line-to-line EMF: its mean is 7/4 of the peak.
    assert pair_constant(SHAPE_DELTA_TRAPEZOIDAL, HALF_RAMP) == pytest.approx(1.75, rel=1e-6)


@pytest.mark.parametrize("flat_top_deg", [0.0, 30.0, 59.0, 60.0, 90.0, 120.0, 150.0, 179.0])
def test_the_equivalent_star_of_any_delta_of_trapezoids_peaks_at_one(flat_top_deg):
    # delta_peak's closed form, against the shapes sampled finely (a wrong one for the narrow
    # flat tops, whose peak is 2·f(60°) at 120°, would scale the EMF and the torque).
    half_ramp = half_ramp_rad(flat_top_deg)
    angles = np.linspace(0.0, 2.0 * math.pi, 14401)
    star = np.array([phase_shapes(a, SHAPE_DELTA_TRAPEZOIDAL, half_ramp) for a in angles])
    assert star.max() == pytest.approx(1.0, abs=1e-6)
    assert np.abs(star.sum(axis=1)).max() < 1e-12


def test_a_delta_of_sines_is_a_star_of_sines_with_no_current_round_it():
    star = np.array([phase_shapes(a, SHAPE_DELTA_SINUSOIDAL, HALF_RAMP) for a in ANGLES])
    assert np.allclose(star[:, 0], np.sin(ANGLES), atol=1e-12)
    assert max(abs(zero_sequence_shape(a, SHAPE_DELTA_SINUSOIDAL, HALF_RAMP))
               for a in ANGLES) < 1e-12
    assert pair_constant(SHAPE_DELTA_SINUSOIDAL, HALF_RAMP) == pytest.approx(
        3.0 * math.sqrt(3.0) / math.pi, rel=1e-6)
    loads = np.array([0.0, 0.03])
    delta = characteristic(_ec45_flat(backemf="sinusoidal", winding="delta"), loads)
    star = characteristic(_ec45_flat(backemf="sinusoidal"), loads)
    assert np.allclose(delta.speed_rpm, star.speed_rpm, rtol=1e-9)
    assert np.allclose(delta.current_a, star.current_a, rtol=1e-9)


def test_a_delta_of_trapezoids_is_its_star_loaded_with_the_circulating_currents_brake():
    loads = np.array([0.0, 0.02, 0.04])
    delta = characteristic(_ec45_flat(winding="delta"), loads)
    m = _ec45_flat().motor
    brake = np.array([circulating_torque(m.ke, 8, m.resistance, 3.0 * m.inductance,
                                         SHAPE_DELTA_TRAPEZOIDAL, HALF_RAMP, n * RPM)
                      for n in delta.speed_rpm])
    star_equivalent = _ec45_flat(flat_top_deg=60.0)
    alone = characteristic(star_equivalent, loads)
    braked = characteristic(star_equivalent, loads + brake)
    # At no load (7030 rpm) 0.39 A RMS goes round the delta (L₀ = 3·L_s) and brakes it by
    # 0.88 mN·m (about a sixth of its friction) ...
    assert delta.speed_rpm[0] == pytest.approx(7000.0, rel=0.01)
    assert circulating_current_rms(m.ke, 8, m.resistance, 3.0 * m.inductance,
                                   SHAPE_DELTA_TRAPEZOIDAL, HALF_RAMP,
                                   delta.speed_rpm[0] * RPM) == pytest.approx(0.39, abs=0.006)
    assert 1e3 * brake[0] == pytest.approx(0.88, abs=0.006)
    # ... so its star without that load runs 17–18 rpm faster ...
    np.testing.assert_allclose(alone.speed_rpm - delta.speed_rpm, [18.0, 17.0, 17.0], atol=0.6)
    # ... and with it, where the delta runs, within 0.01 % (the brake is computed apart, from
    # the harmonics of the zero-sequence EMF).
    assert np.allclose(braked.speed_rpm, delta.speed_rpm, rtol=1e-4)
    # The link pays for the brake's power in both: as copper loss round the delta, as shaft
    # power of the star.
    assert np.allclose(braked.input_power_w, delta.input_power_w, rtol=2e-3)


def test_the_current_round_the_delta_is_the_zero_sequence_emfs_through_its_impedance():
    settings = _ec45_flat(winding="delta", zero_sequence_inductance=0.2e-3)
    result = bldcsim.simulate(with_values(settings, {
        "control.sensorless": False, "sensors.position": "hall", "load.kind": "constant",
        "load.torque": 0.02, "reference.speed_rpm": 5000.0, "simulation.duration": 0.4,
        "simulation.log_period": 2e-6, "verdict.settling_time": 0.2}))
    assert result.status == "ok", result.reason
    steady = result.frame[result.frame.t > 0.3]
    speed = steady.speed_rpm.mean() * RPM
    assert steady.speed_rpm.std() < 0.01 * steady.speed_rpm.mean()
    m = settings.motor
    expected = circulating_current_rms(m.ke, 8, m.resistance, 0.2e-3, SHAPE_DELTA_TRAPEZOIDAL,
                                       HALF_RAMP, speed)
    assert expected > 0.3
    assert np.sqrt(np.mean(steady.i_circulating**2)) == pytest.approx(expected, rel=0.01)


def test_power_balance_of_a_delta_with_its_current_round_it(run_sensored):
    r, l_s, j, b = 0.4, 0.013, 0.004, 0.002
    l_0 = 0.01
    frame = run_sensored(simulation__duration=0.25, simulation__log_period=1e-6,
                         load__time=0.1, motor__winding="delta",
                         motor__zero_sequence_inductance=l_0).frame
    window = frame[(frame.t >= 0.12) & (frame.t <= 0.25)]
    i = window[["i_a", "i_b", "i_c"]].to_numpy()
    i_0 = window.i_circulating.to_numpy()
    v = window[["v_a", "v_b", "v_c"]].to_numpy()
    omega = window.speed_rpm.to_numpy() * RPM
    omega_mid = 0.5 * (omega[:-1] + omega[1:])
    step = 1e-6
    energy_in = step * np.sum(v[:-1] * 0.5 * (i[:-1] + i[1:]))
    # Each winding (3R) carries its share of the terminal currents and i₀: 3R·Σ i_w² is
    # R·Σ i_x² + 9R·i₀²; the path round the delta stores (3/2)·L₀·i₀².
    circulating = step * 9.0 * r * np.sum(0.5 * (i_0[:-1] ** 2 + i_0[1:] ** 2))
    copper = step * r * np.sum(0.5 * (i[:-1] ** 2 + i[1:] ** 2)) + circulating
    magnetic = (0.5 * l_s * (np.sum(i[-1] ** 2) - np.sum(i[0] ** 2))
                + 1.5 * l_0 * (i_0[-1] ** 2 - i_0[0] ** 2))
    kinetic = 0.5 * j * (omega[-1] ** 2 - omega[0] ** 2)
    mechanical = step * np.sum(b * omega_mid**2 + window.load_torque.to_numpy()[:-1] * omega_mid)
    # The current round the delta is seen in the balance: 3.7 A RMS, 8 % of the energy in ...
    assert np.sqrt(np.mean(i_0**2)) == pytest.approx(3.7, abs=0.06)
    assert circulating / energy_in == pytest.approx(0.08, abs=0.006)
    # ... which closes within 1e-6 (measured 3.6e-7).
    assert abs(energy_in - (copper + magnetic + kinetic + mechanical)) / energy_in < 1e-6


def test_a_delta_datasheet_gives_its_no_load_point():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        star = bldcsim.load_config("maxon_ec45_flat_24v",
                                   {"motor": {"datasheet": EC45_FLAT}})
        delta = bldcsim.load_config("maxon_ec45_flat_24v",
                                    {"motor": {"datasheet": EC45_FLAT | {"winding": "delta"}}})
    # The same terminal values; a delta of 120° trapezoids shows its terminals a pair constant
    # of 7/4 (not 2), and part of its no-load current goes round it.
    assert delta.motor.winding == "delta" and delta.motor.resistance == star.motor.resistance
    assert delta.motor.ke == pytest.approx(star.motor.ke * 2.0 / 1.75)
    assert delta.motor.friction_torque < 0.9 * star.motor.friction_torque
    point = characteristic(delta, np.array([0.0])).iloc[0]
    # 6221 rpm and 0.2358 A against the datasheet's 6250 rpm and 0.238 A (the speed an
    # independent check; the current returns the friction calibrated from it).
    assert point.speed_rpm == pytest.approx(6250.0, rel=0.01)
    assert point.speed_rpm == pytest.approx(6221.0, abs=0.6)
    assert point.current_a == pytest.approx(0.2358, abs=6e-5)


def test_a_sinusoidal_datasheet_motor_takes_the_sines_pair_constant():
    settings = bldcsim.load_config("maxon_ec45_flat_24v", {"motor": {
        "backemf": "sinusoidal", "datasheet": EC45_FLAT}})
    assert settings.motor.ke == pytest.approx(30.0 / (math.pi * 265.0) * math.pi
                                              / (3.0 * math.sqrt(3.0)), rel=1e-5)
    point = characteristic(settings, np.array([0.0])).iloc[0]
    assert point.speed_rpm == pytest.approx(6250.0, rel=0.01)


@pytest.mark.parametrize("motor, field", [
    ({"zero_sequence_inductance": 1e-3}, "motor.zero_sequence_inductance"),
    ({"winding": "delta", "saturation": {"kind": "current", "knee_current": 10.0,
                                         "saturated_inductance": 0.01}},
     "motor.saturation.kind"),
])
def test_settings_a_delta_does_not_take_are_refused_naming_them(motor, field):
    with pytest.raises(ConfigError, match=field):
        bldcsim.load_config("paper", {"motor": motor})
