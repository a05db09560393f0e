"""Coulomb friction in the plant: it opposes a turning shaft, holds one at rest, and lets it
through zero speed when the torques on it exceed it."""

import math

import pytest

import bldcsim
from bldcsim.build import plant_params
from bldcsim.model.faults import NO_OPEN_PHASES
from bldcsim.model.machine import plant_interval
from bldcsim.model.mechanics import shaft_motion

FRICTION_NM = 0.5
INERTIA = 0.004  # the paper's J
LEGS_OFF = (0, 0, 0)
STEP_S = 20e-6


def _plant():
    settings = bldcsim.load_config("paper", {"motor.friction_torque": FRICTION_NM,
                                             "motor.damping": 0.0})
    return plant_params(settings)


def _run(plant, speed_rad_s, load_nm, duration_s):
    """The shaft's speeds every control period with the legs open (no current flows: the
    paper motor's line EMF stays far under its 300 V link)."""
    state = (0.0, 0.0, 0.0, speed_rad_s, 0.0, 0.0)
    speeds = []
    for _ in range(round(duration_s / STEP_S)):
        state = plant_interval(state, LEGS_OFF, plant, load_nm, STEP_S, plant.dc_voltage,
                               NO_OPEN_PHASES).state
        speeds.append(state[3])
    return speeds, state


def test_a_coasting_shaft_decelerates_at_the_friction_and_stops_for_good():
    speeds, state = _run(_plant(), 100.0, 0.0, 1.2)
    stop_s = 100.0 * INERTIA / FRICTION_NM  # 0.8 s
    k = round(0.4 / STEP_S) - 1
    assert speeds[k] == pytest.approx(100.0 - FRICTION_NM / INERTIA * 0.4, rel=1e-9)
    stopped = [v for v in speeds[round(stop_s / STEP_S) + 1:]]
    assert stopped and all(v == 0.0 for v in stopped)  # no creep, no chatter, no reversal
    # The angle covered is that of a uniform deceleration, ω0²/(2·T_c/J) (the plant keeps the
    # angle within a turn).
    covered = 100.0**2 / (2.0 * FRICTION_NM / INERTIA)
    assert state[4] == pytest.approx(math.fmod(covered, 2.0 * math.pi), abs=1e-6 * covered)


@pytest.mark.parametrize("share", [0.3, 0.99])
def test_a_torque_within_the_friction_does_not_move_a_shaft_at_rest(share):
    speeds, state = _run(_plant(), 0.0, share * FRICTION_NM, 0.2)
    assert all(v == 0.0 for v in speeds) and state[4] == 0.0


def test_a_torque_beyond_the_friction_breaks_the_shaft_away_against_it():
    speeds, _ = _run(_plant(), 0.0, 1.5 * FRICTION_NM, 0.1)
    # The load torque is positive: it turns the shaft backwards, at (T_L − T_c)/J.
    assert speeds[-1] == pytest.approx(-0.5 * FRICTION_NM / INERTIA * 0.1, rel=1e-9)


def test_an_active_load_carries_the_shaft_through_zero_speed_without_sticking():
    load = 2.0 * FRICTION_NM
    speeds, _ = _run(_plant(), 10.0, load, 0.1)
    through = next(k for k, v in enumerate(speeds) if v <= 0.0)
    # Forward against load and friction, then backward with the load against the friction.
    assert (through + 1) * STEP_S == pytest.approx(10.0 * INERTIA / (load + FRICTION_NM),
                                                   abs=STEP_S)
    assert speeds[through + 1] < 0.0
    assert speeds[-1] - speeds[-2] == pytest.approx(-(load - FRICTION_NM) / INERTIA * STEP_S,
                                                    rel=1e-9)


def test_without_friction_the_motion_is_the_viscous_shafts():
    # (the plant's earlier update, Te − T_L − B·ω over J at the interval's start speed)
    for omega, drive in ((0.0, 1.0), (30.0, -2.0), (-5.0, 0.3)):
        alpha = (drive - 0.002 * omega) / INERTIA
        angle, end = shaft_motion(omega, drive, 1e-4, INERTIA, 0.002, 0.0)
        assert end == omega + 1e-4 * alpha
        assert angle == 1e-4 * (omega + 0.5 * 1e-4 * alpha)
