"""``bldcsim tune``: constraints, the front, outputs, determinism, kill -9 and resume, bad input."""

import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import bldcsim
from bldcsim.build import controller_params
from bldcsim.cli import main
from bldcsim.tuning.evaluation import (
    PENALTY,
    GainsTask,
    evaluate_gains,
    evaluation_overrides,
)
from bldcsim.tuning.front import choose, knee, non_dominated
from bldcsim.tuning.gains import ObserverGains, SlidingConditions, scenario_gains

POP, GEN = 6, 3
SMALL = ["--pop", str(POP), "--gen", str(GEN), "--duration", "0.6", "--seed", "2", "--quiet"]
OBJECTIVES = ["emf_error_pct", "noise_sensitivity_v"]


def _fails(capsys, argv: list[str], option: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert option in err


@pytest.fixture(scope="module")
def tuned(tmp_path_factory) -> Path:
    """The folder of a small search on two workers."""
    out = tmp_path_factory.mktemp("tune") / "out"
    assert main(["tune", *SMALL, "--workers", "2", "--out", str(out)]) == 0
    return out


def test_constraints_follow_the_paper_notes():
    paper = bldcsim.load_config("paper")
    conditions = SlidingConditions.of(paper)
    assert conditions.emf_peak == pytest.approx(4 / 3 * 0.4 * 1500 * math.pi / 30, rel=1e-3)
    assert max(conditions.constraints(scenario_gains(paper))) < 0.0  # the defaults: feasible
    weak = conditions.constraints(ObserverGains(2e3, 0.5, 0.05))  # k1 = 100 A/s
    assert weak[0] > 0.0 and weak[1] < 0.0
    fast = conditions.constraints(ObserverGains(2e4, 2.0, 1.0))  # k1·Tc/Φ = 1.6
    assert fast[1] == pytest.approx(0.6) and fast[0] < 0.0


def test_scenario_gains_reproduce_the_derived_defaults():
    paper = bldcsim.load_config("paper")
    gains = scenario_gains(paper)
    assert gains.bandwidth == pytest.approx(0.2 / paper.control.control_period)
    assert gains.damping == pytest.approx(1.0)
    derived = controller_params(paper).position
    k1, k3 = SlidingConditions.of(paper).gains(gains)
    assert (k1, k3) == pytest.approx((derived.k1, derived.k3))


def test_front_knee_and_choice():
    points = np.array([[1.0, 9.0], [2.0, 4.0], [4.0, 2.0], [9.0, 1.0], [5.0, 5.0], [2.0, 4.0]])
    assert non_dominated(points).tolist() == [True, True, True, True, False, True]
    front = points[:4]
    assert knee(front) in (1, 2)
    assert choose(front, first_limit=1.5) == 0  # only the first is within the limit
    assert choose(front, first_limit=0.5) == knee(front)  # none is: the whole front


def test_a_failed_evaluation_is_recorded_never_raised():
    task = GainsTask(bldcsim.load_config("paper"), ObserverGains(-1.0, 1.0, 0.5), 0.05)
    outcome = evaluate_gains(task)
    assert outcome["status"] == "error"
    assert "observer.bandwidth" in outcome["reason"]
    assert outcome["emf_error_pct"] == outcome["noise_sensitivity_v"] == PENALTY


def test_an_evaluation_that_misses_its_speed_fails():
    settings = bldcsim.load_config("paper", evaluation_overrides(0.6))
    outcome = evaluate_gains(GainsTask(settings, ObserverGains(2e3, 2.0, 0.3), 0.05))
    assert outcome["status"] == "not_tracking"  # about 1150 rpm: the estimate lags too much
    assert outcome["reason"].startswith("noiseless run: at t = ")
    assert outcome["emf_error_pct"] == PENALTY


def test_tune_writes_the_four_outputs(tuned):
    evaluations = pd.read_parquet(tuned / "evaluations.parquet")
    search = evaluations[evaluations.role == "search"]
    assert len(search) == POP * GEN
    assert sorted(zip(search.generation, search["index"], strict=True)) == [
        (g, k) for g in range(GEN) for k in range(POP)]
    assert (evaluations.role == "default").sum() == 1
    assert {"k1", "k3", "g_reaching", "g_discrete", "g_gain_ratio", "status", "reason",
            *OBJECTIVES} <= set(evaluations.columns)
    assert (tuned / "pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    front = pd.read_csv(tuned / "pareto.csv")
    assert len(front) >= 1 and front.chosen.sum() == 1
    f = front[OBJECTIVES].to_numpy()
    for i in range(len(f)):
        for j in range(len(f)):
            assert not (np.all(f[j] <= f[i]) and np.any(f[j] < f[i])), (i, j)
    usable = search[(search.status == "ok") & search.feasible]
    assert set(front.bandwidth) <= set(usable.bandwidth)
    for point in usable[OBJECTIVES].to_numpy():  # every other usable point is dominated
        assert np.any(np.all(f <= point, axis=1))
    best = tomllib.loads((tuned / "best.toml").read_text())
    chosen = front[front.chosen].iloc[0]
    assert best["observer"] == pytest.approx(
        {name: chosen[name] for name in ("bandwidth", "damping", "boundary_layer")})


def test_the_same_seed_gives_the_same_front(tuned, tmp_path, capsys):
    assert main(["tune", *SMALL, "--workers", "1", "--out", str(tmp_path / "again")]) == 0
    capsys.readouterr()
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "again" / "pareto.csv"),
                                  pd.read_csv(tuned / "pareto.csv"))
    assert (tmp_path / "again" / "best.toml").read_text() == (tuned / "best.toml").read_text()


