"""``bldcsim sweep``: cases, outputs, local and dask runs alike, resume, bad input."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import bldcsim
from bldcsim.cli import main
from bldcsim.tuning.cases import Range, grid, monte_carlo, parse_vary
from bldcsim.tuning.sweep import CaseTask, run_case

SHORT = ["--set", "control.sensorless=false", "--set", "simulation.duration=0.3",
         "--set", "load.time=0.1", "--set", "sensors.current_noise=0.05", "--quiet"]
VARY = ["--vary", "motor.inertia=0.003:0.006", "--vary", "sensors.seed=0:9", "--n", "4"]
KEYS = ["motor.inertia", "sensors.seed"]


def _fails(capsys, argv: list[str], option: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    assert option in err


def _table(folder: Path) -> pd.DataFrame:
    """results.parquet without the columns that differ between runs of the same cases."""
    return pd.read_parquet(folder / "results.parquet").drop(columns=["wall_time_s", "session"])


@pytest.fixture(scope="module")
def swept(tmp_path_factory) -> Path:
    """A small Monte Carlo sweep on two local workers."""
    out = tmp_path_factory.mktemp("sweep") / "local"
    assert main(["sweep", *VARY, *SHORT, "--workers", "2", "--out", str(out)]) == 0
    return out


def test_monte_carlo_is_seeded_within_range_and_rounds_integer_settings():
    ranges = [Range("motor.inertia", 0.003, 0.006), Range("sensors.seed", 0, 9)]
    cases = monte_carlo(ranges, 50, seed=7)
    assert cases == monte_carlo(ranges, 50, seed=7) != monte_carlo(ranges, 50, seed=8)
    inertia = np.array([case["motor.inertia"] for case in cases])
    assert inertia.min() >= 0.003 and inertia.max() <= 0.006
    assert all(type(case["sensors.seed"]) is int and 0 <= case["sensors.seed"] <= 9
               for case in cases)


def test_grid_takes_every_combination():
    cases = grid([Range("motor.inertia", 1.0, 3.0), Range("motor.damping", 0.0, 1.0)], 3)
    assert len(cases) == 9
    assert cases[:2] == [{"motor.inertia": 1.0, "motor.damping": 0.0},
                         {"motor.inertia": 1.0, "motor.damping": 0.5}]
    assert {case["motor.inertia"] for case in cases} == {1.0, 2.0, 3.0}


def test_parse_vary():
    assert parse_vary(["motor.ke = 0.3:0.5"]) == [Range("motor.ke", 0.3, 0.5)]


def test_a_failing_case_is_recorded_never_raised():
    outcome = run_case(CaseTask(bldcsim.load_config("paper"), {"motor.inertia": -1.0}))
    assert outcome["status"] == "error" and "inertia" in outcome["reason"]
    assert outcome["metrics"] == {}


def test_sweep_writes_results_summary_and_figures(swept):
    results = pd.read_parquet(swept / "results.parquet")
    assert len(results) == 4 and results.case.tolist() == [0, 1, 2, 3]
    assert {*KEYS, "final_speed_rpm", "emf_rms_error_pct", "status", "reason"} <= set(results)
    assert (results.status == "ok").all()
    assert results["sensors.seed"].dtype == np.int64
    assert results["motor.inertia"].between(0.003, 0.006).all()
    summary = pd.read_csv(swept / "summary.csv").set_index("metric")
    speed = summary.loc["final_speed_rpm"]
    assert speed["count"] == 4
    assert speed["min"] <= speed["p50"] <= speed["max"]
    assert speed["mean"] == pytest.approx(results.final_speed_rpm.mean())
    assert 0.0 <= speed["pass_pct"] <= 100.0 and "1500" in speed["criterion"]
    for name in ("histograms", *(f"scatter-{key}" for key in KEYS)):
        assert (swept / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    records = sorted((swept / "records").glob("*.json"))
    assert len(records) == 4
    assert json.loads(records[0].read_text())["values"]["motor.inertia"] == \
        results["motor.inertia"][0]


def test_a_dask_cluster_gives_the_same_table(swept, tmp_path, capsys):
    from distributed import Client, LocalCluster

    from bldcsim.tuning.execution import worker_cache_folder

    # The workers start with another NUMBA_CACHE_DIR: the sweep gives them the parent's.
    elsewhere = {"NUMBA_CACHE_DIR": str(tmp_path / "elsewhere")}
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True,
                      dashboard_address=None, env=elsewhere) as cluster:
        argv = ["sweep", *VARY, *SHORT, "--scheduler", cluster.scheduler_address,
                "--out", str(tmp_path / "dask")]
        assert main(argv) == 0
        with Client(cluster) as client:
            folders = set(client.run(worker_cache_folder).values())
    assert folders == {worker_cache_folder()}
    assert "4 simulated" in capsys.readouterr().out
    pd.testing.assert_frame_equal(_table(tmp_path / "dask"), _table(swept))


def test_cases_from_a_csv_file(tmp_path):
    cases = tmp_path / "cases.csv"
    cases.write_text("motor.inertia,sensors.position,control.pi.bandwidth\n"
                     "0.004,hall,\n0.005,encoder,60\n")
    out = tmp_path / "out"
    assert main(["sweep", "--cases", str(cases), *SHORT, "--out", str(out), "--workers", "1"]) == 0
    results = pd.read_parquet(out / "results.parquet")
    assert results["sensors.position"].tolist() == ["hall", "encoder"]
    assert results["control.pi.bandwidth"].tolist() == [50.0, 60.0]  # empty: the scenario's
    assert (results.status == "ok").all()


def test_resume_simulates_only_what_is_missing(swept, tmp_path, capsys):
    out = tmp_path / "resumed"
    assert main(["sweep", *VARY, *SHORT, "--workers", "1", "--out", str(out)]) == 0
    kept = {path.name: path.read_bytes() for path in (out / "records").glob("*.json")}
    for name in ("case-000001.json", "case-000003.json"):
        (out / "records" / name).unlink()
        del kept[name]
    (out / "results.parquet").unlink()
    capsys.readouterr()
    assert main(["sweep", *VARY, *SHORT, "--workers", "2", "--out", str(out), "--resume"]) == 0
    assert "(2 simulated, 2 read back)" in capsys.readouterr().out
    for name, content in kept.items():
        assert (out / "records" / name).read_bytes() == content
    results = pd.read_parquet(out / "results.parquet")
    assert results.session.tolist() == [0, 1, 0, 1]
    pd.testing.assert_frame_equal(_table(out), _table(swept))


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--vary", "motor.resistence=0.3:0.5", "--n", "2"], "motor.resistence"),
        (["--vary", "motor.inertia=0.006:0.003", "--n", "2"], "--vary"),
        (["--vary", "motor.inertia=a:b", "--n", "2"], "--vary"),
        (["--vary", "motor.inertia=0.003", "--n", "2"], "--vary"),
        (["--vary", "motor.inertia=0.003:inf", "--n", "2"], "--vary"),
        (["--vary", "motor.inertia=-2:-1", "--n", "2"], "motor.inertia"),
        (["--vary", "motor.inertia=0.003:0.006"], "--n"),
        (["--vary", "motor.inertia=0.003:0.006", "--n", "0"], "--n"),
        (["--vary", "motor.inertia=0.003:0.006", "--n", "two"], "--n"),
        (["--vary", "motor=0.003:0.006", "--n", "2"], "motor"),
        ([], "--vary"),
        (["--vary", "motor.inertia=0.003:0.006", "--n", "2", "--seed", "-1"], "--seed"),
        (["--vary", "motor.inertia=0.003:0.006", "--n", "2", "--workers", "x"], "--workers"),
        (["--vary", "motor.inertia=0.003:0.006", "--n", "2", "--set", "motor.poles=3"],
         "motor.poles"),
    ],
)
def test_bad_sweep_input_is_one_line_and_exit_2(capsys, tmp_path, argv, option):
    _fails(capsys, ["sweep", "--quiet", "--out", str(tmp_path / "out"), *argv], option)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("content", "what"),
    [
        (None, "not found"),
        ("", "empty"),
        ("motor.inertia\n", "no cases"),
        ("motor.inertia,motor.ke\n0.004\n", "row 2"),
        ("motor.inertia,motor.inertia\n0.004,0.005\n", "distinct"),
        ("motor.inertai\n0.004\n", "motor.inertai"),
        ("motor.inertia\n0.004\nabc\n", "row 3"),
        ("motor.inertia\n0.004\n-1\n", "row 3"),
    ],
)
def test_bad_cases_file_is_one_line_and_exit_2(capsys, tmp_path, content, what):
    cases = tmp_path / "cases.csv"
    if content is not None:
        cases.write_text(content)
    argv = ["sweep", "--cases", str(cases), "--quiet", "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--cases" in err and what in err, err
    assert not (tmp_path / "out").exists()


def test_sweep_refuses_a_used_folder_and_other_cases_on_resume(capsys, swept, tmp_path):
    _fails(capsys, ["sweep", *VARY, *SHORT, "--out", str(swept)], "--out")
    other = ["--vary", "motor.inertia=0.003:0.007", "--n", "4"]
    _fails(capsys, ["sweep", *other, *SHORT, "--out", str(swept), "--resume"], "--resume")
    cases = tmp_path / "cases.csv"
    cases.write_text("motor.inertia\n0.004\n")
    _fails(capsys, ["sweep", *VARY, "--cases", str(cases), "--out", str(tmp_path / "o")],
           "--cases")
