"""The FMUs against bldcsim's own runs.

The drive FMU of the paper scenario, simulated by FMPy with the scenario's own speed reference
and load profile as input signals, reproduces the paper run; the plant FMU, driven with the
gate signals and the load of that recorded run, reproduces its phase currents. Both model
descriptions pass FMPy's validation. Bad input is one line and exit code 2, and a failed
export leaves no file.
"""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pythonfmu")
fmpy = pytest.importorskip("fmpy")
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from bldcsim.analysis.verdict import STATUSES  # noqa: E402
from bldcsim.cli import main  # noqa: E402
from bldcsim.fmu.drive_slave import DRIVE_INPUTS, DRIVE_OUTPUTS  # noqa: E402
from bldcsim.fmu.plant_slave import DUTY_INPUTS, PLANT_INPUTS, PLANT_OUTPUTS  # noqa: E402
from bldcsim.scenarios import load_config  # noqa: E402

COMMUNICATION_STEP_S = 1e-3
PLANT_WINDOW_S = 0.4  # the alignment, the go and the first 50 ms on the observer
# What the FMUs must reach (0.1 % final speed, 1 % RMS) they beat by far: the bounds below are
# those the guide quotes.
FINAL_SPEED_TOLERANCE_PCT = 1e-3  # the run's last row is 20 µs before the FMU's last output
SPEED_RMS_TOLERANCE_PCT = 1e-4
CURRENT_RMS_TOLERANCE_PCT = 1e-8
DEAD_TIME_S = 0.5e-6
PWM_PERIOD_S = 50e-6


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """The paper scenario's drive FMU and plant FMU, written by ``bldcsim fmu``."""
    folder = tmp_path_factory.mktemp("fmu")
    paths = {"drive": folder / "drive.fmu", "plant": folder / "plant.fmu",
             "plant_duty": folder / "plant_duty.fmu"}
    assert main(["fmu", "paper", "--out", str(paths["drive"])]) == 0
    assert main(["fmu", "paper", "--plant-only", "--out", str(paths["plant"])]) == 0
    # A rotor too heavy to turn in the test's time, and a dead time (the paper's inverter has
    # none): the duties' mean voltages, less the dead time's by each current's sign.
    assert main(["fmu", "paper", "--plant-only", "--plant-inputs", "duties", "--set",
                 "motor.inertia=1000.0", "--set", f"inverter.dead_time={DEAD_TIME_S}",
                 "--out", str(paths["plant_duty"])]) == 0
    return paths


def _rms_pct(error: np.ndarray, reference: np.ndarray) -> float:
    return 100.0 * float(np.sqrt(np.mean(error**2)) / np.sqrt(np.mean(reference**2)))


def _drive_inputs(duration_s: float) -> np.ndarray:
    """The paper scenario's speed reference (a step at t = 0) and load step as input signals."""
    settings = load_config("paper")
    ref, load = settings.reference, settings.load
    assert ref.kind == "step" and ref.time == 0.0 and load.kind == "step"
    signals = np.zeros(4, dtype=[("time", float), ("speed_ref_rpm", float),
                                 ("load_torque_nm", float)])
    signals["time"] = [0.0, load.time, load.time, duration_s]
    signals["speed_ref_rpm"] = ref.speed_rpm
    signals["load_torque_nm"] = [load.initial_torque, load.initial_torque, load.torque,
                                 load.torque]
    return signals


@pytest.mark.parametrize("kind", ["drive", "plant", "plant_duty"])
def test_the_model_descriptions_validate_with_units(fmus, kind):
    description = fmpy.read_model_description(str(fmus[kind]), validate=True)
    assert validate_fmu(str(fmus[kind])) == []
    inputs, outputs = {"drive": (DRIVE_INPUTS, DRIVE_OUTPUTS),
                       "plant": (PLANT_INPUTS, PLANT_OUTPUTS),
                       "plant_duty": (DUTY_INPUTS, PLANT_OUTPUTS)}[kind]
    declared = {v.name: (v.causality, v.unit) for v in description.modelVariables}
    expected = {v.name: ("input", v.unit or None) for v in inputs}
    expected.update({v.name: ("output", v.unit or None) for v in outputs})
    assert declared == expected
    assert description.coSimulation is not None


