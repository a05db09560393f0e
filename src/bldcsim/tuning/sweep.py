"""Run a sweep: every case simulated once, in parallel, each saved the moment it finishes.

Case ``k`` is saved as ``records/case-<k>.json`` with its values, metrics, status and reason. A
resumed sweep reads those back (they must hold the same values) and simulates only the rest.
"""

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from bldcsim.config import ConfigError, Settings
from bldcsim.progress import progress_bar
from bldcsim.simulation import simulate
from bldcsim.tuning.cases import Case
from bldcsim.tuning.execution import BatchExecutor, error_reason
from bldcsim.tuning.store import RecordStore
from bldcsim.tuning.values import with_values


@dataclass(frozen=True)
class CaseTask:
    """One case for a worker: the scenario's settings and the case's typed values."""

    settings: Settings
    values: Case


@dataclass(frozen=True)
class SweepResult:
    """The records of every case, in case order, and how many this process simulated."""

    records: list[dict[str, Any]]
    simulated: int


def run_case(task: CaseTask) -> dict[str, Any]:
    """Simulate one case (in a worker); never raises.

    Returns
    -------
    dict
        ``status`` (the run's verdict, ``"ok"`` or e.g. ``"not_tracking"``, or ``"error"`` if
        it raised), ``reason`` (empty if ok) and ``metrics`` (empty after an error).
    """
    started = time.perf_counter()
    try:
        result = simulate(with_values(task.settings, task.values))
    except Exception as error:  # a failed case is a result of the sweep, never fatal
        return {"status": "error", "reason": error_reason(error), "metrics": {},
                "wall_time_s": time.perf_counter() - started}
    return {"status": result.status, "reason": result.reason, "metrics": result.metrics,
            "wall_time_s": time.perf_counter() - started}


def case_name(k: int) -> str:
    """Record name of case ``k``."""
    return f"case-{k:06d}"


def run_sweep(settings: Settings, cases: Sequence[Case], store: RecordStore,
              executor: BatchExecutor, show_progress: bool = True) -> SweepResult:
    """Simulate every case not yet saved in ``store``; return all records.

    Raises
    ------
    ConfigError
        ``--resume`` if a saved case holds other values than the same case now.
    """
    saved = store.records()
    records: dict[int, dict[str, Any]] = {}
    for k, values in enumerate(cases):
        record = saved.get(case_name(k))
        if record is None:
            continue
        if record["values"] != json.loads(json.dumps(values)):
            raise ConfigError(f"--resume: the saved {case_name(k)} has other values than the "
                              "same case now")
        records[k] = record
    todo = [k for k in range(len(cases)) if k not in records]
    tasks = [CaseTask(settings, cases[k]) for k in todo]
    with progress_bar(total=len(cases), initial=len(records), desc="sweep", unit="case",
              disable=not show_progress) as bar:
        for position, outcome in executor.run(run_case, tasks):
            k = todo[position]
            record = {"case": k, "values": cases[k], **outcome, "session": store.session}
            store.save(case_name(k), record)
            records[k] = record
            bar.update()
    return SweepResult([records[k] for k in range(len(cases))], len(todo))
