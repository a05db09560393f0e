"""The drive FMU's model: a scenario's whole drive as an FMI 2 co-simulation slave.

Inputs (held over each communication step, taken from the next control instant on):

- ``speed_ref_rpm``: the speed reference, rpm (mechanical);
- ``load_torque_nm``: the load torque, N·m (positive brakes forward rotation).

Outputs, at the control instant that ends each communication step: the plant's speed, phase
currents, electromagnetic torque and DC-link voltage, the latched protection and the verdict
code (:data:`DRIVE_OUTPUTS`). The drive advances in control periods: a communication point is
taken as the nearest control instant.

The slave reads its scenario from the FMU's resources (``scenario.toml``, every setting
resolved), builds the drive when initialization ends (the first time in a fresh numba cache,
this compiles the loop), for the experiment's stop time (else ``simulation.duration``), and
runs it in :class:`bldcsim.fmu.held_run.HeldInputRun`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from bldcsim.engine import PROTECTION
from bldcsim.fmu.export import SCENARIO_RESOURCE
from bldcsim.fmu.held_run import VERDICT_CODES, HeldInputRun
from bldcsim.fmu.variables import (
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Status,
    Variable,
    completed,
    declare,
)
from bldcsim.numba_internals import bound
from bldcsim.paused_loop import CURRENTS, SPEED, TORQUE, V_DC, look, new_view
from bldcsim.scenarios import load_config
from bldcsim.signals import RAD_S_TO_RPM

DRIVE_INPUTS = (
    Variable("speed_ref_rpm", "rpm", "speed reference, mechanical"),
    Variable("load_torque_nm", "N.m", "load torque on the shaft; positive brakes forward "
             "rotation"),
)
DRIVE_OUTPUTS = (
    Variable("speed_rpm", "rpm", "shaft speed (the plant's), mechanical"),
    Variable("i_a", "A", "phase current a (the plant's)"),
    Variable("i_b", "A", "phase current b"),
    Variable("i_c", "A", "phase current c"),
    Variable("torque_nm", "N.m", "electromagnetic torque"),
    Variable("v_dc", "V", "DC-link voltage"),
    Variable("protection", "", "latched protection: 0 none, 1 over-current, 2 start-up "
             "supervision, 3 over-voltage, 4 loss of synchronism"),
    Variable("verdict", "", "0 ok, 1 not_tracking, 2 start_failed, 3 tripped, 4 diverged: "
             "while running the latched protection's or the divergence's, at the stop time "
             "the run judged against the inputs it was given"),
)


class DriveSlave(Fmi2Slave):
    """A bldcsim drive as an FMI 2 co-simulation slave (see the module documentation)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.settings = load_config(Path(self.resources) / SCENARIO_RESOURCE)
        self.description = (f"bldcsim drive of scenario '{self.settings.name}': speed "
                            "reference and load torque in, the plant's state out")
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=self.settings.simulation.duration,
            step_size=self.settings.control.speed_period)
        self.speed_ref_rpm = 0.0
        self.load_torque_nm = 0.0
        self.speed_rpm = self.settings.simulation.initial_speed_rpm
        self.i_a = self.i_b = self.i_c = self.torque_nm = 0.0
        self.v_dc = self.settings.inverter.dc_voltage
        self.protection = self.verdict = 0
        declare(self, DRIVE_INPUTS, Fmi2Causality.input)
        declare(self, DRIVE_OUTPUTS, Fmi2Causality.output)
        self._start_s, self._stop_s = 0.0, None
        self._run: HeldInputRun | None = None
        self._judged, self._verdict = False, 0

    def to_xml(self, model_options: dict[str, str] | None = None):
        return completed(super().to_xml(model_options or {}), DRIVE_INPUTS + DRIVE_OUTPUTS)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self._start_s, self._stop_s = start_time, stop_time

    def exit_initialization_mode(self) -> None:
        duration = (self.settings.simulation.duration if self._stop_s is None
                    else self._stop_s - self._start_s)
        raw = self.settings.model_dump()
        raw["simulation"]["duration"] = duration
        settings = type(self.settings).model_validate(raw)
        run = HeldInputRun(settings, self.speed_ref_rpm, self.load_torque_nm)
        run.advance(0)  # the first instant's samples
        view = new_view()
        args = (run.loop, run.plant, run.sensors, run.faults, run.control, run.tables,
                run.sim.period, view)
        looker = bound(look, 0, *args)
        self._refresh = lambda: looker(run.step, *args)
        self._view, self._run = view, run
        self._publish()

    def do_step(self, current_time: float, step_size: float) -> bool:
        run = self._run
        stop = int(round((current_time + step_size - self._start_s) / run.sim.period))
        if stop > run.steps:
            self.log(f"the run ends at {self._start_s + run.steps * run.sim.period:g} s "
                     "(the experiment's stop time)", Fmi2Status.error)
            return False
        run.speed_ref_rpm, run.load_torque_nm = self.speed_ref_rpm, self.load_torque_nm
        if not run.done:
            run.advance(stop)
        self._publish()
        return True

    def _get_fmu_state(self) -> dict[str, Any]:
        """The slave as it is at this communication point (FMI ``getFMUstate``): its
        variables, and a copy of the whole run (the loop's state, its record, the inputs held
        and their history)."""
        return {"variables": super()._get_fmu_state(),
                "run": None if self._run is None else self._run.snapshot(),
                "judged": (self._judged, self._verdict)}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Return to a state :meth:`_get_fmu_state` gave (FMI ``setFMUstate``).

        Raises
        ------
        RuntimeError
            For a state saved before the drive was built, given to a built one, or the other
            way round (the master sees the call fail).
        """
        if (state["run"] is None) != (self._run is None):
            raise RuntimeError("the FMU state was saved before (or after) initialization, "
                               "which the slave is now past (or not yet)")
        super()._set_fmu_state(state["variables"])
        self._judged, self._verdict = state["judged"]
        if self._run is not None:
            self._run.restore(state["run"])
            self._publish()

    def _publish(self) -> None:
        """The outputs at the control instant the loop rests at."""
        self._refresh()
        view, run = self._view, self._run
        self.speed_rpm = _finite(view[SPEED]) * RAD_S_TO_RPM
        self.i_a, self.i_b, self.i_c = (_finite(view[CURRENTS + j]) for j in range(3))
        self.torque_nm = _finite(view[TORQUE])
        self.v_dc = _finite(view[V_DC])
        self.protection = int(run.loop.counters[PROTECTION])
        if run.done and not self._judged:  # the end of the run: judge it once
            self._verdict = VERDICT_CODES[run.verdict().status]
            self._judged = True
        self.verdict = self._verdict if self._judged else run.live_code()


def _finite(value: float) -> float:
    """``value``, or 0 where a diverged run left it non-finite."""
    return float(value) if math.isfinite(value) else 0.0
