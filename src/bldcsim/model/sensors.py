"""What a real drive measures (Theory, "The controller sees only measurements").

Phase currents are sampled at the control instant, terminal voltages are averaged over the
control period that just ended (as a filtered voltage-sensing channel does), the DC link is
measured, and the rotor position comes from an ideal encoder or from three Hall sensors, which
may be placed off their nominal angle (``sensors.hall_offset_deg``) and whose edges a capture
timer stamps with their time (:func:`hall_edge_age`), or from none: a
sensorless drive is handed no position. Noise is Gaussian and seeded; the offset
is that of the phase-a sensor (an offset common to all three phases would cancel in the Clarke
transform and show nothing). Which position sensor there is is the type of
``SensorParams.position``, so the measurement record's type says it too.
"""

import math
from typing import NamedTuple

from numba import njit
from numba.extending import overload

from bldcsim.emf_shapes import wrap_angle
from bldcsim.inlining import INLINE
from bldcsim.model.comparator import (
    HELD_SINCE,
    LEVEL,
    front_end_interval,
    neutral_differences,
)
from bldcsim.model.faults import ActiveFaults
from bldcsim.model.machine import plant_outputs
from bldcsim.model.noise import normal
from bldcsim.params import ComparatorFrontEnd, SensorParams
from bldcsim.signals import (
    ComparatorReading,
    EncoderReading,
    HallReading,
    Measurements,
    NoPositionReading,
)


class EncoderSensor(NamedTuple):
    """An ideal encoder on the shaft."""


class HallSensors(NamedTuple):
    """Three Hall sensors (:func:`hall_state`), all placed ``offset_rad`` (electrical) late in
    the forward sense: they read the state of ``θ_e − offset_rad``."""

    offset_rad: float = 0.0


class NoPositionSensor(NamedTuple):
    """No position sensor the controller may read."""


POSITION_SENSORS = {"encoder": EncoderSensor(), "hall": HallSensors(), "none": NoPositionSensor()}


@njit(cache=True)
def hall_state(theta_e: float) -> int:
    """Three Hall sensors, each high over 180° electrical, toggling at the sector borders.

    ``H_a`` is high on [330°, 150°), ``H_b`` on [90°, 270°), ``H_c`` on [210°, 30°), so each of
    the six 60° sectors (Theory, "Direct torque control") has its own code.
    """
    h_a = wrap_angle(theta_e + math.pi / 6.0) < math.pi
    h_b = wrap_angle(theta_e - math.pi / 2.0) < math.pi
    h_c = wrap_angle(theta_e - 7.0 * math.pi / 6.0) < math.pi
    return 4 * int(h_a) + 2 * int(h_b) + int(h_c)


@njit(cache=True)
def sample_analog(state, v_integral, period: float, sensors: SensorParams,
                  faults: ActiveFaults, v_terminals, noise) -> tuple[tuple, tuple, tuple]:
    """Sample the analogue channels at a control instant: ``(currents, terminal_voltages,
    terminal_samples)``; the terminal channels' noise is the same in their period means and in
    their samples at the instant.

    Parameters
    ----------
    state : tuple
        Plant state ``(i_a, i_b, i_c, ω_m, θ_m, i₀)``.
    v_integral : 3-tuple of float
        ``∫ v_xN dt`` over the control period that just ended, V·s.
    period : float
        Length of that period, s.
    sensors : SensorParams
    faults : ActiveFaults
        The injected sensor faults acting now: current gains and offsets.
    v_terminals : 3-tuple of float
        The terminal voltages at the instant, V.
    noise : numpy.ndarray
        The run's noise generator (:mod:`bldcsim.model.noise`).
    """
    gain, offset = faults.current_gain, faults.current_offset
    currents = (
        _noisy(gain[0] * state[0] + sensors.current_offset + offset[0], sensors.current_noise,
               noise),
        _noisy(gain[1] * state[1] + offset[1], sensors.current_noise, noise),
        _noisy(gain[2] * state[2] + offset[2], sensors.current_noise, noise),
    )
    means = (v_integral[0] / period, v_integral[1] / period, v_integral[2] / period)
    voltages = (
        _noisy(means[0], sensors.voltage_noise, noise),
        _noisy(means[1], sensors.voltage_noise, noise),
        _noisy(means[2], sensors.voltage_noise, noise),
    )
    samples = (v_terminals[0] + voltages[0] - means[0], v_terminals[1] + voltages[1] - means[1],
               v_terminals[2] + voltages[2] - means[2])
    return currents, voltages, samples


