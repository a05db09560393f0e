"""A newcomer's first ``bldcsim run paper``: wall time with an empty compile cache, two versions
of the package against each other in one run.

Each version runs ``bldcsim run paper --quiet`` (its two cases, PI and MMRAS, in the users'
inlined loop) as a whole process, in a fresh compile cache each time, the versions in turn
(old, new, old, new …) so that a drift of this shared machine's speed hits both alike; then
once more with the cache that run filled (the later runs' time). A calibration
(:func:`bench_long_run.calibration_rate`) is printed before and after. ``SRC`` is a folder
holding the ``bldcsim`` package (a checkout's ``src``)::

    git worktree add /tmp/old <commit>
    python benchmarks/bench_first_run.py /tmp/old/src src [--rounds 2]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_long_run import calibration_rate, stamp_line


def timed_run(source: Path, cache: Path, out: Path) -> float:
    """Seconds of wall time of ``bldcsim run paper`` with ``source`` and the cache ``cache``."""
    env = {key: value for key, value in os.environ.items() if key != "BLDCSIM_INLINE"}
    env.update(PYTHONPATH=str(source.resolve()), NUMBA_CACHE_DIR=str(cache))
    started = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sys; from bldcsim.cli import main; "
                    "sys.exit(main(sys.argv[1:]))", "run", "paper", "--quiet", "--out",
                    str(out)], env=env, check=True, capture_output=True)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    print(stamp_line(), f"({os.cpu_count()} cores)")
    times: dict[str, dict[str, list[float]]] = {"old": {}, "new": {}}
    with tempfile.TemporaryDirectory() as scratch:
        for round_ in range(args.rounds):
            for label, source in (("old", args.old), ("new", args.new)):
                cache = Path(scratch) / f"cache-{label}-{round_}"
                for kind in ("first", "later"):
                    seconds = timed_run(source, cache, Path(scratch) / f"{label}-{round_}-{kind}")
                    times[label].setdefault(kind, []).append(seconds)
                    print(f"round {round_ + 1} {label} {kind} run: {seconds:.1f} s", flush=True)
    print(f"calibration after: {calibration_rate():.1f} M iterations per s")
    for kind in ("first", "later"):
        old, new = times["old"][kind], times["new"][kind]
        ratios = [b / a for a, b in zip(old, new, strict=True)]
        print(f"{kind} run: old {statistics.median(old):.1f} s, new {statistics.median(new):.1f} "
              f"s; new/old median {statistics.median(ratios):.3f} "
              f"({min(ratios):.3f}–{max(ratios):.3f})")


if __name__ == "__main__":
    main()