def test_the_guide_documents_every_variable():
    guide = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "fmu.md").read_text()
    for variable in DRIVE_INPUTS + DRIVE_OUTPUTS + PLANT_INPUTS + DUTY_INPUTS + PLANT_OUTPUTS:
        assert f"`{variable.name}`" in guide, variable.name


def test_the_drive_fmu_reproduces_the_paper_run(fmus, run_paper):
    native = run_paper()
    duration_s = native.settings.simulation.duration
    result = fmpy.simulate_fmu(str(fmus["drive"]), start_time=0.0, stop_time=duration_s,
                               output_interval=COMMUNICATION_STEP_S,
                               input=_drive_inputs(duration_s))
    assert result["time"][-1] == pytest.approx(duration_s)
    t, speed = native.frame["t"].to_numpy(), native.frame["speed_rpm"].to_numpy()
    final_error_pct = 100.0 * abs(result["speed_rpm"][-1] - speed[-1]) / abs(speed[-1])
    assert final_error_pct < FINAL_SPEED_TOLERANCE_PCT
    trace = np.interp(result["time"], t, speed)
    assert _rms_pct(result["speed_rpm"] - trace, trace) < SPEED_RMS_TOLERANCE_PCT
    currents = np.interp(result["time"], t, native.frame["i_a"].to_numpy())
    assert _rms_pct(result["i_a"] - currents, currents) < 5.0  # sampled 1 ms apart, not held
    assert result["v_dc"][-1] == pytest.approx(native.frame["v_dc"].to_numpy()[-1])
    assert STATUSES[result["verdict"][-1]] == native.status == "ok"
    assert np.all(result["protection"] == 0)


def _slave(path: Path):
    """The FMU at ``path`` instantiated in FMPy's co-simulation API, initialised at t = 0; its
    model description, its variables' value references and the folder it was unpacked in."""
    description = fmpy.read_model_description(str(path))
    unzipped = fmpy.extract(str(path))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                      modelIdentifier=description.coSimulation.modelIdentifier,
                      instanceName="drive")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0, stopTime=0.6)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    references = {v.name: v.valueReference for v in description.modelVariables}
    return slave, description, references, unzipped


def _steps(slave, references, start_s: float, count: int, load_nm: float) -> list[float]:
    """``count`` communication steps from ``start_s`` under ``load_nm``; the speed after each."""
    slave.setReal([references["load_torque_nm"]], [load_nm])
    speeds = []
    for k in range(count):
        slave.doStep(start_s + k * COMMUNICATION_STEP_S, COMMUNICATION_STEP_S)
        speeds.append(slave.getReal([references["speed_rpm"]])[0])
    return speeds


def test_the_drive_fmu_saves_and_restores_its_state(fmus):
    """FMI getFMUstate / setFMUstate: a run restored to a saved point goes on exactly as it did
    from there, and another input from there gives another run."""
    slave, description, references, unzipped = _slave(fmus["drive"])
    assert description.coSimulation.canGetAndSetFMUstate
    slave.setReal([references["speed_ref_rpm"]], [1500.0])
    at_save = _steps(slave, references, 0.0, 400, 0.0)[-1]  # through the start-up, to 0.4 s
    saved = slave.getFMUstate()
    first = _steps(slave, references, 0.4, 50, 3.0)
    slave.setFMUstate(saved)
    assert slave.getReal([references["speed_rpm"]])[0] == at_save != first[-1]  # back at 0.4 s
    again = _steps(slave, references, 0.4, 50, 3.0)
    slave.setFMUstate(saved)
    unloaded = _steps(slave, references, 0.4, 50, 0.0)
    slave.freeFMUstate(saved)
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    assert again == first
    assert unloaded[-1] > first[-1] + 1.0  # without the load step the rotor runs faster


