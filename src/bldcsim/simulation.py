"""``simulate``: run one case of a scenario through the compiled loop."""

import time
from collections.abc import Callable

import numpy as np
import pandas as pd

from bldcsim.analysis.metrics import ScenarioTiming, compute_metrics
from bldcsim.analysis.observer_metrics import observer_metrics
from bldcsim.analysis.power_metrics import power_metrics
from bldcsim.analysis.verdict import judge
from bldcsim.build import (
    controller_params,
    controller_tables,
    fault_params,
    load_params,
    plant_params,
    sensor_params,
    simulation_params,
)
from bldcsim.config import Settings
from bldcsim.control.drive import new_controller_state
from bldcsim.engine import (
    NEXT_CONTROL_STEP,
    ROWS,
    STATUS_OK,
    new_loop_state,
    run_chunk,
)
from bldcsim.results import Result
from bldcsim.signals import COLUMNS, INTEGER_COLUMNS

CHUNK_SECONDS = 0.02  # simulated time between progress reports

ProgressCallback = Callable[[float, float], None]  # (simulated seconds done, total)


def scenario_timing(settings: Settings) -> ScenarioTiming:
    """When the speed step and the load step happen, for the metrics.

    A table reference's speed step is its last change: the metrics judge how the drive reached
    the speed it ends at.
    """
    ref, load = settings.reference, settings.load
    if ref.kind == "table":
        changes = [k for k in range(1, len(ref.table_time))
                   if ref.table_speed_rpm[k] != ref.table_speed_rpm[k - 1]]
        last = changes[-1] if changes else 0
        before = ref.table_speed_rpm[last - 1] if changes else ref.table_speed_rpm[0]
        initial, final = before, ref.table_speed_rpm[-1]
        start = ref.table_time[last - 1] if changes else ref.table_time[0]
    else:
        initial, final, start = ref.initial_speed_rpm, ref.speed_rpm, ref.time
    load_step = load.time if load.kind in ("step", "ramp") else None
    if load_step is not None and load_step >= settings.simulation.duration:
        load_step = None
    return ScenarioTiming(
        speed_step_time_s=start,
        speed_initial_rpm=initial,
        speed_final_rpm=final,
        load_step_time_s=load_step,
    )


def simulate(settings: Settings, progress: ProgressCallback | None = None) -> Result:
    """Simulate the scenario's drive and return the logged frame with its metrics.

    Parameters
    ----------
    settings : Settings
        Validated settings (see :func:`bldcsim.load_config`).
    progress : callable, optional
        Called as ``progress(done_s, total_s)`` after every chunk of simulated time.
    """
    plant = plant_params(settings)
    control, tables = controller_params(settings), controller_tables(settings)
    sim = simulation_params(settings)
    faults = fault_params(settings)
    load, sensors = load_params(settings), sensor_params(settings)
    loop = new_loop_state(sim, new_controller_state(control), plant.dc_voltage)
    record = np.zeros((len(COLUMNS), sim.rows))
    chunk = max(1, int(round(CHUNK_SECONDS / settings.control.control_period)))
    started = time.perf_counter()
    status = STATUS_OK
    for stop in range(chunk, sim.control_steps + chunk, chunk):
        status = run_chunk(min(stop, sim.control_steps), plant, load, sensors, control, tables,
                           sim, loop, record, faults)
        if progress is not None:
            progress(min(stop, sim.control_steps) * settings.control.control_period,
                     sim.control_steps * settings.control.control_period)
        if status != STATUS_OK:
            break
    wall = time.perf_counter() - started
    rows = int(loop.counters[ROWS])
    frame = _frame(record[:, :rows])
    simulated = float(loop.counters[NEXT_CONTROL_STEP]) * sim.period
    timing = scenario_timing(settings)
    metrics = compute_metrics(frame, timing, simulated_time_s=simulated, wall_time_s=wall)
    metrics.update(observer_metrics(frame, timing, inertia=settings.motor.inertia,
                                    damping=settings.motor.damping))
    metrics.update(power_metrics(frame, timing, resistance_ohm=settings.motor.resistance,
                                 control_period_s=settings.control.control_period))
    metrics["log_period_s"] = sim.log_period
    verdict = judge(frame, settings, diverged=status != STATUS_OK)
    return Result(
        case=settings.control.speed_controller,
        settings=settings,
        frame=frame,
        metrics=metrics,
        status=verdict.status,
        reason=verdict.reason,
    )


def _frame(record: np.ndarray) -> pd.DataFrame:
    """The recorded signals (one row of ``record`` each) as columns, without copying them."""
    columns = {
        name: record[j].astype(np.int64) if name in INTEGER_COLUMNS else record[j]
        for j, name in enumerate(COLUMNS)
    }
    return pd.DataFrame(columns, copy=False)
