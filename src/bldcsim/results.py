"""The outcome of one simulated case: the logged frame, its metrics and the settings behind it."""

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from bldcsim.config import Settings
from bldcsim.files import atomic_path


@dataclass(frozen=True)
class Result:
    """One run of one case.

    Attributes
    ----------
    case : str
        The case's name (the speed controller, e.g. ``"pi"``).
    settings : Settings
        The fully resolved settings that produced it.
    frame : pandas.DataFrame
        One row per logged sample; columns as :data:`bldcsim.signals.COLUMNS`.
    metrics : dict
        Metric name to value (see :func:`bldcsim.analysis.metrics.compute_metrics`).
    status : str
        The verdict: ``"ok"``, ``"not_tracking"``, ``"start_failed"``, ``"tripped"`` or
        ``"diverged"`` (see :mod:`bldcsim.analysis.verdict`).
    reason : str
        What went wrong, in plain words; empty when ok (an ok run with injected faults says
        it rode through them).
    """

    case: str
    settings: Settings
    frame: pd.DataFrame = field(repr=False)
    metrics: dict[str, float]
    status: str = "ok"
    reason: str = ""

    def save_timeseries(self, folder: Path) -> Path:
        """Write ``timeseries-<case>.parquet`` atomically into ``folder``."""
        path = Path(folder) / f"timeseries-{self.case}.parquet"
        with atomic_path(path) as temporary:
            self.frame.to_parquet(temporary, index=False)
        return path
