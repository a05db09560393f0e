"""Every library preset with a speed reference at three times its rated speed: the verdict, and
the reachable speed its reason names against the plateau the run reaches.

    python benchmarks/bench_reach.py [PRESET ...]

The plateau is the mean speed over the last 10 % of the run; the reachable speed is
:func:`bldcsim.analysis.reach.reachable_speed_rpm` under the load at the run's end.
"""

import subprocess
import sys
import time
import warnings
from datetime import date

import bldcsim
from bldcsim.analysis.reach import ReachWarning, reachable_speed_rpm
from bldcsim.scenarios import preset_names

TIMES_RATED = 3.0


def main(names: list[str]) -> None:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    print(f"commit {commit}, {date.today()}")
    for name in names or preset_names():
        base = bldcsim.load_config(name)
        if base.control.speed_controller == "throttle":
            continue
        settings = bldcsim.load_config(
            name, {"reference.speed_rpm": TIMES_RATED * base.motor.rated_speed_rpm})
        started = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ReachWarning)
            result = bldcsim.simulate(settings)
        frame = result.frame
        end = settings.simulation.duration
        plateau = float(frame.speed_rpm[frame.t >= 0.9 * end].mean())
        reach = reachable_speed_rpm(settings, 1.0, end)
        print(f"{name}: {result.status}, plateau {plateau:.0f} rpm, reachable {reach:.0f} "
              f"({100 * (reach / plateau - 1):+.1f} %), {time.perf_counter() - started:.0f} s; "
              f"{result.reason}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
