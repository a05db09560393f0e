"""The compiled time loop: plant intervals, control instants, speed-loop instants, recorder.

This is the only place that knows the order of the calls and the three rates (Theory,
"The loop and its three rates"):
at each control instant the sensors are read (the analogue channels sampled at the end of the
period before it, so that a loop paused between two periods holds what the controller will
read next), the controller computes leg commands from those measurements alone, and the
plant is advanced over the control period from event to event with
the commands held between them (zero-order hold): the commutation stage's edges within the
period, the end of a reversing leg's dead time, the logged instants, and at most
``simulation.step`` apart; the plant itself cuts at diode current zeros and at the corners of
the EMF (:mod:`bldcsim.model.machine`). The load torque is evaluated at each control instant
and held likewise. A protection that has latched (the controller's, or the over-current trip
on the measured currents) opens every leg; the inverter's cycle-by-cycle current limit opens
them for the rest of a period from the instant a phase current reaches it. Injected faults
(:mod:`bldcsim.model.faults`) are taken at each control instant. A comparator front end
(:mod:`bldcsim.model.comparator`) is advanced over every plant interval, which then also ends
where a diode blocks; the commutation timer the controller armed (:mod:`bldcsim.control.timer`)
watches it and commutates within the period. Samples are logged every ``sim.log_period``. The
loop runs in chunks so that Python can report progress.
"""

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.control import timer as tm
from bldcsim.control.drive import MAX_EDGES, ControllerState, controller_step
from bldcsim.control.dtc import sector_from_angle
from bldcsim.control.parts import part_of
from bldcsim.control.protection import PROTECTION_NONE, latched_protection, open_all_legs
from bldcsim.control.timer import DONE, commuted_legs, disarm, due
from bldcsim.emf_shapes import wrap_angle
from bldcsim.inlining import INLINE
from bldcsim.jit_cache import compile_notice, quiet_inlining
from bldcsim.loads import load_torque
from bldcsim.model.comparator import HELD_SINCE, new_front_end_state
from bldcsim.model.comparator import LEVEL as FRONT_LEVEL
from bldcsim.model.dc_link import dc_link_step
from bldcsim.model.faults import FaultParams, active_faults, faulty_legs, supply_voltage
from bldcsim.model.inverter import current_limit_reached, limit_crossing_share, switchings
from bldcsim.model.machine import open_phase_currents, plant_interval, plant_outputs
from bldcsim.model.noise import new_noise_state, seed_noise
from bldcsim.model.sensors import (
    edge_age_over,
    front_end_reading,
    front_end_step,
    measure,
    reads_within_period,
    sample_analog,
)
from bldcsim.numba_internals import bound, load_cached, loop_variant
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
NEXT_CONTROL_STEP, ROWS, SWITCH_EVENTS, LAST_VECTOR, PROTECTION = range(5)
# Layout of the logging accumulator: the charge drawn and the energy the inverter lost since
# the last logged row, and its time.
LOG_CHARGE, LOG_LOSS, LOG_TIME = range(3)

STATUS_OK = 0
STATUS_DIVERGED = 1
DIVERGED_SPEED = 1e5  # rad/s: a speed estimate beyond this means the estimation diverged
NO_DEAD_TIME = -1.0  # a leg's dead-time end when it is not in one
SAMPLED_SLOTS = 16  # LoopState.sampled
TIME_TOLERANCE = 1e-9  # share of a plant interval within which two instants are one
TIME_ROUNDING = 8.0 * 2.0**-52  # an absolute instant (k·Tc, n·log period) is this share of it
# off at most: the products round to a few units in the last place of the time
ROW_BLOCK = 64  # logged samples gathered sample by sample before they go to the record


