"""The initial position detection on a seeded family of random motors
(:mod:`bldcsim.tuning.family`), each with the magnet's saturation law at a 10 % swing and its
knee at the alignment current: the worst detection error and the most the pulses turned the
rotor, over twelve rotor angles each.

    python benchmarks/bench_ipd_family.py [--seed N] [--count N]
"""

import argparse
import math
import subprocess
import time
from datetime import date

import numpy as np

import bldcsim
from bldcsim.control.supervisor import GO
from bldcsim.control.supervisor_design import ALIGN_CURRENT_SHARE
from bldcsim.tuning.family import random_family

SWING = 0.1
ANGLES_DEG = [7.5 + 30.0 * k for k in range(12)]  # electrical


def detect(overrides: dict[str, object], angle_deg: float) -> tuple[float, float]:
    """``(detection error, rotor turned by the detection)``, electrical degrees."""
    base = bldcsim.load_config("paper", overrides)
    knee = ALIGN_CURRENT_SHARE * base.control.torque_limit / (2.0 * base.motor.ke)
    frame = bldcsim.simulate(bldcsim.load_config("paper", overrides | {
        "startup.method": "ipd", "load.torque": 0.0,
        "motor.saturation": {"kind": "magnet", "knee_current": knee, "inductance_swing": SWING},
        "simulation.initial_angle_deg": angle_deg / (base.motor.poles // 2),
        "simulation.duration": 0.1, "simulation.log_period": base.control.control_period})).frame
    go = int(np.flatnonzero(frame["mode"].to_numpy() == GO)[0])
    detected = math.degrees(frame.angle_detected.iloc[go])
    turned = np.degrees(np.unwrap(frame.theta_e.to_numpy()[:go + 1]))
    return abs((detected - angle_deg + 180.0) % 360.0 - 180.0), abs(turned[-1] - turned[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--count", type=int, default=40)
    args = parser.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    print(f"commit {commit}, {date.today()}, seed {args.seed}, {args.count} motors")
    started = time.perf_counter()
    errors, turns = [], []
    for k, overrides in enumerate(random_family(args.seed, args.count)):
        runs = [detect(overrides, angle) for angle in ANGLES_DEG]
        error, turn = max(e for e, _ in runs), max(t for _, t in runs)
        errors.append(error)
        turns.append(turn)
        time_constant_ms = 1e3 * overrides["motor.inductance"] / overrides["motor.resistance"]
        print(f"{k:3d} poles {overrides['motor.poles']:2d}  "
              f"{overrides['inverter.dc_voltage']:5.0f} V  L/R {time_constant_ms:6.2f} ms"
              f"  worst error {error:5.2f}°  turned {turn:5.2f}°")
    print(f"worst error {max(errors):.2f}°, most turned {max(turns):.2f}° "
          f"({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
