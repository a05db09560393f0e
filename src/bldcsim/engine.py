"""The compiled time loop: plant sub-steps, control instants, speed-loop instants, recorder.

This is the only place that knows the order of the calls and the three rates (architecture):
at each control instant the sensors are read, the controller computes leg commands from those
measurements alone, and the plant is advanced over the control period in sub-steps with the
commands held (zero-order hold, optional dead time on reversing legs); the load torque is
evaluated at each control instant and held likewise. A protection that has latched (the
controller's, or the over-current trip on the measured currents) opens every leg; the
inverter's cycle-by-cycle current limit opens them for the rest of a period once a phase
current reaches it. Injected faults (:mod:`bldcsim.model.faults`) are taken at each control
instant. Samples are logged every ``log_every`` sub-steps. The loop runs in chunks
so that Python can report progress.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.control.drive import ControllerState, controller_step
from bldcsim.control.dtc import sector_from_angle
from bldcsim.control.parts import part_of
from bldcsim.control.protection import PROTECTION_NONE, latched_protection, open_all_legs
from bldcsim.jit_cache import stop_disk_cache
from bldcsim.model.dc_link import dc_link_step
from bldcsim.model.faults import FaultParams, active_faults, faulty_legs, supply_voltage
from bldcsim.model.inverter import current_limit_reached
from bldcsim.model.machine import open_phase_currents, plant_substep
from bldcsim.model.mechanics import load_torque
from bldcsim.model.sensors import measure
from bldcsim.params import (
    ControllerParams,
    ControllerTables,
    LoadParams,
    PlantParams,
    SensorParams,
    SimulationParams,
)
from bldcsim.signals import DRIVE_SIGNALS, RAD_S_TO_RPM, RECORD_SCALE, Signal, clarke

# Layout of the loop's integer counters.
NEXT_CONTROL_STEP, SUBSTEP_COUNT, ROWS, SWITCH_EVENTS, LAST_VECTOR, PROTECTION = range(6)

STATUS_OK = 0
STATUS_DIVERGED = 1
DIVERGED_SPEED = 1e5  # rad/s: a speed estimate beyond this means the estimation diverged


class LoopState(NamedTuple):
    """Everything the loop carries from one chunk to the next."""

    plant: np.ndarray  # (5,) i_a, i_b, i_c, ω_m, θ_m
    controller: ControllerState
    legs_command: np.ndarray  # (3,) what the controller asks for
    legs: np.ndarray  # (3,) what the inverter applies (after dead time)
    dead_time_left: np.ndarray  # (3,) sub-steps left with the leg off
    v_integral: np.ndarray  # (3,) ∫ v_xN dt over the running control period
    dc_link: np.ndarray  # (2,) link voltage (V), chopper conducting (1) or not (0)
    counters: np.ndarray  # int64, see NEXT_CONTROL_STEP …


def new_loop_state(sim: SimulationParams, controller: ControllerState, dc_voltage: float
                   ) -> LoopState:
    """Initial loop state: rotor at the initial angle and speed, no current, all legs off, the
    DC link charged to ``dc_voltage``."""
    plant = np.zeros(5)
    plant[3] = sim.initial_speed_m
    plant[4] = sim.initial_angle_m
    return LoopState(plant, controller, np.zeros(3, np.int64), np.zeros(3, np.int64),
                     np.zeros(3, np.int64), np.zeros(3), np.array([dc_voltage, 0.0]),
                     np.zeros(6, np.int64))


def _run_chunk(
    stop_step: int, plant: PlantParams, load: LoadParams, sensors: SensorParams,
    control: ControllerParams, tables: ControllerTables, sim: SimulationParams, loop: LoopState,
    record, faults: FaultParams,
) -> int:
    """Run control periods up to (not including) ``stop_step``; return a status code.

    The loop state's arrays are taken out of their record once, before the loop: every
    extraction inside it would be reference-counted. A commutation stage that switches within
    the period (edges below 1) has its later leg states applied from the sub-step nearest each
    edge.
    """
    counters = loop.counters
    controller = loop.controller
    signals, later_legs = controller.signals, controller.later_legs
    legs_command, legs_applied, dead_time_left = loop.legs_command, loop.legs, loop.dead_time_left
    h = sim.step
    decay = math.exp(-plant.motor.resistance * h / plant.motor.inductance_s)
    period = sim.substeps * h
    p = loop.plant
    state = (p[0], p[1], p[2], p[3], p[4])
    v_sum = (loop.v_integral[0], loop.v_integral[1], loop.v_integral[2])
    v_dc, brake_on = loop.dc_link[0], loop.dc_link[1] > 0.5
    if counters[NEXT_CONTROL_STEP] == 0:
        np.random.seed(sensors.seed)
    status = STATUS_OK
    for k in range(counters[NEXT_CONTROL_STEP], stop_step):
        t_k = k * period
        active = active_faults(t_k, faults)
        supply = supply_voltage(t_k, plant.dc_voltage, faults)
        meas = measure(state, v_sum, period, v_dc, plant.motor.pole_pairs, sensors, active)
        v_sum = (0.0, 0.0, 0.0)
        first, second = controller_step(k, meas, control, tables, controller, legs_command)
        if counters[PROTECTION] == PROTECTION_NONE:  # the first protection to latch stays
            counters[PROTECTION] = latched_protection(int(signals[Signal.PROTECTION]), meas,
                                                      control)
        if counters[PROTECTION] != PROTECTION_NONE:
            open_all_legs(legs_command)
            first, second = 1.0, 1.0
        vector = int(signals[Signal.VECTOR])
        if k > 0 and vector != counters[LAST_VECTOR]:
            counters[SWITCH_EVENTS] += 1
        counters[LAST_VECTOR] = vector
        signals[Signal.SWITCH_EVENTS] = counters[SWITCH_EVENTS]
        signals[Signal.PROTECTION] = counters[PROTECTION]
        first_substep = int(round(first * sim.substeps))
        second_substep = int(round(second * sim.substeps))
        _apply_dead_time(legs_command, legs_applied, dead_time_left, plant.dead_time_steps)
        legs = faulty_legs(legs_applied, active)
        state = open_phase_currents(state, active.phase_open)
        torque_load = load_torque(t_k, state[3], load)
        limited = False
        for j in range(sim.substeps):
            if not limited and j == second_substep:  # (the later row where the edges meet)
                legs = _take_later_legs(later_legs, 1, legs_command, legs_applied,
                                        dead_time_left, plant.dead_time_steps, active)
            elif not limited and j == first_substep:
                legs = _take_later_legs(later_legs, 0, legs_command, legs_applied,
                                        dead_time_left, plant.dead_time_steps, active)
            if not limited and current_limit_reached(state, plant.current_limit):
                limited = True  # the comparator opens every leg until the next period
                open_all_legs(legs_applied)
                open_all_legs(dead_time_left)
                legs = (0, 0, 0)
            if plant.dead_time_steps > 0 and not limited:
                _release_dead_time(legs_command, legs_applied, dead_time_left)
                legs = faulty_legs(legs_applied, active)
            n = counters[SUBSTEP_COUNT]
            t = n * h
            step = plant_substep(state, legs, plant, torque_load, h, decay, v_dc,
                                 active.phase_open)
            if n % sim.log_every == 0 and counters[ROWS] < record.shape[1]:
                _record_row(record, counters[ROWS], t, state, step, torque_load, plant,
                            signals, v_dc, h)
                counters[ROWS] += 1
            state = step.state
            v_dc, brake_on = dc_link_step(v_dc, brake_on, step.dc_charge / h, supply, plant, h)
            v_sum = (v_sum[0] + step.v_integral[0], v_sum[1] + step.v_integral[1],
                     v_sum[2] + step.v_integral[2])
            counters[SUBSTEP_COUNT] = n + 1
        counters[NEXT_CONTROL_STEP] = k + 1
        # NaN is a legal speed estimate before the first one exists; a huge one is not.
        if not (math.isfinite(state[0]) and math.isfinite(state[1]) and math.isfinite(state[3])
                and math.isfinite(signals[Signal.TORQUE_REF])
                and not abs(signals[Signal.SPEED_EST_RPM]) > DIVERGED_SPEED):
            status = STATUS_DIVERGED
            break
    for j in range(5):
        p[j] = state[j]
    for j in range(3):
        loop.v_integral[j] = v_sum[j]
    loop.dc_link[0] = v_dc
    loop.dc_link[1] = 1.0 if brake_on else 0.0
    return status


_run_chunk_compiled = njit(cache=True, nogil=True)(_run_chunk)  # nogil: a dask worker's
# event loop runs alongside


def run_chunk(stop_step, plant, load, sensors, control, tables, sim, loop, record, faults
              ) -> int:
    """:func:`_run_chunk`, compiled for the controller's combination of parts.

    A combination with a part from outside bldcsim compiles without the disk cache
    (:func:`bldcsim.jit_cache.stop_disk_cache`).
    """
    if not _builtin_parts(control):
        stop_disk_cache()
    return _run_chunk_compiled(stop_step, plant, load, sensors, control, tables, sim, loop,
                               record, faults)


def _builtin_parts(control: ControllerParams) -> bool:
    """Every part of the controller is bldcsim's own."""
    return all(part_of(record).builtin for record in (control.commutation, control.position,
                                                      control.speed_law, control.shaft))