class LoopState(NamedTuple):
    """Everything the loop carries from one chunk to the next."""

    plant: np.ndarray  # (6,) i_a, i_b, i_c, ω_m, θ_m, i₀ (round a delta winding)
    controller: ControllerState
    legs_command: np.ndarray  # (3,) what the controller asks for
    legs: np.ndarray  # (3,) what the inverter applies (after dead time)
    dead_time_end: np.ndarray  # (3,) s, when a leg held off for the dead time takes its command
    v_integral: np.ndarray  # (3,) ∫ v_xN dt over the running control period
    dc_link: np.ndarray  # (2,) link voltage (V), chopper conducting (1) or not (0)
    since_log: np.ndarray  # (3,) see LOG_CHARGE …
    inverter_legs: np.ndarray  # (3,) the legs the inverter last applied (faults included)
    turn_ons: np.ndarray  # (7,) s: each switch's last turn-on (upper a, b, c, lower a, b, c),
    # then the interval between the last two turn-ons of the switch that turned on last
    rows: np.ndarray  # (signals, ROW_BLOCK): the latest logged samples, one column each
    counters: np.ndarray  # int64, see NEXT_CONTROL_STEP …
    sampled: np.ndarray  # (16,) the analogue samples (currents, A; terminal voltages, their
    # period means and at the instant, V) of the next control instant, taken at the end of the
    # period before it: what the controller will read there
    # (:func:`bldcsim.model.sensors.sample_analog`); then the Hall edge's age there, s
    # (:func:`bldcsim.model.sensors.edge_age_over`); then the comparator front end's reading
    # there (:func:`bldcsim.model.sensors.front_end_reading`)
    front_end: np.ndarray  # the comparator front end's state (bldcsim.model.comparator)
    noise: np.ndarray  # the sensors' noise generator (bldcsim.model.noise)


def new_loop_state(sim: SimulationParams, controller: ControllerState, dc_voltage: float
                   ) -> LoopState:
    """Initial loop state: rotor at the initial angle (wrapped to a turn) and speed, no current,
    all legs off, the DC link charged to ``dc_voltage``."""
    plant = np.zeros(6)
    plant[3] = sim.initial_speed_m
    plant[4] = wrap_angle(sim.initial_angle_m)  # the plant's angle is kept in [0, 2π)
    return LoopState(plant, controller, np.zeros(3, np.int64), np.zeros(3, np.int64),
                     np.full(3, NO_DEAD_TIME), np.zeros(3), np.array([dc_voltage, 0.0]),
                     np.zeros(3), np.zeros(3, np.int64), np.full(7, np.nan),
                     np.zeros((len(Signal), ROW_BLOCK)), np.zeros(5, np.int64),
                     np.zeros(SAMPLED_SLOTS), new_front_end_state(), new_noise_state())