NO_FRONT_END = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""The comparator front end's reading (:func:`measure`) where there is none."""


@njit(cache=True)
def measure(currents, voltages, samples, theta_m: float, dc_voltage: float, pole_pairs: float,
            sensors: SensorParams, faults: ActiveFaults, edge_age: float,
            front_end) -> Measurements:
    """A control instant's measurements: the analogue samples (:func:`sample_analog`), the DC
    link and the position sensor's reading at the rotor angle ``theta_m`` (mechanical rad),
    with the injected stuck Hall bits ``faults``, the Hall edge's age ``edge_age`` (s,
    :func:`edge_age_over`) and, for the comparator front end, its levels and how long each has
    held (``front_end``, six floats: :func:`front_end_reading`)."""
    position = read_position(sensors.position, theta_m, pole_pairs, faults, edge_age,
                             front_end)
    return Measurements(currents, voltages, dc_voltage, position, samples)


def read_position(sensor, theta_m: float, pole_pairs: float, faults, edge_age: float = 0.0,
                  front_end=NO_FRONT_END):
    """The position sensor's reading at the rotor angle ``theta_m`` (mechanical rad); a Hall
    reading carries ``edge_age``, the time since its code last changed (s); the comparator
    front end gives no position, its comparators' ``front_end`` (levels a, b, c, then how long
    each has held, s).

    Compiled, the reader is chosen by the type of ``sensor`` (an overload), run uncompiled by
    its value.
    """
    if isinstance(sensor, EncoderSensor):
        return EncoderReading(wrap_angle(theta_m))
    if isinstance(sensor, HallSensors):
        return HallReading(_hall_code(theta_m, pole_pairs, sensor.offset_rad, faults),
                           edge_age)
    if isinstance(sensor, ComparatorFrontEnd):
        return _comparator_reading(front_end)
    return NoPositionReading()


@njit(cache=True, inline=INLINE)
def _comparator_reading(front_end) -> ComparatorReading:
    """The six floats of a front end's reading as its record."""
    return ComparatorReading((int(front_end[0]), int(front_end[1]), int(front_end[2])),
                             (front_end[3], front_end[4], front_end[5]))


@overload(read_position)
def _read_position(sensor, theta_m, pole_pairs, faults, edge_age=0.0, front_end=NO_FRONT_END):
    kind = getattr(sensor, "instance_class", None)
    if kind is EncoderSensor:
        return (lambda sensor, theta_m, pole_pairs, faults, edge_age=0.0,
                front_end=NO_FRONT_END: EncoderReading(wrap_angle(theta_m)))
    if kind is HallSensors:
        return (lambda sensor, theta_m, pole_pairs, faults, edge_age=0.0,
                front_end=NO_FRONT_END: HallReading(
                    _hall_code(theta_m, pole_pairs, sensor.offset_rad, faults), edge_age))
    if kind is ComparatorFrontEnd:
        return (lambda sensor, theta_m, pole_pairs, faults, edge_age=0.0,
                front_end=NO_FRONT_END: _comparator_reading(front_end))
    if kind is NoPositionSensor:
        return (lambda sensor, theta_m, pole_pairs, faults, edge_age=0.0,
                front_end=NO_FRONT_END: NoPositionReading())
    return None


