"""A long run with default settings: its peak memory and wall time, beside a machine calibration.

The paper preset (sensorless, MMRAS) run for 600 s in a fresh process: the record is kept within
``simulation.max_record_mb`` by logging more sparsely, so the peak memory stays bounded. The
calibration is the rate of a fixed compiled loop, so that a wall time can be compared between
machines (the same code has measured 3x apart on two of them).

    python benchmarks/bench_long_run.py [DURATION_S]
"""

import json
import subprocess
import sys
import time

import numpy as np
from numba import njit

LONG_RUN = """
import json, re, sys, time
from pathlib import Path
started = time.perf_counter()
import bldcsim
result = bldcsim.simulate(bldcsim.load_config("paper", {"simulation.duration": float(sys.argv[1]),
                                                        "control.speed_controller": "mmras"}))
peak_kb = int(re.search(r"VmHWM:\\s+(\\d+)", Path("/proc/self/status").read_text()).group(1))
print(json.dumps({"wall_s": time.perf_counter() - started, "peak_rss_mb": peak_kb / 1024,
                  "status": result.status, "reason": result.reason,
                  "log_period_s": result.metrics["log_period_s"], "rows": len(result.frame),
                  "final_speed_rpm": result.metrics["final_speed_rpm"]}))
"""


@njit(cache=True)
def _calibration_loop(n: int) -> float:
    """A fixed floating-point loop of the kind the plant runs (exp, multiply-add)."""
    x, total = 0.5, 0.0
    for _ in range(n):
        x = x * 0.999999 + 1e-6 * np.exp(-x)
        total += x
    return total


def calibration_rate() -> float:
    """Million iterations of :func:`_calibration_loop` per wall second (best of three)."""
    _calibration_loop(10)
    best = 0.0
    for _ in range(3):
        started = time.perf_counter()
        _calibration_loop(20_000_000)
        best = max(best, 20.0 / (time.perf_counter() - started))
    return best


def main(duration: float) -> None:
    before = calibration_rate()
    done = subprocess.run([sys.executable, "-c", LONG_RUN, str(duration)], capture_output=True,
                          text=True, check=True)
    run = json.loads(done.stdout)
    after = calibration_rate()
    print(f"calibration: {before:.1f} / {after:.1f} M iterations per s (before / after)")
    print(f"{duration:g} s of the paper drive (sensorless MMRAS, default settings): "
          f"{run['wall_s']:.1f} s wall, {duration / run['wall_s']:.2f} sim-s per wall-s, "
          f"peak memory {run['peak_rss_mb']:.0f} MB")
    print(f"record: {run['rows']} rows at {run['log_period_s'] * 1e6:.0f} µs; verdict "
          f"{run['status']} {run['reason']}; final speed {run['final_speed_rpm']:.2f} rpm")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 600.0)
