"""The two AM32 bench rigs: the real captures, AM32's own simulator (its SITL logs) and bldcsim,
through the same metric code; the replay's wall time beside the calibration.

    python benchmarks/bench_am32_rigs.py [--fit]

``--fit`` first fits ke, damping and the drag, and on the 1404 its effective dead time
(``bldcsim.bench.fit``, on each rig's steady sweep alone), and prints them; the replays then use
the presets as they are, each holding its fit (see the presets).
"""

import subprocess
import sys
import time
from pathlib import Path

from bench_long_run import calibration_rate

from bldcsim.bench.capture import read_capture
from bldcsim.bench.fit import fit_steady
from bldcsim.bench.replay import compare, run_replay
from bldcsim.scenarios import load_config

DATA = Path(__file__).resolve().parents[1] / "data" / "am32"
RIGS = {
    "am32_vimdrones_1404": ("VIMDRONES_L431", "sweep1", "square2",
                            {"sweep1": "sitl_sweep_v2", "square2": "sitl_square_v2"}),
    "am32_vimdrones_nano_2216": ("VIMDRONES_NANO_2216", "sweep1", "square1",
                                 {"square1": "sitl_square_v1"}),
}
# The settings fitted per rig, and whether its sweep's bus current is a valid reading (the
# 1404's sweep1 ran stock firmware, whose current sense read +3.27 A at standstill).
FITTED = {"am32_vimdrones_1404": (("motor.ke", "motor.damping", "load.torque",
                                   "inverter.dead_time"), False),
          "am32_vimdrones_nano_2216": (("motor.ke", "motor.damping", "load.torque"), True)}


HOLD_S = {"am32_vimdrones_1404": 1.0, "am32_vimdrones_nano_2216": 2.5}
"""Each steady level's hold in the fit: several mechanical time constants (the Nano's propeller
makes its own about 0.3 s)."""


def _number(value, digits=0) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def table(name: str, capture: str, real_sim: dict, sitl: dict | None) -> None:
    """Print the steady and square comparison of one capture."""
    print(f"\n{name} / {capture}")
    sitl_steady = {row["throttle"]: row["real_rpm"] for row in (sitl or {}).get("steady", [])}
    for row in real_sim["steady"]:
        level = row["throttle"]
        other = sitl_steady.get(level)
        other_error = (100.0 * (other / row["real_rpm"] - 1.0)
                       if other is not None and row["real_rpm"] else None)
        print(f"  steady {level:.2f}: real {_number(row['real_rpm'])} rpm, AM32 SITL "
              f"{_number(other)} ({_number(other_error, 2)} %), bldcsim "
              f"{_number(row['sim_rpm'])} ({_number(row['error_pct'], 2)} %)")
    sitl_square = {(row["delta"], row["direction"]): row["real_ms"]
                   for row in (sitl or {}).get("square", [])}
    for row in real_sim["square"]:
        key = (row["delta"], row["direction"])
        print(f"  square {row['delta']:.2f} {row['direction']:>4}: real "
              f"{_number(row['real_ms'])} ms, AM32 SITL {_number(sitl_square.get(key))}, "
              f"bldcsim {_number(row['sim_ms'])}")
    peak = real_sim["bus_peak_v"]
    sitl_peak = (sitl or {}).get("bus_peak_v", {}).get("real")
    print(f"  bus peak: real {_number(peak['real'], 2)} V, AM32 SITL {_number(sitl_peak, 2)}, "
          f"bldcsim {_number(peak['sim'], 2)}; desyncs real {real_sim['desyncs']['real']}, "
          f"bldcsim {real_sim['desyncs']['sim']}")


def main(fit: bool) -> None:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, cwd=Path(__file__).parent).stdout.strip()
    print(f"commit {commit or '?'}, {time.strftime('%Y-%m-%d')}; calibration before: "
          f"{calibration_rate():.1f} M iterations per s", flush=True)
    for preset, (folder, sweep, square, sitl_logs) in RIGS.items():
        settings = load_config(preset)
        if fit:
            started = time.perf_counter()
            parameters, currents = FITTED[preset]
            result = fit_steady(settings, read_capture(DATA / folder / f"{sweep}.jsonl.gz"),
                                parameters, hold_s=HOLD_S[preset], currents=currents)
            print(f"\n{preset}: fitted on {sweep} in {time.perf_counter() - started:.0f} s "
                  f"({result.evaluations} runs):")
            for path, value in result.values.items():
                print(f"  {path} = {value:.6g} (was {result.start[path]:.6g})")
            print("  steady errors %: " + ", ".join(
                f"{level:.2f}: {error:+.2f}"
                for level, error in zip(result.levels, result.error_pct, strict=True)))
        for name in (sweep, square):
            capture = read_capture(DATA / folder / f"{name}.jsonl.gz")
            started = time.perf_counter()
            replay = run_replay(settings, capture)
            wall = time.perf_counter() - started
            sitl = None
            if name in sitl_logs:
                log = read_capture(DATA / folder / f"{sitl_logs[name]}.jsonl.gz")
                sitl = compare(log, log.status)
            table(preset, name, replay.summary, sitl)
            print(f"  replay of {capture.end_time_s:.1f} s in {wall:.1f} s wall "
                  f"({capture.end_time_s / wall:.1f} sim-s per wall-s, compile included on the "
                  f"first)", flush=True)
    print(f"\ncalibration after: {calibration_rate():.1f} M iterations per s")


if __name__ == "__main__":
    main("--fit" in sys.argv[1:])
