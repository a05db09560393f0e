"""``[motor.datasheet]``: a motor from its maker's values, converted, checked, and simulated
against them.

What the conversion uses and what it does not: the model's R, L, Ke, J and poles come from the
terminal resistance and inductance, the speed constant (else the torque constant), the rotor's
inertia and the pole pairs, and its friction from the no-load current (``k_M·I₀``). The no-load
current therefore comes back by construction (a calibration: the tests below show the simulated
one sits where the friction puts it); the printed no-load speed and the speed–torque gradient
are never read, so the simulated ones are independent checks of the model against the sheet.
"""

import functools
import math
import warnings

import numpy as np
import pandas as pd
import pytest

import bldcsim
from bldcsim.characteristic import characteristic, gradient_rpm_per_nm, ideal_motor
from bldcsim.cli import main
from bldcsim.config import ConfigError, DatasheetWarning
from bldcsim.scenarios import preset_names, settings_to_toml

# maxon EC 45 flat 50 W, 24 V (Theory, "From a datasheet to the model"): the values as the
# catalog gives them.
EC45_FLAT = {"terminal_resistance": 0.942, "terminal_inductance": 0.363e-3,
             "speed_constant_rpm_per_v": 265.0, "torque_constant": 0.0360,
             "rotor_inertia": 1.35e-5, "pole_pairs": 8, "nominal_voltage": 24.0,
             "no_load_speed_rpm": 6250.0, "no_load_current": 0.238}


def _motor(sheet, **motor):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DatasheetWarning)
        return bldcsim.load_config("paper", {"motor": {"datasheet": sheet, **motor}}).motor


def test_terminal_values_become_the_star_equivalents_phase():
    motor = _motor(EC45_FLAT)
    k_m = 30.0 / (math.pi * 265.0)  # the speed constant's torque constant, 36.04 mN·m/A
    assert motor.poles == 16
    assert motor.resistance == pytest.approx(0.471)
    assert motor.inductance == pytest.approx(0.1815e-3) and motor.mutual_inductance == 0.0
    assert motor.ke == pytest.approx(k_m / 2.0)
    assert motor.inertia == 1.35e-5
    assert motor.friction_torque == pytest.approx(k_m * 0.238) and motor.damping == 0.0
    # Two phases in series give back the maker's figures: its speed-torque gradient,
    # 6.92 rpm/mN·m, and its no-load speed from k_n·(U − R_tt·I₀) within 1 %.
    r_tt, k_pair = 2.0 * motor.resistance, 2.0 * motor.ke
    assert 30.0 / math.pi * r_tt / k_pair**2 / 1e3 == pytest.approx(6.92, rel=3e-3)
    no_load = 30.0 / (math.pi * k_pair) * (24.0 - r_tt * 0.238)
    assert no_load == pytest.approx(6250.0, rel=0.01)


def test_viscous_friction_gives_the_no_load_currents_torque_at_the_no_load_speed():
    motor = _motor({**EC45_FLAT, "friction": "viscous"})
    assert motor.friction_torque == 0.0
    assert motor.damping * 6250.0 * math.pi / 30.0 == pytest.approx(
        30.0 / (math.pi * 265.0) * 0.238)


def test_speed_and_torque_constants_ten_percent_apart_warn_naming_both():
    with pytest.warns(DatasheetWarning) as caught:
        bldcsim.load_config("paper", {"motor": {"datasheet": {**EC45_FLAT,
                                                              "torque_constant": 0.0396}}})
    message = str(caught[0].message)
    assert "speed_constant_rpm_per_v" in message and "torque_constant" in message
    assert "9.0 % apart" in message


def test_constants_in_different_conventions_are_an_error():
    # A torque constant given per phase (half the pair's) against the speed constant.
    with pytest.raises(ConfigError, match=r"speed_constant_rpm_per_v.*torque_constant.*"
                                          r"another convention"):
        bldcsim.load_config("paper", {"motor": {"datasheet": {**EC45_FLAT,
                                                              "torque_constant": 0.018}}})


