"""The seeded random motor family: motors within its bounds with a rated point they can hold,
and the sliding-mode drive on some of them, nobody having tuned it for them (the whole family:
``benchmarks/bench_family_drives.py``)."""

import math

import pytest

import bldcsim
from bldcsim.analysis.reach import reachable_speed_rpm
from bldcsim.build import controller_params
from bldcsim.tuning.compare import method_overrides
from bldcsim.tuning.family import (
    BOUNDS,
    MOST_RADIANS_PER_TIME_CONSTANT,
    REACH_MARGIN,
    random_family,
)

FAMILY = random_family(seed=1, count=40)


def test_the_same_seed_draws_the_same_motors():
    assert random_family(seed=1, count=3) == FAMILY[:3]
    assert random_family(seed=2, count=3) != FAMILY[:3]


@pytest.mark.parametrize("k", range(0, 40, 3))
def test_each_motor_lies_within_the_bounds_and_can_hold_its_rated_point(k):
    motor = FAMILY[k]
    r, l_s = motor["motor.resistance"], motor["motor.inductance"]
    tau_e = l_s / r
    tau_m = 2.0 * r * motor["motor.inertia"] / (2.0 * motor["motor.ke"]) ** 2
    for name, value in (("poles", motor["motor.poles"]),
                        ("dc_voltage", motor["inverter.dc_voltage"]), ("resistance", r),
                        ("electrical_time_constant", tau_e),
                        ("mechanical_time_constant", tau_m)):
        low, high = BOUNDS[name]
        assert low * (1 - 1e-12) <= value <= high * (1 + 1e-12), name
    rated = motor["motor.rated_speed_rpm"]
    omega_e = rated * math.pi / 30.0 * motor["motor.poles"] / 2
    assert omega_e * tau_e <= MOST_RADIANS_PER_TIME_CONSTANT * (1 + 1e-9)
    settings = bldcsim.load_config("paper", motor)
    reach = reachable_speed_rpm(settings, 1.0, motor["load.time"])
    assert reach >= REACH_MARGIN * rated * (1 - 1e-6)
    assert settings.load.torque == pytest.approx(0.5 * settings.control.torque_limit)


def test_29_of_the_40_motors_ramp_their_go():
    """The figure the docs quote: the fixed go vector brings 29 of the seed's 40 rotors to less
    than 1.5 times the hand-over speed."""
    ramped = [controller_params(bldcsim.load_config(
        "paper", motor | {"control.sensorless": True})).startup.go_acceleration > 0.0
        for motor in FAMILY]
    assert sum(ramped) == 29


# Four motors the sliding-mode drive holds: two whose go ramps (12 and 4 poles), two whose fixed
# go suffices (2 and 14 poles).
HELD = {4: True, 21: True, 8: False, 2: False}


@pytest.mark.parametrize("sense", [1.0, -1.0])
@pytest.mark.parametrize("k", list(HELD))
def test_the_sliding_mode_drive_holds_motors_nobody_tuned_it_for(k, sense):
    motor = FAMILY[k]
    base = bldcsim.load_config("paper", motor)
    settings = bldcsim.load_config("paper", motor | method_overrides(base, "smo") | {
        "reference.speed_rpm": sense * motor["reference.speed_rpm"],
        "load.torque": sense * motor["load.torque"], "simulation.log_period": 1e-3})
    assert (controller_params(settings).startup.go_acceleration > 0.0) == HELD[k]
    result = bldcsim.simulate(settings)
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(
        sense * motor["reference.speed_rpm"], rel=0.01)