@njit(cache=True)
def _take_later_legs(later_legs, segment: int, command, legs, dead_time_left,
                     dead_time_steps: int, active):
    """At an edge within the period: the commutation's legs of ``segment`` become the command
    (a reversing leg is held off for the dead time); the legs the faulty inverter applies."""
    for x in range(3):
        command[x] = later_legs[segment, x]
    _apply_dead_time(command, legs, dead_time_left, dead_time_steps)
    return faulty_legs(legs, active)


@njit(cache=True)
def _apply_dead_time(command, legs, dead_time_left, dead_time_steps: int) -> None:
    """Take new leg commands; a leg that reverses is first held off for the dead time."""
    for x in range(3):
        if command[x] == legs[x]:
            continue
        if dead_time_steps > 0 and legs[x] != 0 and command[x] != 0:
            legs[x] = 0
            dead_time_left[x] = dead_time_steps
        else:
            legs[x] = command[x]
            dead_time_left[x] = 0


@njit(cache=True)
def _release_dead_time(command, legs, dead_time_left) -> None:
    """Count down the dead time; a leg whose dead time is over takes its command."""
    for x in range(3):
        if dead_time_left[x] > 0:
            dead_time_left[x] -= 1
        elif legs[x] != command[x]:
            legs[x] = command[x]