def _run_chunk(
    stop_step: int, plant: PlantParams, load: LoadParams, sensors: SensorParams,
    control: ControllerParams, tables: ControllerTables, sim: SimulationParams, loop: LoopState,
    record, faults: FaultParams,
) -> int:
    """Run control periods up to (not including) ``stop_step``; return a status code.

    Each control period is advanced from event to event (:func:`_next_instant`): the
    commutation stage's edges within the period (edges below 1), the end of a reversing leg's
    dead time, the logged instants and the plant's longest interval (``sim.intervals`` to a
    period); the cycle-by-cycle current limit is located within its interval. The loop state's
    arrays are taken out of their record once, before the loop: every extraction inside it
    would be reference-counted.
    """
    counters, since_log, inverter_legs = loop.counters, loop.since_log, loop.inverter_legs
    turn_ons, rows, front, noise = loop.turn_ons, loop.rows, loop.front_end, loop.noise
    controller = loop.controller
    signals, later_legs = controller.signals, controller.later_legs
    timer, last_legs = controller.timer, controller.last_legs
    stops = reads_within_period(sensors.position)  # the plant stops at diode blocks for it
    legs_command, legs_applied, dead_time_end = loop.legs_command, loop.legs, loop.dead_time_end
    period = sim.period
    longest = period / sim.intervals
    tolerance = TIME_TOLERANCE * longest
    p = loop.plant
    state = (p[0], p[1], p[2], p[3], p[4], p[5])
    v_sum = (loop.v_integral[0], loop.v_integral[1], loop.v_integral[2])
    v_dc, brake_on = loop.dc_link[0], loop.dc_link[1] > 0.5
    if counters[NEXT_CONTROL_STEP] == 0:
        seed_noise(noise, sensors.seed)
        currents, voltages, samples = _sample(state, legs_applied, v_sum, period, v_dc, plant,
                                              sensors, active_faults(0.0, faults), noise)
        edge_age = 0.0
        front_reading = front_end_reading(sensors.position, front, 0.0)
    else:
        sampled = loop.sampled
        currents = (sampled[0], sampled[1], sampled[2])
        voltages = (sampled[3], sampled[4], sampled[5])
        samples = (sampled[6], sampled[7], sampled[8])
        edge_age = sampled[9]
        front_reading = (sampled[10], sampled[11], sampled[12], sampled[13], sampled[14],
                         sampled[15])
    status = STATUS_OK
    for k in range(counters[NEXT_CONTROL_STEP], stop_step):
        t_k = k * period
        slack = tolerance + TIME_ROUNDING * t_k  # instants within it of t_k or t_k + Tc are those
        active = active_faults(t_k, faults)
        supply = supply_voltage(t_k, plant.dc_voltage, faults)
        meas = measure(currents, voltages, samples, state[4], v_dc, plant.motor.pole_pairs,
                       sensors, active, edge_age, front_reading)
        angle_at_instant = state[4]
        v_sum = (0.0, 0.0, 0.0)
        first, second, third = controller_step(k, meas, control, tables, controller,
                                               legs_command)
        if counters[PROTECTION] == PROTECTION_NONE:  # the first protection to latch stays
            counters[PROTECTION] = latched_protection(int(signals[Signal.PROTECTION]), meas,
                                                      control)
        if counters[PROTECTION] != PROTECTION_NONE:
            open_all_legs(legs_command)
            first, second, third = 1.0, 1.0, 1.0
            disarm(timer)
        vector = int(signals[Signal.VECTOR])
        if k > 0 and vector != counters[LAST_VECTOR]:
            counters[SWITCH_EVENTS] += 1
        counters[LAST_VECTOR] = vector
        signals[Signal.SWITCH_EVENTS] = counters[SWITCH_EVENTS]
        signals[Signal.PROTECTION] = counters[PROTECTION]
        # Instants within the period, s from its start; inf: none (any more).
        edges = (first * period if first < 1.0 else math.inf,
                 second * period if second < 1.0 else math.inf,
                 third * period if third < 1.0 else math.inf)
        edges_taken = 0
        _apply_dead_time(legs_command, legs_applied, dead_time_end, plant.dead_time, t_k)
        state = open_phase_currents(state, active.phase_open)
        torque_load = load_torque(t_k, state[3], load)
        limited = tripped = False
        t = 0.0
        while True:
            if not limited:
                while edges_taken < MAX_EDGES and edges[edges_taken] <= t + tolerance:
                    if timer[DONE] > 0.0:  # commutated by the timer: the stage's rows after
                        commuted_legs(timer, edges_taken + 1, legs_command)
                    else:
                        for x in range(3):
                            legs_command[x] = later_legs[edges_taken, x]
                    _apply_dead_time(legs_command, legs_applied, dead_time_end,
                                     plant.dead_time, t_k + t)
                    edges_taken += 1
                if due(timer) - t_k <= t + tolerance:
                    commuted_legs(timer, edges_taken, legs_command)
                    _apply_dead_time(legs_command, legs_applied, dead_time_end,
                                     plant.dead_time, t_k + t)
                    timer[DONE] = 1.0
                _release_dead_time(legs_command, legs_applied, dead_time_end, t_k + t + tolerance)
                if tripped or current_limit_reached(state, plant.current_limit):
                    limited = True  # the comparator opens every leg until the next period
                    open_all_legs(legs_applied)
                    dead_time_end[:] = NO_DEAD_TIME
            if t >= period - tolerance:
                break  # (an instant at the period's end belongs to the next control instant)
            legs = faulty_legs(legs_applied, active)
            switched = (legs[0] != inverter_legs[0] or legs[1] != inverter_legs[1]
                        or legs[2] != inverter_legs[2])
            switching_loss = _take_switchings(inverter_legs, legs, state, turn_ons, t_k + t,
                                              plant.switch_energy_per_va * v_dc)
            row = counters[ROWS]
            if row < record.shape[1] and _log_offset(row, sim.log_period, t_k, period,
                                                     slack) <= t + tolerance:
                _record_row(record, rows, row, t_k + t, state, legs, torque_load, plant,
                            signals, v_dc, active.phase_open, since_log, turn_ons)
                counters[ROWS] = row + 1
            since_log[LOG_LOSS] += switching_loss
            t_next = _next_instant(
                t, period, longest, tolerance,
                math.inf if limited else min(
                    math.inf if edges_taken == MAX_EDGES else edges[edges_taken],
                    due(timer) - t_k),
                math.inf if limited else _earliest(dead_time_end) - t_k,
                _log_offset(counters[ROWS], sim.log_period, t_k, period, slack)
                if counters[ROWS] < record.shape[1] else math.inf)
            tau = t_next - t
            step = plant_interval(state, legs, plant, torque_load, tau, v_dc, active.phase_open,
                                  stops)
            if step.duration < tau:  # (the front end's interval ends at a diode's block)
                tau = step.duration
                t_next = t + tau
            if not limited:
                share = limit_crossing_share(state, step.state, plant.current_limit)
                if share < 1.0:  # the comparator trips within the interval: stop there
                    tau *= share
                    t_next = t + tau
                    tripped = True
                    step = plant_interval(state, legs, plant, torque_load, tau, v_dc,
                                          active.phase_open, stops)
            front_end_step(sensors.position, front, state, step.state, legs, plant, v_dc,
                           active.phase_open, t_k + t, tau, noise)
            _watch_timer(timer, front, t_k, t_k + t, switched)
            state = step.state
            # The link also supplies the energy the switchings at the interval's start lost.
            charge = step.dc_charge + (switching_loss / v_dc if v_dc > 0.0 else 0.0)
            since_log[LOG_CHARGE] += charge
            since_log[LOG_LOSS] += step.conduction_loss
            v_dc, brake_on = dc_link_step(v_dc, brake_on, charge / tau, supply, plant, tau)
            v_sum = (v_sum[0] + step.v_integral[0], v_sum[1] + step.v_integral[1],
                     v_sum[2] + step.v_integral[2])
            t = t_next
        counters[NEXT_CONTROL_STEP] = k + 1
        if timer[DONE] > 0.0:  # the legs the period ended on are the timer's
            for x in range(3):
                last_legs[x] = legs_command[x]
        at_end = active_faults((k + 1) * period, faults)
        currents, voltages, samples = _sample(state, legs_applied, v_sum, period, v_dc, plant,
                                              sensors, at_end, noise)
        edge_age = edge_age_over(sensors.position, angle_at_instant, state[4],
                                 plant.motor.pole_pairs, at_end, period)
        front_reading = front_end_reading(sensors.position, front, (k + 1) * period)
        # NaN is a legal speed estimate before the first one exists; a huge one is not.
        if not (math.isfinite(state[0]) and math.isfinite(state[1]) and math.isfinite(state[3])
                and math.isfinite(signals[Signal.TORQUE_REF])
                and not abs(signals[Signal.SPEED_EST_RPM]) > DIVERGED_SPEED):
            status = STATUS_DIVERGED
            break
    _close_means(rows, counters[ROWS], since_log, counters[NEXT_CONTROL_STEP] * period)
    if counters[ROWS] > 0:  # the rows of the running block so far (again when it is full)
        first = (counters[ROWS] - 1) // ROW_BLOCK * ROW_BLOCK
        _flush_rows(record, rows, first, counters[ROWS] - first)
    for j in range(6):
        p[j] = state[j]
    for j in range(3):
        loop.v_integral[j] = v_sum[j]
        loop.sampled[j] = currents[j]
        loop.sampled[3 + j] = voltages[j]
        loop.sampled[6 + j] = samples[j]
    loop.sampled[9] = edge_age
    for j in range(6):
        loop.sampled[10 + j] = front_reading[j]
    loop.dc_link[0] = v_dc
    loop.dc_link[1] = 1.0 if brake_on else 0.0
    return status