def edge_age_over(sensor, theta_from: float, theta_to: float, pole_pairs: float, faults,
                  period: float) -> float:
    """The Hall edge's age at the end of a period (:func:`hall_edge_age`); 0 for any other
    sensor. Compiled, chosen by the type of ``sensor``."""
    if isinstance(sensor, HallSensors):
        return hall_edge_age(theta_from, theta_to, pole_pairs, sensor.offset_rad, faults,
                             period)
    return 0.0


def front_end_step(sensor, front, state_from, state_to, legs, plant, v_dc: float,
                   open_phases, t_from: float, tau: float, noise) -> None:
    """Advance the comparator front end's state ``front`` over a plant interval of ``tau`` s
    from ``t_from`` (s), in which the plant went from ``state_from`` to ``state_to`` under the
    inverter's ``legs`` (:func:`bldcsim.model.comparator.front_end_interval`, its noise from
    the generator ``noise``); nothing for any other sensor. Compiled, chosen by the type of
    ``sensor``."""
    if isinstance(sensor, ComparatorFrontEnd):
        _front_end_step(sensor, front, state_from, state_to, legs, plant, v_dc, open_phases,
                        t_from, tau, noise)


@njit(cache=True, inline=INLINE)
def _front_end_step(sensor, front, state_from, state_to, legs, plant, v_dc, open_phases,
                    t_from, tau, noise) -> None:
    u_start = neutral_differences(plant_outputs(state_from, legs, plant, v_dc, open_phases)[1])
    u_end = neutral_differences(plant_outputs(state_to, legs, plant, v_dc, open_phases)[1])
    front_end_interval(sensor, front, u_start, u_end, t_from, tau, noise)


@overload(front_end_step)
def _front_end_step_compiled(sensor, front, state_from, state_to, legs, plant, v_dc,
                             open_phases, t_from, tau, noise):
    if getattr(sensor, "instance_class", None) is ComparatorFrontEnd:
        def step(sensor, front, state_from, state_to, legs, plant, v_dc, open_phases, t_from,
                 tau, noise):
            _front_end_step(sensor, front, state_from, state_to, legs, plant, v_dc,
                            open_phases, t_from, tau, noise)
        return step

    def nothing(sensor, front, state_from, state_to, legs, plant, v_dc, open_phases, t_from,
                tau, noise):
        return None
    return nothing


def reads_within_period(sensor) -> bool:
    """Whether the sensor reads the terminals within the period (the comparator front end),
    so that the plant's intervals must end where a diode blocks. Compiled, chosen by the type
    of ``sensor``."""
    return isinstance(sensor, ComparatorFrontEnd)


@overload(reads_within_period)
def _reads_within_period(sensor):
    if getattr(sensor, "instance_class", None) is ComparatorFrontEnd:
        return lambda sensor: True
    return lambda sensor: False


def front_end_reading(sensor, front, t: float) -> tuple:
    """The comparator front end's reading at ``t`` (s): its levels and how long each has held
    (six floats, :func:`measure`); :data:`NO_FRONT_END` for any other sensor. Compiled, chosen
    by the type of ``sensor``."""
    if isinstance(sensor, ComparatorFrontEnd):
        return _front_end_reading(front, t)
    return NO_FRONT_END


@njit(cache=True, inline=INLINE)
def _front_end_reading(front, t: float) -> tuple:
    return (front[LEVEL, 0], front[LEVEL, 1], front[LEVEL, 2], t - front[HELD_SINCE, 0],
            t - front[HELD_SINCE, 1], t - front[HELD_SINCE, 2])


@overload(front_end_reading)
def _front_end_reading_compiled(sensor, front, t):
    if getattr(sensor, "instance_class", None) is ComparatorFrontEnd:
        return lambda sensor, front, t: _front_end_reading(front, t)
    return lambda sensor, front, t: NO_FRONT_END


