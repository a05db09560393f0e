"""Snapshot every preset's metrics and time series, or compare two snapshots.

A refactoring that must not change the numbers is checked by running this on the commit before
and the commit after, then comparing::

    python benchmarks/metrics_snapshot.py save /tmp/before   # on the old commit
    python benchmarks/metrics_snapshot.py save /tmp/after    # on the new commit
    python benchmarks/metrics_snapshot.py compare /tmp/before /tmp/after

Each preset runs with both speed laws, sensorless and sensored (the paper preset's position
sensor, an encoder, for every preset); the paper preset also on its Hall sensors. ``compare``
prints each metric whose values differ in their 6th significant digit and the largest difference
of each recorded column; it exits 1 if anything differs.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

import bldcsim
import bldcsim.build

try:
    from bldcsim.scenarios import preset_names
except ImportError:  # a version from before the scenarios module
    from bldcsim.config import preset_names

TIMING_METRICS = {"wall_time_s", "sim_s_per_wall_s", "realtime_factor"}


def cases() -> list[tuple[str, dict]]:
    """(name, overrides) of every preset as it is and, where its speed law can be chosen, ×
    speed law × position source."""
    found = []
    for preset in preset_names():
        found.append((f"{preset}-as-is", {}))
        if bldcsim.load_config(preset).control.speed_controller == "throttle":
            continue  # an ESC: throttle-commanded, on its own front end
        for law in ("pi", "mmras"):
            for sensorless in (True, False):
                name = f"{preset}-{law}-{'sensorless' if sensorless else 'sensored'}"
                overrides = {"control.speed_controller": law,
                             "control.sensorless": sensorless}
                if not sensorless:
                    overrides["sensors.position"] = "encoder"
                found.append((name, overrides))
            if preset == "paper":
                found.append((f"{preset}-{law}-hall", {
                    "control.speed_controller": law, "control.sensorless": False,
                    "sensors.position": "hall"}))
    return found


def save(folder: Path) -> None:
    """Run every case; a case the settings refuse is kept as its error."""
    folder.mkdir(parents=True, exist_ok=True)
    snapshot = {}
    for name, overrides in cases():
        try:
            settings = bldcsim.load_config(name.split("-")[0], overrides)
            bldcsim.build.check_buildable(settings)
        except bldcsim.ConfigError as error:
            snapshot[name] = {"status": "refused", "reason": str(error), "metrics": {}}
            print(name, "refused", flush=True)
            continue
        result = bldcsim.simulate(settings)
        snapshot[name] = {"status": result.status, "reason": result.reason,
                          "metrics": {k: v for k, v in result.metrics.items()
                                      if k not in TIMING_METRICS}}
        result.frame.to_parquet(folder / f"{name}.parquet")
        print(name, result.status, flush=True)
    (folder / "metrics.json").write_text(json.dumps(snapshot, indent=1, default=str))


def _differs(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return False
        return not math.isclose(a, b, rel_tol=5e-6, abs_tol=1e-12)
    return a != b


def compare(before: Path, after: Path) -> int:
    old = json.loads((before / "metrics.json").read_text())
    new = json.loads((after / "metrics.json").read_text())
    failures = 0
    for name in sorted(set(old) | set(new)):
        if name not in old or name not in new:
            print(f"{name}: only in one snapshot")
            failures += 1
            continue
        a, b = old[name], new[name]
        for key in ("status", "reason"):
            if a[key] != b[key]:
                print(f"{name}: {key} {a[key]!r} -> {b[key]!r}")
                failures += 1
        for metric in sorted(set(a["metrics"]) | set(b["metrics"])):
            va, vb = a["metrics"].get(metric), b["metrics"].get(metric)
            if _differs(va, vb):
                print(f"{name}: {metric} {va!r} -> {vb!r}")
                failures += 1
        if a["status"] == "refused":
            continue
        frame_a = pd.read_parquet(before / f"{name}.parquet")
        frame_b = pd.read_parquet(after / f"{name}.parquet")
        if list(frame_a.columns) != list(frame_b.columns) or len(frame_a) != len(frame_b):
            print(f"{name}: columns or length differ")
            failures += 1
            continue
        for column in frame_a.columns:
            x, y = frame_a[column].to_numpy(float), frame_b[column].to_numpy(float)
            same = np.array_equal(x, y, equal_nan=True)
            if not same:
                print(f"{name}: {column} max |diff| {np.nanmax(np.abs(x - y)):.3g}")
                failures += 1
    print("identical" if failures == 0 else f"{failures} differences")
    return 1 if failures else 0


if __name__ == "__main__":
    command, *folders = sys.argv[1:]
    if command == "save":
        save(Path(folders[0]))
    else:
        sys.exit(compare(Path(folders[0]), Path(folders[1])))
