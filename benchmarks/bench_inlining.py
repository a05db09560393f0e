"""Compiling with numba's inlining and without it (``BLDCSIM_INLINE``, bldcsim.inlining): the
first run's compile time in an empty cache and the warm run's speed of several drives.

For each drive and each mode a fresh process builds the drive in an empty numba cache (the
compile time), then runs it once and three more times (best simulated seconds per wall
second); the modes are taken in turn, drive by drive, so that a drift of this shared machine's
speed hits both alike. The final speeds are printed to show that the runs are the same. A
calibration (:func:`bench_long_run.calibration_rate`) is printed before and after.

Run: ``python benchmarks/bench_inlining.py [DRIVE ...]`` (default: every one of
:data:`DRIVES`).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_long_run import calibration_rate

ROOT = Path(__file__).resolve().parents[1]
DRIVES = {  # the paper's motor but for the ESC, 1 s each
    "sensorless": ("paper", {}),
    "sensored": ("paper", {"control.sensorless": False}),
    "six-step": ("paper", {"control.sensorless": False, "sensors.position": "hall",
                           "control.commutation": "six_step", "control.control_period": 5e-5}),
    "zero-crossing": ("paper", {"control.commutation": "six_step",
                                "control.position": "zero_crossing",
                                "control.control_period": 5e-5}),
    "esc": ("am32_vimdrones_1404", {}),
}
MODES = ("always", "never")
MEASURE = """
import json, sys, time, warnings
warnings.simplefilter("ignore")
import bldcsim
from bldcsim.simulation import CompiledRun
preset, overrides = json.loads(sys.argv[1])
settings = bldcsim.load_config(preset, {**overrides, "simulation.duration": 1.0})
started = time.perf_counter()
CompiledRun(settings)
compile_s = time.perf_counter() - started
bldcsim.simulate(settings)
best = 0.0
for _ in range(3):
    started = time.perf_counter()
    result = bldcsim.simulate(settings)
    best = max(best, 1.0 / (time.perf_counter() - started))
print(json.dumps({"compile_s": compile_s, "rate": best,
                  "final_rpm": result.metrics["final_speed_rpm"]}))
"""


def measure(drive: str, mode: str) -> dict:
    """One fresh process of ``drive`` compiled in ``mode`` in an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        environment = {**os.environ, "NUMBA_CACHE_DIR": cache, "BLDCSIM_INLINE": mode}
        done = subprocess.run([sys.executable, "-c", MEASURE, json.dumps(DRIVES[drive])],
                              capture_output=True, text=True, env=environment, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("drives", nargs="*", help=f"of {', '.join(DRIVES)} (default: all)")
    args = parser.parse_args()
    unknown = sorted(set(args.drives) - set(DRIVES))
    if unknown:
        parser.error(f"unknown drives {unknown} (known: {', '.join(DRIVES)})")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    print(f"commit {commit or '?'}, {time.strftime('%Y-%m-%d')}; calibration before: "
          f"{calibration_rate():.1f} M iterations per s", flush=True)
    print("| drive | compile inlined / not (s) | sim-s/s inlined / not | not / inlined | "
          "final rpm equal |")
    print("|---|---|---|---|---|")
    for drive in args.drives or list(DRIVES):
        inlined, separate = (measure(drive, mode) for mode in MODES)
        print(f"| {drive} | {inlined['compile_s']:.0f} / {separate['compile_s']:.0f} | "
              f"{inlined['rate']:.2f} / {separate['rate']:.2f} | "
              f"{separate['rate'] / inlined['rate']:.2f} | "
              f"{inlined['final_rpm'] == separate['final_rpm']} |", flush=True)
    print(f"calibration after: {calibration_rate():.1f} M iterations per s")


if __name__ == "__main__":
    main()
