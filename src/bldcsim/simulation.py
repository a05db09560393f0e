"""``simulate``: run one case of a scenario through the compiled loop."""

import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pandas as pd

from bldcsim import loads
from bldcsim.analysis.metrics import ScenarioTiming, compute_metrics
from bldcsim.analysis.observer_metrics import observer_metrics
from bldcsim.analysis.power_metrics import power_metrics
from bldcsim.analysis.reach import warn_of_unreachable_references
from bldcsim.analysis.verdict import held_stretches, judge, law_settling_time
from bldcsim.build import (
    controller_params,
    controller_tables,
    fault_params,
    load_params,
    plant_params,
    sensor_params,
    simulation_params,
)
from bldcsim.config import ConfigError, Settings
from bldcsim.control.drive import new_controller_state
from bldcsim.control.external import ACTIONS, attached
from bldcsim.engine import (
    NEXT_CONTROL_STEP,
    ROWS,
    STATUS_OK,
    chunk_runner,
    loop_to_compile,
    new_loop_state,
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
    load_step = loads.find(load.kind).step_time(load)
    if load_step is not None and load_step >= settings.simulation.duration:
        load_step = None
    return ScenarioTiming(
        speed_step_time_s=start,
        speed_initial_rpm=initial,
        speed_final_rpm=final,
        load_step_time_s=load_step,
    )


class RunSnapshot(NamedTuple):
    """A run's state at a control instant (:meth:`CompiledRun.snapshot`)."""

    arrays: list  # copies of the loop state's arrays, in the order of its records' fields
    record: np.ndarray
    status: int
    wall_time_s: float


def _arrays(tree) -> list[np.ndarray]:
    """Every array of a record of arrays, records and numbers (a loop state), depth first.

    Raises
    ------
    TypeError
        For any other value in it (a state this copy would not save).
    """
    if isinstance(tree, np.ndarray):
        return [tree]
    if isinstance(tree, tuple):
        return [array for branch in tree for array in _arrays(branch)]
    if isinstance(tree, int | float | bool | np.number):
        return []  # (a number cannot change in place)
    raise TypeError(f"a loop state holds a {type(tree).__name__}, which a snapshot cannot save")


def needs_compiling(settings: Settings) -> bool:
    """Whether a run of ``settings`` would compile its loop first (the first run of its
    combination of bldcsim's own parts; :func:`bldcsim.engine.loop_to_compile`).

    Raises
    ------
    ConfigError
        If the design rules of a part refuse the settings.
    """
    return loop_to_compile(*run_records(settings, rows=1))


class RunRecords(NamedTuple):
    """What the compiled loop runs on, in :func:`bldcsim.engine.chunk_runner`'s order."""

    plant: object
    load: object
    sensors: object
    control: object
    tables: object
    sim: object
    loop: object
    record: np.ndarray
    faults: object


def run_records(settings: Settings, rows: int | None = None) -> RunRecords:
    """The records of a run of ``settings`` at power-up, its record of ``rows`` samples (all
    the run logs when None; the types, which the compiled loop is keyed by, are the same).

    Raises
    ------
    ConfigError
        If the design rules of a part refuse the settings.
    """
    plant, sim = plant_params(settings), simulation_params(settings)
    control = controller_params(settings)
    loop = new_loop_state(sim, new_controller_state(control), plant.dc_voltage)
    return RunRecords(plant, load_params(settings), sensor_params(settings), control,
                      controller_tables(settings), sim, loop,
                      np.zeros((len(COLUMNS), sim.rows if rows is None else rows)),
                      fault_params(settings))


def compile_run(settings: Settings) -> float:
    """Prepare a run of ``settings``, compiling its loop into the disk cache if it is not
    there; the seconds it took (for a process that compiles ahead of the run)."""
    started = time.perf_counter()
    CompiledRun(settings)
    return time.perf_counter() - started


class CompiledRun:
    """One case of a scenario in the compiled loop, advanced control period by control period.

    :func:`simulate` runs it to the end; :class:`bldcsim.env.BldcEnv` a step at a time. Between
    two calls of :meth:`advance` the loop rests at a control instant, holding the measurements
    the controller reads there (``loop.sampled``).

    Parameters
    ----------
    settings : Settings
        Validated settings.

    Raises
    ------
    ConfigError
        If the design rules of a part refuse the settings.
    """

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        records = run_records(settings)
        self.plant, self.load, self.sensors = records.plant, records.load, records.sensors
        self.control, self.tables, self.sim = records.control, records.tables, records.sim
        self.loop, self.record, self.faults = records.loop, records.record, records.faults
        # The verdict's allowance, from the parts as built (a Python law is asked after its
        # power-up).
        self.settling_s = law_settling_time(self.control, settings)
        self.status = STATUS_OK
        self.wall_time_s = 0.0
        self._run_to = chunk_runner(*records)

    @property
    def step(self) -> int:
        """The next control instant."""
        return int(self.loop.counters[NEXT_CONTROL_STEP])

    @property
    def steps(self) -> int:
        """The run's control instants."""
        return self.sim.control_steps

    @property
    def done(self) -> bool:
        """The run has reached its end, or diverged."""
        return self.step >= self.steps or self.status != STATUS_OK

    def advance(self, stop_step: int) -> int:
        """Run the control periods up to (not including) ``stop_step`` (at most the run's end);
        return the loop's status."""
        started = time.perf_counter()
        self.status = self._run_to(min(stop_step, self.steps))
        self.wall_time_s += time.perf_counter() - started
        return self.status

    def snapshot(self) -> "RunSnapshot":
        """The run as it rests at this control instant: a copy of every array of its loop, of
        the rows it has logged and its status (:meth:`restore` returns to it). A Python part's
        own state (:mod:`bldcsim.control.external`) is not in it."""
        rows = int(self.loop.counters[ROWS])
        return RunSnapshot([array.copy() for array in _arrays(self.loop)],
                           self.record[:, :rows].copy(), self.status, self.wall_time_s)

    def restore(self, snapshot: "RunSnapshot") -> None:
        """Return to ``snapshot`` of this run (:meth:`snapshot`): its values copied back into
        the loop's own arrays, which the compiled loop holds (the rows logged after it are
        logged again). The wall time is the snapshot's: the branch left is not counted.

        Raises
        ------
        ValueError
            If the snapshot's arrays are not this run's.
        """
        arrays = _arrays(self.loop)
        if [(a.shape, a.dtype) for a in arrays] != [(a.shape, a.dtype)
                                                     for a in snapshot.arrays]:
            raise ValueError("the snapshot is of another run")
        for array, saved in zip(arrays, snapshot.arrays, strict=True):
            np.copyto(array, saved)
        self.record[:, :snapshot.record.shape[1]] = snapshot.record
        self.status, self.wall_time_s = snapshot.status, snapshot.wall_time_s

    def result(self) -> Result:
        """The logged frame so far, with its metrics and verdict."""
        settings, sim = self.settings, self.sim
        frame = _frame(self.record[:, :int(self.loop.counters[ROWS])])
        timing = scenario_timing(settings)
        metrics = compute_metrics(frame, timing, simulated_time_s=self.step * sim.period,
                                  wall_time_s=self.wall_time_s)
        metrics.update(observer_metrics(frame, timing, inertia=settings.motor.inertia,
                                        damping=settings.motor.damping))
        metrics.update(power_metrics(frame, timing, resistance_ohm=settings.motor.resistance,
                                     control_period_s=settings.control.control_period))
        metrics["log_period_s"] = sim.log_period
        verdict = judge(frame, settings, self.status != STATUS_OK, self.settling_s)
        return Result(
            case=settings.control.speed_controller,
            settings=settings,
            frame=frame,
            metrics=metrics,
            status=verdict.status,
            reason=verdict.reason,
        )


def simulate(settings: Settings, progress: ProgressCallback | None = None,
             controller: object | None = None) -> Result:
    """Simulate the scenario's drive and return the logged frame with its metrics.

    Parameters
    ----------
    settings : Settings
        Validated settings (see :func:`bldcsim.load_config`).
    progress : callable, optional
        Called as ``progress(done_s, total_s)`` after every chunk of simulated time.
    controller : object, optional
        A Python controller (:mod:`bldcsim.control.external`) in place of a compiled part: its
        ``action`` attribute, ``"torque_reference"``, ``"switch_states"`` or ``"duty"``, says
        which (the speed law, the commutation stage, the six-step stage's duty);
        ``step(inputs)`` gives the action, ``reset(info)`` hears of the (re)starts.

    Raises
    ------
    ConfigError
        If a part refuses the settings, or the controller is not one.

    Warns
    -----
    ReachWarning
        For a held speed reference plainly beyond the motor's reach at its DC link
        (:mod:`bldcsim.analysis.reach`).
    """
    warn_of_unreachable_references(settings, held_stretches(settings,
                                                            settings.simulation.duration))
    if controller is None:
        return _run(CompiledRun(settings), progress)
    settings = with_external_part(settings, controller)
    with attached(controller):
        return _run(CompiledRun(settings), progress)


def with_external_part(settings: Settings, controller: object) -> Settings:
    """The settings with the part that ``controller.action`` names made ``"external"``.

    Raises
    ------
    ConfigError
        If the controller has no valid ``action``.
    """
    action = getattr(controller, "action", None)
    if action not in ACTIONS:
        raise ConfigError(f"controller: action {action!r} is not one of {', '.join(ACTIONS)}")
    setting, part = ACTIONS[action]
    raw = settings.model_dump()
    raw["control"][setting.split(".")[1]] = part
    return Settings.model_validate(raw)


def _run(run: CompiledRun, progress: ProgressCallback | None) -> Result:
    """Run ``run`` to its end in chunks of :data:`CHUNK_SECONDS`, reporting progress."""
    period = run.settings.control.control_period
    chunk = max(1, int(round(CHUNK_SECONDS / period)))
    while not run.done:
        run.advance(run.step + chunk)
        if progress is not None:
            progress(run.step * period, run.steps * period)
    return run.result()


def _frame(record: np.ndarray) -> pd.DataFrame:
    """The recorded signals (one row of ``record`` each) as columns, without copying them."""
    columns = {
        name: record[j].astype(np.int64) if name in INTEGER_COLUMNS else record[j]
        for j, name in enumerate(COLUMNS)
    }
    return pd.DataFrame(columns, copy=False)
