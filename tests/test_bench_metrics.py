"""Bench captures and their metrics: the AM32 rigs' reference values recomputed from the
captures, the metrics on series whose answer is known, and bad captures refused."""

import gzip
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bldcsim.bench.capture import CaptureError, read_capture
from bldcsim.bench.metrics import (
    holds,
    square_medians,
    square_mid,
    square_swings,
    steady_levels,
)
from bldcsim.cli import main

DATA = Path(__file__).resolve().parents[1] / "data" / "am32"
RIGS = {"VIMDRONES_L431": ("sweep1", "square2"), "VIMDRONES_NANO_2216": ("sweep1", "square1")}


def _expected(rig: str) -> dict:
    return json.loads((DATA / rig / "expected.json").read_text())


def _metrics_of(path: Path):
    capture = read_capture(path)
    status = capture.status
    t, rpm = status["t"].to_numpy(), status["rpm"].to_numpy()
    mid = capture.square_mid if capture.square_mid is not None else square_mid(capture.commands)
    steady = steady_levels(capture.commands, t, rpm, capture.end_time_s)
    swings = square_swings(capture.commands, t, rpm, capture.end_time_s, mid)
    return capture, steady, swings


def test_the_1404_sweep_gives_its_expected_steady_speeds():
    # The mean of the last 60 % of each 4 s hold, both legs pooled: 4372/8576/12956/17105/21004
    # rpm at 0.10..0.50; the rig's expected.json holds 4373, 8577, 12965, 17106, 21004 (within
    # 9 rpm, 0.07 %: its values were taken from another window of the same capture).
    _, steady, _ = _metrics_of(DATA / "VIMDRONES_L431" / "sweep1.jsonl.gz")
    for level, rpm in _expected("VIMDRONES_L431")["steady"]["levels"].items():
        assert steady[float(level)] == pytest.approx(rpm, abs=10.0)
    got = [round(steady[level]) for level in (0.1, 0.2, 0.3, 0.4, 0.5)]
    assert got == [4372, 8576, 12956, 17105, 21004]
    assert len(steady) == 10  # 0.05 … 0.50


def test_the_nano_sweep_gives_its_expected_steady_speeds():
    # The Nano's expected values are its sweep1's; its top levels sit on the 8 A limiter.
    _, steady, _ = _metrics_of(DATA / "VIMDRONES_NANO_2216" / "sweep1.jsonl.gz")
    for level, rpm in _expected("VIMDRONES_NANO_2216")["steady"]["levels"].items():
        assert steady[float(level)] == pytest.approx(rpm, abs=1.5)
    assert max(steady) == 0.95


@pytest.mark.parametrize("rig", RIGS)
def test_the_square_captures_give_their_expected_down_times(rig):
    _, _, swings = _metrics_of(DATA / rig / f"{RIGS[rig][1]}.jsonl.gz")
    medians = square_medians(swings)
    for delta, down_ms in _expected(rig)["square"]["down_ms"].items():
        assert round(1e3 * medians[(float(delta), "down")]) == down_ms
    assert {delta for delta, _ in medians} == {round(0.03 * k, 4) for k in range(1, 9)}
    assert not any(swing.desync for swing in swings)


def _square_series(tau: float, deltas=(0.05, 0.1), mid=0.5, hold=1.2, dt=0.005, dip=None):
    """Commands of a square wave about ``mid`` and a first-order speed response to them
    (1000 rpm per 0.1 of throttle plus 2000), sampled every ``dt``."""
    times, values, t = [0.0], [mid], 2.0
    for delta in deltas:
        for value in (mid + delta, mid - delta, mid + delta, mid):
            times.append(t)
            values.append(value)
            t += hold
    commands = pd.DataFrame({"t": times, "throttle": values})
    grid = np.arange(0.0, t, dt)
    rpm = np.empty_like(grid)
    speed = 2000.0 + 10000.0 * mid
    for j, now in enumerate(grid):
        target = 2000.0 + 10000.0 * values[np.searchsorted(times, now, side="right") - 1]
        speed += (target - speed) * (1.0 - math.exp(-dt / tau))
        rpm[j] = speed
    if dip is not None:
        rpm[(grid > dip) & (grid < dip + 0.05)] = 0.0
    return commands, grid, rpm, t


def test_a_first_order_response_takes_tau_ln9_from_10_to_90_percent():
    tau = 0.04
    commands, t, rpm, end = _square_series(tau)
    swings = square_swings(commands, t, rpm, end, square_mid(commands))
    # Per delta: up (mid-d to mid+d) once, down (mid+d to mid-d) once.
    assert sorted((s.delta, s.direction) for s in swings) == [
        (0.05, "down"), (0.05, "up"), (0.1, "down"), (0.1, "up")]
    for swing in swings:
        assert swing.time_s == pytest.approx(tau * math.log(9.0), abs=0.0051)
    # Only the first hold (2 s at mid) is a level: the 1.2 s holds are a dynamic profile's.
    assert steady_levels(commands, t, rpm, end) == {0.5: pytest.approx(7000.0)}


def test_a_collapse_in_a_swing_is_a_desync_and_not_timed():
    commands, t, rpm, end = _square_series(0.04, deltas=(0.1,), dip=2.0 + 1.2 + 0.3)
    assert square_mid(commands) is None  # 0.5 and 0.6 are commanded equally often
    swings = square_swings(commands, t, rpm, end, 0.5)
    flagged = [s for s in swings if s.desync]
    assert len(flagged) == 1 and flagged[0].direction == "down"
    assert (0.1, "down") not in square_medians(swings)


