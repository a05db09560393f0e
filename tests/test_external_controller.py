"""A Python speed law or commutation stage in the compiled loop (``simulate(controller=)``)."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

import bldcsim
from bldcsim.build import controller_params
from bldcsim.config import ConfigError
from bldcsim.control.dtc import VECTOR_LEGS, sector_from_angle, switching_vector
from bldcsim.control.six_step import (
    COMPLEMENTARY,
    Ints,
    commutation_share,
    held_pair,
    new_six_step_state,
)
from bldcsim.control.torque import torque_estimate


def _example(name: str):
    """A module of ``examples/`` (the test keeps the example working)."""
    path = Path(__file__).parents[1] / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


PythonPI = _example("python_pi").PythonPI


class PythonDTC:
    """Table I and the torque hysteresis (paper §III) in Python, on the source's angle."""

    action = "switch_states"

    def __init__(self, band, motor):
        self.band, self.motor = band, motor
        self.increasing = True

    def reset(self, info):
        self.increasing = True

    def step(self, x):
        m = self.motor
        torque = torque_estimate(x.theta_e_rad, x.currents_a, m.ke, m.shape_kind,
                                 m.half_ramp_rad)
        if torque < x.torque_reference_nm - self.band:
            self.increasing = True
        elif torque > x.torque_reference_nm + self.band:
            self.increasing = False
        return switching_vector(sector_from_angle(x.theta_e_rad), self.increasing)


def test_a_python_pi_reproduces_the_compiled_pi_of_the_paper_preset():
    # The sensorless paper drive from standstill through its load step: the Python law is
    # asked at the same instants with the same estimates, and restarted where the drive
    # restarts its speed loop (the hand-over).
    settings = bldcsim.load_config("paper")
    compiled = bldcsim.simulate(settings)
    events = []

    class Listening(PythonPI):
        def reset(self, info):
            events.append(info["event"])
            super().reset(info)

    pi = Listening(controller_params(settings).speed_law)
    python = bldcsim.simulate(settings, controller=pi)
    assert compiled.status == python.status == "ok"
    assert events[0] == "power_up" and "restart" in events
    assert pi.calls == 1148  # the speed law asked once a 1 ms period from the hand-over on
    np.testing.assert_allclose(python.frame.speed_rpm, compiled.frame.speed_rpm, rtol=1e-6,
                               atol=1e-9)
    np.testing.assert_allclose(python.frame.torque_ref, compiled.frame.torque_ref, rtol=1e-6,
                               atol=1e-9)


def test_a_python_dtc_reproduces_the_compiled_commutation_stage():
    settings = bldcsim.load_config("paper", {"control.sensorless": False,
                                             "simulation.duration": 0.6,
                                             "load.time": 0.3})
    compiled = bldcsim.simulate(settings)
    motor = controller_params(settings).commutation
    python = bldcsim.simulate(settings, controller=PythonDTC(settings.control.torque_band,
                                                             motor))
    assert compiled.status == python.status == "ok"
    np.testing.assert_array_equal(python.frame.vector, compiled.frame.vector)
    np.testing.assert_allclose(python.frame.speed_rpm, compiled.frame.speed_rpm, rtol=1e-6,
                               atol=1e-9)


class PythonCurrentPI:
    """The six-step stage's current PI (:mod:`bldcsim.control.six_step`) in Python, giving the
    signed duty of the pair that motors in the sense of rotation."""

    action = "duty"

    def __init__(self, six):
        self.six = six
        self.integral = 0.0
        self.ahead = new_six_step_state()  # the six-step stage's record of a commutation ahead

    def reset(self, info):
        self.integral = 0.0

    def step(self, x):
        six, speed, torque_ref = self.six, x.speed_rad_s, x.torque_reference_nm
        if speed > 0.0 or speed < 0.0:
            sense = 1.0 if speed > 0.0 else -1.0
        else:
            sense = 1.0 if torque_ref >= 0.0 else -1.0
        # The pair the stage drives: the sector of the angle, or the next one if it commutated
        # there ahead of the angle within the last period (its predicted instant).
        _, sector, up, down, ahead = held_pair(self.ahead, x.theta_e_rad, sense,
                                               six.advance_rad)
        share = 1.0 if ahead else commutation_share(x.theta_e_rad, six.advance_rad, sense,
                                                    speed * six.pole_pairs, six.period)
        if share < 1.0:
            ahead_sector = sector % 6 + 1 if sense > 0.0 else (sector + 4) % 6 + 1
            self.ahead.ints[Ints.AHEAD_SECTOR] = ahead_sector
            self.ahead.ints[Ints.AHEAD_SENSE] = int(sense)
        motoring = sense * torque_ref
        if six.mode != COMPLEMENTARY:
            motoring = max(motoring, 0.0)
        error = motoring / (2.0 * six.ke) - 0.5 * (x.currents_a[up] - x.currents_a[down])
        duty = (six.kp * error + self.integral) / six.dc_voltage
        if (duty < 1.0 or error < 0.0) and (duty > 0.0 or error > 0.0):
            self.integral += six.ki * error * six.period
        return sense * min(max(duty, 0.0), 1.0)


