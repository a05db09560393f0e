"""Long runs as a user starts them: verdict, final speed, wall time and peak memory.

Each case is ``bldcsim run`` in a fresh process writing its whole run folder (time series,
figures, report); its peak resident memory is the operating system's account of that process
(what GNU ``time -v`` reports as its maximum resident set size). The record is kept within
``simulation.max_record_mb`` by logging more sparsely, so the peak stays bounded however long
the run. The calibration is the rate of a fixed compiled loop, measured before and after, so
that a wall time can be compared between machines (the same code has measured 3x apart on two
of them).

    python benchmarks/bench_long_run.py [CASE ...]

with CASE one of the names of :data:`CASES` (default: all).
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

CASES = {
    # The paper's scenario for ten minutes, the load step at 1 s.
    "paper-600s": ("paper", {"simulation.duration": 600, "load.time": 1.0}),
    # One hour at twice the paper's speed.
    "paper-3000rpm-3600s": ("paper", {"simulation.duration": 3600, "load.time": 1.0,
                                      "reference.speed_rpm": 3000}),
    # One hour of the 16-pole flat motor at its rated speed (the preset's reference and load).
    "maxon_ec45_flat-3600s": ("maxon_ec45_flat_24v", {"simulation.duration": 3600}),
}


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


def stamp_line() -> str:
    """``commit …, date; calibration before: …``: the line a benchmark's output opens with."""
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"],
                            cwd=Path(__file__).resolve().parent, capture_output=True,
                            text=True).stdout.strip()
    return (f"commit {commit or '?'}, {time.strftime('%Y-%m-%d')}; calibration before: "
            f"{calibration_rate():.1f} M iterations per s")


def run_case(preset: str, overrides: dict, folder: Path) -> dict:
    """``bldcsim run`` of one case (PI) in a fresh process; its wall time, peak memory and
    outcome."""
    command = [sys.executable, "-m", "bldcsim.cli", "run", preset, "--controller", "pi",
               "--quiet", "--out", str(folder)]
    for key, value in overrides.items():
        command += ["--set", f"{key}={value}"]
    started = time.perf_counter()
    with tempfile.TemporaryFile() as errors:  # (a pipe left unread could block the run)
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=errors)
        _, status, usage = os.wait4(process.pid, 0)
        wall = time.perf_counter() - started
        errors.seek(0)
        stderr = errors.read().decode(errors="replace")
    metrics = json.loads((folder / "metrics.json").read_text()) if (
        folder / "metrics.json").exists() else {"cases": {}, "verdicts": {}}
    case = metrics["cases"].get("pi", {})
    verdict = metrics["verdicts"].get("pi", {})
    return {"exit": os.waitstatus_to_exitcode(status), "wall_s": wall,
            "peak_rss_mb": usage.ru_maxrss / 1024.0, "status": verdict.get("status"),
            "reason": verdict.get("reason", stderr[-300:]),
            "final_speed_rpm": case.get("final_speed_rpm"),
            "log_period_s": case.get("log_period_s")}


def main(names: list[str]) -> None:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, cwd=Path(__file__).parent).stdout.strip()
    print(f"commit {commit or '?'}, {time.strftime('%Y-%m-%d')}; calibration before: "
          f"{calibration_rate():.1f} M iterations per s", flush=True)
    with tempfile.TemporaryDirectory() as root:
        for name in names:
            preset, overrides = CASES[name]
            run = run_case(preset, overrides, Path(root) / name)
            duration = overrides["simulation.duration"]
            print(f"{name}: exit {run['exit']}, verdict {run['status']}, final speed "
                  f"{run['final_speed_rpm']:.2f} rpm, {run['wall_s']:.1f} s wall "
                  f"({duration / run['wall_s']:.1f} sim-s per wall-s, compile included if the "
                  f"cache was cold), peak memory {run['peak_rss_mb']:.0f} MiB, logged every "
                  f"{run['log_period_s'] * 1e6:.0f} µs {run['reason']}", flush=True)
    print(f"calibration after: {calibration_rate():.1f} M iterations per s")


if __name__ == "__main__":
    main(sys.argv[1:] or list(CASES))