def test_a_steady_level_is_the_mean_of_the_last_60_percent_of_its_holds():
    commands = pd.DataFrame({"t": [0.0, 5.0, 10.0], "throttle": [0.2, 0.4, 0.2]})
    t = np.arange(0.0, 15.0, 0.01)
    rpm = np.where(t < 5.0, 1000.0, np.where(t < 10.0, 3000.0, 1200.0))
    rpm[(t > 5.0) & (t < 6.5)] = 9999.0  # the first 40 % (2 s) of the second hold is left out
    levels = steady_levels(commands, t, rpm, 15.0)
    assert levels[0.4] == pytest.approx(3000.0)
    assert levels[0.2] == pytest.approx(1100.0, rel=1e-3)  # both legs pooled
    assert [h.previous for h in holds(commands, 15.0)] == [0.0, 0.2, 0.4]


def test_a_csv_capture_reads_as_its_jsonl_original(tmp_path):
    original = read_capture(DATA / "VIMDRONES_L431" / "sweep1.jsonl.gz")
    status = original.status
    index = np.searchsorted(original.commands["t"], status["t"], side="right") - 1
    throttle = np.where(index >= 0, original.commands["throttle"].to_numpy()[index], 0.0)
    path = tmp_path / "sweep.csv.gz"
    frame = pd.DataFrame({"t": status["t"], "throttle": throttle, "rpm": status["rpm"],
                          "v_bus": status["v_bus"]})
    path.write_bytes(gzip.compress(frame.to_csv(index=False).encode()))
    again = read_capture(path)
    a = steady_levels(original.commands, status["t"].to_numpy(), status["rpm"].to_numpy(),
                      original.end_time_s)
    b = steady_levels(again.commands, again.status["t"].to_numpy(),
                      again.status["rpm"].to_numpy(), again.end_time_s)
    # The CSV's commands fall on the first sample after each command: within 5 ms.
    assert b.keys() == a.keys()
    for level in a:
        assert b[level] == pytest.approx(a[level], rel=2e-3)


def test_a_throttle_profile_without_speeds_is_a_prediction(tmp_path):
    path = tmp_path / "profile.csv"
    path.write_text("t,throttle\n0.0,0.1\n1.0,0.3\n2.0,0.0\n")
    capture = read_capture(path)
    assert not capture.measured
    assert capture.commands["throttle"].tolist() == [0.1, 0.3, 0.0]
    assert capture.end_time_s == 2.0


BAD = {
    "no_throttle.jsonl": ('{"t": 0.1, "type": "status", "rpm": 0, "volt": 12}\n',
                          "no throttle command"),
    "negative.jsonl": ('{"t": 0.1, "type": "cmd", "throttle": -0.2}\n',
                       "throttle -0.2 at t = 0.1 s is outside [0, 1]"),
    "order.jsonl": ('{"t": 0.5, "type": "cmd", "throttle": 0.2}\n'
                    '{"t": 0.2, "type": "cmd", "throttle": 0.3}\n',
                    "throttle commands out of time order (t = 0.2 s after 0.5 s)"),
    "status_order.csv": ("t,throttle,rpm\n0.0,0.1,0\n0.2,0.1,100\n0.1,0.1,200\n",
                         "out of time order"),
    "capture.txt": ("t,throttle\n0,0.1\n", "unknown capture format"),
    "broken.jsonl": ('{"t": 0.1, "type": "cmd"\n', "line 1: not a capture row"),
    "columns.csv": ("time,thr\n0,0.1\n", "no column t, throttle"),
}


@pytest.mark.parametrize("name", BAD)
def test_a_bad_capture_is_refused_in_one_line_naming_what_is_wrong(tmp_path, name, capsys):
    text, message = BAD[name]
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(CaptureError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        read_capture(path)
    assert main(["replay", str(path), "--scenario", "am32_vimdrones_1404",
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bldcsim: error: ") and message in err[0]


def test_a_missing_or_corrupt_capture_is_refused(tmp_path, capsys):
    assert main(["replay", str(tmp_path / "none.jsonl"), "--scenario",
                 "am32_vimdrones_1404"]) == 2
    assert "cannot be read" in capsys.readouterr().err
    path = tmp_path / "bad.jsonl.gz"
    path.write_bytes(b"not gzip")
    with pytest.raises(CaptureError, match="cannot be read"):
        read_capture(path)


def test_a_capture_too_short_to_replay_or_damaged_inside_is_refused(tmp_path, capsys):
    short = tmp_path / "short.csv"
    short.write_text("t,throttle\n0,0.5\n")
    assert main(["replay", str(short), "--scenario", "am32_vimdrones_1404"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the capture spans 0 s; a replay needs at least" in err[0]
    damaged = tmp_path / "damaged.jsonl.gz"
    body = gzip.compress(b'{"t": 0.1, "type": "cmd", "throttle": 0.2}\n' * 200)
    damaged.write_bytes(body[:20] + b"\xff" * 40 + body[60:])
    with pytest.raises(CaptureError, match="cannot be read"):
        read_capture(damaged)


def test_replay_refuses_a_scenario_that_is_no_throttle_drive(tmp_path, capsys):
    path = tmp_path / "p.csv"
    path.write_text("t,throttle\n0.0,0.1\n1.0,0.0\n")
    assert main(["replay", str(path), "--scenario", "paper"]) == 2
    err = capsys.readouterr().err
    assert "'paper' is not a throttle drive" in err and "control.speed_controller" in err
