"""Two versions of the package against each other in one run: drive speed, compile time and
accuracy.

Each figure is taken in a fresh process per version, the versions in turn (old, new, old, new
…) so that a drift of this shared machine's speed hits both alike:

- the paper drive's simulated seconds per wall second and per CPU second of the process after
  warm-up, sensored DTC, sensorless DTC and six-step PWM at 20 kHz on Hall sensors (PI, 1 s,
  best of three inside the process; the CPU-time rate does not count the time another process
  had the core);
- the first run in an empty numba cache (compile included), sensorless PI, 0.05 s;
- with ``--accuracy STEP``: the old version with ``simulation.step = STEP`` against the new one
  at its defaults, the paper's 1.5 s scenario in the same three drives: final speed, RMS phase
  current and torque ripple (peak to peak) from 1.2 s on, and the new one's deviations.

A calibration (:func:`bench_long_run.calibration_rate`, a fixed compiled loop) is printed
before and after. ``SRC`` is a folder holding the ``bldcsim`` package (a checkout's ``src``)::

    git worktree add /tmp/old <commit>
    python benchmarks/bench_versions.py /tmp/old/src src [--rounds 3]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_long_run import calibration_rate

CASES = """
CASES = {
    "sensored": {"control.sensorless": False},
    "sensorless": {"control.sensorless": True},
    "six-step": {"control.sensorless": False, "control.commutation": "six_step",
                 "sensors.position": "hall", "control.control_period": 5e-5},
}
"""

RATE = CASES + """
import json, sys, time
import bldcsim
rates = {}
for name, case in CASES.items():
    settings = bldcsim.load_config("paper", {**case, "simulation.duration": 1.0})
    bldcsim.simulate(bldcsim.load_config("paper", {**case, "simulation.duration": 0.05}))
    best, best_cpu = float("inf"), float("inf")
    for _ in range(3):
        started, started_cpu = time.perf_counter(), time.process_time()
        bldcsim.simulate(settings)
        best = min(best, time.perf_counter() - started)
        best_cpu = min(best_cpu, time.process_time() - started_cpu)
    rates[name] = 1.0 / best
    rates[name + " per CPU-s"] = 1.0 / best_cpu
print(json.dumps(rates))
"""

FIRST_RUN = """
import json, time
started = time.perf_counter()
import bldcsim
bldcsim.simulate(bldcsim.load_config("paper", {"simulation.duration": 0.05}))
print(json.dumps({"first_run_s": time.perf_counter() - started}))
"""


ACCURACY = CASES + """
import json, math, sys
import bldcsim
step = json.loads(sys.argv[1])
figures = {}
for name, case in CASES.items():
    result = bldcsim.simulate(bldcsim.load_config("paper", {**case, **step}))
    steady = result.frame[result.frame.t > 1.2]
    rms = math.sqrt((steady[["i_a", "i_b", "i_c"]] ** 2).to_numpy().mean())
    figures[name] = [result.metrics["final_speed_rpm"], rms,
                     float(steady.torque.max() - steady.torque.min())]
print(json.dumps(figures))
"""


def _child(source: Path, code: str, cache: Path, *args: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(source.resolve()), NUMBA_CACHE_DIR=str(cache))
    done = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                          text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--accuracy", type=float, metavar="STEP",
                        help="compare the old version at this simulation.step (s) with the new "
                             "one at its defaults, instead of the speeds")
    args = parser.parse_args()
    if args.accuracy is not None:
        accuracy(args.old, args.new, args.accuracy)
        return
    print(f"calibration before: {calibration_rate():.1f} M iterations/s")
    figures: dict[str, dict[str, list[float]]] = {"old": {}, "new": {}}
    with tempfile.TemporaryDirectory() as scratch:
        warm = {label: Path(scratch) / f"warm-{label}" for label in figures}
        for label, source in (("old", args.old), ("new", args.new)):
            _child(source, FIRST_RUN, warm[label])  # fill the warm caches
        for round_ in range(args.rounds):
            for label, source in (("old", args.old), ("new", args.new)):
                rates = _child(source, RATE, warm[label])
                cold = _child(source, FIRST_RUN, Path(scratch) / f"cold-{label}-{round_}")
                for key, value in rates.items() | cold.items():
                    figures[label].setdefault(key, []).append(value)
    print(f"calibration after: {calibration_rate():.1f} M iterations/s")
    for key in figures["old"]:
        old, new = figures["old"][key], figures["new"][key]
        ratios = [b / a for a, b in zip(old, new, strict=True)]
        unit = "s" if key.endswith("_s") else "sim-s/s" if "CPU" not in key else "sim-s/CPU-s"
        print(f"{key}: old {statistics.median(old):.3g} {unit} ({min(old):.3g}–{max(old):.3g}), "
              f"new {statistics.median(new):.3g} ({min(new):.3g}–{max(new):.3g}); new/old "
              f"median {statistics.median(ratios):.3f} ({min(ratios):.3f}–{max(ratios):.3f})")


def accuracy(old: Path, new: Path, step: float) -> None:
    """The new version's defaults against the old one at ``step``: the deviations."""
    with tempfile.TemporaryDirectory() as scratch:
        reference = _child(old, ACCURACY, Path(scratch) / "old", json.dumps(
            {"simulation.step": step}))
        figures = _child(new, ACCURACY, Path(scratch) / "new", json.dumps({}))
    print(f"old at simulation.step = {step:g} s against new at its defaults")
    for name, (speed, rms, ripple) in figures.items():
        ref = reference[name]
        print(f"{name}: final speed {ref[0]:.4f} → {speed:.4f} rpm "
              f"({100 * (speed / ref[0] - 1):+.4f} %), RMS current {ref[1]:.5f} → {rms:.5f} A "
              f"({100 * (rms / ref[1] - 1):+.3f} %), torque ripple {ref[2]:.4f} → {ripple:.4f} "
              f"N·m ({100 * (ripple / ref[2] - 1):+.2f} %)")


if __name__ == "__main__":
    main()
