"""A commutation stage in C against the compiled one it mirrors: simulated seconds per wall
second of the paper's scenario on a sensorless zero-crossing drive, in one process, beside the
machine's calibration.

Two drives, the same method: the C zero-crossing drive of ``examples/c/zero_crossing_stage.c``
(``control.commutation = "c"``, ``control.position = "c"``: its detector, timer, current PI and
start-up in C, called by address from the compiled loop once a PWM period) and the compiled
zero-crossing source on the six-step stage, both at 20 kHz with a complementary PWM. Every rate
is the best of ``--repeat`` runs after a warm-up run (compile excluded), the two drives' runs
interleaved; the ratio is within this run.

Run: ``python benchmarks/bench_c_stage.py [--repeat 5]``
"""

import argparse
import time
from pathlib import Path

from bench_long_run import calibration_rate, stamp_line

import bldcsim

ROOT = Path(__file__).resolve().parents[1]
STAGE = ROOT / "examples" / "c" / "zero_crossing_stage.c"
PWM = {"control.control_period": 5e-5, "simulation.log_period": 1e-4}
DRIVES = {
    "c": {"control.sensorless": True, "control.position": "c", "control.commutation": "c",
          "control.c.source": str(STAGE)} | PWM,
    "compiled": {"control.sensorless": True, "control.position": "zero_crossing",
                 "control.commutation": "six_step", "control.pwm.frequency": 20e3,
                 "control.pwm.mode": "complementary"} | PWM,
}


def rates(repeat: int) -> dict[str, tuple[float, str, float]]:
    """For each drive: (best simulated s per wall s, verdict, final speed rpm)."""
    settings = {name: bldcsim.load_config("paper", overrides)
                for name, overrides in DRIVES.items()}
    for s in settings.values():
        bldcsim.simulate(s)  # compile
    best = dict.fromkeys(DRIVES, 0.0)
    last = {}
    for _ in range(repeat):
        for name, s in settings.items():
            started = time.perf_counter()
            result = bldcsim.simulate(s)
            best[name] = max(best[name], s.simulation.duration
                             / (time.perf_counter() - started))
            last[name] = (result.status, result.metrics["final_speed_rpm"])
    return {name: (best[name], *last[name]) for name in DRIVES}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(stamp_line(), flush=True)
    measured = rates(args.repeat)
    for name, (rate, status, final) in measured.items():
        print(f"{name:9s} {rate:6.2f} sim-s/s  {status}  final {final:.3f} rpm", flush=True)
    print(f"C / compiled {measured['c'][0] / measured['compiled'][0]:.3f}x", flush=True)
    print(f"calibration after: {calibration_rate():.1f} M iterations per s")


if __name__ == "__main__":
    main()
