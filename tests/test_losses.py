"""Inverter losses and efficiency: the DC link's power is the shaft's, the copper's, the
inverter's and the stored energy's, and the metrics say so."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.config import ConfigError

RPM = math.pi / 30.0
R, L_S, J = 0.4, 0.013, 0.004
LOSSY = {"inverter.on_resistance": 0.1, "inverter.diode_drop": 1.5, "inverter.dead_time": 2e-6,
         "inverter.switch_energy": 2e-4, "inverter.switch_energy_current": 4.0}
"""A lossy inverter: 0.1 Ω switches, 1.5 V diodes, 2 µs dead time, 0.2 mJ per switching at
300 V and 4 A."""
SENSORED = {"control.sensorless": False, "load.time": 0.1, "simulation.duration": 0.25,
            "simulation.log_period": 1e-6}


@pytest.fixture(scope="module")
def lossy():
    return bldcsim.simulate(bldcsim.load_config("paper", SENSORED | LOSSY))


def _energies(frame, t0: float, t1: float) -> dict[str, float]:
    """Energies (J) over ``[t0, t1]`` from the 1 µs samples: the link's, the copper's, the
    inverter's, the shaft's electromagnetic work and the change of the stored magnetic
    energy."""
    w = frame[(frame.t >= t0) & (frame.t <= t1)]
    dt = np.diff(w.t.to_numpy())
    i = w[["i_a", "i_b", "i_c"]].to_numpy()
    mechanical = w.torque.to_numpy() * w.speed_rpm.to_numpy() * RPM
    return {
        "link": float(np.sum((w.v_dc * w.i_dc).to_numpy()[:-1] * dt)),  # means over each row
        "inverter": float(np.sum(w.inverter_loss.to_numpy()[:-1] * dt)),
        "copper": float(R * np.sum(0.5 * (i[:-1] ** 2 + i[1:] ** 2).sum(axis=1) * dt)),
        "work": float(np.sum(0.5 * (mechanical[:-1] + mechanical[1:]) * dt)),
        "magnetic": float(0.5 * L_S * (np.sum(i[-1] ** 2) - np.sum(i[0] ** 2))),
    }


@pytest.mark.parametrize("window", [(0.0, 0.05), (0.12, 0.25)], ids=["accelerating", "loaded"])
def test_link_power_is_shaft_copper_inverter_and_stored_power(lossy, window):
    e = _energies(lossy.frame, *window)
    out = e["work"] + e["copper"] + e["inverter"] + e["magnetic"]
    assert e["link"] > 10.0
    assert abs(e["link"] - out) / e["link"] < 0.01
    # The inverter's share is large enough to be seen: without it the balance fails.
    assert e["inverter"] > 0.03 * e["link"]
    assert abs(e["link"] - (out - e["inverter"])) / e["link"] > 0.03


def test_the_switching_loss_is_energy_per_switching_in_proportion_to_volts_and_amperes():
    from bldcsim.control.dtc import VECTOR_LEGS

    base = SENSORED | {"simulation.duration": 0.15}
    lossless = bldcsim.simulate(bldcsim.load_config("paper", base)).frame
    frame = bldcsim.simulate(bldcsim.load_config("paper", base | {
        "inverter.switch_energy": 2e-4, "inverter.switch_energy_current": 4.0})).frame
    assert np.all(lossless.inverter_loss == 0.0)
    # Without conduction losses the inverter loses only its switchings: at each change of the
    # DTC's vector, 2e-4 J·(300 V / 300 V)·(|i| / 4 A) for every switch that turns on or off.
    w = frame[frame.t > 0.12]
    assert (w.vector > 0).all()  # an active vector throughout: its legs are known
    legs = VECTOR_LEGS[w.vector.to_numpy()[1:] - 1], VECTOR_LEGS[w.vector.to_numpy()[:-1] - 1]
    changed = ((legs[0] == 1) != (legs[1] == 1)).astype(int) + (
        (legs[0] == -1) != (legs[1] == -1)).astype(int)
    assert changed.sum() > 100
    expected = np.sum(changed * 2e-4 * w[["i_a", "i_b", "i_c"]].abs().to_numpy()[1:] / 4.0)
    # (the first row's switching, if any, belongs to its own row's loss)
    lost = np.sum(w.inverter_loss.to_numpy()[1:-1] * np.diff(w.t.to_numpy())[1:])
    assert lost == pytest.approx(expected, rel=1e-6)


def test_the_efficiency_is_shaft_power_over_link_power_and_the_losses_lower_it(lossy):
    ideal = bldcsim.simulate(bldcsim.load_config("paper", SENSORED))
    for result in (ideal, lossy):
        m = result.metrics
        # The metrics' window: the last 30 % of the time after the load step at 0.1 s.
        steady = result.frame[result.frame.t >= 0.1 + 0.7 * 0.15]
        speed = steady.speed_rpm.to_numpy() * RPM
        link = (steady.v_dc * steady.i_dc).mean()
        # The link's power goes to the load, the copper, the inverter, the friction B·ω² and
        # the rotor's kinetic energy (still recovering from the load step).
        acceleration = np.polyfit(steady.t.to_numpy(), speed, 1)[0]
        kinetic = J * np.mean(speed) * acceleration
        losses = m["copper_loss_w"] + m["inverter_loss_w"] + 0.002 * np.mean(speed**2)
        assert m["efficiency_pct"] == pytest.approx(100.0 * (link - losses - kinetic) / link,
                                                    abs=0.2)
    assert lossy.metrics["inverter_loss_w"] > 20.0
    assert ideal.metrics["inverter_loss_w"] == 0.0
    assert lossy.metrics["efficiency_pct"] < ideal.metrics["efficiency_pct"] - 3.0
    # At 1500 rpm and 3 N·m: 87.6 % with the ideal inverter, 84.2 % with the lossy one.
    assert ideal.metrics["efficiency_pct"] == pytest.approx(87.6, abs=0.06)
    assert lossy.metrics["efficiency_pct"] == pytest.approx(84.2, abs=0.06)


def test_a_switch_energy_needs_its_current():
    with pytest.raises(ConfigError, match=r"^inverter\.switch_energy_current: needed"):
        bldcsim.load_config("paper", {"inverter.switch_energy": 1e-4})
