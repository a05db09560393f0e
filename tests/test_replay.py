"""bldcsim replay against the AM32 rigs' captures: what it writes, and how close the presets
come to the real rigs where the model is complete enough to say so."""

import json
from pathlib import Path

import pytest

from bldcsim.bench.capture import read_capture
from bldcsim.bench.replay import compare
from bldcsim.cli import main
from bldcsim.scenarios import load_config

DATA = Path(__file__).resolve().parents[1] / "data" / "am32"


def _replay(capture: Path, scenario: str, out: Path, capsys, *overrides: str) -> dict:
    options = [option for value in overrides for option in ("--set", value)]
    assert main(["replay", str(capture), "--scenario", scenario, "--out", str(out),
                 *options]) == 0
    printed = capsys.readouterr().out
    assert f"replay: {out / 'replay.json'}" in printed and "bus peak [V]" in printed
    assert (out / "figures" / "replay.png").stat().st_size > 10_000
    return json.loads((out / "replay.json").read_text())


def test_the_1404_square_wave_replay_meets_the_real_down_times_and_bus_peak(tmp_path, capsys):
    # Nothing of the square capture was fitted: AM32's plant values, the firmware's behaviour.
    summary = _replay(DATA / "VIMDRONES_L431" / "square2.jsonl.gz", "am32_vimdrones_1404",
                      tmp_path / "out", capsys)
    assert summary["measured"] and summary["steady"] == []
    down = [row for row in summary["square"] if row["direction"] == "down"]
    assert [row["delta"] for row in down] == pytest.approx([0.03 * k for k in range(1, 9)])
    for row in down:  # measured: 60/45 ms at 0.03, within 11 ms of the real from 0.06 on
        assert abs(row["sim_ms"] - row["real_ms"]) <= max(20.0, 0.2 * row["real_ms"]), row
    peak = summary["bus_peak_v"]
    assert peak["sim"] == pytest.approx(peak["real"], rel=0.10)  # measured 18.30 V, 17.97 V
    # The ESC's own count over the capture: one desync on the real rig, one simulated (on its
    # comparator, the firmware's check).
    assert summary["desyncs"]["real"] == 1
    assert abs(summary["desyncs"]["sim"] - 1) <= 2  # measured 1


def test_the_1404_sweep_replay_meets_the_real_steady_speeds(tmp_path, capsys):
    # The preset's ke, damping, drag and dead time are fitted on this sweep's speeds.
    summary = _replay(DATA / "VIMDRONES_L431" / "sweep1.jsonl.gz", "am32_vimdrones_1404",
                      tmp_path / "out", capsys)
    errors = {row["throttle"]: row["error_pct"] for row in summary["steady"]}
    assert sorted(errors) == pytest.approx([0.05 * k for k in range(1, 11)])
    assert max(abs(error) for error in errors.values()) < 2.1, errors  # measured 1.97 %
    assert summary["desyncs"] == {"real": 0, "sim": 0}
    assert summary["cut_outs"] == {"sim": 0}


def test_the_nano_sweep_replay_meets_the_real_steady_speeds_below_the_limiter(tmp_path,
                                                                              capsys):
    # The preset's ke, damping and drag are fitted on this sweep (its speeds and currents).
    # Left out: the 0.85-0.95 levels, on the real ESC's 8 A limiter, and 0.05 (18 % slow; at a
    # 5 % duty the dead time's share of the voltage turns on the sign of the current's ripple
    # at each turn-on, which the motor's inductance sets: Halls read the same speed, so the
    # real ESC's polling there is not the cause).
    summary = _replay(DATA / "VIMDRONES_NANO_2216" / "sweep1.jsonl.gz",
                      "am32_vimdrones_nano_2216", tmp_path / "out", capsys)
    errors = {row["throttle"]: row["error_pct"] for row in summary["steady"]}
    assert len(errors) == 19
    for level, error in errors.items():
        if 0.1 <= level <= 0.8:
            assert abs(error) < 1.6, (level, error)  # measured -1.33 ... +1.52 %
    assert max(abs(errors[level]) for level in (0.85, 0.9, 0.95)) < 3.5  # measured 3.24 %
    assert summary["desyncs"] == {"real": 0, "sim": 0}  # none on the real rig, none simulated


def test_a_throttle_profile_without_speeds_is_replayed_as_a_prediction(tmp_path, capsys):
    profile = tmp_path / "profile.csv"
    profile.write_text("t,throttle\n0.1,0.2\n2.6,0.4\n5.1,0.0\n")
    summary = _replay(profile, "am32_vimdrones_1404", tmp_path / "out", capsys)
    assert not summary["measured"]
    assert [row["throttle"] for row in summary["steady"]] == [0.2, 0.4]
    assert all(row["real_rpm"] is None and row["sim_rpm"] > 0 for row in summary["steady"])
    low, high = (row["sim_rpm"] for row in summary["steady"])
    assert 1.8 < high / low < 2.2  # the speed about in proportion to the duty
    assert summary["bus_peak_v"]["real"] is None


def test_a_replay_names_the_simulated_esc_s_stuck_rotor_cut_outs(tmp_path, capsys):
    # A locked rotor under the 1404's ESC (a comparator's 10 mV hysteresis deciding the level
    # at the virtual neutral, which a locked rotor's floating phase sits at): cut out once per
    # throttle-on, after more than 10 timeouts.
    profile = tmp_path / "profile.csv"
    profile.write_text("t,throttle\n0.05,0.3\n0.5,0.0\n0.6,0.3\n1.0,0.0\n")
    out = tmp_path / "out"
    options = [option for value in ("load.kind=locked", "control.comparator.hysteresis=0.01")
               for option in ("--set", value)]
    assert main(["replay", str(profile), "--scenario", "am32_vimdrones_1404", "--out",
                 str(out), *options]) == 0
    assert "stuck-rotor cut-outs, sim: 2" in capsys.readouterr().out
    assert json.loads((out / "replay.json").read_text())["cut_outs"] == {"sim": 2}


def test_a_replay_keeps_the_settings_it_simulated(tmp_path, capsys):
    profile = tmp_path / "profile.csv"
    profile.write_text("t,throttle\n0.05,0.2\n0.3,0.0\n")
    out = tmp_path / "out"
    _replay(profile, "am32_vimdrones_1404", out, capsys, "motor.damping=1.5e-7")
    saved = load_config(str(out / "config.toml"))
    assert saved.motor.damping == 1.5e-7  # the override
    assert saved.throttle.time == [0.05, 0.3] and saved.throttle.value == [0.2, 0.0]


def test_another_simulator_s_log_compares_without_a_count_of_cut_outs():
    # AM32's own simulator's log, compared as the simulation (the rigs' benchmark does so):
    # its telemetry has no cut-outs to count.
    log = read_capture(DATA / "VIMDRONES_L431" / "sitl_square_v2.jsonl.gz")
    summary = compare(log, log.status)
    assert summary["cut_outs"] == {"sim": None}
    assert summary["square"] and summary["bus_peak_v"]["sim"] > 12.0
