"""The sensorless methods on a seeded family of random motors (:mod:`bldcsim.tuning.family`),
nothing tuned per motor: each motor's scenario (the paper's: rated speed from rest, a load
step to half the torque limit's torque) forward and reverse, with the zero-crossing and
integration sources on the six-step stage and the sliding-mode observer on the DTC, as
``bldcsim compare`` sets them, and (``c_zero_crossing``) the zero-crossing drive in C of
``examples/c/zero_crossing_stage.c``, which starts the motor itself, on the same PWM period. A
run passes with verdict ok and its final speed within 1 % of the reference; the failures are
listed with the verdict's reason, and the failed starts counted by the mode the drive was in
when the run ended.

    python benchmarks/bench_family_drives.py [--seed N] [--count N] [--workers N]
        [--methods zero_crossing,integration,smo,c_zero_crossing]
"""

import argparse
import subprocess
import time
import warnings
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from datetime import date
from pathlib import Path

import bldcsim
from bldcsim.analysis.paper_figures import MODE_NAMES, OCCASIONAL_MODE_NAMES
from bldcsim.analysis.reach import ReachWarning
from bldcsim.tuning.compare import method_overrides
from bldcsim.tuning.family import random_family

SPEED_BAND = 0.01  # the final speed, share of the reference
METHODS = ("zero_crossing", "integration", "smo", "c_zero_crossing")
C_STAGE = Path(__file__).resolve().parents[1] / "examples" / "c" / "zero_crossing_stage.c"


def drive_overrides(base: bldcsim.Settings, method: str, sense: float) -> dict[str, object]:
    """The settings of ``method``'s drive (the C one on the six-step stage's PWM period)."""
    if method != "c_zero_crossing":
        return method_overrides(base, method)
    six_step = method_overrides(base, "zero_crossing")
    return {"control.sensorless": True, "control.position": "c", "control.commutation": "c",
            "control.c.source": str(C_STAGE), "control.c.parameters": [sense],
            "control.control_period": six_step["control.control_period"]}


def run(task: tuple[int, dict[str, object], str, float]
        ) -> tuple[int, str, float, str, str, str]:
    """``(motor, method, sense, status, reason, the mode at the end)``; status ``ok`` only
    within the band."""
    k, overrides, method, sense = task
    warnings.simplefilter("ignore", ReachWarning)  # a reference out of reach: in the verdict
    base = bldcsim.load_config("paper", overrides)
    values = overrides | drive_overrides(base, method, sense) | {
        "reference.speed_rpm": sense * overrides["reference.speed_rpm"],
        "load.torque": sense * overrides["load.torque"], "simulation.log_period": 1e-3}
    try:
        result = bldcsim.simulate(bldcsim.load_config("paper", values))
    except bldcsim.ConfigError as error:
        return k, method, sense, "refused", str(error), ""
    final = result.metrics["final_speed_rpm"]
    reference = values["reference.speed_rpm"]
    mode = int(result.frame["mode"].iloc[-1])
    ended_in = (MODE_NAMES | OCCASIONAL_MODE_NAMES).get(mode, str(mode))
    if result.status == "ok" and abs(final - reference) > SPEED_BAND * abs(reference):
        return (k, method, sense, "off_speed", f"final {final:.0f} rpm against {reference:.0f}",
                ended_in)
    return k, method, sense, result.status, result.reason, ended_in


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--count", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--methods", default=",".join(METHODS))
    args = parser.parse_args()
    methods = args.methods.split(",")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    print(f"commit {commit}, {date.today()}, seed {args.seed}, {args.count} motors, "
          f"methods {', '.join(methods)}")
    family = random_family(args.seed, args.count)
    tasks = [(k, overrides, method, sense) for k, overrides in enumerate(family)
             for method in methods for sense in (1.0, -1.0)]
    started = time.perf_counter()
    statuses: dict[str, Counter] = {method: Counter() for method in methods}
    failed_starts_ended: dict[str, Counter] = {method: Counter() for method in methods}
    with ProcessPoolExecutor(args.workers) as pool:
        for k, method, sense, status, reason, ended_in in pool.map(run, tasks):
            statuses[method][status] += 1
            if status == "start_failed":
                failed_starts_ended[method][ended_in] += 1
            if status != "ok":
                motor = family[k]
                tau_e = 1e3 * motor["motor.inductance"] / motor["motor.resistance"]
                print(f"{k:3d} {method:13s} {'fwd' if sense > 0 else 'rev'} "
                      f"poles {motor['motor.poles']:2d} {motor['inverter.dc_voltage']:5.0f} V "
                      f"L/R {tau_e:5.2f} ms {motor['motor.rated_speed_rpm']:6.0f} rpm "
                      f"T_max {motor['control.torque_limit']:8.3f} N·m: "
                      f"{status}: {reason[:160]}", flush=True)
    for method in methods:
        counts = statuses[method]
        total = sum(counts.values())
        print(f"{method}: {counts['ok']}/{total} pass ({100.0 * counts['ok'] / total:.1f} %); "
              + ", ".join(f"{status} {n}" for status, n in counts.most_common()
                          if status != "ok"))
        if failed_starts_ended[method]:
            print("  failed starts ended in: " + ", ".join(
                f"{mode} {n}" for mode, n in failed_starts_ended[method].most_common()))
    print(f"({time.perf_counter() - started:.0f} s on {args.workers} workers)")


if __name__ == "__main__":
    main()
