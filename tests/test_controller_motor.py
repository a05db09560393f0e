"""``[control.motor]``: each field reaches the controller and no plant, each plant change the
plant and not the controller."""

import numpy as np
import pytest

import bldcsim
from bldcsim.build import controller_params, controller_tables, plant_params
from bldcsim.config import PLANT_ONLY_MOTOR_FIELDS, ControllerMotorSettings, MotorSettings

# A valid value other than the paper's for every field of the controller's model.
CHANGED = {"poles": 4, "resistance": 0.6, "inductance": 0.02, "mutual_inductance": 0.002,
           "ke": 0.44, "inertia": 0.008, "damping": 0.004, "friction_torque": 0.01,
           "backemf": "sinusoidal",
           "flat_top_deg": 100.0, "winding": "delta", "rated_speed_rpm": 1800.0}
SENSORLESS = {"control.sensorless": True}


def _controller(settings):
    return controller_params(settings), controller_tables(settings)


def _same_controller(a, b) -> bool:
    (params_a, tables_a), (params_b, tables_b) = a, b
    return params_a == params_b and all(
        np.array_equal(x, y) for x, y in zip(tables_a, tables_b, strict=True))


def test_the_model_has_every_motor_field_but_the_plant_only_ones():
    assert set(ControllerMotorSettings.model_fields) == (
        set(MotorSettings.model_fields) - set(PLANT_ONLY_MOTOR_FIELDS))
    assert set(CHANGED) == set(ControllerMotorSettings.model_fields)


@pytest.mark.parametrize("field", sorted(CHANGED))
def test_a_controller_model_field_reaches_the_controller_only(field):
    paper = bldcsim.load_config("paper", SENSORLESS)
    assert getattr(paper.motor, field) != CHANGED[field]
    modelled = bldcsim.load_config("paper", SENSORLESS | {f"control.motor.{field}":
                                                          CHANGED[field]})
    assert not _same_controller(_controller(modelled), _controller(paper))
    assert plant_params(modelled) == plant_params(paper)


@pytest.mark.parametrize("field", sorted(CHANGED))
def test_a_plant_change_with_the_model_held_reaches_the_plant_only(field):
    paper = bldcsim.load_config("paper", SENSORLESS)
    held = bldcsim.load_config("paper", SENSORLESS | {
        f"motor.{field}": CHANGED[field],
        f"control.motor.{field}": getattr(paper.motor, field)})
    assert _same_controller(_controller(held), _controller(paper))
    if field == "rated_speed_rpm":  # a datasheet figure the plant's equations do not hold
        assert plant_params(held) == plant_params(paper)
    else:
        assert plant_params(held) != plant_params(paper)


def test_saturation_is_the_plants_alone():
    paper = bldcsim.load_config("paper", SENSORLESS)
    saturating = bldcsim.load_config("paper", SENSORLESS | {
        "motor.saturation.kind": "current", "motor.saturation.knee_current": 5.0,
        "motor.saturation.saturated_inductance": 0.008})
    assert _same_controller(_controller(saturating), _controller(paper))
    assert plant_params(saturating).knee_current == 5.0