def test_the_plant_fmu_reproduces_a_recorded_runs_currents(fmus, run_paper):
    native = run_paper()
    settings = native.settings
    step_s = settings.control.control_period
    assert settings.simulation.log_period == step_s  # one logged row per control period
    steps = int(round(PLANT_WINDOW_S / step_s))
    frame = native.frame.iloc[:steps + 1]
    legs = frame["legs"].to_numpy()
    digits = np.stack([legs // 100 - 1, legs // 10 % 10 - 1, legs % 10 - 1], axis=1)
    signals = np.zeros(steps + 1, dtype=[("time", float)] + [(v.name, float)
                                                              for v in PLANT_INPUTS])
    signals["time"] = np.arange(steps + 1) * step_s
    for j, phase in enumerate("abc"):
        signals[f"gate_upper_{phase}"] = digits[:, j] == 1
        signals[f"gate_lower_{phase}"] = digits[:, j] == -1
    signals["load_torque_nm"] = frame["load_torque"].to_numpy()
    result = fmpy.simulate_fmu(str(fmus["plant"]), start_time=0.0, stop_time=steps * step_s,
                               output_interval=step_s, input=signals)
    assert len(result) == steps + 1
    np.testing.assert_allclose(result["time"], frame["t"].to_numpy(), atol=1e-12)
    for phase in "abc":
        recorded = frame[f"i_{phase}"].to_numpy()
        assert _rms_pct(result[f"i_{phase}"] - recorded, recorded) < CURRENT_RMS_TOLERANCE_PCT
    speed = frame["speed_rpm"].to_numpy()
    assert _rms_pct(result["speed_rpm"] - speed, speed) < SPEED_RMS_TOLERANCE_PCT
    assert result["v_dc"][-1] == pytest.approx(settings.inverter.dc_voltage)


def test_the_duty_plant_fmu_applies_the_duties_mean_voltages_less_the_dead_times(fmus):
    # Legs at 0.52, 0.48, 0.48 of the 300 V link put phase a 8 V above the star point, b and c
    # 4 V below, at a standstill. Each dead time (the leg open, its diodes carrying the current)
    # takes the leg to the rail its current flows to: leg a loses DEAD_TIME_S/PWM_PERIOD_S of
    # its duty, legs b and c gain it, and phase a sees 4 V; its current settles at that over
    # R = 0.4 ohm (L/R = 32.5 ms), b's and c's at half of it the other way.
    settings = load_config("paper")
    share = DEAD_TIME_S / PWM_PERIOD_S
    duties = (0.52, 0.48, 0.48)
    effective = (duties[0] - share, duties[1] + share, duties[2] + share)
    v_a = (effective[0] - sum(effective) / 3.0) * settings.inverter.dc_voltage
    expected = v_a / settings.motor.resistance
    signals = np.zeros(2, dtype=[("time", float)] + [(v.name, float) for v in DUTY_INPUTS])
    signals["time"] = [0.0, 1.0]
    for phase, duty in zip("abc", duties, strict=True):
        signals[f"duty_{phase}"] = duty
    stop_s = 0.3  # 9 time constants
    result = fmpy.simulate_fmu(str(fmus["plant_duty"]), start_time=0.0, stop_time=stop_s,
                               step_size=PWM_PERIOD_S, output_interval=PWM_PERIOD_S,
                               input=signals)
    last = result[result["time"] > stop_s - 0.01]
    assert v_a == pytest.approx(4.0, rel=1e-9)  # the dead time takes half of the 8 V
    assert np.mean(last["i_a"]) == pytest.approx(expected, rel=2e-3)
    assert np.mean(last["i_b"]) == pytest.approx(-expected / 2, rel=2e-3)
    assert abs(np.mean(last["speed_rpm"])) < 0.1


def test_a_duty_outside_0_to_1_is_refused(fmus):
    signals = np.zeros(2, dtype=[("time", float)] + [(v.name, float) for v in DUTY_INPUTS])
    signals["time"] = [0.0, 1e-3]
    signals["duty_c"] = 1.5
    messages = []
    result = fmpy.simulate_fmu(str(fmus["plant_duty"]), stop_time=1e-4, output_interval=2e-5,
                               input=signals, debug_logging=True,
                               logger=lambda *args: messages.append(args[-1].decode()))
    assert result["time"][-1] == 0.0
    assert any("duty_c: must be in [0, 1] (got 1.5)" in message for message in messages)


def test_a_shoot_through_is_refused(fmus):
    signals = np.zeros(2, dtype=[("time", float)] + [(v.name, float) for v in PLANT_INPUTS])
    signals["time"] = [0.0, 1e-3]
    signals["gate_upper_b"] = signals["gate_lower_b"] = 1.0
    messages = []
    result = fmpy.simulate_fmu(str(fmus["plant"]), stop_time=1e-4, output_interval=2e-5,
                               input=signals, debug_logging=True,
                               logger=lambda *args: messages.append(args[-1].decode()))
    assert result["time"][-1] == 0.0  # the first step is refused: the master stops there
    assert any("shoot-through" in message for message in messages)


def test_an_fmu_loads_many_times_in_one_process(fmus):
    signals = np.zeros(2, dtype=[("time", float)] + [(v.name, float) for v in PLANT_INPUTS])
    signals["time"] = [0.0, 1e-3]
    for _ in range(4):
        result = fmpy.simulate_fmu(str(fmus["plant"]), stop_time=1e-4, output_interval=2e-5,
                                   input=signals)
        assert result["time"][-1] == pytest.approx(1e-4)


def _fails(capsys, argv: list[str], what: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("bldcsim: error: ") and what in err
    assert "Traceback" not in err


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    _fails(capsys, ["fmu", "no_such_preset", "--out", str(tmp_path / "x.fmu")], "unknown preset")
    _fails(capsys, ["fmu", "paper", "--out", str(tmp_path / "missing" / "x.fmu")], "--out")
    (tmp_path / "a_file").write_text("")
    _fails(capsys, ["fmu", "paper", "--out", str(tmp_path / "a_file" / "x.fmu")], "--out")
    _fails(capsys, ["fmu", "paper", "--out", str(tmp_path / "drive.zip")], ".fmu")
    (tmp_path / "folder.fmu").mkdir()
    _fails(capsys, ["fmu", "paper", "--out", str(tmp_path / "folder.fmu")], "folder")
    _fails(capsys, ["fmu", "paper", "--set", "load.kind=locked", "--out",
                    str(tmp_path / "x.fmu")], "load.kind")
    _fails(capsys, ["fmu", "paper", "--plant-inputs", "duties", "--out",
                    str(tmp_path / "x.fmu")], "--plant-only")
    _fails(capsys, ["fmu", "paper", "--set", "motor.inertia=-1", "--out",
                    str(tmp_path / "x.fmu")], "motor.inertia")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "folder.fmu"]


def test_a_failed_export_leaves_no_half_written_fmu(tmp_path, capsys, monkeypatch):
    from pythonfmu import FmuBuilder

    def build_half(script, dest, **kwargs):
        Path(dest).write_bytes(b"PK half an FMU")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(FmuBuilder, "build_FMU", staticmethod(build_half))
    out = tmp_path / "drive.fmu"
    out.write_bytes(b"the FMU of before")
    _fails(capsys, ["fmu", "paper", "--out", str(out)], "No space left on device")
    assert [p.name for p in tmp_path.iterdir()] == ["drive.fmu"]
    assert out.read_bytes() == b"the FMU of before"


def test_without_pythonfmu_the_export_names_the_extra(tmp_path):
    code = ("import sys\nsys.modules['pythonfmu'] = None\n"
            "from bldcsim.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    done = subprocess.run([sys.executable, "-c", code, "fmu", "paper", "--out",
                           str(tmp_path / "drive.fmu")], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 2
    assert done.stderr.splitlines() == [done.stderr.strip()]
    assert done.stderr.startswith("bldcsim: error: ") and 'bldcsim[fmu]' in done.stderr
    assert list(tmp_path.iterdir()) == []
