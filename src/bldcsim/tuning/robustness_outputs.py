"""What ``bldcsim robustness`` writes: the results table, the pass rates and where it breaks.

- ``results.parquet``: one row per run: ``case``, ``draw``, ``direction``, the drawn value of
  every tolerance (dotted names; a load torque as drawn, before the reverse run's sign),
  ``speed_ref_rpm``, every metric, ``status`` and ``reason`` (the verdict), the three pass
  flags of :data:`CRITERIA` and ``session``.
- ``summary.csv``: per direction and over all runs, the number of runs and the share (%) that
  pass each criterion, all three together, and the count of each verdict status.
- ``figures/pass-rate.png``: one panel per tolerance: each run's pass or fail against its drawn
  value, and the pass rate of each criterion in bins of that value.
"""

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from bldcsim.analysis.figures import save_figures
from bldcsim.analysis.verdict import STATUSES
from bldcsim.files import atomic_path
from bldcsim.tuning.robustness import StudyCase
from bldcsim.tuning.sweep_outputs import ALL_METRICS, panel_grid
from bldcsim.tuning.tolerances import Tolerance

SPEED_BAND_PCT = 1.0
"""Final speed within this share of the reference, %."""
INERTIA_BAND_PCT = 10.0
"""Identified inertia within this share of the plant's, %."""
CRITERIA = {
    "verdict_ok": "verdict ok",
    "speed_within_1pct": f"|final speed − reference| <= {SPEED_BAND_PCT:g} %",
    "inertia_within_10pct": f"|Ĵ − J| <= {INERTIA_BAND_PCT:g} % of J",
}
"""The pass flags of each run and what they say."""
ALL_PASS = "all_three"
BINS = 8
"""Bins of a tolerance's range in the pass-rate panels."""


def results_frame(records: Sequence[dict[str, Any]], cases: Sequence[StudyCase],
                  draws: Sequence[Mapping[str, float]], tolerances: Sequence[Tolerance]
                  ) -> pd.DataFrame:
    """The records of the runs as the table of ``results.parquet``."""
    keys = [t.key for t in tolerances]
    rows = []
    for record, case in zip(records, cases, strict=True):
        metrics = record["metrics"]
        reference = float(case.values["reference.speed_rpm"])
        rows.append({"case": record["case"], "draw": case.draw, "direction": case.direction,
                     **{key: draws[case.draw][key] for key in keys},
                     "speed_ref_rpm": reference,
                     **{name: metrics.get(name) for name in ALL_METRICS},
                     "status": record["status"], "reason": record["reason"],
                     "session": record["session"]})
    frame = pd.DataFrame(rows, columns=["case", "draw", "direction", *keys, "speed_ref_rpm",
                                        *ALL_METRICS, "status", "reason", "session"])
    frame[list(ALL_METRICS)] = frame[list(ALL_METRICS)].astype(float)
    speed_error = (frame["final_speed_rpm"] - frame["speed_ref_rpm"]).abs()
    frame["verdict_ok"] = frame["status"] == "ok"
    frame["speed_within_1pct"] = speed_error <= SPEED_BAND_PCT / 100.0 * frame[
        "speed_ref_rpm"].abs()
    frame["inertia_within_10pct"] = frame["inertia_error_pct"].abs() <= INERTIA_BAND_PCT
    return frame


def summary_frame(results: pd.DataFrame) -> pd.DataFrame:
    """The rows of ``summary.csv``: each direction, then all runs."""
    groups = [(direction, results[results["direction"] == direction])
              for direction in dict.fromkeys(results["direction"])]
    rows = []
    for name, group in [*groups, ("all", results)]:
        passed = group[list(CRITERIA)]
        row: dict[str, Any] = {"direction": name, "runs": len(group)}
        row |= {f"{flag}_pct": 100.0 * float(passed[flag].mean()) for flag in CRITERIA}
        row[f"{ALL_PASS}_pct"] = 100.0 * float(passed.all(axis=1).mean())
        row |= {status: int((group["status"] == status).sum())
                for status in (*STATUSES, "error")}
        rows.append(row)
    return pd.DataFrame(rows)


def write_robustness_outputs(folder: Path, results: pd.DataFrame,
                             tolerances: Sequence[Tolerance]
                             ) -> tuple[pd.DataFrame, dict[str, Path]]:
    """Write ``results.parquet``, ``summary.csv`` and the figure; return the summary and the
    figure files by caption."""
    with atomic_path(folder / "results.parquet") as temporary:
        results.to_parquet(temporary, index=False)
    summary = summary_frame(results)
    with atomic_path(folder / "summary.csv") as temporary:
        summary.to_csv(temporary, index=False)
    (figure,) = save_figures({"pass-rate": pass_rate_figure(results, tolerances)},
                             folder / "figures")
    caption = ("Pass or fail of each run against each varied setting (points: the verdict, "
               "jittered; lines: the pass rate of each criterion per bin)")
    return summary, {caption: figure}


def pass_rate_figure(results: pd.DataFrame, tolerances: Sequence[Tolerance]) -> Figure:
    """One panel per tolerance: verdicts as points at 1 (ok) and 0, pass rates per bin."""
    fig, axes = panel_grid(len(tolerances))
    rng = np.random.default_rng(0)  # the jitter only
    jitter = rng.uniform(-0.04, 0.04, len(results))
    ok = results["verdict_ok"].to_numpy()
    for ax, tolerance in zip(axes, tolerances, strict=False):
        x = results[tolerance.key].to_numpy(dtype=float)
        ax.scatter(x[ok], 1.0 + jitter[ok], s=8, color="C2", alpha=0.6, label="ok")
        ax.scatter(x[~ok], jitter[~ok], s=8, color="C3", alpha=0.6, label="not ok")
        edges = (np.geomspace(tolerance.low, tolerance.high, BINS + 1) if tolerance.log
                 else np.linspace(tolerance.low, tolerance.high, BINS + 1))
        if tolerance.high > tolerance.low:
            which = np.clip(np.digitize(x, edges) - 1, 0, BINS - 1)
            centres = (np.sqrt(edges[:-1] * edges[1:]) if tolerance.log
                       else 0.5 * (edges[:-1] + edges[1:]))
            for n, (flag, label) in enumerate(CRITERIA.items()):
                passed = results[flag].to_numpy(dtype=float)
                rate = [passed[which == b].mean() if np.any(which == b) else np.nan
                        for b in range(BINS)]
                ax.plot(centres, rate, marker="o", color=("C0", "C1", "C4")[n], label=label)
        if tolerance.log:
            ax.set_xscale("log")
        ax.set_xlabel(f"{tolerance.key} ({tolerance.text})")
        ax.set_ylabel("pass rate")
        ax.set_ylim(-0.1, 1.1)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small", loc="best")
    return fig