@overload(edge_age_over)
def _edge_age_over(sensor, theta_from, theta_to, pole_pairs, faults, period):
    if getattr(sensor, "instance_class", None) is HallSensors:
        return lambda sensor, theta_from, theta_to, pole_pairs, faults, period: hall_edge_age(
            theta_from, theta_to, pole_pairs, sensor.offset_rad, faults, period)
    return lambda sensor, theta_from, theta_to, pole_pairs, faults, period: 0.0


HALL_BORDER = math.pi / 6.0  # the first sector border: the codes change every 60° from here
HALL_SPACING = math.pi / 3.0
HALL_SIDE = 1e-9  # rad either side of a border at which the codes are compared


@njit(cache=True)
def hall_edge_age(theta_from: float, theta_to: float, pole_pairs: float, offset_rad: float,
                  faults, period: float) -> float:
    """How long before the end of a period the Hall code last changed, as a capture timer
    stamps the edge: the rotor turned from ``theta_from`` to ``theta_to`` (mechanical rad) over
    the ``period`` s, at a steady speed within it, under sensors placed ``offset_rad``
    (electrical) late. The last sector border crossed at which the code (the injected stuck
    bits ``faults`` included) changes; 0 where none is.
    """
    turn = theta_to - theta_from
    turn -= 2.0 * math.pi * math.floor(turn / (2.0 * math.pi) + 0.5)  # to [−π, π)
    step = pole_pairs * turn
    if step == 0.0:
        return 0.0
    start = pole_pairs * theta_from - offset_rad
    end = start + step
    sense = 1.0 if step > 0.0 else -1.0
    # The last border before ``end`` in the sense of the turn, then back towards ``start``.
    index = math.floor((end - HALL_BORDER) / HALL_SPACING) if sense > 0.0 else \
        math.ceil((end - HALL_BORDER) / HALL_SPACING)
    border = HALL_BORDER + index * HALL_SPACING
    # Forward, a border at ``start`` was crossed before the period (the code there is already
    # the next sector's); backward, leaving it is this period's edge.
    while sense * (border - start) > 0.0 or (sense < 0.0 and border == start):
        before = _code_at(border - sense * HALL_SIDE, faults)
        after = _code_at(border + sense * HALL_SIDE, faults)
        if before != after:
            return period * (end - border) / step
        border -= sense * HALL_SPACING
    return 0.0


@njit(cache=True)
def _code_at(theta_e: float, faults) -> int:
    """The Hall code at the sensors' electrical angle ``theta_e``, with the stuck bits."""
    return (hall_state(theta_e) & ~faults.hall_mask) | faults.hall_bits


@njit(cache=True)
def _hall_code(theta_m: float, pole_pairs: float, offset_rad: float, faults) -> int:
    """The Hall code of the sensors placed ``offset_rad`` late, with the injected stuck bits."""
    return _code_at(pole_pairs * theta_m - offset_rad, faults)


@njit(cache=True)
def _noisy(value: float, sigma: float, noise) -> float:
    """``value`` plus Gaussian noise of standard deviation ``sigma`` (none if zero) from the
    generator ``noise``."""
    if sigma > 0.0:
        return value + normal(noise, 0.0, sigma)
    return value


def reading_value(reading) -> float:
    """The position reading as one number: the encoder's angle (mechanical rad), the Hall
    code, or NaN without a sensor. Compiled, chosen by the reading's type."""
    if isinstance(reading, EncoderReading):
        return reading.angle_m
    if isinstance(reading, HallReading):
        return float(reading.code)
    return math.nan  # (no position: none, or the comparator front end)


@overload(reading_value)
def _reading_value(reading):
    kind = getattr(reading, "instance_class", None)
    if kind is EncoderReading:
        return lambda reading: reading.angle_m
    if kind is HallReading:
        return lambda reading: float(reading.code)
    if kind is NoPositionReading or kind is ComparatorReading:
        return lambda reading: math.nan
    return None
