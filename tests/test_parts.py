"""Parts added from outside the package, by the route "Adding a part" documents, and the registry.

The toy parts live in ``tests/toy_parts.py``: registering them is all it takes for a scenario to
choose them (``control.speed_controller``, ``control.position``, ``control.commutation``) and to
give them settings (``[control.<name>]``). Their runs go in a child process that imports them
by name, as a user's script does; what it compiles for them is not saved to the disk cache,
and the shipped combinations still load from it there.
"""

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import toy_parts
from toy_parts import (
    DUTY,
    OFFSET_DEG,
    ProportionalParams,
    ProportionalSettings,
    proportional_reset,
    proportional_step,
)

import bldcsim
from bldcsim.build import controller_params
from bldcsim.cli import main
from bldcsim.config import ConfigError
from bldcsim.control.parts import Part, PartRegistry, find, names, register
from bldcsim.scenarios import settings_to_toml

TOY_PARTS = Path(toy_parts.__file__)
OVERRIDES = {"control.sensorless": False, "sensors.position": "encoder",
             "control.position": "offset_encoder", "control.speed_controller": "proportional",
             "load.kind": "constant", "load.torque": 2.0, "simulation.duration": 0.3,
             "verdict.settling_time": 0.1}
FILE_GAIN = 0.4  # N·m·s/rad, not the toy law's default
FILE_OFFSET_DEG = 7.0  # not the toy source's default
PART_SECTIONS = f"""
[control.proportional]
gain = {FILE_GAIN}

[control.offset_encoder]
offset_deg = {FILE_OFFSET_DEG}
"""


def _scenario_file(folder: Path, sections: str = PART_SECTIONS) -> Path:
    """The paper scenario as a TOML file of its own, with the toy parts' sections appended as
    a user writes them (the parts are chosen by :data:`OVERRIDES`)."""
    path = folder / "toy.toml"
    path.write_text(settings_to_toml(bldcsim.load_config("paper")) + sections)
    return path


SHIPPED_RUN = ("import bldcsim\nfrom bldcsim import engine\n"
               "bldcsim.simulate(bldcsim.load_config('paper', {'control.sensorless': False, "
               "'simulation.duration': 0.01}))\n"
               "hits = sum(engine._LEAN_LOOP.stats.cache_hits.values())\n"
               "print('loaded from the cache:', hits)\n")
"""A run of a combination of shipped parts, which says whether its loop came from the cache."""


