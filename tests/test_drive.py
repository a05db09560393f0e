"""The sensored drive end to end, and the wall between controller and plant."""

import ast
import inspect
from pathlib import Path

import pytest
from conftest import SENSORED

import bldcsim
from bldcsim.build import sensor_params
from bldcsim.control.drive import controller_step
from bldcsim.model.faults import active_faults, no_faults
from bldcsim.model.sensors import NO_FRONT_END, measure
from bldcsim.signals import EncoderReading, NoPositionReading

CONTROL = Path(bldcsim.__file__).parent / "control"
ALLOWED_OUTSIDE_CONTROL = {"bldcsim.params", "bldcsim.profiles", "bldcsim.emf_shapes",
                           "bldcsim.signals", "bldcsim.config", "bldcsim.inlining",
                           "bldcsim.c.library", "bldcsim.c.calls", "bldcsim.c.parts",
                           "bldcsim.state_layout",
                           "bldcsim.loads"}  # the start-up's design reads the scenario's load


def test_paper_preset_sensored_pi_meets_its_figures(run_sensored):
    m = run_sensored().metrics
    assert m["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    assert m["torque_ripple_pp_nm"] <= 1.0
    assert m["overshoot_pct"] <= 3.0
    assert m["load_dip_pct"] <= 5.0
    assert 5e3 < m["switching_frequency_hz"] < 2e4


def test_pi_without_anti_windup_overshoots_much_more(run_sensored):
    with_aw = run_sensored(simulation__duration=0.45).metrics["overshoot_pct"]
    without = run_sensored(simulation__duration=0.45, control__anti_windup=False).metrics
    assert without["overshoot_pct"] > 10.0 * with_aw
    assert without["overshoot_pct"] > 20.0


def test_hall_sensors_drive_to_speed(run_sensored):
    m = run_sensored(sensors__position="hall").metrics
    assert m["final_speed_rpm"] == pytest.approx(1500.0, abs=5.0)
    assert m["torque_ripple_pp_nm"] <= 2.0


def test_reverse_and_from_other_angles(run_sensored):
    for angle in (0.0, 95.0, 222.0):
        m = run_sensored(reference__speed_rpm=-1000.0, load__torque=-2.0,
                      simulation__initial_angle_deg=angle, simulation__duration=0.7).metrics
        assert m["final_speed_rpm"] == pytest.approx(-1000.0, abs=3.0)


def test_noise_is_seeded_and_reproducible(run_sensored):
    a = run_sensored(sensors__current_noise=0.05, simulation__duration=0.05)
    b = bldcsim.simulate(bldcsim.load_config("paper", {**SENSORED, "sensors.current_noise": 0.05,
                                                       "simulation.duration": 0.05}))
    c = run_sensored(sensors__current_noise=0.05, simulation__duration=0.05, sensors__seed=1)
    assert a.frame.i_a.equals(b.frame.i_a)
    assert not a.frame.i_a.equals(c.frame.i_a)


def test_controller_step_sees_measurements_and_its_own_state_only():
    names = list(inspect.signature(controller_step.py_func).parameters)
    assert names == ["k", "meas", "params", "tables", "state", "legs_out"]


PLANT_RECORDS = {"PlantParams", "LoadParams", "SensorParams", "SimulationParams"}


def test_control_package_does_not_import_the_plant():
    for path in CONTROL.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    assert not alias.name.startswith("bldcsim.model"), path.name
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{path.name}: relative import"
                module = node.module
                if module.startswith("bldcsim"):
                    assert (module.startswith("bldcsim.control")
                            or module in ALLOWED_OUTSIDE_CONTROL), f"{path.name} imports {module}"
                    imported = {alias.name for alias in node.names}
                    assert not imported & PLANT_RECORDS, f"{path.name} imports {imported}"


def test_a_sensorless_controller_is_handed_no_position_field():
    sensorless = bldcsim.load_config("paper")
    assert sensorless.control.sensorless and sensorless.sensors.position == "encoder"
    state, faults = (0.0, 0.0, 0.0, 10.0, 1.0, 0.0), active_faults(0.0, no_faults())
    reading = measure(state[:3], (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), state[4], 300.0, 1.0,
                      sensor_params(sensorless), faults, 0.0, NO_FRONT_END).position
    assert reading == NoPositionReading() and reading._fields == ()
    sensored = bldcsim.load_config("paper", {"control.sensorless": False})
    reading = measure(state[:3], (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), state[4], 300.0, 1.0,
                      sensor_params(sensored), faults, 0.0, NO_FRONT_END).position
    assert reading == EncoderReading(1.0)


@pytest.mark.parametrize("position", ["encoder", "hall"])
def test_sensored_multi_pole_motor_reaches_rated_speed(position):
    # 16 poles at 5170 rpm: the electrical angle turns 8x faster than the shaft.
    m = bldcsim.simulate(bldcsim.load_config("maxon_ec45_flat_24v", {
        "control.sensorless": False, "sensors.position": position})).metrics
    assert m["final_speed_rpm"] == pytest.approx(5170.0, rel=0.005)


def test_mmras_sensored_from_a_running_rotor_and_a_small_step(run_sensored):
    running = run_sensored(control__speed_controller="mmras", simulation__initial_speed_rpm=1000.0,
                           reference__initial_speed_rpm=1000.0, simulation__duration=0.6,
                           load__kind="none")
    speed = running.frame.speed_rpm
    assert speed.min() > 990.0  # the reference model starts from the rotor's speed
    assert running.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    small = run_sensored(control__speed_controller="mmras", simulation__initial_speed_rpm=1490.0,
                         reference__initial_speed_rpm=1490.0, simulation__duration=0.6,
                         load__kind="none")
    assert small.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    assert small.frame.speed_rpm.max() < 1520.0
