"""What ``bldcsim sweep`` writes: the results table, its summary and figures.

- ``results.parquet``: one row per case: ``case``, the varied settings (dotted names), every
  metric, ``status``, ``reason``, ``session`` (0 for the first start, +1 per resume). The only
  column that differs between two runs of the same cases is ``wall_time_s``.
- ``summary.csv``: per metric the count of finite values, mean, std, min, percentiles 5, 25,
  50, 75, 95 and max; for a metric with a criterion of the paper's figures
  (:mod:`bldcsim.analysis.criteria`) the criterion and the share of all cases that meet it (a
  failed case does not).
- ``figures/histograms.png``: the distribution of the key metrics;
  ``figures/scatter-<key>.png``: the key metrics against each varied setting.
"""

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from bldcsim.analysis.criteria import DRIVE_LIMITS, ESTIMATION_LIMITS
from bldcsim.analysis.figures import save_figures
from bldcsim.analysis.metrics import METRIC_NAMES
from bldcsim.analysis.observer_metrics import OBSERVER_METRIC_NAMES
from bldcsim.analysis.power_metrics import POWER_METRIC_NAMES
from bldcsim.files import atomic_path

ALL_METRICS = METRIC_NAMES + OBSERVER_METRIC_NAMES + POWER_METRIC_NAMES
KEY_METRICS = ("final_speed_rpm", "overshoot_pct", "settling_time_s", "torque_ripple_pp_nm",
               "emf_rms_error_pct", "speed_est_rms_error_rpm")
"""Metrics drawn in the figures (those with at least one finite value)."""
PERCENTILES = (5, 25, 50, 75, 95)
LIMITS = {limit.metric: limit for limit in DRIVE_LIMITS + ESTIMATION_LIMITS}


def results_frame(records: Sequence[dict[str, Any]], keys: Sequence[str]) -> pd.DataFrame:
    """The records as the table of ``results.parquet``."""
    rows = [{"case": r["case"], **{key: r["values"][key] for key in keys},
             **{name: r["metrics"].get(name) for name in ALL_METRICS},
             "status": r["status"], "reason": r["reason"], "session": r["session"]}
            for r in records]
    frame = pd.DataFrame(rows, columns=["case", *keys, *ALL_METRICS, "status", "reason",
                                        "session"])
    frame[list(ALL_METRICS)] = frame[list(ALL_METRICS)].astype(float)
    return frame


def summary_frame(results: pd.DataFrame) -> pd.DataFrame:
    """The rows of ``summary.csv``, one per metric."""
    rows = []
    for name in ALL_METRICS:
        values = results[name].to_numpy(dtype=float)
        finite = values[np.isfinite(values)]
        row: dict[str, Any] = {"metric": name, "count": finite.size}
        if finite.size:
            row |= {"mean": finite.mean(), "std": finite.std(ddof=1) if finite.size > 1
                    else math.nan, "min": finite.min()}
            row |= {f"p{q:02d}": float(np.percentile(finite, q)) for q in PERCENTILES}
            row["max"] = finite.max()
        limit = LIMITS.get(name)
        if limit is not None and finite.size:
            passed = [limit.contains(float(v)) for v in values]
            row |= {"criterion": f"{limit.name}: {limit.text()}",
                    "pass_pct": 100.0 * float(np.mean(passed))}
        rows.append(row)
    columns = ["metric", "count", "mean", "std", "min", *(f"p{q:02d}" for q in PERCENTILES),
               "max", "criterion", "pass_pct"]
    return pd.DataFrame(rows, columns=columns)


def write_sweep_outputs(folder: Path, records: Sequence[dict[str, Any]], keys: Sequence[str]
                        ) -> pd.DataFrame:
    """Write ``results.parquet``, ``summary.csv`` and the figures; return the results table."""
    results = results_frame(records, keys)
    with atomic_path(folder / "results.parquet") as temporary:
        results.to_parquet(temporary, index=False)
    with atomic_path(folder / "summary.csv") as temporary:
        summary_frame(results).to_csv(temporary, index=False)
    shown = [name for name in KEY_METRICS if np.isfinite(results[name]).any()]
    figures = {"histograms": histogram_figure(results, shown)}
    for key in keys:
        if _plottable(results[key]):
            figures[f"scatter-{key}"] = scatter_figure(results, key, shown)
    save_figures(figures, folder / "figures")
    return results


def histogram_figure(results: pd.DataFrame, metrics: Sequence[str]) -> Figure:
    """One histogram per metric over the cases with a finite value."""
    fig, axes = panel_grid(len(metrics))
    for ax, name in zip(axes, metrics, strict=False):
        values = results[name].to_numpy(dtype=float)
        ax.hist(values[np.isfinite(values)], bins="auto", color="C0", alpha=0.8)
        ax.set_xlabel(name)
        ax.set_ylabel("cases")
    return fig


def scatter_figure(results: pd.DataFrame, key: str, metrics: Sequence[str]) -> Figure:
    """Each metric against the varied setting ``key``; failed cases are left out."""
    fig, axes = panel_grid(len(metrics))
    ok = results[results["status"] == "ok"]
    for ax, name in zip(axes, metrics, strict=False):
        ax.scatter(ok[key], ok[name], s=12, color="C0")
        ax.set_xlabel(key)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    return fig


def panel_grid(panels: int) -> tuple[Figure, list]:
    """A figure with ``panels`` axes in two columns (at least one axes)."""
    rows = max(1, math.ceil(panels / 2))
    fig = Figure(figsize=(9.0, 1.0 + 2.8 * rows), layout="constrained")
    axes = list(fig.subplots(rows, 2, squeeze=False).ravel())
    for ax in axes[max(panels, 1):]:
        ax.set_visible(False)
    return fig, axes


def _plottable(column: pd.Series) -> bool:
    """Whether a varied setting's values can be axis values (numbers, flags or names)."""
    return (pd.api.types.is_numeric_dtype(column) or pd.api.types.is_bool_dtype(column)
            or bool(column.map(lambda value: isinstance(value, str)).all()))