def _runs_in_child(runs: list[tuple[dict, Path, str]]) -> SimpleNamespace:
    """Runs of ``(overrides, folder, scenario)`` one after the other in one process of its
    own (its compiles shared), then :data:`SHIPPED_RUN`: each run's frame, its summary and the
    settings, and what the shipped run printed."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(TOY_PARTS.parent), os.environ.get("PYTHONPATH", "")]))
    # Imported by its name, as a user's module is (run as a script its classes would be
    # __main__'s, which the cache pickles by value).
    code = "import toy_parts\n" + "".join(
        f"toy_parts.main({json.dumps(overrides)!r}, {str(folder)!r}, {scenario!r})\n"
        for overrides, folder, scenario in runs) + SHIPPED_RUN
    done = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                          capture_output=True, text=True)
    return SimpleNamespace(shipped=done.stdout.strip().splitlines()[-1], runs=[
        SimpleNamespace(frame=pd.read_parquet(folder / "frame.parquet"),
                        settings=bldcsim.load_config(scenario, overrides),
                        **json.loads((folder / "summary.json").read_text()))
        for overrides, folder, scenario in runs])


FIXED_DUTY_RUN = {"control.sensorless": False, "control.commutation": "fixed_duty",
                  "load.kind": "locked", "simulation.duration": 0.002,
                  "simulation.log_period": 1e-6}


@pytest.fixture(scope="module")
def toy_runs(tmp_path_factory):
    """The toy law on the toy source, from a scenario file; the toy stage on the paper."""
    folder = tmp_path_factory.mktemp("toy")
    # The shipped run once beforehand, so that the disk cache holds its loop.
    subprocess.run([sys.executable, "-c", SHIPPED_RUN], check=True, capture_output=True)
    return _runs_in_child([(OVERRIDES, folder / "law", str(_scenario_file(folder))),
                           (FIXED_DUTY_RUN, folder / "stage", "paper")])


@pytest.fixture(scope="module")
def toy_run(toy_runs):
    return toy_runs.runs[0]


def test_the_toy_parts_are_registered_beside_the_shipped_ones():
    assert {"pi", "mmras", "proportional"} <= set(names("speed_law"))
    assert {"sensor", "smo", "offset_encoder"} <= set(names("position"))
    params = controller_params(bldcsim.load_config("paper", OVERRIDES))
    assert params.speed_law == ProportionalParams(ProportionalSettings().gain)
    assert params.position.offset_e == math.radians(OFFSET_DEG)


def test_the_toy_parts_read_their_settings_from_the_scenario_file(tmp_path):
    settings = bldcsim.load_config(_scenario_file(tmp_path), OVERRIDES)
    params = controller_params(settings)
    assert params.speed_law == ProportionalParams(FILE_GAIN)
    assert params.position.offset_e == pytest.approx(math.radians(FILE_OFFSET_DEG), rel=1e-15)
    # Saved with the run's other settings, they read back the same; an override reaches them.
    again = tmp_path / "again.toml"
    again.write_text(settings_to_toml(settings))
    assert bldcsim.load_config(again) == settings
    changed = bldcsim.load_config(again, {"control.proportional.gain": 0.7})
    assert controller_params(changed).speed_law == ProportionalParams(0.7)


@pytest.mark.parametrize(("sections", "message"), [
    ("[control.proportional]\ngain = -1.0\n",
     r"control\.proportional\.gain: must be > 0 \(got -1\.0\)"),
    ("[control.proportional]\ngian = 0.4\n",
     r"control\.proportional\.gian: unknown setting \(did you mean 'gain'\?\)"),
    ("[control.offset_encoder]\noffset_deg = '7'\n",
     r"control\.offset_encoder\.offset_deg: must be a valid number \(got '7'\)"),
    ("[control.fixed_duty]\nduty = 1.5\n",
     r"control\.fixed_duty\.duty: must be <= 1 \(got 1\.5\)"),
    ("[control.nonesuch]\nduty = 1.5\n", r"control\.nonesuch: unknown section: no registered "
     r"part named 'nonesuch' takes settings .*"),
])
def test_a_wrong_setting_of_an_outside_part_is_one_line_naming_it(tmp_path, capsys, sections,
                                                                     message):
    path = _scenario_file(tmp_path, sections)
    with pytest.raises(ConfigError, match=f"^{message}$"):
        bldcsim.load_config(path, OVERRIDES)
    # The command line says the same, in one line, exit 2, and writes no run folder.
    sets = [arg for key, value in OVERRIDES.items() for arg in ("--set", f"{key}={value}")]
    code = main(["--parts", "toy_parts", "run", str(path), "--out", str(tmp_path / "run"), *sets])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1
    assert re.match(message, lines[0].removeprefix("bldcsim: error: "))
    assert not (tmp_path / "run").exists()


def test_the_command_line_imports_the_users_parts_module(tmp_path):
    # In a process of its own, which has not imported the toy parts: --parts registers them
    # (from the working folder), so their settings are known.
    path = _scenario_file(tmp_path, "[control.proportional]\ngain = -1.0\n")
    sets = [arg for key, value in OVERRIDES.items() for arg in ("--set", f"{key}={value}")]
    script = "import sys; from bldcsim.cli import main; sys.exit(main(sys.argv[1:]))"
    for parts, expected in ((["--parts", "toy_parts"], "control.proportional.gain: must be > 0"),
                            ([], "control.proportional: unknown section: no registered part named "
                             "'proportional' takes settings"),
                            (["--parts", "no_such_module"], "--parts no_such_module: cannot "
                             "import it (No module named 'no_such_module')")):
        done = subprocess.run([sys.executable, "-c", script, *parts, "run", str(path),
                               "--out", str(tmp_path / "run"), *sets], cwd=TOY_PARTS.parent,
                              capture_output=True, text=True)
        assert done.returncode == 2, done.stderr[-2000:]
        assert done.stderr.strip().startswith(f"bldcsim: error: {expected}"), done.stderr


def test_a_part_cannot_take_a_section_of_bldcsims_own_settings():
    from pydantic import BaseModel

    class PWM(BaseModel):
        frequency: float = 1.0

    with pytest.raises(ValueError, match=r"control\.pwm is one of bldcsim's own settings"):
        register(Part("speed_law", "pwm", ProportionalParams, lambda s, m: None,
                      lambda p, s: None, {"step": proportional_step,
                                          "reset": proportional_reset}, settings=PWM))


def test_the_drive_commutates_on_the_toy_sources_angle(toy_run):
    frame = toy_run.frame
    error = (frame.theta_e_est - frame.theta_e + math.pi) % (2.0 * math.pi) - math.pi
    running = frame.t > 0.01
    assert np.allclose(error[running], math.radians(FILE_OFFSET_DEG), atol=1e-9)


def test_the_toy_law_sets_the_torque_reference(toy_run):
    # At each speed-loop instant (every 1 ms) the reference is the law's, from that instant's
    # speed estimate.
    frame = toy_run.frame
    milliseconds = frame.t.to_numpy() * 1e3
    instants = (np.abs(milliseconds - np.round(milliseconds)) < 1e-6) & (milliseconds > 2.0)
    error_rad_s = (frame.speed_ref_rpm - frame.speed_est_rpm)[instants] * math.pi / 30.0
    limit = toy_run.settings.control.torque_limit
    expected = np.clip(FILE_GAIN * error_rad_s, -limit, limit)
    assert instants.sum() == 297  # 3 … 299 ms
    assert np.allclose(frame.torque_ref[instants], expected, rtol=1e-12, atol=1e-12)


def test_the_toy_law_droops_as_its_gain_says_and_the_verdict_sees_it(toy_run):
    # P-only at steady state: gain·(ω* − ω) = T_L + B·ω, so ω = (gain·ω* − T_L)/(gain + B):
    # 55 rpm below the reference at the file's gain, which an integrator would remove (the
    # hysteresis band and the 7° offset move the mean torque by a few hundredths of a N·m, a
    # rpm or so).
    settings = toy_run.settings
    reference_rad_s = settings.reference.speed_rpm * math.pi / 30.0
    expected_rad_s = ((FILE_GAIN * reference_rad_s - settings.load.torque)
                      / (FILE_GAIN + settings.motor.damping))
    final = toy_run.final_speed_rpm
    assert final == pytest.approx(expected_rad_s * 30.0 / math.pi, abs=3.0)
    assert toy_run.status == "not_tracking"  # 3.7 % off: outside the 1 % band


def test_a_law_without_a_settling_time_needs_the_verdicts():
    overrides = {k: v for k, v in OVERRIDES.items() if k != "verdict.settling_time"}
    with pytest.raises(ConfigError, match=r"^verdict\.settling_time: .*'proportional'"):
        controller_params(bldcsim.load_config("paper", overrides))


def test_unknown_part_names_are_refused_naming_the_setting():
    with pytest.raises(ConfigError, match=r"^control\.commutation: unknown commutation stage 'x' "
                                          r"\(known: c, dtc, esc, external, external_duty, "
                                          r"fixed_duty, six_step\)"):
        controller_params(bldcsim.load_config("paper", {"control.commutation": "x"}))
    with pytest.raises(ConfigError, match=r"^control\.position: 'smo' is a sensorless source"):
        controller_params(bldcsim.load_config("paper", {"control.sensorless": False,
                                                        "control.position": "smo"}))


def test_registering_an_incomplete_or_clashing_part_is_refused():
    with pytest.raises(ValueError, match="lacks reset"):
        register(Part("speed_law", "half", ProportionalParams, lambda s, m: None,
                      lambda p, s: None, {"step": proportional_step}))
    with pytest.raises(ValueError, match="already registered"):
        register(Part("speed_law", "pi", ProportionalParams, lambda s, m: None,
                      lambda p, s: None, {"step": proportional_step,
                                          "reset": proportional_reset}))


def test_the_engine_switches_at_the_stages_edge_within_the_period(toy_runs):
    run = toy_runs.runs[1]
    settings, frame = run.settings, run.frame
    substeps = round(settings.control.control_period / settings.simulation.log_period)
    on = (frame.v_a.to_numpy() >= settings.inverter.dc_voltage - 1e-9).reshape(-1, substeps)
    # The upper switch of a is on between the two edges, about the middle of each period (0.35
    # and 0.65 of it: the samples 7 to 12 of 20, 1 µs apart; the plant stops at each edge).
    first, second = round((0.5 - 0.5 * DUTY) * substeps), round((0.5 + 0.5 * DUTY) * substeps)
    assert (first, second) == (7, 13)
    assert on[:, first:second].all() and not on[:, :first].any() and not on[:, second:].any()
    assert np.all(frame.i_a.to_numpy() >= -1e-12)  # the current only ever flows one way
    assert frame.i_a.max() > 0.01


def test_a_process_that_ran_an_outside_part_leaves_the_disk_cache_readable(toy_runs):
    # The toy runs compiled the drive's functions for the toy records; had they saved them,
    # this process's next run could not read the cache's index (it cannot import the toy
    # module).
    done = subprocess.run([sys.executable, "-c", SHIPPED_RUN], capture_output=True, text=True)
    assert str(TOY_PARTS.parent) not in os.environ.get("PYTHONPATH", "")  # (no toy parts there)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().endswith("loaded from the cache: 1")


def test_a_process_that_ran_an_outside_part_still_loads_the_shipped_ones_from_the_cache(
        toy_runs):
    # The toy process's own shipped run after the toy runs: its loop from the disk cache, not
    # compiled again (only the toy records' specialisations are kept off the disk).
    assert toy_runs.shipped == "loaded from the cache: 1"


def test_only_bldcsims_own_record_types_are_saved_to_the_disk_cache():
    from numba import typeof

    from bldcsim.jit_cache import own_types_only

    shipped = controller_params(bldcsim.load_config("paper"))
    toy = controller_params(bldcsim.load_config("paper", OVERRIDES))
    assert own_types_only((typeof(shipped), typeof(np.zeros(3)), typeof(1.0)))
    assert not own_types_only((typeof(1.0), typeof(toy)))  # a toy record inside the controller's
    assert not own_types_only((typeof(ProportionalParams(0.5)),))


def test_the_shaft_estimator_follows_the_rls_switch_where_not_given():
    from bldcsim.control.nominal_shaft import NominalShaftParams
    from bldcsim.control.rls import RLSParams

    chosen = controller_params(bldcsim.load_config("paper", {"control.shaft_estimator": "none"}))
    switched_off = controller_params(bldcsim.load_config("paper",
                                                         {"observer.rls.enabled": False}))
    assert chosen == switched_off and chosen.shaft == NominalShaftParams()
    assert isinstance(controller_params(bldcsim.load_config("paper")).shaft, RLSParams)
    with pytest.raises(ConfigError, match=r"^control\.shaft_estimator: 'rls', but observer\.rls"):
        controller_params(bldcsim.load_config("paper", {"observer.rls.enabled": False,
                                                        "control.shaft_estimator": "rls"}))


def test_the_documented_example_registers_its_law_and_reads_its_gain():
    # The docs' example, in a process of its own (the toy law holds its name here), up to the
    # run: the setting it gives reaches the law's record.
    page = (Path(__file__).parents[1] / "docs" / "adding-a-part.md").read_text()
    example = page.split("```python\n", 1)[1].split("```", 1)[0]
    assert example.rstrip().endswith("result = bldcsim.simulate(settings)")
    check = ("\nfrom bldcsim.build import controller_params\n"
             "print(controller_params(settings).speed_law.gain)\n")
    code = example.rstrip().removesuffix("result = bldcsim.simulate(settings)") + check
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "0.4"


def test_every_shipped_part_with_a_section_of_its_name_declares_that_sections_model():
    from bldcsim.config import ControlSettings, sub_model
    from bldcsim.control.parts import find

    declared = 0
    for kind in ("commutation", "position", "speed_law", "shaft"):
        for name in names(kind):
            part = find(kind, name)
            section = sub_model(ControlSettings, name)
            if part.builtin and name in ControlSettings.model_fields and section is not None:
                assert part.settings is section or (part.settings is None and kind == "position"
                                                    and name == "c"), (kind, name)
                declared += part.settings is not None
    assert declared == 6  # pi, mmras, esc, comparator, and the C law and stage


def test_compares_methods_are_the_registered_sources_stages():
    from bldcsim.tuning.compare import methods

    assert methods() == {"smo": ("smo", "dtc"), "smo_six_step": ("smo", "six_step"),
                         "zero_crossing": ("zero_crossing", "six_step"),
                         "integration": ("integration", "six_step")}
    with pytest.raises(ValueError, match="only a sensorless position source is compared"):
        register(Part("speed_law", "compared_law", ProportionalParams, lambda s, m: None,
                      lambda p, s: None, {"step": proportional_step,
                                          "reset": proportional_reset}, compare_on=("dtc",)))
    # A sensorless source of one's own that asks to be compared joins the methods (in a
    # process of its own: the registry here stays as the other tests know it).
    code = """
