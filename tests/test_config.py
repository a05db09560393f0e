"""Tests of bldcsim.config: presets, overrides, validation messages, resolved TOML."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError

from bldcsim.config import ConfigError, Settings, whole_ratio
from bldcsim.files import write_text_atomic
from bldcsim.scenarios import load_config, parse_set_options, preset_names, settings_to_toml


def write(path: Path, text: str) -> str:
    """Write ``text`` to ``path`` and return the path as a string."""
    path.write_text(text, encoding="utf-8")
    return str(path)


def config_error(*args: object) -> str:
    """Return the message of the ConfigError that ``load_config(*args)`` raises."""
    with pytest.raises(ConfigError) as info:
        load_config(*args)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_paper_preset_has_table2_values() -> None:
    s = load_config("paper")
    assert s.name == "paper"
    m = s.motor
    assert (m.poles, m.resistance, m.inductance, m.mutual_inductance) == (2, 0.4, 0.013, 0.0)
    assert (m.ke, m.inertia, m.damping, m.rated_speed_rpm) == (0.4, 0.004, 0.002, 1500.0)
    assert (m.backemf, m.flat_top_deg) == ("trapezoidal", 120.0)
    assert s.inverter.dc_voltage == 300.0
    assert (s.reference.kind, s.reference.initial_speed_rpm) == ("step", 0.0)
    assert (s.reference.speed_rpm, s.reference.time) == (1500.0, 0.0)
    assert (s.load.kind, s.load.initial_torque, s.load.torque, s.load.time) == (
        "step",
        0.0,
        3.0,
        1.0,
    )
    c = s.control
    assert (c.control_period, c.speed_period, c.torque_band, c.torque_limit) == (
        20e-6,
        1e-3,
        0.1,
        8.0,
    )
    assert c.sensorless and s.sensors.position == "encoder"
    assert s.cases == ["pi", "mmras"]
    assert c.pi.kp is None and c.pi.ki is None
    assert (s.simulation.duration, s.simulation.step, s.simulation.log_period) == (1.5, None, 20e-6)


def test_defaults_are_the_paper_motor_sensored() -> None:
    paper = load_config()
    assert paper.motor == Settings().motor and paper.inverter == Settings().inverter
    assert not Settings().control.sensorless and Settings().cases == []
    assert Settings().name == "custom"


def test_preset_names_lists_paper() -> None:
    assert "paper" in preset_names()
    assert preset_names() == sorted(preset_names())


def test_round_trip_through_resolved_toml(tmp_path: Path) -> None:
    s = load_config(
        "paper",
        {
            "name": "trip",
            "load.kind": "table",
            "load.table_time": [0.0, 0.25, 1.0],
            "load.table_torque": [0.0, 1.5, -2.0],
            "load.fan_speed_rpm": 900.0,
            "control.pi.kp": 0.35,
            "sensors.position": "hall",
        },
    )
    path = tmp_path / "config.toml"
    write_text_atomic(path, settings_to_toml(s))
    assert load_config(path) == s
    assert load_config(str(path)) == s


def test_resolved_toml_has_every_default_but_no_none() -> None:
    text = settings_to_toml(load_config())
    assert "ramp_duration = 0.1" in text and "anti_windup = true" in text
    assert "[control.pi]" in text
    assert "\nkp =" not in text and "fan_speed_rpm" not in text  # (None: left out)


def test_overrides_by_dotted_path_parse_strings() -> None:
    s = load_config(
        "paper",
        {
            "motor.inertia": "0.008",
            "control.sensorless": "true",
            "sensors.position": "hall",
            "reference.table_time": "[0, 1]",
            "reference.table_speed_rpm": "[0, 1000]",
            "control.pi.bandwidth": 30,
            "motor.backemf": '"sinusoidal"',
        },
    )
    assert s.motor.inertia == 0.008
    assert s.control.sensorless is True
    assert s.sensors.position == "hall"
    assert s.reference.table_time == [0.0, 1.0]
    assert s.reference.table_speed_rpm == [0.0, 1000.0]
    assert s.control.pi.bandwidth == 30.0
    assert s.motor.backemf == "sinusoidal"
    assert s.motor.resistance == 0.4


def test_override_creates_sections_missing_from_file(tmp_path: Path) -> None:
    path = write(tmp_path / "mini.toml", 'name = "mini"\n')
    s = load_config(path, {"control.pi.ki": "12.5"})
    assert (s.name, s.control.pi.ki, s.motor.inductance) == ("mini", 12.5, 0.013)


def test_parse_set_options() -> None:
    items = ["motor.inertia=0.008", " sensors.position = hall", "name=a=b"]
    overrides = parse_set_options(items)
    assert overrides == {"motor.inertia": "0.008", "sensors.position": "hall", "name": "a=b"}
    s = load_config("paper", overrides)
    assert (s.motor.inertia, s.sensors.position, s.name) == (0.008, "hall", "a=b")


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("motor.inertia", "--set 'motor.inertia': expected key=value"),
        ("=3", "--set '=3': empty key"),
    ],
)
def test_bad_set_options(item: str, message: str) -> None:
    with pytest.raises(ConfigError, match="^" + message.replace("(", r"\(") + "$"):
        parse_set_options(["motor.poles=2", item])


@pytest.mark.parametrize(
    ("setting", "value", "expected"),
    [
        ("motor.resistance", -0.4, "motor.resistance: must be > 0 (got -0.4)"),
        ("motor.resistance", 0, "motor.resistance: must be > 0 (got 0)"),
        ("motor.inductance", 0.0, "motor.inductance: must be > 0"),
        ("motor.inductance", -1e-3, "motor.inductance: must be > 0"),
        ("motor.inertia", 0.0, "motor.inertia: must be > 0"),
        ("motor.inertia", "-0.004", "motor.inertia: must be > 0"),
        ("inverter.dc_voltage", 0, "inverter.dc_voltage: must be > 0"),
        ("inverter.dc_voltage", -300.0, "inverter.dc_voltage: must be > 0"),
        ("motor.poles", 3, "motor.poles: must be even (got 3)"),
        ("motor.poles", 0, "motor.poles: must be >= 2"),
        ("motor.poles", 2.0, "motor.poles: must be a valid integer"),
        ("motor.resistance", math.nan, "motor.resistance: must be a finite number"),
        ("motor.resistance", "nan", "motor.resistance: must be a finite number"),
        ("motor.inertia", "inf", "motor.inertia: must be a finite number (got inf)"),
        ("control.pi.kp", "-inf", "control.pi.kp: must be a finite number"),
        ("motor.resistance", "abc", "motor.resistance: must be a valid number (got 'abc')"),
        ("control.sensorless", "yes", "control.sensorless: must be a valid boolean"),
        ("sensors.position", "hal", "sensors.position: must be 'encoder', 'hall' or 'none'"),
        ("motor.flat_top_deg", 180, "motor.flat_top_deg: must be < 180"),
        ("motor", 3, "motor: must be a table (got 3)"),
        ("load.table_time", [0, "a"], "load.table_time.1: must be a valid number"),
    ],
)
def test_bad_value_override(setting: str, value: object, expected: str) -> None:
    assert config_error("paper", {setting: value}).startswith(expected)


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (
            {"motor.resistence": 1.0},
            "motor.resistence: unknown setting (did you mean 'resistance'?)",
        ),
        ({"motr.inertia": 1.0}, "motr: unknown setting (did you mean 'motor'?)"),
        ({"control.pi.bandwith": 1.0}, "control.pi.bandwith: unknown setting (did you mean"),
        ({"motor.ke.x": 1.0}, "motor.ke.x: unknown setting (motor.ke has no sub-settings)"),
        ({"zzz": 1.0}, "zzz: unknown setting"),
    ],
)
def test_unknown_override(overrides: dict[str, object], expected: str) -> None:
    assert config_error("paper", overrides).startswith(expected)


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ("[motor]\nresistance = -0.4\n", "motor.resistance: must be > 0 (got -0.4)"),
        ("[motor]\ninertia = 0\n", "motor.inertia: must be > 0"),
        ("[motor]\npoles = 5\n", "motor.poles: must be even (got 5)"),
        ("[motor]\nresistance = nan\n", "motor.resistance: must be a finite number (got nan)"),
        ("[inverter]\ndc_voltage = inf\n", "inverter.dc_voltage: must be a finite number"),
        ("[motor]\nresistence = 0.4\n", "motor.resistence: unknown setting (did you mean"),
        ("[motr]\nresistance = 0.4\n", "motr: unknown setting (did you mean 'motor'?)"),
        ('[motor]\nresistance = "abc"\n', "motor.resistance: must be a valid number (got 'abc')"),
        ('[motor]\nresistance = "0.4"\n', "motor.resistance: must be a valid number"),
        ("motor = 1\n", "motor: must be a table"),
    ],
)
def test_bad_file(tmp_path: Path, body: str, expected: str) -> None:
    assert config_error(write(tmp_path / "bad.toml", body)).startswith(expected)


def test_toml_syntax_error_names_file_and_line(tmp_path: Path) -> None:
    path = write(tmp_path / "broken.toml", "[motor]\nresistance = 0.4\ninertia 0.004\n")
    message = config_error(path)
    assert message.startswith(f"file {path!r}: TOML syntax error at line 3")


def test_unknown_preset() -> None:
    assert config_error("papr") == (
        f"scenario 'papr': unknown preset (known: {', '.join(preset_names())})"
    )
    assert "maxon_ec45_flat_24v, maxon_ec4pole32_48v" in config_error("papr")


def test_missing_file(tmp_path: Path) -> None:
    path = str(tmp_path / "x.toml")
    assert config_error(path) == f"file {path!r}: not found"
    assert config_error("x.toml") == "file 'x.toml': not found"


def test_folder_is_not_a_file(tmp_path: Path) -> None:
    assert config_error(tmp_path).startswith(f"file {str(tmp_path)!r}: cannot read")


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (
            {"control.speed_period": 1.01e-3},
            "control.speed_period: must be a whole number of control.control_period "
            "(0.00101 / 2e-05 = 50.5)",
        ),
        ({"simulation.duration": 5e-4}, "simulation.duration: must be >= control.speed_period"),
        ({"inverter.dead_time": 20e-6}, "inverter.dead_time: must be < control.control_period"),
        ({"motor.mutual_inductance": 0.013}, "motor.mutual_inductance: must be < motor.inductance"),
    ],
)
def test_cross_field_checks(overrides: dict[str, object], expected: str) -> None:
    assert config_error("paper", overrides).startswith(expected)


def test_whole_multiples_within_tolerance_pass() -> None:
    s = load_config("paper", {"control.speed_period": 0.1e-3 * 3})
    assert s.control.speed_period == pytest.approx(3e-4, rel=1e-12)
    assert whole_ratio(1e-3, 20e-6, "a", "b") == 50
    assert whole_ratio(0.3, 0.1, "a", "b") == 3


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (
            {"load.kind": "table", "load.table_time": [0, 1, 2], "load.table_torque": [0, 1]},
            "load.table_torque: must have as many entries as load.table_time (got 2 vs 3)",
        ),
        (
            {"load.kind": "fan", "load.torque": -3.0},
            "load.torque: must be >= 0 for a fan load (got -3)",
        ),
        (
            {"reference.table_time": [0, 1], "reference.table_speed_rpm": [0]},
            "reference.table_speed_rpm: must have as many entries as reference.table_time",
        ),
        (
            {"load.kind": "table", "load.table_time": [0], "load.table_torque": [1]},
            "load.table_time: kind 'table' needs at least 2 points (got 1)",
        ),
        ({"reference.kind": "table"}, "reference.table_time: kind 'table' needs at least 2"),
        (
            {"load.kind": "table", "load.table_time": [0, 1, 1], "load.table_torque": [0, 1, 2]},
            "load.table_time: must be strictly increasing",
        ),
    ],
)
def test_bad_tables(overrides: dict[str, object], expected: str) -> None:
    assert config_error("paper", overrides).startswith(expected)


def test_settings_are_frozen() -> None:
    s = load_config()
    with pytest.raises(ValidationError):
        s.motor.resistance = 1.0  # type: ignore[misc]


def test_write_text_atomic_replaces_and_leaves_no_temp(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    write_text_atomic(path, "old")
    write_text_atomic(str(path), "new ü\n")
    assert path.read_text(encoding="utf-8") == "new ü\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_write_text_atomic_keeps_old_file_on_failure(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    write_text_atomic(path, "old")
    with pytest.raises(UnicodeEncodeError):
        write_text_atomic(path, "bad \udc80")
    assert path.read_text(encoding="utf-8") == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


positive = st.floats(min_value=0.0, exclude_min=True, allow_nan=False, allow_infinity=False)


@given(resistance=positive)
def test_any_positive_finite_resistance_round_trips(
    resistance: float, tmp_path_factory: pytest.TempPathFactory
) -> None:
    s = load_config("paper", {"motor.resistance": repr(resistance)})
    assert s.motor.resistance == resistance
    path = tmp_path_factory.mktemp("rt") / "config.toml"
    write_text_atomic(path, settings_to_toml(s))
    assert load_config(path) == s


@given(resistance=st.floats(max_value=0.0, allow_nan=False) | st.just(math.nan))
def test_any_non_positive_resistance_is_rejected(resistance: float) -> None:
    assert config_error("paper", {"motor.resistance": resistance}).startswith("motor.resistance: ")
