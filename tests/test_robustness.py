"""``bldcsim robustness``: outputs, the controller's model held at nominal, the draws, resume,
bad input."""

import json
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import bldcsim
from bldcsim.build import controller_params
from bldcsim.cli import main
from bldcsim.config import ConfigError, Settings
from bldcsim.control.smo_source import build_smo
from bldcsim.tuning.robustness import parse_directions
from bldcsim.tuning.tolerances import default_tolerances, draw, parse_tolerances
from bldcsim.tuning.values import with_values

SHORT = ["--set", "control.sensorless=false", "--set", "simulation.duration=0.3",
         "--set", "load.time=0.15", "--quiet"]
N = 3
NOMINAL_L = 0.013
BOUNDS = {  # the default tolerances on the paper preset
    "motor.resistance": (0.28, 0.52),
    "motor.inductance": (0.0104, 0.0156),
    "motor.ke": (0.36, 0.44),
    "motor.inertia": (0.002, 0.008),
    "sensors.current_noise": (0.0, 0.05),
    "simulation.initial_angle_deg": (0.0, 360.0),
    "load.torque": (0.0, 3.0),
}


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    """A small study: three draws, forward and reverse, on two local workers."""
    out = tmp_path_factory.mktemp("robustness") / "study"
    assert main(["robustness", "--n", str(N), "--seed", "5", *SHORT, "--workers", "2",
                 "--out", str(out)]) == 0
    return out


def _records(folder: Path) -> list[dict]:
    return [json.loads(path.read_text()) for path in sorted((folder / "records").glob("*.json"))]


def _nominal_settings(folder: Path) -> Settings:
    spec = json.loads((folder / "run.json").read_text())["spec"]
    return Settings.model_validate(tomllib.loads(spec["settings"]))


def test_the_study_writes_results_summary_figures_and_report(study):
    results = pd.read_parquet(study / "results.parquet")
    assert len(results) == 2 * N
    assert list(results["direction"]) == ["forward", "reverse"] * N
    assert {"draw", *BOUNDS, "final_speed_rpm", "inertia_error_pct", "status", "reason",
            "verdict_ok", "speed_within_1pct", "inertia_within_10pct"} <= set(results.columns)
    summary = pd.read_csv(study / "summary.csv")
    assert list(summary["direction"]) == ["forward", "reverse", "all"]
    assert list(summary["runs"]) == [N, N, 2 * N]
    overall = summary.iloc[-1]
    assert overall["verdict_ok_pct"] == pytest.approx(100.0 * results["verdict_ok"].mean())
    assert (study / "figures" / "pass-rate.png").stat().st_size > 10_000
    report = (study / "report.html").read_text(encoding="utf-8")
    assert "data:image/png;base64," in report and "<link" not in report
    assert "verdict ok (%)" in report and "motor.inductance" in report


def test_the_controller_model_stays_at_the_nominal_motor(study):
    nominal = _nominal_settings(study)
    assert nominal.control.motor.inductance == NOMINAL_L
    inductances = set()
    for record in _records(study):
        settings = with_values(nominal, record["values"])
        inductances.add(settings.motor.inductance)
        nominal_motor = settings.control.motor.resolve(settings.motor)
        assert build_smo(settings, nominal_motor).inductance_s == NOMINAL_L
        assert controller_params(settings).motor.inertia == 0.004
    assert len(inductances) == N and NOMINAL_L not in inductances


def test_a_reverse_run_mirrors_the_reference_and_the_load(study):
    records = _records(study)
    for forward, reverse in zip(records[::2], records[1::2], strict=True):
        assert reverse["values"]["reference.speed_rpm"] == -1500.0
        assert reverse["values"]["load.torque"] == -forward["values"]["load.torque"]
        assert reverse["values"]["motor.resistance"] == forward["values"]["motor.resistance"]


def test_the_draws_stay_within_the_tolerances(study):
    results = pd.read_parquet(study / "results.parquet")
    for key, (low, high) in BOUNDS.items():
        assert results[key].between(low, high).all(), key
    tolerances = parse_tolerances([], bldcsim.load_config("paper"))
    for key, (low, high) in BOUNDS.items():
        values = np.array([d[key] for d in draw(tolerances, 500, 1)])
        assert low <= values.min() and values.max() <= high, key
        assert values.min() < low + 0.1 * (high - low) and values.max() > high - 0.1 * (
            high - low), key
    inertia = np.array([d["motor.inertia"] for d in draw(tolerances, 2000, 1)])
    assert np.mean(inertia < 0.004) == pytest.approx(0.5, abs=0.05)  # log-uniform about J


def test_the_load_ranges_up_to_the_scenarios_own():
    for preset, torque in (("paper", 3.0), ("maxon_ec45_flat_24v", 0.0455)):
        load = {t.key: t for t in parse_tolerances([], bldcsim.load_config(preset))}
        assert (load["load.torque"].low, load["load.torque"].high) == (0.0, torque)


def test_the_same_seed_gives_the_same_draws():
    tolerances = parse_tolerances([], bldcsim.load_config("paper"))
    assert draw(tolerances, 20, 3) == draw(tolerances, 20, 3) != draw(tolerances, 20, 4)


