"""A speed law written in C (``control.speed_controller = "c"``), called from the compiled loop."""

from pathlib import Path

import numpy as np
import pytest

import bldcsim
from bldcsim.build import controller_params
from bldcsim.c.library import ABI_VERSION, HEADER, cache_root, compile_source, first_error_line
from bldcsim.cli import main
from bldcsim.config import ConfigError
from bldcsim.control.c_speed_law import c_settling_time
from bldcsim.control.speed_pi import pi_settling_time

C_PI = Path(__file__).parents[1] / "examples" / "c" / "pi_speed_law.c"
ENTRY = '#include "bldcsim_controller.h"\n'


def _c_pi(settings: bldcsim.Settings, **more: object) -> bldcsim.Settings:
    """``settings`` with the C PI as its speed law, on the PI settings' bandwidth and damping."""
    pi = settings.control.pi
    return settings.model_copy(update={"control": settings.control.model_copy(update={
        "speed_controller": "c",
        "c": settings.control.c.model_copy(update={
            "source": str(C_PI), "parameters": [pi.bandwidth, pi.damping], **more})})})


def _with_source(tmp_path: Path, text: str, name: str = "law.c", **overrides: object):
    source = tmp_path / name
    source.write_text(text)
    return bldcsim.load_config("paper", {"control.speed_controller": "c",
                                         "control.c.source": str(source), **overrides})


@pytest.fixture(scope="module")
def paper_runs():
    """The paper's sensorless run with the compiled PI and with the C PI."""
    settings = bldcsim.load_config("paper")
    return bldcsim.simulate(settings), bldcsim.simulate(_c_pi(settings))


def test_the_c_pi_gives_the_compiled_pi_s_torque_reference_at_every_sample(paper_runs):
    compiled, c = paper_runs
    a, b = compiled.frame, c.frame
    assert len(a) == len(b) > 1000
    for column in ("torque_ref", "speed_rpm", "speed_est_rpm", "torque"):
        scale = np.max(np.abs(a[column].to_numpy()))
        np.testing.assert_allclose(b[column].to_numpy(), a[column].to_numpy(), rtol=1e-12,
                                   atol=1e-12 * scale, err_msg=column)
    assert c.status == compiled.status == "ok"
    assert np.ptp(a.torque_ref.to_numpy()) > 1.0  # the speed law worked: a step and a load


def test_a_c_pi_with_other_gains_gives_another_run():
    """The comparison above can fail: a bandwidth 2 % off moves the torque reference."""
    settings = bldcsim.load_config("paper", {"simulation.duration": 0.6})
    compiled = bldcsim.simulate(settings)
    off = _c_pi(settings)
    off = off.model_copy(update={"control": off.control.model_copy(update={
        "c": off.control.c.model_copy(update={
            "parameters": [1.02 * settings.control.pi.bandwidth, settings.control.pi.damping]})})})
    other = bldcsim.simulate(off)
    difference = np.max(np.abs(other.frame.torque_ref.to_numpy()
                               - compiled.frame.torque_ref.to_numpy()))
    assert difference > 1e-3


def test_the_c_pi_states_the_compiled_pi_s_settling_time():
    settings = bldcsim.load_config("paper")
    compiled = controller_params(settings).speed_law
    c = controller_params(_c_pi(settings)).speed_law
    for inertia, damping in ((0.004, 0.002), (0.012, 0.0), (0.001, 0.01)):
        for tolerance_pct in (1.0, 2.0):
            expected = pi_settling_time(compiled, inertia, damping, tolerance_pct)
            got = c_settling_time(c, inertia, damping, tolerance_pct)
            assert got == pytest.approx(expected, rel=1e-12)


def test_the_speed_law_is_compiled_once_and_again_when_its_source_changes(tmp_path):
    source = tmp_path / "pi.c"
    source.write_text(C_PI.read_text())
    first = compile_source(source, None, ["-O2"])
    stamp = first.stat().st_mtime_ns
    assert compile_source(source, None, ["-O2"]) == first
    assert first.stat().st_mtime_ns == stamp
    assert first.is_relative_to(cache_root())
    source.write_text(C_PI.read_text() + "\n/* edited */\n")
    assert compile_source(source, None, ["-O2"]) != first
    assert not [p for p in first.parent.iterdir() if p.name.startswith(".")]  # no partial file


def test_a_relative_source_in_a_scenario_file_is_taken_from_the_file_s_folder(tmp_path):
    folder = tmp_path / "rig"
    folder.mkdir()
    (folder / "pi.c").write_text(C_PI.read_text())
    scenario = folder / "drive.toml"
    scenario.write_text('[control]\nspeed_controller = "c"\n[control.c]\nsource = "pi.c"\n')
    settings = bldcsim.load_config(scenario)
    assert Path(settings.control.c.source) == folder / "pi.c"
    assert controller_params(settings).speed_law.step_address != 0
    override = bldcsim.load_config(scenario, {"control.c.source": "elsewhere.c"})
    assert override.control.c.source == "elsewhere.c"  # the command line's: the working folder


