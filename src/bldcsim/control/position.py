"""Position source ``"sensor"``: rotor position and speed from an encoder or three Hall sensors.

The Hall code convention (sensor side, :func:`bldcsim.model.sensors.hall_state`) gives sector
Θ1 = 010, Θ2 = 011, Θ3 = 001, Θ4 = 101, Θ5 = 100, Θ6 = 110. The edges come time-stamped, as a
capture timer stamps them (``HallReading.edge_age``), not at the control instant that first sees
the new code: the speed from the last two edges is then not quantised to control periods (at
20 kHz a 60° sector of 10 periods would read 11 % apart from one of 9). An edge back across
the border the last edge crossed is a reversal: the rotor turned round inside the sector, and
the time between the two edges is no measure of its speed, which passes through zero there.
Between edges the angle is extrapolated with that speed and kept inside the current sector.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from bldcsim.config import ConfigError, MotorSettings, Settings, whole_ratio
from bldcsim.control.parts import Part, PositionEstimate, register
from bldcsim.emf_shapes import wrap_angle
from bldcsim.inlining import INLINE
from bldcsim.signals import EncoderReading, HallReading

SECTOR_WIDTH = math.pi / 3.0
INSIDE_MARGIN = 1e-6  # rad: how far inside its sector a Hall angle is held
SECTOR1_START = 5.0 * math.pi / 6.0
# Hall code 0…7 → sector 1…6 (0 for the invalid codes 000 and 111).
HALL_TO_SECTOR = np.array([0, 3, 1, 2, 5, 4, 6, 0], dtype=np.int64)

# Layout of the position state array.
LAST_SECTOR, LAST_EDGE_TIME, SPEED_E, PREVIOUS_ANGLE_M, HAVE_EDGE, SPEED_M, EDGE_SENSE = range(7)
POSITION_STATE_SIZE = 7


class SensorSourceParams(NamedTuple):
    """What the sensor source needs: the motor's pole pairs and the rates (which sensor it
    reads is the type of the measurements' position reading)."""

    pole_pairs: float
    control_period: float  # s, Tc
    speed_steps: int  # control periods per speed-loop period (the encoder's speed interval)


def build_sensor_source(settings: Settings, nominal: MotorSettings) -> SensorSourceParams:
    """The sensor the drive reads.

    Raises
    ------
    ConfigError
        If the scenario has no position sensor.
    """
    if settings.sensors.position == "none":
        raise ConfigError(
            "sensors.position: 'none' needs control.sensorless = true (a sensored drive needs "
            "an encoder or Hall sensors)")
    c = settings.control
    return SensorSourceParams(
        pole_pairs=nominal.poles / 2.0,
        control_period=c.control_period,
        speed_steps=whole_ratio(c.speed_period, c.control_period, "control.speed_period",
                                "control.control_period"),
    )


def new_position_state(params: SensorSourceParams, signals: np.ndarray) -> np.ndarray:
    """Fresh state: no sector seen, no edge, zero speed (no speed yet from an encoder)."""
    state = np.zeros(POSITION_STATE_SIZE)
    state[PREVIOUS_ANGLE_M] = math.nan
    state[SPEED_M] = math.nan  # the Hall sensors give one at once, the encoder after a period
    return state


@njit(cache=True, inline=INLINE)
def sensor_estimate(params, tables, state, k, meas, last_legs, aligning, mode, direction,
                    signals, timer) -> PositionEstimate:
    """Angle from the sensor now; speed from the encoder's angle change over each speed-loop
    period, or from the Hall edges."""
    theta_e = _read(meas.position, params, state, k)
    speed = state[SPEED_M]
    sense = 0.0 if math.isnan(speed) or speed == 0.0 else math.copysign(1.0, speed)
    return PositionEstimate(theta_e, speed, sense, not math.isnan(speed), math.nan, math.nan,
                            math.nan, math.nan)


def _read(reading, params, state, k) -> float:
    """The electrical angle from ``reading`` (the speed into ``state[SPEED_M]``), uncompiled."""
    if isinstance(reading, EncoderReading):
        return _encoder(reading, params, state, k)
    if isinstance(reading, HallReading):
        return _hall(reading, params, state, k)
    raise TypeError(f"the sensor source cannot read {type(reading).__name__}")


@overload(_read)
def _read_compiled(reading, params, state, k):
    kind = getattr(reading, "instance_class", None)
    if kind is EncoderReading:
        return lambda reading, params, state, k: _encoder(reading, params, state, k)
    if kind is HallReading:
        return lambda reading, params, state, k: _hall(reading, params, state, k)
    return None


@njit(cache=True, inline=INLINE)
def _encoder(reading, params, state, k) -> float:
    if k % params.speed_steps == 0:
        period = params.speed_steps * params.control_period
        state[SPEED_M] = encoder_speed(state, reading.angle_m, period)
    return params.pole_pairs * reading.angle_m