def test_a_no_load_speed_the_constants_do_not_give_warns():
    with pytest.warns(DatasheetWarning, match="no_load_speed_rpm"):
        bldcsim.load_config("paper", {"motor": {"datasheet": {**EC45_FLAT,
                                                              "no_load_speed_rpm": 6600.0}}})


def test_missing_values_are_one_line_naming_them(capsys):
    sheet = {k: v for k, v in EC45_FLAT.items() if k != "terminal_resistance"}
    with pytest.raises(ConfigError, match=r"^motor\.datasheet\.terminal_resistance"):
        bldcsim.load_config("paper", {"motor": {"datasheet": sheet}})
    neither = {k: v for k, v in EC45_FLAT.items()
               if k not in ("speed_constant_rpm_per_v", "torque_constant")}
    with pytest.raises(ConfigError, match="speed_constant_rpm_per_v or torque_constant"):
        bldcsim.load_config("paper", {"motor": {"datasheet": neither}})
    code = main(["run", "maxon_ec45_flat_24v", "--set", "motor.datasheet.pole_pairs=0"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "motor.datasheet.pole_pairs" in err


def test_a_field_beside_the_datasheet_replaces_its_value_and_says_so():
    with pytest.warns(DatasheetWarning, match="motor.inertia = 3e-05 replaces"):
        motor = bldcsim.load_config("paper", {"motor": {"datasheet": EC45_FLAT,
                                                        "inertia": 3e-5}}).motor
    assert motor.inertia == 3e-5 and motor.resistance == pytest.approx(0.471)


def test_the_resolved_settings_reload_equal_and_quietly(tmp_path):
    settings = bldcsim.load_config("maxon_ec45_flat_24v")
    path = tmp_path / "config.toml"
    path.write_text(settings_to_toml(settings))
    with warnings.catch_warnings():
        warnings.simplefilter("error", DatasheetWarning)
        again = bldcsim.load_config(str(path))
    assert again == settings
    assert "resistance = 0.471" in path.read_text()


LIBRARY = [name for name in preset_names()
           if bldcsim.load_config(name).motor.datasheet is not None]


def test_the_library_holds_six_motors_across_sizes_and_pole_counts():
    sheets = [bldcsim.load_config(name).motor.datasheet for name in LIBRARY]
    assert len(sheets) >= 6
    assert {sheet.pole_pairs for sheet in sheets} >= {1, 2, 8, 12, 21}


# The library as simulated at its nominal voltage, the no-load current's torque as Coulomb
# friction: the no-load speed (rpm) and supply current (A), ω_e·L_s/R at the rated speed, and
# the speed–torque gradient up to the rated torque over the datasheet line's R_tt/k_M².
LIBRARY_FIGURES = {
    "maxon_ec13_12v": (27068.0, 0.0904, 0.03, 1.01),
    "maxon_ecmax22_12v": (12366.0, 0.2258, 0.05, 1.02),
    "faulhaber_3564b_48v": (12247.0, 0.1089, 0.17, 1.08),
    "maxon_ec4pole32_48v": (6455.0, 0.1488, 0.35, 1.18),
    "maxon_ec45_flat_24v": (6227.0, 0.2353, 1.67, 1.88),
    "maxon_ec90_flat_48v": (1954.0, 0.2756, 2.66, 2.42),
    "maxon_ec87_flat_uav_24v": (3484.0, 0.8875, 2.68, 2.39),
}
RPM_QUOTED, AMPERE_QUOTED, RATIO_QUOTED = 0.6, 6e-5, 0.006
"""Tolerances of a figure quoted to the rpm, to 0.1 mA and to two decimals (half the last digit,
and a little more)."""


def _coulomb(preset: str):
    return bldcsim.load_config(preset, {"motor.datasheet.friction": "coulomb"})


@functools.cache
def _no_load_point(preset: str) -> pd.Series:
    """Sensored six-step at full duty on the nominal voltage, no load (bldcsim motor's first
    point)."""
    return characteristic(_coulomb(preset), np.array([0.0])).iloc[0]


def test_every_library_motor_has_its_figures():
    assert sorted(LIBRARY_FIGURES) == sorted(LIBRARY)


@pytest.mark.parametrize("preset", LIBRARY)
def test_the_no_load_speed_is_an_independent_check_of_the_datasheet(preset):
    # The conversion never reads the printed no-load speed: the model's speed at no load, from
    # its Ke (the speed constant) less what R and the friction take, meets the maker's within
    # 1 % on every motor.
    sheet = _coulomb(preset).motor.datasheet
    assert _coulomb(preset).inverter.dc_voltage == sheet.nominal_voltage
    speed = _no_load_point(preset).speed_rpm
    assert speed == pytest.approx(sheet.no_load_speed_rpm, rel=0.01)
    assert speed == pytest.approx(LIBRARY_FIGURES[preset][0], abs=RPM_QUOTED)


@pytest.mark.parametrize("preset", LIBRARY)
def test_the_no_load_current_is_the_calibration_of_the_friction(preset):
    # Not a check of the model: the friction is set to k_M·I₀, so the ideal motor draws the
    # datasheet's I₀ exactly at no load, and the simulated current differs from it only by what
    # six-step adds (within 1.5 %: the commutation's ripple and late current rise).
    settings = _coulomb(preset)
    sheet = settings.motor.datasheet
    assert ideal_motor(settings).no_load_current == pytest.approx(sheet.no_load_current,
                                                                  rel=1e-9)
    current = _no_load_point(preset).current_a
    assert current == pytest.approx(sheet.no_load_current, rel=0.015)
    assert current == pytest.approx(LIBRARY_FIGURES[preset][1], abs=AMPERE_QUOTED)


def _omega_l_over_r_at_rated_speed(preset: str) -> float:
    """``ω_e·L_s/R`` at the preset motor's rated speed."""
    m = bldcsim.load_config(preset).motor
    return m.poles / 2 * m.rated_speed_rpm * math.pi / 30.0 * m.inductance / m.resistance


KEEPING_UP = [name for name in LIBRARY if _omega_l_over_r_at_rated_speed(name) < 0.3]


def test_three_library_motors_have_a_winding_that_keeps_up():
    assert KEEPING_UP == ["faulhaber_3564b_48v", "maxon_ec13_12v", "maxon_ecmax22_12v"]
    for preset in LIBRARY:
        assert _omega_l_over_r_at_rated_speed(preset) == pytest.approx(
            LIBRARY_FIGURES[preset][2], abs=RATIO_QUOTED)


@pytest.mark.parametrize("preset", LIBRARY)
def test_the_gradient_against_the_datasheets_line(preset):
    # An independent check too: the speed falls with the load, up to the rated torque (twice
    # the scenario's load step), as the datasheet's line R_tt/k_M² says within 10 % where
    # w_e*L/R at the rated speed is below 0.3, and up to 2.4 times faster where it is large
    # (the current of the pair that takes over rises late in each sector).
    settings = _coulomb(preset)
    table = characteristic(settings, np.linspace(0.0, 2.0 * settings.load.torque, 3))
    ratio = gradient_rpm_per_nm(table) / ideal_motor(settings).gradient_rpm_per_nm
    assert ratio == pytest.approx(LIBRARY_FIGURES[preset][3], abs=RATIO_QUOTED)
    if preset in KEEPING_UP:
        assert ratio == pytest.approx(1.0, abs=0.10)


@pytest.mark.parametrize("preset", LIBRARY)
def test_each_library_motor_runs_its_scenario(preset):
    result = bldcsim.simulate(bldcsim.load_config(preset))
    assert result.status == "ok", result.reason
    reference = result.settings.reference.speed_rpm
    assert result.metrics["final_speed_rpm"] == pytest.approx(reference, rel=0.01)


def test_the_motor_commands_characteristics_part_from_the_line_as_their_inductance_says():
    # bldcsim motor's 8 points up to half the ideal stall torque. The EC 45 flat (Coulomb
    # friction): 6227 rpm and 0.235 A at no load, where w_e*L/R = 2.0, against 6250 rpm and
    # 0.238 A in the catalog; the speed falls 8.79 rpm/mN·m against the line's 6.93 (1.27×).
    ec45 = _coulomb("maxon_ec45_flat_24v")
    ideal = ideal_motor(ec45)
    table = characteristic(ec45, np.linspace(0.0, 0.5 * ideal.stall_torque_nm, 8))
    assert table.speed_rpm.iloc[0] == pytest.approx(6227.0, abs=RPM_QUOTED)
    assert table.current_a.iloc[0] == pytest.approx(0.235, abs=6e-4)
    assert table.omega_l_over_r.iloc[0] == pytest.approx(2.0, abs=0.06)
    assert gradient_rpm_per_nm(table) / 1e3 == pytest.approx(8.79, abs=0.006)
    assert ideal.gradient_rpm_per_nm / 1e3 == pytest.approx(6.93, abs=0.006)
    assert gradient_rpm_per_nm(table) / ideal.gradient_rpm_per_nm == pytest.approx(
        1.27, abs=RATIO_QUOTED)
    # The EC-4pole 32 (w_e*L/R = 0.40 at no load) falls 1.07× the line's 1.93 rpm/mN·m.
    ec4pole = bldcsim.load_config("maxon_ec4pole32_48v")
    ideal = ideal_motor(ec4pole)
    table = characteristic(ec4pole, np.linspace(0.0, 0.5 * ideal.stall_torque_nm, 8))
    assert table.omega_l_over_r.iloc[0] == pytest.approx(0.40, abs=RATIO_QUOTED)
    assert ideal.gradient_rpm_per_nm / 1e3 == pytest.approx(1.93, abs=0.006)
    assert gradient_rpm_per_nm(table) / ideal.gradient_rpm_per_nm == pytest.approx(
        1.07, abs=RATIO_QUOTED)


@pytest.mark.parametrize(("inductance", "omega_l_over_r", "ratio", "tolerance"), [
    # With a quarter of its inductance (w_e*L/R = 0.10 at no load) the commutation keeps up,
    # and the speed falls within 3 % of the datasheet's line (2.96 %) ...
    (0.0745e-3, 0.10, 1.0, 0.03),
    # ... with the catalog's own (0.40), 1.12× as fast over the same third of its stall torque.
    (None, 0.40, 1.12, RATIO_QUOTED),
], ids=["quarter-inductance", "catalog-inductance"])
def test_with_a_short_winding_time_constant_the_gradient_is_the_ideal_lines(
        inductance, omega_l_over_r, ratio, tolerance):
    overrides = {"motor.datasheet.friction": "coulomb"}
    if inductance is not None:
        overrides["motor.datasheet.terminal_inductance"] = inductance
    settings = bldcsim.load_config("maxon_ec4pole32_48v", overrides)
    ideal = ideal_motor(settings)
    table = characteristic(settings, np.linspace(0.0, 0.3 * ideal.stall_torque_nm, 4))
    assert table.omega_l_over_r.iloc[0] == pytest.approx(omega_l_over_r, abs=RATIO_QUOTED)
    assert gradient_rpm_per_nm(table) / ideal.gradient_rpm_per_nm == pytest.approx(
        ratio, abs=tolerance)


def test_the_motor_command_writes_the_characteristic(tmp_path, capsys):
    out = tmp_path / "ec45"
    assert main(["motor", "maxon_ec45_flat_24v", "--out", str(out), "--points", "3"]) == 0
    table = pd.read_csv(out / "characteristic.csv")
    assert len(table) == 3 and (out / "figures" / "characteristic.png").is_file()
    assert table.speed_rpm.is_monotonic_decreasing
    printed = capsys.readouterr().out
    assert "speed-torque gradient" in printed and "w_e*L/R" in printed
    assert main(["motor", "maxon_ec45_flat_24v", "--out", str(tmp_path / "x"),
                 "--points", "1"]) == 2
    assert "--points" in capsys.readouterr().err
