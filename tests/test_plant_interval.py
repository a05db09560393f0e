"""One plant interval against its closed form: the shaft takes the exact mean of the R–L
current over the interval, however long the interval is against L/R."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.build import plant_params
from bldcsim.model.inverter import LEG_LOWER, LEG_OFF, LEG_UPPER
from bldcsim.model.machine import phase_emf, plant_interval

NO_FAULT = (False, False, False)


@pytest.mark.parametrize("lengths", [0.2, 1.0, 3.0])
def test_the_shaft_takes_the_exact_mean_current_of_an_interval(lengths):
    # Phases a and b on their flat tops, a on the upper rail and b on the lower, c open; no
    # switch drop, friction or damping: 2L·di/dt = V − 2E − 2R·i, so over τ from i₀ the mean is
    # i∞ + (i₀ − i∞)·(1 − e^{−x})/x with x = Rτ/L, and the shaft's speed gains 2·ke·mean·τ/J.
    settings = bldcsim.load_config("am32_vimdrones_1404", {
        "inverter.on_resistance": 0.0, "motor.damping": 0.0, "motor.friction_torque": 0.0})
    plant = plant_params(settings)
    m = plant.motor
    omega = 1.0  # rad/s: the EMF's angle moves 7e-4 electrical degrees over the interval
    theta = next(angle for angle in np.linspace(0.0, 2.0 * math.pi / m.pole_pairs, 721)
                 if np.allclose(phase_emf(plant, omega, angle)[0][:2], (1.0, -1.0)))
    emf = m.ke * omega
    v_dc, r, l_s = settings.inverter.dc_voltage, m.resistance, m.inductance_s
    settled = (v_dc - 2.0 * emf) / (2.0 * r)
    start = 0.1 * settled
    tau = lengths * l_s / r
    x = r * tau / l_s
    mean = settled + (start - settled) * (1.0 - math.exp(-x)) / x
    step = plant_interval((start, -start, 0.0, omega, theta, 0.0), (LEG_UPPER, LEG_LOWER,
                                                                    LEG_OFF),
                          plant, 0.0, tau, v_dc, NO_FAULT)
    end = settled + (start - settled) * math.exp(-x)
    assert step.state[0] == pytest.approx(end, rel=1e-9)
    gained = step.state[3] - omega
    assert gained * m.inertia / tau == pytest.approx(2.0 * m.ke * mean, rel=1e-9)
