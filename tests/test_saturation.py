"""The plant's inductance saturation: its law, the settings, Σ i = 0, the power balance and the
convergence in the step."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.build import plant_params
from bldcsim.config import ConfigError
from bldcsim.model.saturation import phase_inductance

RPM = math.pi / 30.0
R, L_S = 0.4, 0.013
KNEE, L_SAT = 2.5, 0.005  # the loaded current (3.75 A) is on the slope, the acceleration's 10 A
SATURATED = {"motor__saturation__kind": "current", "motor__saturation__knee_current": KNEE,
             "motor__saturation__saturated_inductance": L_SAT}


def stored_energy(current: np.ndarray, knee: float, l0: float, l_sat: float) -> np.ndarray:
    """``W(i) = ∫₀^|i| x·L_s(x) dx`` of the law in :mod:`bldcsim.model.saturation`, J."""
    a = np.abs(current)
    slope = (l0 - l_sat) / knee
    below = 0.5 * l0 * np.minimum(a, knee) ** 2
    b = np.clip(a, knee, 2.0 * knee)
    on_slope = (0.5 * (l0 + slope * knee) * (b**2 - knee**2)
                - slope * (b**3 - knee**3) / 3.0)
    beyond = 0.5 * l_sat * (np.maximum(a, 2.0 * knee) ** 2 - 4.0 * knee**2)
    return below + on_slope + beyond


def _power_balance(frame, t0: float, t1: float, step: float, energy) -> tuple[float, float]:
    """DC-link energy in against copper losses, mechanical work and the stored magnetic energy,
    from the recorded v_dc, i_dc, phase currents, torque and speed (one row per interval)."""
    w = frame[(frame.t >= t0) & (frame.t <= t1)]
    i = w[["i_a", "i_b", "i_c"]].to_numpy()
    power_in = w.v_dc.to_numpy() * w.i_dc.to_numpy()  # mean from the row to the next
    mechanical = w.torque.to_numpy() * w.speed_rpm.to_numpy() * RPM
    energy_in = step * np.sum(power_in[:-1])
    copper = step * R * np.sum(0.5 * (i[:-1] ** 2 + i[1:] ** 2))
    work = step * np.sum(0.5 * (mechanical[:-1] + mechanical[1:]))
    magnetic = np.sum(energy(i[-1])) - np.sum(energy(i[0]))
    return energy_in, copper + work + magnetic


def test_the_law_falls_linearly_from_the_knee_to_twice_it():
    plant = plant_params(bldcsim.load_config("paper", {
        "motor.saturation": {"kind": "current", "knee_current": KNEE,
                             "saturated_inductance": L_SAT}}))
    values = [phase_inductance(i, plant) for i in (0.0, -KNEE, 1.5 * KNEE, -2 * KNEE, 9.0)]
    assert values == pytest.approx([L_S, L_S, 0.5 * (L_S + L_SAT), L_SAT, L_SAT], rel=1e-12)


@pytest.mark.parametrize(("overrides", "message"), [
    ({"motor.saturation.kind": "current", "motor.saturation.knee_current": 2.0},
     "motor.saturation.saturated_inductance: needed with motor.saturation.kind = 'current'"),
    ({"motor.saturation.saturated_inductance": 0.005},
     "motor.saturation.saturated_inductance: not a setting of motor.saturation.kind = 'none'"),
    ({"motor.saturation.kind": "magnet", "motor.saturation.knee_current": 2.0,
      "motor.saturation.saturated_inductance": 0.005},
     "motor.saturation.saturated_inductance: not a setting of motor.saturation.kind = 'magnet'"),
    ({"motor.saturation.kind": "magnet", "motor.saturation.knee_current": 2.0},
     "motor.saturation.inductance_swing: needed with motor.saturation.kind = 'magnet'"),
    ({"motor.saturation.kind": "magnet", "motor.saturation.knee_current": 2.0,
      "motor.saturation.inductance_swing": 1.0}, "motor.saturation.inductance_swing: must be < 1"),
    ({"motor.saturation.kind": "current", "motor.saturation.knee_current": 2.0,
      "motor.saturation.saturated_inductance": 0.013},
     "motor.saturation.saturated_inductance: must be < motor.inductance - "
     "motor.mutual_inductance"),
    ({"motor.saturation.kind": "current", "motor.saturation.knee_current": 2.0,
      "motor.saturation.saturated_inductance": 0.0},
     "motor.saturation.saturated_inductance: must be > 0"),
    ({"control.motor.saturation": {"kind": "none"}}, "control.motor.saturation: unknown"),
    ({"motor.saturation_current": 2.0}, "motor.saturation_current: unknown"),
])
def test_bad_saturation_settings_are_one_line_naming_the_setting(overrides, message):
    with pytest.raises(ConfigError) as error:
        bldcsim.load_config("paper", overrides)
    assert str(error.value).startswith(message)
    assert "\n" not in str(error.value)


def test_a_knee_never_reached_is_the_unsaturated_plant_bit_for_bit(run_sensored):
    # (At the same longest interval: a saturating plant's default is shorter.)
    plain = run_sensored(simulation__duration=0.1, simulation__step=1e-6)
    far = run_sensored(simulation__duration=0.1, simulation__step=1e-6,
                       motor__saturation__kind="current", motor__saturation__knee_current=1e6,
                       motor__saturation__saturated_inductance=L_SAT)
    np.testing.assert_array_equal(far.frame.to_numpy(), plain.frame.to_numpy())


def test_saturation_keeps_the_currents_summing_to_zero_and_changes_the_ripple(run_sensored):
    plain = run_sensored(simulation__duration=0.25, simulation__log_period=1e-6, load__time=0.1)
    frame = run_sensored(simulation__duration=0.25, simulation__log_period=1e-6, load__time=0.1,
                         **SATURATED).frame
    i = frame[["i_a", "i_b", "i_c"]].to_numpy()
    assert np.abs(i).max() > 2.0 * KNEE  # the acceleration saturates the iron
    assert np.abs(i.sum(axis=1)).max() < 1e-9 * np.abs(i).max()
    # The loaded current (on the slope of the law) ripples more with the smaller inductance.
    ripple = [np.std(np.diff(f[f.t > 0.15].i_a.to_numpy())) for f in (plain.frame, frame)]
    assert ripple[1] > 1.1 * ripple[0]


def _saturated_energy(i: np.ndarray) -> np.ndarray:
    return stored_energy(i, KNEE, L_S, L_SAT)


def _unsaturated_energy(i: np.ndarray) -> np.ndarray:
    return 0.5 * L_S * i**2


@pytest.mark.parametrize(("extra", "energy", "window", "residual", "tolerance"), [
    # Each R–L branch integrated exactly: the balance closes to 1.4e-5 accelerating ...
    ({}, _unsaturated_energy, (0.0, 0.06), 1.4e-5, 0.06e-5),
    # ... and better still under load (1.4e-7).
    ({}, _unsaturated_energy, (0.12, 0.25), 0.0, 1.45e-5),
    # L_s held over each (1 µs) interval: 7e-5 (6.6e-5) in the saturated acceleration.
    (SATURATED, _saturated_energy, (0.0, 0.06), 7e-5, 0.6e-5),
], ids=["unsaturated-accelerating", "unsaturated-loaded", "saturated-accelerating"])
def test_dc_link_power_is_copper_mechanical_and_magnetic(run_sensored, extra, energy, window,
                                                         residual, tolerance):
    frame = run_sensored(simulation__duration=0.25, simulation__log_period=1e-6, load__time=0.1,
                         **extra).frame
    energy_in, energy_out = _power_balance(frame, *window, 1e-6, energy)
    assert energy_in > 10.0
    assert abs(energy_in - energy_out) / energy_in == pytest.approx(residual, abs=tolerance)


def test_on_the_slope_of_the_law_the_power_balance_converges_at_first_order(run_sensored):
    # L_s held at the interval's start current misses ½·i·L_s'(i)·Δi² of stored energy per
    # interval: 0.9 % of the energy in at 1 µs, 0.46 % at 0.5 µs.
    residuals, results = [], []
    for step in (1e-6, 0.5e-6):
        result = run_sensored(simulation__duration=0.2, simulation__step=step,
                              simulation__log_period=step, simulation__max_record_mb=200.0,
                              load__time=0.1, **SATURATED)
        energy_in, energy_out = _power_balance(result.frame, 0.12, 0.2, step, _saturated_energy)
        residuals.append(abs(energy_in - energy_out) / energy_in)
        results.append(result)
    assert residuals[0] == pytest.approx(0.009, abs=0.0006)
    assert residuals[1] == pytest.approx(0.0046, abs=0.00006)
    assert 0.4 < residuals[1] / residuals[0] < 0.6
    # Halving the step changes the final speed by < 0.1 % and the RMS current by < 1 %
    # (measured: 6e-7 and 1.5e-4).
    coarse, fine = results
    assert abs(coarse.metrics["final_speed_rpm"] / fine.metrics["final_speed_rpm"] - 1.0) < 1e-3
    rms = [math.sqrt((r.frame[r.frame.t > 0.15][["i_a", "i_b", "i_c"]] ** 2).to_numpy().mean())
           for r in results]
    assert abs(rms[0] / rms[1] - 1.0) < 1e-2