def test_a_tolerance_replaces_its_default_or_adds_one():
    settings = bldcsim.load_config("paper")
    tolerances = {t.key: t for t in parse_tolerances(
        ["motor.resistance=0.3:0.35", "motor.damping=+-50%", "motor.inertia=×1:4"], settings)}
    assert len(tolerances) == len(default_tolerances(settings)) + 1
    assert (tolerances["motor.resistance"].low, tolerances["motor.resistance"].high) == (0.3,
                                                                                         0.35)
    assert tolerances["motor.damping"].low == pytest.approx(0.001)
    assert tolerances["motor.inertia"].high == pytest.approx(0.016)
    assert tolerances["motor.inertia"].log


def test_resume_runs_nothing_that_was_saved(study, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(study, copy)
    argv = ["robustness", "--n", str(N), "--seed", "5", *SHORT, "--workers", "1", "--out",
            str(copy), "--resume"]
    capsys.readouterr()
    assert main(argv) == 0
    assert f"({2 * N} simulated" not in capsys.readouterr().out
    assert all(record["session"] == 0 for record in _records(copy))
    (copy / "records" / "case-000004.json").unlink()  # as if killed before it was saved
    assert main(argv) == 0
    assert f"{2 * N} runs (1 simulated, {2 * N - 1} read back)" in capsys.readouterr().out
    assert [record["session"] for record in _records(copy)] == [0, 0, 0, 0, 2, 0]
    pd.testing.assert_frame_equal(
        pd.read_parquet(copy / "results.parquet").drop(columns=["wall_time_s", "session"]),
        pd.read_parquet(study / "results.parquet").drop(columns=["wall_time_s", "session"]))


def test_one_direction_only(tmp_path):
    out = tmp_path / "forward"
    assert main(["robustness", "--n", "2", *SHORT, "--workers", "1", "--directions",
                 "forward", "--out", str(out)]) == 0
    assert list(pd.read_csv(out / "summary.csv")["direction"]) == ["forward", "all"]


@pytest.mark.parametrize("tolerance", [
    "motor.resistanc=±30%",
    "motor.resistance=30%",
    "motor.resistance=±x%",
    "motor.resistance=0.5:0.1",
    "motor.resistance=0.1:inf",
    "motor.poles=±10%",
    "motor=±10%",
    "inverter.current_limit=±10%",
    "motor.inertia=x0:2",
    "motor.resistance",
])
def test_a_bad_tolerance_exits_2_with_one_line_naming_it(capsys, tmp_path, tolerance):
    assert main(["robustness", "--n", "2", "--tolerance", tolerance, "--out",
                 str(tmp_path / "bad"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"bldcsim: error: --tolerance {tolerance!r}: "), err
    assert not (tmp_path / "bad").exists()


def test_a_tolerance_outside_the_valid_settings_names_the_draw(capsys, tmp_path):
    assert main(["robustness", "--n", "2", "--tolerance", "motor.resistance=-1:-0.5", "--out",
                 str(tmp_path / "bad"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bldcsim: error: --tolerance: draw 0 (forward): motor.resistance: "), err


def test_bad_directions_are_refused():
    with pytest.raises(ConfigError, match="--directions"):
        parse_directions("forward,up")


def test_the_sensorless_paper_drive_passes_its_tolerances(tmp_path):
    # The study at its default tolerances on the paper preset, the controller's model at the
    # nominal motor: 25 draws of a seed no other test uses, forward and reverse (the full
    # 200-draw study's figures: Validation, "Robustness"). Ĵ within 10 % needs the Ke scale of the
    # RLS (it held in about half the runs without it).
    out = tmp_path / "paper"
    assert main(["robustness", "--n", "25", "--seed", "3", "--workers", "2", "--quiet",
                 "--out", str(out)]) == 0
    overall = pd.read_csv(out / "summary.csv").iloc[-1]
    assert overall["runs"] == 50
    assert overall["verdict_ok_pct"] >= 95.0
    assert overall["speed_within_1pct_pct"] >= 95.0
    assert overall["inertia_within_10pct_pct"] >= 90.0


@pytest.mark.parametrize("preset", ["maxon_ec45_flat_24v", "maxon_ec4pole32_48v"])
def test_the_sensorless_maxon_drives_pass_their_tolerances(tmp_path, preset):
    # The same on the two small motors, whose EMF is small beside R·I: Ĵ within 10 % needs
    # the RLS to take the EMF speed's bias by the resistance's error times the current apart
    # (it held in about half the runs without it, and in under two thirds of the EC-4pole's
    # without the shorter warm-up that lets the fit see a light rotor's first transient).
    out = tmp_path / preset
    assert main(["robustness", preset, "--n", "25", "--seed", "3", "--workers", "2",
                 "--quiet", "--out", str(out)]) == 0
    overall = pd.read_csv(out / "summary.csv").iloc[-1]
    assert overall["runs"] == 50
    assert overall["verdict_ok_pct"] >= 90.0
    assert overall["speed_within_1pct_pct"] >= 90.0
    assert overall["inertia_within_10pct_pct"] >= 85.0
