"""A speed law in C against the compiled PI and the Python hook: simulated seconds per wall
second of the paper's sensorless drive, in one process, beside the machine's calibration.

Three speed laws, the same PI: the compiled part ``"pi"``, the C PI of
``examples/c/pi_speed_law.c`` (``"c"``, called by address from the compiled loop) and the PI of
``examples/python_pi.py`` through the Python hook (``simulate(controller=)``). Each at the
paper's speed-loop period (1 ms) and with the speed loop run at every control period (20 µs),
where the call's cost weighs most. Every rate is the best of ``--repeat`` runs after a warm-up
run (compile excluded), the laws' runs interleaved; the ratios are within this run.

Run: ``python benchmarks/bench_c_controller.py [--repeat 5]``
"""

import argparse
import importlib.util
import time
from pathlib import Path

from bench_long_run import calibration_rate, stamp_line

import bldcsim
from bldcsim.build import controller_params

ROOT = Path(__file__).resolve().parents[1]
C_PI = ROOT / "examples" / "c" / "pi_speed_law.c"
SPEED_PERIODS_S = (1e-3, 20e-6)
LAWS = ("pi", "c", "python")


def _python_pi_class():
    spec = importlib.util.spec_from_file_location("python_pi", ROOT / "examples" / "python_pi.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.PythonPI


def _settings(law: str, speed_period_s: float) -> bldcsim.Settings:
    overrides: dict[str, object] = {"control.speed_period": speed_period_s}
    if law == "c":
        pi = bldcsim.load_config("paper").control.pi
        overrides.update({"control.speed_controller": "c", "control.c.source": str(C_PI),
                          "control.c.parameters": [pi.bandwidth, pi.damping]})
    return bldcsim.load_config("paper", overrides)


def rates(speed_period_s: float, repeat: int) -> dict[str, tuple[float, float]]:
    """For each law: (best simulated s per wall s, final speed rpm) at that speed-loop period,
    the laws' runs interleaved so that the machine's load drifts over all of them alike."""
    python_pi = _python_pi_class()
    runs = {}
    for law in LAWS:
        settings = _settings(law, speed_period_s)
        if law == "python":
            runs[law] = (settings, lambda s=settings: bldcsim.simulate(s, controller=python_pi(
                controller_params(s).speed_law)))
        else:
            runs[law] = (settings, lambda s=settings: bldcsim.simulate(s))
        runs[law][1]()  # compile
    best = dict.fromkeys(LAWS, 0.0)
    final = {}
    for _ in range(repeat):
        for law, (settings, run) in runs.items():
            started = time.perf_counter()
            result = run()
            best[law] = max(best[law], settings.simulation.duration
                            / (time.perf_counter() - started))
            final[law] = float(result.frame.speed_rpm.to_numpy()[-1])
    return {law: (best[law], final[law]) for law in LAWS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(stamp_line(), flush=True)
    for period in SPEED_PERIODS_S:
        measured = rates(period, args.repeat)
        for law, (rate, final) in measured.items():
            print(f"speed loop {period * 1e6:6.0f} us  {law:6s} {rate:6.2f} sim-s/s  "
                  f"final {final:.3f} rpm", flush=True)
        c, compiled, hook = measured["c"][0], measured["pi"][0], measured["python"][0]
        print(f"  C / compiled {c / compiled:.3f}x, C / Python hook {c / hook:.2f}x",
              flush=True)
    print(f"calibration after: {calibration_rate():.1f} M iterations per s")


if __name__ == "__main__":
    main()
