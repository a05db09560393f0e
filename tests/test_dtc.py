"""Table I and the hysteresis comparator (paper §III; Theory, "Direct torque control")."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import bldcsim
from bldcsim.build import plant_params
from bldcsim.control.dtc import (
    VECTOR_CODES,
    VECTOR_LEGS,
    legs_from_code,
    sector_from_angle,
    switching_vector,
    torque_hysteresis,
)
from bldcsim.control.position import HALL_TO_SECTOR
from bldcsim.model.faults import NO_OPEN_PHASES
from bldcsim.model.machine import electromagnetic_torque, phase_emf, plant_interval
from bldcsim.model.sensors import hall_state


def test_every_vector_is_two_phase_on_without_shoot_through():
    for code in VECTOR_CODES:
        for leg in range(3):
            assert code[2 * leg : 2 * leg + 2] != "11"
        legs = legs_from_code(code)
        assert sorted(legs) == [-1, 0, 1]
    assert len({tuple(row) for row in VECTOR_LEGS}) == 6


def test_the_classical_reading_would_short_a_leg():
    with pytest.raises(ValueError, match="shorts leg"):
        legs_from_code("110000")


def test_table_i_as_printed():
    # Θ1…Θ6: TI = V2, V3, V4, V5, V6, V1; TD = V5, V6, V1, V2, V3, V4.
    assert [switching_vector(k, True) for k in range(1, 7)] == [2, 3, 4, 5, 6, 1]
    assert [switching_vector(k, False) for k in range(1, 7)] == [5, 6, 1, 2, 3, 4]
    for k in range(1, 7):
        ti, td = switching_vector(k, True), switching_vector(k, False)
        np.testing.assert_array_equal(VECTOR_LEGS[td - 1], -VECTOR_LEGS[ti - 1])


def test_sector_one_is_where_phase_b_is_positive_and_c_negative():
    for degrees in (150.0, 170.0, 209.9):
        assert sector_from_angle(math.radians(degrees)) == 1
    assert sector_from_angle(math.radians(210.0)) == 2
    assert sector_from_angle(math.radians(149.9)) == 6
    assert sector_from_angle(math.radians(30.0)) == 5


@given(st.floats(min_value=-50.0, max_value=50.0))
def test_hall_code_decodes_to_the_true_sector(theta_e):
    # Keep away from the borders, where one float rounding may fall either side.
    offset = (theta_e - 5 * math.pi / 6) % (math.pi / 3)
    if min(offset, math.pi / 3 - offset) < 1e-9:
        return
    assert HALL_TO_SECTOR[hall_state(theta_e)] == sector_from_angle(theta_e)


@pytest.mark.parametrize("sector", range(1, 7))
def test_ti_raises_and_td_lowers_torque_in_every_sector(sector):
    plant = plant_params(bldcsim.load_config("paper"))
    theta_e = math.radians(150.0 + 60.0 * (sector - 1) + 30.0)  # mid-sector
    omega = 1000.0 * math.pi / 30.0
    ti = switching_vector(sector, True)
    legs = tuple(int(v) for v in VECTOR_LEGS[ti - 1])
    current = 2.0
    currents = tuple(current * leg for leg in legs)  # the TI pair carries the current
    state = (*currents, omega, theta_e, 0.0)
    shapes, _ = phase_emf(plant, omega, theta_e)
    torque_0 = electromagnetic_torque(plant.motor.ke, shapes, currents)
    assert torque_0 > 0.0
    for increase, sign in ((True, 1.0), (False, -1.0)):
        vector = switching_vector(sector, increase)
        legs = tuple(int(v) for v in VECTOR_LEGS[vector - 1])
        step = plant_interval(state, legs, plant, 0.0, 1e-6, plant.dc_voltage, NO_OPEN_PHASES)
        shapes_1, _ = phase_emf(plant, step.state[3], step.state[4])
        torque_1 = electromagnetic_torque(plant.motor.ke, shapes_1, step.state[:3])
        assert sign * (torque_1 - torque_0) > 1e-3


def test_hysteresis_has_memory():
    assert torque_hysteresis(False, 0.8, 1.0, 0.1) is True  # below the band: increase
    assert torque_hysteresis(True, 1.2, 1.0, 0.1) is False  # above the band: decrease
    assert torque_hysteresis(True, 1.05, 1.0, 0.1) is True  # inside: hold
    assert torque_hysteresis(False, 0.95, 1.0, 0.1) is False
