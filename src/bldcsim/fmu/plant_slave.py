"""The plant FMU's model: a scenario's machine, inverter, DC link and shaft alone, as an FMI 2
co-simulation slave (:class:`PlantSlave`, driven by gate signals, or :class:`DutyPlantSlave`,
by leg duties).

Inputs, held over each communication step:

- the six gate signals ``gate_upper_a`` … ``gate_lower_c`` (on above 0.5): a leg with its
  upper switch on is at the positive rail, with its lower switch on at the negative one, with
  both off it floats on its diodes; both on (a shoot-through) fails the step. The gates are
  the switches' states: ``inverter.dead_time`` is not added (the gate signals carry their
  own);
- or the three leg duties ``duty_a`` … ``duty_c`` in [0, 1], each communication step one
  centre-aligned complementary PWM period (:mod:`bldcsim.fmu.leg_duties`), with
  ``inverter.dead_time`` before each switch's turn-on; a duty outside [0, 1] fails the step;
- ``load_torque_nm``: the load torque, N·m (positive brakes forward rotation).

The inverter's cycle-by-cycle current limit, a comparator of the drive, is not in the plant.
The scenario's plant faults (open switches, broken phases, a supply sag) are. Outputs at the
end of each step: :data:`PLANT_OUTPUTS`.

The plant is advanced in pieces of at most the drive loop's longest plant interval (the control
period over the whole number of plant steps, :func:`bldcsim.config.plant_step`, it takes), cut
at the communication points (and, driven by duties, at the legs' edges).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from bldcsim.build import fault_params, plant_params, simulation_params
from bldcsim.config import ConfigError
from bldcsim.fmu.export import SCENARIO_RESOURCE
from bldcsim.fmu.leg_duties import period_segments
from bldcsim.fmu.plant_loop import (
    OUT_CURRENTS,
    OUT_SIZE,
    OUT_TERMINALS,
    OUT_TORQUE,
    advance_plant,
)
from bldcsim.fmu.variables import (
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Status,
    Variable,
    completed,
    declare,
)
from bldcsim.model.inverter import LEG_LOWER, LEG_OFF, LEG_UPPER
from bldcsim.numba_internals import bound
from bldcsim.scenarios import load_config
from bldcsim.signals import RAD_S_TO_RPM

GATE_ON = 0.5  # a gate signal above this turns its switch on
PHASES = "abc"

PLANT_INPUTS = tuple(
    Variable(f"gate_{side}_{phase}", "1", f"gate of leg {phase}'s {side} switch: on above "
             f"{GATE_ON}", discrete=True)
    for side in ("upper", "lower") for phase in PHASES
) + (Variable("load_torque_nm", "N.m", "load torque on the shaft; positive brakes forward "
              "rotation"),)
PLANT_OUTPUTS = (
    *(Variable(f"i_{phase}", "A", f"phase current {phase}") for phase in PHASES),
    *(Variable(f"v_{phase}", "V", f"terminal {phase} to the negative rail") for phase in PHASES),
    Variable("speed_rpm", "rpm", "shaft speed, mechanical"),
    Variable("theta_m_rad", "rad", "rotor angle, mechanical, in [0, 2*pi)"),
    Variable("torque_nm", "N.m", "electromagnetic torque"),
    Variable("v_dc", "V", "DC-link voltage"),
)


class PlantSlave(Fmi2Slave):
    """A bldcsim plant as an FMI 2 co-simulation slave (see the module documentation)."""

    inputs = PLANT_INPUTS
    """Its input variables: the legs' (:meth:`_steps` reads them), then the load torque."""
    driven_by = "gate signals"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        settings = load_config(Path(self.resources) / SCENARIO_RESOURCE)
        self.description = (f"bldcsim plant of scenario '{settings.name}': {self.driven_by} and "
                            "load torque in, currents, terminal voltages and shaft out")
        self._dead_time_s = settings.inverter.dead_time
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=settings.simulation.duration,
            step_size=settings.control.control_period)
        self._plant, self._faults = plant_params(settings), fault_params(settings)
        sim = simulation_params(settings)
        self._longest = sim.period / sim.intervals  # the loop's longest plant interval
        self._state = np.zeros(6)
        self._state[3], self._state[4] = sim.initial_speed_m, sim.initial_angle_m % (2 * math.pi)
        self._dc_link = np.array([self._plant.dc_voltage, 0.0])
        self._legs = np.zeros(3, np.int64)
        self._out = np.zeros(OUT_SIZE)
        for variable in self.inputs:
            setattr(self, variable.name, 0.0)
        self._start_s = 0.0
        self._advance = None
        self._publish()
        declare(self, self.inputs, Fmi2Causality.input)
        declare(self, PLANT_OUTPUTS, Fmi2Causality.output)

    def to_xml(self, model_options: dict[str, str] | None = None):
        return completed(super().to_xml(model_options or {}), self.inputs + PLANT_OUTPUTS)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self._start_s = start_time

    def exit_initialization_mode(self) -> None:
        self._advance = bound(advance_plant, *self._arguments(0.0, 0.0))  # compiles if need be
        self._advance(*self._arguments(0.0, 0.0))  # the outputs at the start
        self._publish()

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            steps = self._steps(step_size)
        except ConfigError as error:
            self.log(str(error), Fmi2Status.error)
            return False
        for start, duration, legs in steps:
            self._legs[:] = legs
            if duration > 0.0:
                self._advance(*self._arguments(current_time - self._start_s + start, duration))
        self._publish()
        return True

    def _steps(self, step_size: float) -> list[tuple[float, float, tuple[int, int, int]]]:
        """The communication step's pieces: ``(start, duration, legs)`` from the inputs.

        Raises
        ------
        ConfigError
            On inputs the legs cannot take (here: a shoot-through).
        """
        return [(0.0, step_size, tuple(self._gate_legs()))]

    def _arguments(self, t_s: float, duration_s: float) -> tuple:
        """The arguments of :func:`advance_plant` for a step from ``t_s`` over ``duration_s``."""
        return (self._state, self._dc_link, self._legs, float(self.load_torque_nm), t_s,
                duration_s, self._longest, self._plant, self._faults, self._out)

    def _gate_legs(self) -> list[int]:
        """The legs the gate inputs set.

        Raises
        ------
        ConfigError
            On a shoot-through (both switches of a leg on).
        """
        legs = []
        for phase in PHASES:
            upper = getattr(self, f"gate_upper_{phase}") > GATE_ON
            lower = getattr(self, f"gate_lower_{phase}") > GATE_ON
            if upper and lower:
                raise ConfigError(f"gate_upper_{phase}, gate_lower_{phase}: both switches of "
                                  f"leg {phase} on (a shoot-through)")
            legs.append(LEG_UPPER if upper else LEG_LOWER if lower else LEG_OFF)
        return legs

    def _publish(self) -> None:
        """The outputs after the last step."""
        out, state = self._out, self._state
        self.i_a, self.i_b, self.i_c = (float(out[OUT_CURRENTS + j]) for j in range(3))
        self.v_a, self.v_b, self.v_c = (float(out[OUT_TERMINALS + j]) for j in range(3))
        self.torque_nm = float(out[OUT_TORQUE])
        self.speed_rpm = float(state[3]) * RAD_S_TO_RPM
        self.theta_m_rad = float(state[4])
        self.v_dc = float(self._dc_link[0])


DUTY_INPUTS = tuple(
    Variable(f"duty_{phase}", "1", f"duty of leg {phase} in [0, 1]: its upper switch's on-time "
             "share of the communication step, centre-aligned")
    for phase in PHASES
) + PLANT_INPUTS[6:]


class DutyPlantSlave(PlantSlave):
    """The plant driven by three leg duties, each communication step one PWM period
    (:mod:`bldcsim.fmu.leg_duties`; ``inverter.dead_time`` before each turn-on)."""

    inputs = DUTY_INPUTS
    driven_by = "leg duties"

    def _steps(self, step_size: float) -> list[tuple[float, float, tuple[int, int, int]]]:
        """The PWM period of the duty inputs.

        Raises
        ------
        ConfigError
            For a duty outside [0, 1].
        """
        duties = tuple(float(getattr(self, f"duty_{phase}")) for phase in PHASES)
        for phase, duty in zip(PHASES, duties, strict=True):
            if not 0.0 <= duty <= 1.0:
                raise ConfigError(f"duty_{phase}: must be in [0, 1] (got {duty:g})")
        return period_segments(duties, step_size, self._dead_time_s)
