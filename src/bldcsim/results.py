"""The outcome of one simulated case: the logged frame, its metrics and the settings behind it."""

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from bldcsim.config import Settings
from bldcsim.files import atomic_path

ROWS_PER_GROUP = 4096
"""Rows of the time series written at a time, one Parquet row group each."""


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
        """Write ``timeseries-<case>.parquet`` atomically into ``folder``.

        The frame goes out :data:`ROWS_PER_GROUP` rows at a time, one Parquet row group each,
        so that writing a long run's record takes memory for one group, not for a copy of it.
        """
        path = Path(folder) / f"timeseries-{self.case}.parquet"
        frame = self.frame
        with atomic_path(path) as temporary:
            schema = pa.Schema.from_pandas(frame.iloc[:0], preserve_index=False)
            with pq.ParquetWriter(temporary, schema) as writer:
                for start in range(0, max(len(frame), 1), ROWS_PER_GROUP):
                    part = frame.iloc[start:start + ROWS_PER_GROUP]
                    writer.write_table(pa.Table.from_pandas(part, schema=schema,
                                                            preserve_index=False))
        pa.default_memory_pool().release_unused()  # Arrow keeps freed buffers otherwise
        return path