def _compiled(name: str, reference_counting: bool):
    """:func:`_run_chunk` compiled as ``name`` (each variant keeps its own entry in the disk
    cache), with or without numba's reference counting of arrays.

    With it, every array taken from a record or handed to a function costs two atomic
    operations per control period: 17 % of the sensored paper loop's time in a profile. Without
    it no array may be created in the loop (bldcsim's own parts create none). nogil: a dask
    worker's event loop runs alongside.
    """
    return loop_variant(_run_chunk, name, reference_counting, nogil=True)


_LEAN_LOOP = _compiled("_run_chunk_lean", reference_counting=False)
_COUNTING_LOOP = _compiled("_run_chunk_counting", reference_counting=True)


def chunk_runner(plant, load, sensors, control, tables, sim, loop, record, faults
                 ) -> Callable[[int], int]:
    """``run(stop_step) -> status``: :func:`_run_chunk` on these records, compiled for the
    controller's combination of parts (:func:`bldcsim.numba_internals.bound`).

    The loop counts references only for a combination with a part that may create arrays
    (:attr:`bldcsim.control.parts.Part.counts_references`). A combination with a part from
    outside bldcsim is not saved to the disk cache
    (:func:`bldcsim.jit_cache.keep_foreign_types_off_disk`).
    """
    parts = _parts(control)
    args = (plant, load, sensors, control, tables, sim, loop, record, faults)
    combination = " + ".join(part.name for part in parts)
    with quiet_inlining(), compile_notice(f"the drive ({combination})"):
        run = bound(_loop_for(parts), 0, *args)

    def run_to(stop_step: int) -> int:
        return run(stop_step, *args)
    return run_to


