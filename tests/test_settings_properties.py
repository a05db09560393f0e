"""Property-based: any valid settings run to a verdict; any invalid value gets one clear line."""

import contextlib
import io
import math
import re

from hypothesis import HealthCheck, event, given
from hypothesis import settings as hypothesis_settings
from hypothesis import strategies as st

import bldcsim
from bldcsim.analysis.verdict import STATUSES
from bldcsim.build import check_buildable
from bldcsim.cli import EXIT_BAD_INPUT, main
from bldcsim.config import ConfigError
from bldcsim.control.parts import names

SETTING_LINE = re.compile(r"^[a-z][a-z0-9_.]*[a-z0-9]: \S")


def _valid_overrides():
    """Values inside every field's documented range, on a short run of the paper preset."""
    return st.fixed_dictionaries({
        "simulation.duration": st.sampled_from([0.02, 0.05]),
        "motor.poles": st.sampled_from([2, 4, 8, 16]),
        "motor.resistance": st.floats(0.05, 5.0),
        "motor.inductance": st.floats(1e-3, 0.05),
        "motor.ke": st.floats(0.02, 1.0),
        "motor.inertia": st.floats(1e-4, 0.05),
        "motor.damping": st.floats(0.0, 0.05),
        "inverter.dc_voltage": st.floats(12.0, 600.0),
        "load.kind": st.sampled_from(["none", "constant", "step", "fan", "locked"]),
        "load.torque": st.floats(-5.0, 5.0),
        "load.time": st.floats(0.0, 0.05),
        "reference.speed_rpm": st.floats(-3000.0, 3000.0),
        "control.sensorless": st.booleans(),
        "control.speed_controller": st.sampled_from(["pi", "mmras"]),
        "sensors.current_noise": st.floats(0.0, 0.1),
        "sensors.seed": st.integers(0, 1000),
        "protection.trip_current": st.one_of(st.none(), st.floats(1.0, 100.0)),
        "inverter.current_limit": st.one_of(st.none(), st.floats(1.0, 100.0)),
        "simulation.initial_angle_deg": st.floats(0.0, 360.0),
    }).map(lambda d: {k: v for k, v in d.items() if v is not None})


@hypothesis_settings(max_examples=30, deadline=None,
                     suppress_health_check=[HealthCheck.too_slow])
@given(overrides=_valid_overrides())
def test_random_valid_settings_end_in_a_verdict_never_an_exception(overrides):
    try:
        settings = bldcsim.load_config("paper", overrides)
        check_buildable(settings)  # what the CLI refuses before a run, naming the setting
    except ConfigError as error:
        assert SETTING_LINE.match(str(error)) and "\n" not in str(error), str(error)
        event("refused before the run")
        return
    result = bldcsim.simulate(settings)
    event(result.status)
    assert result.status in STATUSES
    assert (result.status == "ok") == (result.reason == "")
    assert math.isfinite(result.metrics["simulated_time_s"])


POSITIVE = ["motor.resistance", "motor.inductance", "motor.ke", "motor.inertia",
            "inverter.dc_voltage", "control.control_period", "control.torque_limit",
            "simulation.duration", "simulation.step", "inverter.current_limit",
            "protection.trip_current", "verdict.speed_tolerance_pct", "simulation.max_record_mb"]
CHOICES = ["load.kind", "reference.kind", "control.speed_controller", "sensors.position",
           "motor.backemf"]


VALID_CHOICES = {"none", "step", "ramp", "table", "fan", "hall", "encoder", "locked",
                 "constant", "trapezoidal", "sinusoidal"} | set(names("speed_law"))
"""Every value one of :data:`CHOICES` may take (the speed laws from the parts registry)."""


def _invalid_setting():
    not_positive = st.tuples(st.sampled_from(POSITIVE),
                             st.one_of(st.floats(-1e6, 0.0), st.just("nan"), st.just("-inf")))
    not_a_choice = st.tuples(st.sampled_from(CHOICES),
                             st.text("abcdefghijklmnopqrstuvwxyz", min_size=1, max_size=12)
                             .filter(lambda s: s not in VALID_CHOICES))
    odd_poles = st.tuples(st.just("motor.poles"), st.integers(0, 401).filter(lambda p: p % 2))
    return st.one_of(not_positive, not_a_choice, odd_poles)


@hypothesis_settings(max_examples=40, deadline=None)
@given(setting=_invalid_setting())
def test_random_invalid_values_exit_2_with_one_line_naming_the_setting(setting, tmp_path_factory):
    key, value = setting
    out = tmp_path_factory.mktemp("bad") / "run"
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
        code = main(["run", "--quiet", "--out", str(out), "--set", f"{key}={value}"])
    lines = stderr.getvalue().splitlines()
    assert code == EXIT_BAD_INPUT
    assert len(lines) == 1 and lines[0].startswith(f"bldcsim: error: {key}"), lines
    assert not out.exists()
