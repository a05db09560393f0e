"""The magnet's saturation law (``motor.saturation.kind = "magnet"``): the inductance it gives
at the magnet's axis, and the energy balance its motional EMF and torque close."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.build import plant_params
from bldcsim.model.saturation import magnet_inductance, phase_inductances

RPM = math.pi / 30.0
R, L_S = 0.4, 0.013  # the paper motor's
SWING, KNEE = 0.3, 2.5  # a strong law, so that its torque and EMF carry energy worth seeing
MAGNET = {"motor.saturation": {"kind": "magnet", "knee_current": KNEE,
                               "inductance_swing": SWING}}
AXES = np.array([0.0, 2.0 * math.pi / 3.0, -2.0 * math.pi / 3.0])


def field_energy(i: np.ndarray, theta_e: np.ndarray) -> np.ndarray:
    """``Σ_x (i·ψ_x − W'_x)`` of the law in :mod:`bldcsim.model.saturation`, J, per row."""
    u = i / KNEE
    c = -np.cos(theta_e[:, None] - AXES)
    grow = np.sqrt(1.0 + u * u) - 1.0
    coenergy_integral = 0.5 * (u * np.sqrt(1.0 + u * u) + np.arcsinh(u)) - u
    linkage = L_S * i - L_S * SWING * KNEE * c * grow
    coenergy = 0.5 * L_S * i * i - L_S * SWING * KNEE**2 * c * coenergy_integral
    return (i * linkage - coenergy).sum(axis=1)


def test_a_current_along_the_magnet_sees_less_inductance_than_one_against_it():
    plant = plant_params(bldcsim.load_config("paper", MAGNET))
    # Phase A's axis on the magnet's at θ_e = π (where its EMF shape crosses zero falling).
    along, against = (magnet_inductance(i, math.pi, 0.0, plant) for i in (10 * KNEE, -10 * KNEE))
    assert along == pytest.approx(L_S * (1 - SWING * 10 / math.sqrt(101)), rel=1e-12)
    assert against == pytest.approx(L_S * (1 + SWING * 10 / math.sqrt(101)), rel=1e-12)
    # Across the magnet (θ_e = ±π/2) either sign sees L − M; at zero current every angle does.
    for theta in (0.5 * math.pi, 1.5 * math.pi):
        assert magnet_inductance(3 * KNEE, theta, 0.0, plant) == pytest.approx(L_S, rel=1e-12)
    assert phase_inductances((0.0, 0.0, 0.0), 1.0, plant) == (L_S, L_S, L_S)


def _balance(frame, t0: float, t1: float, step: float) -> tuple[float, float]:
    """DC-link energy in, and copper losses plus mechanical work plus the change of the field
    energy, from the record (one row per interval)."""
    w = frame[(frame.t >= t0) & (frame.t <= t1)]
    i = w[["i_a", "i_b", "i_c"]].to_numpy()
    power_in = w.v_dc.to_numpy() * w.i_dc.to_numpy()
    mechanical = w.torque.to_numpy() * w.speed_rpm.to_numpy() * RPM
    copper = step * R * np.sum(0.5 * (i[:-1] ** 2 + i[1:] ** 2))
    work = step * np.sum(0.5 * (mechanical[:-1] + mechanical[1:]))
    field = field_energy(i[[0, -1]], w.theta_e.to_numpy()[[0, -1]])
    return step * np.sum(power_in[:-1]), copper + work + field[1] - field[0]


@pytest.fixture(scope="module")
def sensored_run():
    """The sensored paper drive on the magnet's law, a sample per (1 µs) interval."""
    return bldcsim.simulate(bldcsim.load_config("paper", MAGNET | {
        "control.sensorless": False, "load.time": 0.1, "simulation.duration": 0.25,
        "simulation.log_period": 1e-6}))


@pytest.mark.parametrize("window", [(0.0, 0.06), (0.12, 0.25)],
                         ids=["accelerating", "loaded"])
def test_dc_link_power_is_copper_mechanical_and_field_energy(sensored_run, window):
    # Measured: 1.0e-5 accelerating, 0.9e-5 loaded. Without the law's torque the balance
    # misses by 2.2 % and 0.7 %, without its motional EMF by 4.9 % and 1.9 %; the field
    # energy stored accelerating is 3.9 % of the energy in.
    energy_in, energy_out = _balance(sensored_run.frame, *window, 1e-6)
    assert energy_in > 10.0
    assert abs(energy_in - energy_out) / energy_in < 3e-5