def loop_to_compile(plant, load, sensors, control, tables, sim, loop, record, faults) -> bool:
    """Whether :func:`chunk_runner` would compile the loop for these records: bldcsim's own
    combination of parts, neither compiled in this process nor held by the disk cache (one it
    holds is loaded now). A combination with a part from outside bldcsim: False (it compiles
    in the process that runs it, and is not saved to the disk cache)."""
    parts = _parts(control)
    if not all(part.builtin for part in parts):
        return False
    return not load_cached(_loop_for(parts), 0, plant, load, sensors, control, tables, sim,
                           loop, record, faults)


def _parts(control) -> list:
    """The controller's parts: commutation stage, position source, speed law, shaft."""
    return [part_of(record) for record in (control.commutation, control.position,
                                           control.speed_law, control.shaft)]


def _loop_for(parts):
    """The loop variant the parts need: reference counting for a part that may create
    arrays."""
    return _COUNTING_LOOP if any(part.counts_references for part in parts) else _LEAN_LOOP


@njit(cache=True, inline=INLINE)
def _sample(state, legs, v_sum, period: float, v_dc: float, plant: PlantParams, sensors,
            active, noise) -> tuple[tuple, tuple, tuple]:
    """The analogue channels at the end of a period (:func:`sample_analog`, their noise from
    the generator ``noise``), the terminals at that instant under the legs the inverter applies
    (the injected faults included) where the sensors sample them (NaN where not)."""
    v_terminals = (math.nan, math.nan, math.nan)
    if sensors.terminal_samples:
        v_terminals = plant_outputs(state, faulty_legs(legs, active), plant, v_dc,
                                    active.phase_open)[1]
    return sample_analog(state, v_sum, period, sensors, active, v_terminals, noise)