@pytest.mark.parametrize("mode", ["high_side", "complementary"])
def test_a_python_current_loop_through_the_duty_reproduces_the_six_step_stage(mode):
    settings = bldcsim.load_config("paper", {
        "control.sensorless": False, "sensors.position": "hall",
        "control.commutation": "six_step", "control.pwm.frequency": 20e3,
        "control.control_period": 50e-6, "control.pwm.mode": mode,
        "simulation.duration": 0.6, "load.time": 0.3})
    compiled = bldcsim.simulate(settings)
    six = controller_params(settings).commutation
    python = bldcsim.simulate(settings, controller=PythonCurrentPI(six))
    assert compiled.status == python.status == "ok"
    np.testing.assert_array_equal(python.frame.vector, compiled.frame.vector)
    np.testing.assert_allclose(python.frame.speed_rpm, compiled.frame.speed_rpm, rtol=1e-6,
                               atol=1e-9)
    np.testing.assert_allclose(python.frame.i_a, compiled.frame.i_a, rtol=1e-6, atol=1e-9)


def test_the_open_vector_lets_the_currents_decay():
    class Pulse:
        action = "switch_states"

        def reset(self, info):
            pass

        def step(self, x):
            return 1 if x.currents_a[0] < 5.0 and not self.done else 0

        done = False

    pulse = Pulse()
    settings = bldcsim.load_config("paper", {"control.sensorless": False,
                                             "simulation.duration": 0.01})
    result = bldcsim.simulate(settings, controller=pulse)
    frame = result.frame
    on = frame.vector.to_numpy() == 1
    assert on.any() and (frame.vector.to_numpy() == 0).any()
    # V1 is a+ c−: the current enters phase a and leaves by phase c; b carries none.
    assert tuple(VECTOR_LEGS[0]) == (1, 0, -1)
    assert np.abs(frame.i_b).max() < 1e-9
    assert frame.i_a.max() > 4.0


def test_bad_controllers_are_refused_with_the_reason():
    settings = bldcsim.load_config("paper", {"simulation.duration": 0.01})

    class NoAction:
        def reset(self, info):
            pass

        def step(self, x):
            return 0.0

    with pytest.raises(ConfigError, match="action"):
        bldcsim.simulate(settings, controller=NoAction())

    class NoStep:
        action = "torque_reference"

        def reset(self, info):
            pass

    with pytest.raises(ConfigError, match="step"):
        bldcsim.simulate(settings, controller=NoStep())

    class NoSettling(NoAction):
        action = "torque_reference"

    with pytest.raises(ConfigError, match="verdict.settling_time"):
        bldcsim.simulate(settings, controller=NoSettling())


def test_an_action_that_is_not_one_stops_the_run_with_the_reason():
    class NotAVector:
        action = "switch_states"

        def reset(self, info):
            pass

        def step(self, x):
            return 9

    settings = bldcsim.load_config("paper", {"control.sensorless": False,
                                             "simulation.duration": 0.01})
    with pytest.raises(ValueError, match="not a voltage vector"):
        bldcsim.simulate(settings, controller=NotAVector())

    class TooMuchDuty(NotAVector):
        action = "duty"

        def step(self, x):
            return 1.5

    six_step = bldcsim.load_config("paper", {
        "control.sensorless": False, "control.commutation": "six_step",
        "control.pwm.frequency": 20e3, "control.control_period": 50e-6,
        "simulation.duration": 0.01})
    with pytest.raises(ValueError, match="duty 1.5"):
        bldcsim.simulate(six_step, controller=TooMuchDuty())

    class NaNTorque(PythonPI):
        def step(self, x):
            return math.nan

    law = controller_params(settings).speed_law
    with pytest.raises(ValueError, match="torque reference nan"):
        bldcsim.simulate(settings, controller=NaNTorque(law))


def test_external_in_the_settings_without_a_controller_is_a_config_error():
    for setting in ("control.speed_controller", "control.commutation"):
        settings = bldcsim.load_config("paper", {setting: "external"})
        with pytest.raises(ConfigError, match=setting.replace(".", r"\.")):
            bldcsim.simulate(settings)