@njit(cache=True)
def _record_row(record, row, t, start, step, torque_load, plant, signals, v_dc, h) -> None:
    """Write one logged sample: the plant's truth beside the drive's signals.

    ``record`` holds one row per signal (so that each signal is contiguous) and one column per
    sample; the drive's signals are copied in the unit of their column. ``i_dc`` is the mean
    current drawn from the positive rail over the sub-step ``h`` that starts at the sample.
    """
    for j in DRIVE_SIGNALS:
        record[j, row] = signals[j] * RECORD_SCALE[j]
    record[Signal.T, row] = t
    record[Signal.SPEED_RPM, row] = start[3] * RAD_S_TO_RPM
    record[Signal.TORQUE, row] = step.torque
    record[Signal.LOAD_TORQUE, row] = torque_load
    for j in range(3):
        record[Signal.I_A + j, row] = start[j]
        record[Signal.V_A + j, row] = step.v_term[j]
        record[Signal.E_A + j, row] = step.emf[j]
    e_alpha, e_beta = clarke(step.emf[0], step.emf[1], step.emf[2])
    record[Signal.E_ALPHA, row] = e_alpha
    record[Signal.E_BETA, row] = e_beta
    theta_e = plant.motor.pole_pairs * start[4]
    record[Signal.THETA_E, row] = theta_e % (2.0 * math.pi)
    record[Signal.SECTOR, row] = sector_from_angle(theta_e)
    record[Signal.V_DC, row] = v_dc
    record[Signal.I_DC, row] = step.dc_charge / h