@njit(cache=True, inline=INLINE)
def _watch_timer(timer, front, period_start: float, interval_start: float,
                 switched: bool) -> None:
    """The commutation timer's watch (:mod:`bldcsim.control.timer`) over the comparator front
    end's state ``front``, after each plant interval (from ``interval_start``, s;
    ``switched``: the inverter switched there): fire on the watched comparator's edge to its
    level at or after ``FROM`` within this period (from ``period_start``, s), or on a switching
    where its input rings, or clear a fire the comparator undid within ``FILTER``."""
    if timer[tm.ARMED] == 0.0 or timer[tm.DONE] > 0.0:
        return
    phase = int(timer[tm.PHASE])
    since = front[HELD_SINCE, phase]
    if timer[tm.FIRED] > 0.0:
        if not timer[tm.EDGE_AT] < since <= timer[tm.EDGE_AT] + timer[tm.FILTER]:
            return
        timer[tm.FIRED] = 0.0  # the level did not hold over the re-reads
    if front[FRONT_LEVEL, phase] != timer[tm.LEVEL]:
        return
    edge = math.inf
    if since >= timer[tm.FROM] and since >= period_start:
        edge = since
    elif switched and timer[tm.RINGS] > 0.0 and interval_start >= timer[tm.FROM]:
        edge = interval_start
    if edge < math.inf:
        timer[tm.FIRED] = 1.0
        timer[tm.EDGE_AT] = edge
        timer[tm.COMMUTE_AT] = edge + timer[tm.FILTER] + timer[tm.DELAY]


@njit(cache=True)
def _next_instant(t: float, period: float, longest: float, tolerance: float, edge: float,
                  dead_time_end: float, log: float) -> float:
    """The next instant (s from the period's start) at which the plant's interval ends: the
    next multiple of the longest interval, or an earlier edge, dead-time end or logged instant.
    """
    grid = min(period, longest * (math.floor((t + tolerance) / longest) + 1.0))
    for instant in (edge, dead_time_end, log):
        if t + tolerance < instant < grid - tolerance:  # (none a round-off's width away)
            grid = instant
    return grid


@njit(cache=True, inline=INLINE)
def _log_offset(row: int, log_period: float, t_k: float, period: float, slack: float) -> float:
    """The logged instant ``row·log_period``, s from the start ``t_k`` of its control period.

    An instant within the rounding ``slack`` of the period's start or end is taken as that
    control instant exactly: ``row·log_period`` and ``k·Tc`` round apart as the time grows
    (2.8e-14 s from 128 s on), and a sample due at a control instant was taken sometimes just
    before the controller's step and sometimes after it.
    """
    offset = row * log_period - t_k
    if abs(offset) <= slack:
        return 0.0
    if abs(offset - period) <= slack:
        return period
    return offset


@njit(cache=True)
def _earliest(dead_time_end) -> float:
    """The earliest pending dead-time end, s; inf if no leg is in one."""
    earliest = math.inf
    for x in range(3):
        if dead_time_end[x] != NO_DEAD_TIME and dead_time_end[x] < earliest:
            earliest = dead_time_end[x]
    return earliest


@njit(cache=True)
def _apply_dead_time(command, legs, dead_time_end, dead_time: float, now: float) -> None:
    """Take new leg commands at ``now`` (s); a leg that reverses is first held off for the
    dead time, and a leg in its dead time stays off until it ends."""
    for x in range(3):
        if command[x] == legs[x]:
            continue
        if command[x] != 0 and dead_time_end[x] != NO_DEAD_TIME:
            continue  # held off until its running dead time ends (_release_dead_time)
        if dead_time > 0.0 and legs[x] != 0 and command[x] != 0:
            legs[x] = 0
            dead_time_end[x] = now + dead_time
        else:
            legs[x] = command[x]
            dead_time_end[x] = NO_DEAD_TIME


@njit(cache=True)
def _release_dead_time(command, legs, dead_time_end, now: float) -> None:
    """A leg whose dead time has ended by ``now`` (s) takes its command."""
    for x in range(3):
        if dead_time_end[x] != NO_DEAD_TIME and dead_time_end[x] <= now:
            legs[x] = command[x]
            dead_time_end[x] = NO_DEAD_TIME


@njit(cache=True)
def _close_means(rows, count: int, since_log, now: float) -> None:
    """Write the last logged sample's link current and inverter loss into its row of the
    block ``rows``: their means since that sample, up to ``now`` (s). ``count``: samples
    logged so far."""
    elapsed = now - since_log[LOG_TIME]
    if count > 0 and elapsed > 0.0:
        slot = (count - 1) % ROW_BLOCK
        rows[Signal.I_DC, slot] = since_log[LOG_CHARGE] / elapsed
        rows[Signal.INVERTER_LOSS, slot] = since_log[LOG_LOSS] / elapsed