@njit(cache=True, inline=INLINE)
def _hall(reading, params, state, k) -> float:
    theta_e, omega_e = hall_position(state, reading.code, k * params.control_period,
                                     reading.edge_age)
    state[SPEED_M] = omega_e / params.pole_pairs
    return theta_e


def hall_speed_delay(pole_pairs: float, speed: float, speed_period: float) -> float:
    """How old the Hall speed is, on average, when the speed loop acts on it, s.

    The speed from the last two edges is the mean over the last sector, half a sector old at
    the second edge, and it is held until the next edge, a sector later: on average it is one
    sector, ``π/(3·p·|ω|)``, old. The speed loop reads it once a period and holds its torque
    reference for that period: half a period more.

    Parameters
    ----------
    pole_pairs : float
        The motor's pole pairs p.
    speed : float
        Mechanical rad/s, not zero.
    speed_period : float
        The speed-loop period, s.
    """
    return SECTOR_WIDTH / (pole_pairs * abs(speed)) + 0.5 * speed_period


def encoder_speed_delay(speed_period: float) -> float:
    """How old the encoder's speed is, on average, when the speed loop acts on it, s.

    The speed is the mean over the last speed-loop period, half a period old when it is read,
    and the torque reference it gives is held for a period: half a period more.

    Parameters
    ----------
    speed_period : float
        The speed-loop period, s.
    """
    return speed_period


@njit(cache=True)
def wrap_to_pi(angle: float) -> float:
    """Wrap an angle to [−π, π)."""
    return wrap_angle(angle + math.pi) - math.pi


@njit(cache=True)
def encoder_speed(state, angle_m: float, period: float) -> float:
    """Mechanical speed from the encoder's angle change since the previous speed-loop instant.

    Differenced in mechanical angle, so it is unambiguous up to ``π/Ts`` (30 000 rpm at 1 ms)
    whatever the number of poles; NaN before a previous angle exists.
    """
    previous = state[PREVIOUS_ANGLE_M]
    state[PREVIOUS_ANGLE_M] = angle_m
    if math.isnan(previous):
        return math.nan
    return wrap_to_pi(angle_m - previous) / period


@njit(cache=True)
def hall_position(state, hall_code: int, t: float, edge_age: float) -> tuple[float, float]:
    """Electrical angle and speed from the Hall code at time ``t``, whose last change came
    ``edge_age`` s before ``t``.

    Returns
    -------
    (theta_e, omega_e) : tuple of float
        rad and rad/s. At standstill or before two edges: the sector's mid angle and zero speed.
    """
    sector = HALL_TO_SECTOR[hall_code & 7]
    if sector == 0:
        return math.nan, 0.0
    last = int(state[LAST_SECTOR])
    if last != 0 and sector != last:
        forward = sector == last % 6 + 1
        backward = last == sector % 6 + 1
        edge_time = t - edge_age
        if forward or backward:
            sense = 1.0 if forward else -1.0
            interval = edge_time - state[LAST_EDGE_TIME]
            if state[HAVE_EDGE] > 0.0 and state[EDGE_SENSE] != sense:
                state[SPEED_E] = 0.0  # a reversal (module docstring)
            elif state[HAVE_EDGE] > 0.0 and interval > 0.0:
                state[SPEED_E] = sense * SECTOR_WIDTH / interval
            state[HAVE_EDGE] = 1.0
            state[EDGE_SENSE] = sense
        else:
            state[HAVE_EDGE] = 0.0
            state[SPEED_E] = 0.0
        state[LAST_EDGE_TIME] = edge_time
    state[LAST_SECTOR] = sector
    start = SECTOR1_START + (sector - 1) * SECTOR_WIDTH
    speed = state[SPEED_E]
    if speed == 0.0:
        return wrap_angle(start + 0.5 * SECTOR_WIDTH), 0.0
    elapsed = t - state[LAST_EDGE_TIME]
    if elapsed * abs(speed) > SECTOR_WIDTH:  # slower than the last interval: no edge came yet
        speed = math.copysign(SECTOR_WIDTH / elapsed, speed)
    # Held inside the sector: the next sector begins at its Hall edge, not where the angle
    # extrapolated from the last interval says (an angle at the border would already read as
    # the next sector, and a slowing rotor would be commutated a sector early).
    if speed > 0.0:
        return wrap_angle(start + min(speed * elapsed, SECTOR_WIDTH - INSIDE_MARGIN)), speed
    return wrap_angle(start + SECTOR_WIDTH + max(speed * elapsed,
                                                 INSIDE_MARGIN - SECTOR_WIDTH)), speed


SENSOR = register(Part(
    kind="position", name="sensor", params_type=SensorSourceParams, build=build_sensor_source,
    new_state=new_position_state, functions={"estimate": sensor_estimate},
    timed_commutation=True,
))
