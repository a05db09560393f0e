"""The DC link: charge balance while braking, over-voltage trip, brake chopper."""

import numpy as np
import pytest

import bldcsim
from bldcsim.config import ConfigError

C_F = 1e-3
BRAKING = {"control.sensorless": False, "load.kind": "none", "reference.kind": "table",
           "reference.table_time": [0.0, 0.15, 0.1501, 1.0],
           "reference.table_speed_rpm": [1500.0, 1500.0, 0.0, 0.0],
           "simulation.duration": 0.3, "simulation.log_period": 1e-6,
           "simulation.max_record_mb": 150.0,
           "inverter.dc_capacitance": C_F, "inverter.supply_sinks_current": False}
"""At 1500 rpm by 0.1 s, then braked to a stop: ½·J·ω² = 49 J goes back to the link."""


@pytest.fixture(scope="module")
def unprotected() -> bldcsim.Result:
    return bldcsim.simulate(bldcsim.load_config("paper", BRAKING))


def test_braking_charges_the_link_as_the_charge_balance_says(unprotected):
    frame = unprotected.frame
    dt = unprotected.metrics["log_period_s"]
    assert dt == pytest.approx(1e-6)
    v, i_dc = frame.v_dc.to_numpy(), frame.i_dc.to_numpy()
    # From the last sample at or below the supply's 300 V on, the supply is off: it cannot sink.
    first, last = int(np.flatnonzero(v <= 300.0)[-1]) + 1, len(v) - 2
    rise = v[last] - v[first]
    assert rise > 100.0  # the link really charges
    # From 300 V to 421 V: 44 J (43.6) stored of the rotor's 50 J (49.9, at 1508 rpm when the
    # braking begins; 49.3 J at the 1500 rpm reference), the rest lost in the copper and B·ω.
    assert v.max() == pytest.approx(421.0, abs=0.6)
    assert 0.5 * C_F * (v.max() ** 2 - 300.0**2) == pytest.approx(44.0, abs=0.6)
    braking = frame.speed_rpm[frame.t >= 0.15].iloc[0] * np.pi / 30.0
    assert 0.5 * 0.004 * braking**2 == pytest.approx(50.0, abs=0.6)
    # C·Δv = −∫ i_dc dt, each logged v at the start of the 1 µs that i_dc is the mean over.
    assert C_F * (v[last + 1] - v[first]) == pytest.approx(-np.sum(i_dc[first:last + 1]) * dt,
                                                            rel=1e-6)


def test_the_dc_current_is_the_current_of_the_phases_on_the_positive_rail(unprotected):
    frame = unprotected.frame
    currents = frame[["i_a", "i_b", "i_c"]].to_numpy()
    terminals = frame[["v_a", "v_b", "v_c"]].to_numpy()
    on_rail = terminals >= frame.v_dc.to_numpy()[:, None] - 1e-6
    rebuilt = np.sum(currents * on_rail, axis=1)
    error = rebuilt - frame.i_dc.to_numpy()  # the sample's current against the step's mean
    assert np.sqrt(np.mean(error**2)) < 0.01 * np.sqrt(np.mean(rebuilt**2))


def test_braking_returns_no_more_energy_than_the_rotor_had(unprotected):
    frame = unprotected.frame
    kinetic = 0.5 * 0.004 * (np.max(frame.speed_rpm) * np.pi / 30.0) ** 2
    stored = 0.5 * C_F * (frame.v_dc.max() ** 2 - 300.0**2)
    assert 0.5 * kinetic < stored < kinetic  # less the copper and friction losses
    assert abs(frame.speed_rpm.iloc[-1]) < 15.0  # stopped, within 1 % of 1500 rpm


def test_a_supply_that_sinks_current_holds_the_link():
    frame = bldcsim.simulate(bldcsim.load_config(
        "paper", {**BRAKING, "inverter.supply_sinks_current": True})).frame
    peak_current = np.max(np.abs(frame.i_dc))
    assert frame.v_dc.max() <= 300.0 + 0.1 * peak_current + 1e-9  # R_s·i at most


def test_the_over_voltage_trip_opens_the_legs_before_that_voltage(unprotected):
    result = bldcsim.simulate(bldcsim.load_config("paper", {**BRAKING,
                                                            "protection.overvoltage": 400.0}))
    assert result.status == "tripped"
    assert "protection.overvoltage" in result.reason
    frame = result.frame
    assert frame.v_dc.max() < unprotected.frame.v_dc.max()
    assert frame.v_dc.max() < 400.0 + 5.0  # the last period's charge after the threshold
    tripped = frame.t[frame.protection == 3].iloc[0]
    assert frame.v_dc[frame.t < tripped].max() <= 400.0 + 1.0


def test_a_brake_chopper_holds_the_link_and_completes_the_stop():
    result = bldcsim.simulate(bldcsim.load_config("paper", {
        **BRAKING, "inverter.brake_resistance": 50.0, "inverter.brake_voltage": 380.0}))
    assert result.status == "ok"
    frame = result.frame
    assert frame.v_dc.max() <= 380.0 * 1.01
    assert frame.v_dc.max() > 370.0  # it was needed
    assert abs(frame.speed_rpm.iloc[-1]) < 15.0  # stopped, within 1 % of 1500 rpm


@pytest.mark.parametrize(("overrides", "message"), [
    ({"inverter.brake_resistance": 50.0, "inverter.dc_capacitance": 1e-3},
     "inverter.brake_voltage: inverter.brake_resistance and inverter.brake_voltage go together"),
    ({"inverter.brake_resistance": 50.0, "inverter.brake_voltage": 380.0},
     "inverter.brake_resistance: a brake chopper needs inverter.dc_capacitance"),
    ({"protection.overvoltage": 250.0}, "protection.overvoltage: must be > inverter.dc_voltage"),
])
def test_inconsistent_dc_link_settings_are_refused(overrides, message):
    with pytest.raises(ConfigError, match="^" + message.replace(".", r"\.")):
        bldcsim.load_config("paper", overrides)


def test_the_plant_resolves_the_links_time_constant():
    from bldcsim.build import simulation_params

    stiff = simulation_params(bldcsim.load_config("paper"))
    assert stiff.period / stiff.intervals == pytest.approx(20e-6)  # the control period
    # C·R_s = 100 µF · 0.1 Ω = 10 µs: intervals of at most 1 µs
    sim = simulation_params(bldcsim.load_config("paper", {"inverter.dc_capacitance": 100e-6}))
    assert sim.period / sim.intervals == pytest.approx(1e-6)