@njit(cache=True)
def _flush_rows(record, rows, first: int, count: int) -> None:
    """Copy ``count`` samples of the block, from sample ``first`` on, into the record (both
    hold one row per signal)."""
    start = first % ROW_BLOCK
    for j in range(rows.shape[0]):
        for r in range(count):
            record[j, first + r] = rows[j, start + r]


@njit(cache=True, inline=INLINE)
def _take_switchings(inverter_legs, legs, state, turn_ons, now: float,
                     energy_per_ampere: float) -> float:
    """The inverter goes from ``inverter_legs`` to ``legs`` at ``now`` (s; then taken as the
    new ones): note each switch's turn-on in ``turn_ons``, and return the energy (J) all the
    switchings lose, at ``energy_per_ampere`` (J/A) of each phase current."""
    energy = 0.0
    for x in range(3):
        if legs[x] != inverter_legs[x]:
            upper_on, lower_on, changed = switchings(inverter_legs[x], legs[x])
            for switch, on in ((x, upper_on), (3 + x, lower_on)):
                if on:
                    turn_ons[6] = now - turn_ons[switch]
                    turn_ons[switch] = now
            energy += changed * energy_per_ampere * abs(state[x])
            inverter_legs[x] = legs[x]
    return energy


@njit(cache=True, inline=INLINE)
def _record_row(record, rows, row, t, state, legs, torque_load, plant, signals, v_dc,
                open_phases, since_log, turn_ons) -> None:
    """Log sample ``row`` at ``t`` (s): the plant's truth beside the drive's signals.

    The sample goes into its column of the block ``rows``; a full block goes to ``record``, which
    holds one row per signal (so that each signal is contiguous) and one column per sample,
    when the next block begins. The drive's signals are copied in the unit of their column.
    ``i_dc`` and ``inverter_loss``, the mean current drawn from the positive rail and the mean
    power lost in the inverter from one sample to the next, are written into the previous
    sample when this one is taken.
    """
    _close_means(rows, row, since_log, t)
    if row > 0 and row % ROW_BLOCK == 0:
        _flush_rows(record, rows, row - ROW_BLOCK, ROW_BLOCK)
    since_log[LOG_CHARGE] = 0.0
    since_log[LOG_LOSS] = 0.0
    since_log[LOG_TIME] = t
    slot = row % ROW_BLOCK
    torque, v_term, emf = plant_outputs(state, legs, plant, v_dc, open_phases)
    for j in DRIVE_SIGNALS:
        rows[j, slot] = signals[j] * RECORD_SCALE[j]
    rows[Signal.T, slot] = t
    rows[Signal.SPEED_RPM, slot] = state[3] * RAD_S_TO_RPM
    rows[Signal.TORQUE, slot] = torque
    rows[Signal.LOAD_TORQUE, slot] = torque_load
    for j in range(3):
        rows[Signal.I_A + j, slot] = state[j]
        rows[Signal.V_A + j, slot] = v_term[j]
        rows[Signal.E_A + j, slot] = emf[j]
    rows[Signal.I_CIRCULATING, slot] = state[5]
    rows[Signal.LEGS, slot] = 100 * (legs[0] + 1) + 10 * (legs[1] + 1) + (legs[2] + 1)
    e_alpha, e_beta = clarke(emf[0], emf[1], emf[2])
    rows[Signal.E_ALPHA, slot] = e_alpha
    rows[Signal.E_BETA, slot] = e_beta
    theta_e = plant.motor.pole_pairs * state[4]
    rows[Signal.THETA_E, slot] = wrap_angle(theta_e)
    rows[Signal.SECTOR, slot] = sector_from_angle(theta_e)
    rows[Signal.V_DC, slot] = v_dc
    rows[Signal.I_DC, slot] = 0.0
    rows[Signal.INVERTER_LOSS, slot] = 0.0
    rows[Signal.TURN_ON_INTERVAL, slot] = turn_ons[6]
