"""A scenario's drive whose speed reference and load torque are held inputs.

The compiled loop reads the speed reference and the load torque from profiles
(:mod:`bldcsim.profiles`); a table profile is interpolated in arrays the loop reads at every
control instant. :class:`HeldInputRun` builds the scenario's drive as :class:`CompiledRun` does
(every part designed from the scenario's own settings) and then turns both profiles into
two-point tables that hold one value: writing :attr:`HeldInputRun.speed_ref_rpm` or
:attr:`HeldInputRun.load_torque_nm` before :meth:`HeldInputRun.advance` makes the loop take that
value over the control periods it runs. Types and array layouts stay those of the scenario's
loop, so nothing is compiled again.

The values held are kept as a history of changes, so that the run can be judged
(:meth:`HeldInputRun.verdict`) against the reference and load it was given.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bldcsim import loads
from bldcsim.analysis.verdict import STATUSES, Verdict, judge
from bldcsim.config import ConfigError, Settings
from bldcsim.control.protection import PROTECTION_NONE, PROTECTION_STARTUP
from bldcsim.engine import PROTECTION, ROWS, STATUS_OK, chunk_runner
from bldcsim.params import REFERENCE_TABLE
from bldcsim.signals import RPM_TO_RAD_S
from bldcsim.simulation import CompiledRun, RunSnapshot, _frame

CHANGE_WIDTH_S = 1e-9  # a held value's change, as the judged table shows it: a ramp this long
VERDICT_CODES = {status: code for code, status in enumerate(STATUSES)}
"""The verdict code of each status (:mod:`bldcsim.analysis.verdict`): 0 ok, 1 not_tracking,
2 start_failed, 3 tripped, 4 diverged."""


class HeldSnapshot(NamedTuple):
    """A held-input run's state at a control instant (:meth:`HeldInputRun.snapshot`)."""

    run: RunSnapshot
    speed_table: np.ndarray
    load_table: np.ndarray
    history: dict


class HeldInputRun(CompiledRun):
    """The drive of ``settings`` in the compiled loop, its speed reference and load torque
    held inputs.

    Parameters
    ----------
    settings : Settings
        Validated settings; ``simulation.duration`` is the run's length.
    speed_ref_rpm, load_torque_nm : float
        The inputs held from the start.

    Raises
    ------
    ConfigError
        If the scenario's shaft is locked (its load is a brake, not a torque), or a part
        refuses the settings.
    """

    def __init__(self, settings: Settings, speed_ref_rpm: float = 0.0,
                 load_torque_nm: float = 0.0) -> None:
        if loads.find(settings.load.kind).locks_shaft:
            raise ConfigError("load.kind: 'locked' holds the shaft with a brake; a drive with "
                              "a load torque input needs another kind")
        super().__init__(settings)
        self._speed_table = np.zeros(2)
        self._load_table = np.zeros(2)
        self.control = self.control._replace(
            reference=self.control.reference._replace(kind=REFERENCE_TABLE))
        self.tables = self.tables._replace(reference_time=np.array([0.0, 1.0]),
                                           reference_speed=self._speed_table)
        self.load = self.load._replace(kind=loads.code("table"), table_time=np.array([0.0, 1.0]),
                                       table_torque=self._load_table, own=())
        self._run_to = chunk_runner(self.plant, self.load, self.sensors, self.control,
                                    self.tables, self.sim, self.loop, self.record, self.faults)
        self._history: dict[str, list[tuple[float, float]]] = {"speed": [], "load": []}
        self.speed_ref_rpm = speed_ref_rpm
        self.load_torque_nm = load_torque_nm

    @property
    def speed_ref_rpm(self) -> float:
        """The speed reference held from now on, rpm."""
        return float(self._speed_table[0]) / RPM_TO_RAD_S

    @speed_ref_rpm.setter
    def speed_ref_rpm(self, value: float) -> None:
        self._speed_table[:] = float(value) * RPM_TO_RAD_S
        self._note("speed", float(value))

    @property
    def load_torque_nm(self) -> float:
        """The load torque held from now on, N·m (positive brakes forward rotation)."""
        return float(self._load_table[0])

    @load_torque_nm.setter
    def load_torque_nm(self, value: float) -> None:
        self._load_table[:] = float(value)
        self._note("load", float(value))

    def snapshot(self) -> HeldSnapshot:
        """The run and the inputs it holds, as they are at this control instant."""
        return HeldSnapshot(super().snapshot(), self._speed_table.copy(),
                            self._load_table.copy(),
                            {which: list(changes) for which, changes in self._history.items()})

    def restore(self, snapshot: HeldSnapshot) -> None:
        """Return to ``snapshot`` (:meth:`snapshot`): the run, its inputs and their history."""
        super().restore(snapshot.run)
        np.copyto(self._speed_table, snapshot.speed_table)
        np.copyto(self._load_table, snapshot.load_table)
        self._history = {which: list(changes) for which, changes in snapshot.history.items()}

    def _note(self, which: str, value: float) -> None:
        """Keep ``value``, held from the next control instant on, in the history."""
        history = self._history[which]
        now = self.step * self.sim.period
        if history and history[-1][0] == now:
            history.pop()
        if not history or history[-1][1] != value:
            history.append((now, value))

    def live_code(self) -> int:
        """The verdict code the run has earned so far without judging its record: diverged,
        tripped or start_failed (a latched protection), else ok (0)."""
        if self.status != STATUS_OK:
            return VERDICT_CODES["diverged"]
        protection = int(self.loop.counters[PROTECTION])
        if protection == PROTECTION_NONE:
            return VERDICT_CODES["ok"]
        return VERDICT_CODES["start_failed" if protection == PROTECTION_STARTUP else "tripped"]

    def judged_settings(self) -> Settings:
        """The run's settings with the reference and load it was given, as tables (each change
        of a held value a ramp of :data:`CHANGE_WIDTH_S`), over the time run so far."""
        end_s = max(self.step * self.sim.period, CHANGE_WIDTH_S)
        raw = self.settings.model_dump()
        raw["simulation"]["duration"] = end_s
        for section, which, values in (("reference", "speed", "table_speed_rpm"),
                                       ("load", "load", "table_torque")):
            times, held = _table(self._history[which], end_s)
            raw[section].update(kind="table", table_time=times, **{values: held})
        return Settings.model_validate(raw)

    def verdict(self) -> Verdict:
        """The run so far judged as bldcsim judges a run (:func:`bldcsim.analysis.verdict.judge`),
        against the reference and load it was given."""
        frame = _frame(self.record[:, :int(self.loop.counters[ROWS])])
        return judge(frame, self.judged_settings(), self.status != STATUS_OK, self.settling_s)


def _table(history: list[tuple[float, float]], end_s: float) -> tuple[list[float], list[float]]:
    """The held values of ``history`` (``(from, value)`` pairs) as a piecewise-linear table
    over ``[0, end_s]``."""
    times, values = [0.0], [history[0][1]]
    for start, value in history[1:]:
        if start >= end_s:
            break
        if start - CHANGE_WIDTH_S > times[-1]:
            times.append(start - CHANGE_WIDTH_S)
            values.append(values[-1])
        times.append(start)
        values.append(value)
    if end_s > times[-1]:
        times.append(end_s)
        values.append(values[-1])
    return times, values