def test_a_prebuilt_library_is_taken_as_it_is(tmp_path):
    library = compile_source(C_PI, None, ["-O2"])
    settings = bldcsim.load_config("paper", {"control.speed_controller": "c",
                                             "control.c.library": str(library)})
    params = controller_params(settings).speed_law
    assert params.step_address != 0 and params.settling_address != 0


BAD = {
    "does not compile": (ENTRY + "BLDCSIM_EXPORT_ABI\nint broken(void) { return 1 }\n",
                         r"control\.c\.source: .* does not compile: .*error"),
    "lacks the step": (ENTRY + "BLDCSIM_EXPORT_ABI\nsize_t bldcsim_state_size(void) "
                       "{ return 8; }\nint bldcsim_init(void *s, const bldcsim_config *c) "
                       "{ return 0; }\nvoid bldcsim_speed_law_reset(void *s, double w) {}\n",
                       r"control\.c\.source: .* lacks bldcsim_speed_law_step"),
    "another ABI": (ENTRY + "int bldcsim_abi_version(void) { return 0; }\n",
                    rf"control\.c\.source: .* was built for controller ABI 0; this bldcsim "
                    rf"calls ABI {ABI_VERSION}"),
    "no ABI": ("int nothing(void) { return 0; }\n",
               r"control\.c\.source: .* has no bldcsim_abi_version"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_c_speed_law_is_refused_in_one_line(tmp_path, case):
    text, message = BAD[case]
    settings = _with_source(tmp_path, text, name=f"{case.replace(' ', '_')}.c")
    with pytest.raises(ConfigError, match=message) as refused:
        controller_params(settings)
    assert "\n" not in str(refused.value)


def test_the_command_line_refuses_a_c_file_that_does_not_compile_with_exit_2(tmp_path, capsys):
    source = tmp_path / "broken.c"
    source.write_text(ENTRY + "int broken(void) { return 1 }\n")
    code = main(["run", "paper", "--quiet", "--out", str(tmp_path / "run"),
                 "--set", "control.speed_controller=c", "--set", f"control.c.source={source}"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("bldcsim: error: control.c.source:")
    assert "broken.c:2" in err and "error" in err.lower()
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("overrides, message", [
    ({"control.c.compiler": "no-such-cc"}, r"control\.c\.compiler: no C compiler 'no-such-cc'"),
    ({"control.c.source": None}, r"control\.c\.source: .* needs the C file"),
    ({"control.c.library": "/nonexistent/law.so"}, r"control\.c\.source: .*one of them"),
    ({"control.c.parameters": [50.0, 1.0, 1.0, 9.0]},
     r"control\.c\.parameters: the speed law's bldcsim_init refused \[50\.0, 1\.0, 1\.0, 9\.0\]"),
])
def test_c_speed_law_settings_that_cannot_work_are_refused(overrides, message):
    settings = bldcsim.load_config("paper", {"control.speed_controller": "c",
                                             "control.c.source": str(C_PI), **overrides})
    with pytest.raises(ConfigError, match=message):
        controller_params(settings)


def test_a_library_that_is_missing_or_no_library_is_refused(tmp_path):
    text = tmp_path / "law.so"
    text.write_text("not a library")
    for path, message in ((tmp_path / "none.so", "not found"),
                          (text, "is not a loadable shared library")):
        settings = bldcsim.load_config("paper", {"control.speed_controller": "c",
                                                 "control.c.library": str(path)})
        with pytest.raises(ConfigError, match=rf"control\.c\.library: .*{message}"):
            controller_params(settings)


def test_a_speed_law_without_a_settling_time_needs_the_verdict_s_allowance(tmp_path):
    text = C_PI.read_text()
    cut = text.index("/* The verdict's allowance")
    settings = _with_source(tmp_path, text[:cut])
    with pytest.raises(ConfigError, match=r"verdict\.settling_time: the C speed law defines no"):
        controller_params(settings)
    allowed = settings.model_copy(update={"verdict": settings.verdict.model_copy(
        update={"settling_time": 0.2})})
    assert controller_params(allowed).speed_law.settling_address == 0


def test_an_error_the_c_step_returns_stops_the_run_naming_it(tmp_path):
    text = C_PI.read_text().replace("    out->torque_reference_nm = torque;\n    return 0;",
                                    "    out->torque_reference_nm = torque;\n"
                                    "    return in->speed_estimate_rad_s > 50.0;")
    assert text != C_PI.read_text()
    settings = _with_source(tmp_path, text, **{"simulation.duration": 0.5})
    with pytest.raises(ConfigError, match=r"control\.c: the speed law's "
                       r"bldcsim_speed_law_step returned an error"):
        bldcsim.simulate(settings)


def test_the_header_s_version_is_the_one_bldcsim_calls():
    assert f"#define BLDCSIM_CONTROLLER_ABI {ABI_VERSION}\n" in HEADER.read_text()


def test_the_first_error_line_is_the_compiler_s_first_error():
    output = ("law.c: In function 'f':\nlaw.c:3:5: warning: unused variable 'x'\n"
              "law.c:4:12: error: expected ';' before '}' token\nlaw.c:9:1: error: later\n")
    assert first_error_line(output) == "law.c:4:12: error: expected ';' before '}' token"
    assert first_error_line("") == "(the compiler printed nothing)"