from typing import NamedTuple
import bldcsim
from bldcsim.control.parts import Part, find, register
from bldcsim.tuning.compare import method_overrides, methods
class Params(NamedTuple):
    x: float
smo = find("position", "smo")
register(Part("position", "own_observer", Params, lambda s, m: Params(0.0), smo.new_state,
              smo.functions, sensorless=True, compare_on=("six_step", "dtc")))
print(list(methods())[-2:])
print(method_overrides(bldcsim.load_config("paper"), "own_observer_dtc"))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.strip().splitlines()
    assert lines[0] == "['own_observer', 'own_observer_dtc']"
    assert lines[1] == ("{'control.sensorless': True, 'control.position': 'own_observer', "
                        "'control.commutation': 'dtc'}")


def test_the_generated_dispatch_calls_the_parts_function_compiled_and_not():
    from numba import njit

    from bldcsim.control import parts

    law = ProportionalParams(0.5)
    arguments = (law, np.zeros(1), 10.0, 4.0, 0.0, 1e-3, 0.0, -1.0, 1.0, 1e-3, np.zeros(3))
    assert parts.speed_law_step(*arguments) == 1.0  # clipped 0.5·6 N·m: the law's own result
    assert parts.speed_law_step(*arguments[:2], 4.0, 3.0, *arguments[4:]) == 0.5

    @njit
    def compiled_step(*arguments):
        return parts.speed_law_step(*arguments)

    assert compiled_step(*arguments) == 1.0
    # A part may leave out an optional function: the dispatch gives its stated value.
    sensor = controller_params(bldcsim.load_config("paper", {"control.sensorless": False}))
    assert "lost" not in parts.part_of(sensor.position).functions
    assert parts.position_lost(sensor.position, np.zeros(1)) == parts.OPTIONAL["lost"] == 0

    @njit
    def compiled_lost(params, state):
        return parts.position_lost(params, state)

    assert compiled_lost(sensor.position, np.zeros(1)) == 0
    assert [name for name in parts.DISPATCH if not callable(getattr(parts, name))] == []


def test_a_registry_of_its_own_holds_its_parts_only():
    mine = PartRegistry()
    pi = find("speed_law", "pi")
    assert mine.register(pi) is pi
    assert mine.names("speed_law") == ["pi"] and mine.registered("position") == []
    with pytest.raises(ConfigError, match=r"^control\.speed_controller: unknown speed law "
                                          r"'mmras' \(known: pi\)$"):
        mine.find("speed_law", "mmras")
    assert {"pi", "mmras", "throttle"} <= set(names("speed_law"))  # the default keeps its own