def test_the_chosen_gains_meet_the_sensorless_figures_on_the_paper_preset(tuned):
    best = tomllib.loads((tuned / "best.toml").read_text())
    overrides = {f"observer.{name}": str(value) for name, value in best["observer"].items()}
    settings = bldcsim.load_config("paper", {"control.sensorless": "true", **overrides})
    m = bldcsim.simulate(settings).metrics
    assert m["emf_rms_error_pct"] <= 4.0
    assert m["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    assert m["speed_est_rms_error_rpm"] <= 2.0


def test_kill_9_then_resume_loses_and_repeats_nothing(tuned, tmp_path, capsys):
    out = tmp_path / "killed"
    records = out / "records"
    command = [sys.executable, "-m", "bldcsim.cli", "tune", *SMALL, "--workers", "1",
               "--out", str(out)]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 180.0
    while len(list(records.glob("*.json"))) < 4 and time.monotonic() < deadline:
        assert process.poll() is None, "the run ended before it could be killed"
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the command and its worker process
    process.wait()
    saved = {path.name: path.read_bytes() for path in records.glob("*.json")}
    assert 4 <= len(saved) < POP * GEN + 1
    assert not (out / "pareto.csv").exists()

    assert main(["tune", *SMALL, "--workers", "2", "--out", str(out), "--resume"]) == 0
    simulated = POP * GEN + 1 - len(saved)
    assert f"({simulated} simulated, {len(saved)} read back)" in capsys.readouterr().out
    for name, content in saved.items():
        assert (records / name).read_bytes() == content
    evaluations = pd.read_parquet(out / "evaluations.parquet")
    assert len(evaluations) == POP * GEN + 1
    assert (evaluations.session == 1).sum() == simulated
    assert not list(out.rglob("*.tmp"))
    pd.testing.assert_frame_equal(pd.read_csv(out / "pareto.csv"),
                                  pd.read_csv(tuned / "pareto.csv"))


def test_a_search_without_a_usable_point_still_writes_its_outputs(tmp_path, capsys):
    out = tmp_path / "out"  # 0.1 s is too short to start: every evaluation misses its speed
    argv = ["tune", "--pop", "2", "--gen", "1", "--duration", "0.1", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    assert "0 on the Pareto front" in capsys.readouterr().out
    assert (pd.read_parquet(out / "evaluations.parquet").status == "start_failed").all()
    assert len(pd.read_csv(out / "pareto.csv")) == 0
    assert (out / "pareto.png").exists()
    best = tomllib.loads((out / "best.toml").read_text())["observer"]
    assert best["bandwidth"] == pytest.approx(1e4)  # the scenario's own gains


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--pop", "1"], "--pop"),
        (["--pop", "many"], "--pop"),
        (["--gen", "0"], "--gen"),
        (["--duration", "-0.5"], "--duration"),
        (["--noise", "nan"], "--noise"),
        (["--seed", "1.5"], "--seed"),
        (["--workers", "0"], "--workers"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "--workers"),
        (["--scheduler", "nowhere"], "--scheduler"),
        (["--set", "observer.bandwith=1e4"], "observer.bandwith"),
        (["--resume"], "--resume"),
    ],
)
def test_bad_tune_input_is_one_line_and_exit_2(capsys, tmp_path, argv, option):
    out = [] if "--resume" in argv else ["--out", str(tmp_path / "out")]
    _fails(capsys, ["tune", "--quiet", *out, *argv], option)
    assert not (tmp_path / "out" / "records").exists()


def test_tune_refuses_a_used_folder_and_other_options_on_resume(capsys, tuned, tmp_path):
    used = tmp_path / "used"
    used.mkdir()
    (used / "notes.txt").write_text("mine")
    _fails(capsys, ["tune", *SMALL, "--out", str(used)], "--out")
    assert (used / "notes.txt").read_text() == "mine"
    _fails(capsys, ["tune", *SMALL, "--out", str(tuned)], "--out")
    other = [*SMALL[:SMALL.index("--seed")], "--seed", "3", "--quiet"]
    _fails(capsys, ["tune", *other, "--out", str(tuned), "--resume"], "--resume")
