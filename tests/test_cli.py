"""The command line: a run folder on success, one clear line and exit code 2 on bad input."""

import importlib.metadata
import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from bldcsim.cli import EXIT_FAILED_RUN, main

SHORT = ["--set", "simulation.duration=0.05", "--quiet"]


def _fails(capsys, argv: list[str], setting: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    assert setting in err
    return err


@pytest.mark.parametrize(
    ("override", "setting"),
    [
        ("motor.resistance=-0.4", "motor.resistance"),
        ("motor.resistance=0", "motor.resistance"),
        ("motor.inductance=0", "motor.inductance"),
        ("motor.inertia=-1", "motor.inertia"),
        ("inverter.dc_voltage=0", "inverter.dc_voltage"),
        ("motor.poles=3", "motor.poles"),
        ("motor.ke=nan", "motor.ke"),
        ("motor.ke=inf", "motor.ke"),
        ("motor.resistence=0.4", "motor.resistence"),
        ("motor.resistance=abc", "motor.resistance"),
        ("control.control_period=0", "control.control_period"),
        ("sensors.position=sonar", "sensors.position"),
        ("inverter.dead_time=-3e-7", "inverter.dead_time"),
        ("observer.bandwidth=1e6", "observer.bandwidth"),
        ("observer.speed_weight=0.1", "observer.speed_weight"),
        ("control.mmras.natural_frequency=5000", "control.mmras.natural_frequency"),
        ("motor.inertia", "--set"),
        ("=3", "--set"),
    ],
)
def test_bad_settings_through_the_cli(capsys, tmp_path, override, setting):
    _fails(capsys, ["run", "--out", str(tmp_path / "out"), "--set", override, "--quiet"], setting)
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_bad_files_and_presets(capsys, tmp_path):
    _fails(capsys, ["run", "nosuchpreset"], "nosuchpreset")
    _fails(capsys, ["run", str(tmp_path / "missing.toml")], "missing.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[motor]\nresistance = = 1\n")
    err = _fails(capsys, ["run", str(broken)], "broken.toml")
    assert "line 2" in err
    typo = tmp_path / "typo.toml"
    typo.write_text("[motor]\ninertia = 0.004\nintertia = 0.1\n")
    _fails(capsys, ["run", str(typo)], "motor.intertia")


def test_existing_run_folder_is_never_overwritten(capsys, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    _fails(capsys, ["run", "--out", str(out), *SHORT], "--out")
    assert (out / "notes.txt").read_text() == "mine"


def test_unknown_controller(capsys, tmp_path):
    _fails(capsys, ["run", "--out", str(tmp_path / "o"), "--controller", "lqr", *SHORT],
           "--controller")


def test_run_writes_the_run_folder(capsys, tmp_path):
    out = tmp_path / "run"  # 0.05 s is too short for the start-up: the verdict says so
    assert main(["run", "--out", str(out), *SHORT]) == EXIT_FAILED_RUN
    printed = capsys.readouterr()
    assert "report:" in printed.out
    assert "bldcsim: case 'pi' start_failed: the start-up had not handed over" in printed.err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdicts"]["mmras"]["status"] == "start_failed"
    assert metrics["scenario"] == "paper"
    assert set(metrics["cases"]) == {"pi", "mmras"}
    frame = pd.read_parquet(out / "timeseries-pi.parquet")
    assert (out / "timeseries-mmras.parquet").exists()
    for column in ("t", "speed_rpm", "speed_ref_rpm", "torque", "torque_est", "torque_ref",
                   "load_torque", "i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "e_a", "e_b", "e_c",
                   "e_alpha", "e_beta", "theta_e", "sector"):
        assert column in frame.columns
    assert len(frame) == pytest.approx(0.05 / 20e-6, abs=2)
    assert metrics["cases"]["pi"]["simulated_time_s"] == pytest.approx(0.05)
    assert {p.name for p in (out / "figures").iterdir()} >= {"speed.png", "torque.png",
                                                            "commutation.png"}
    # The resolved config re-runs to the same result.
    again = tmp_path / "again"
    rerun_argv = ["run", str(out / "config.toml"), "--out", str(again), "--quiet"]
    assert main(rerun_argv) == EXIT_FAILED_RUN
    rerun = pd.read_parquet(again / "timeseries-pi.parquet")
    pd.testing.assert_frame_equal(frame, rerun)


def test_the_installed_command_exits_2_without_traceback(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "bldcsim.cli", "run", "--set", "motor.poles=3"],
        capture_output=True, text=True, cwd=tmp_path, timeout=300, check=False,
    )
    assert done.returncode == 2
    assert done.stderr.strip().startswith("bldcsim: error: motor.poles")
    assert "Traceback" not in done.stderr
    assert not Path(tmp_path, "runs").exists()


def test_version_and_plain_help(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"bldcsim {importlib.metadata.version('bldcsim')}"
    with pytest.raises(SystemExit):
        main(["--help"])
    shown = capsys.readouterr().out
    assert "``" not in shown and ":mod:" not in shown  # no docstring markup
    assert "Exit codes" in shown
