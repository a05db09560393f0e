"""A seeded family of random motors, each with a drive sized from it: for checking that a
method or a design rule works on motors nobody tuned it for.

Each motor is drawn log-uniformly within bounds a library of small and mid-sized BLDC motors
spans (:data:`BOUNDS`): its poles, link voltage, resistance, electrical time constant
``L_s/R`` and mechanical time constant ``2R·J/(2·Ke)²``, and its rated speed, log-uniformly
up to where the electrical angle turns :data:`MOST_RADIANS_PER_TIME_CONSTANT` in ``L_s/R`` (a
faster motor's inductance would keep its current, and its torque, from the rated point: real
motors' lie below 2 rad, the EC 45 flat's at 1.7). The rest follows from the voltage: ``Ke``
puts the pair's EMF ``2·Ke·ω`` at rated speed at :data:`RATED_EMF_SHARE` of the link, the
rated current is what :data:`RATED_DROP_SHARE` of the link drives through the pair's
resistance, the torque limit twice the rated current's torque, and the load (``load.torque``)
half the limit's. Where the link cannot drive that load at :data:`REACH_MARGIN` times the
rated speed (:func:`bldcsim.analysis.reach.reachable_speed_rpm`: the resistance's and the
inductance's drops), the rated speed is lowered to a :data:`REACH_MARGIN`-th of what it
reaches, so that the rated point is one the motor can hold. The drive is the paper preset's,
with its control period (and a six-step stage's PWM period) a twentieth of ``L_s/R`` (between
1 µs and the preset's 20 µs) and its speed period 1 ms. The scenario's times follow the motor
(:func:`scenario_times`): a heavy rotor takes seconds to park and to reach its rated speed,
where the preset's 1 s suits the paper's.
"""

from __future__ import annotations

import math

import numpy as np

from bldcsim.analysis.reach import reachable_speed_rpm
from bldcsim.build import controller_params
from bldcsim.control.supervisor_design import STARTUP_TIMEOUT_FACTOR
from bldcsim.scenarios import load_config

BOUNDS = {
    "poles": (2, 16),
    "dc_voltage": (12.0, 300.0),  # V
    "resistance": (0.05, 5.0),  # Ω per phase
    "electrical_time_constant": (1e-4, 1e-2),  # s
    "mechanical_time_constant": (5e-3, 2.0),  # s
}
RATED_SPEED_RPM = (1000.0, 20000.0)
MOST_RADIANS_PER_TIME_CONSTANT = 2.0  # ω_e·L_s/R at rated speed, at most
RATED_EMF_SHARE = 0.8
REACH_MARGIN = 1.1  # the link drives the rated load at this many times the rated speed
RATED_DROP_SHARE = 0.1
LONGEST_CONTROL_PERIOD = 2e-5  # s, the paper preset's
SHORTEST_CONTROL_PERIOD = 1e-6  # s
SPEED_PERIOD = 1e-3  # s
PRESET_LOAD_TIME = 1.0  # s, the paper preset's load step
PRESET_HOLD = 0.5  # s, and how long the preset runs after it
START_MARGIN = 2.0  # the load step after this many start-up times ...
RUN_UP_MARGIN = 4.0  # ... and this many run-ups to rated speed at the torque limit


def _log_uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    low, high = bounds
    return float(math.exp(rng.uniform(math.log(low), math.log(high))))


def random_motor(rng: np.random.Generator) -> dict[str, object]:
    """One motor and its drive as overrides of the paper preset (dotted keys)."""
    low, high = BOUNDS["poles"]
    poles = int(2 * rng.integers(low // 2, high // 2 + 1))
    v_dc = _log_uniform(rng, BOUNDS["dc_voltage"])
    r = _log_uniform(rng, BOUNDS["resistance"])
    tau_e = _log_uniform(rng, BOUNDS["electrical_time_constant"])
    tau_m = _log_uniform(rng, BOUNDS["mechanical_time_constant"])
    low, high = RATED_SPEED_RPM
    high = min(high, MOST_RADIANS_PER_TIME_CONSTANT / (poles / 2 * tau_e) * 30.0 / math.pi)
    rated_speed = _log_uniform(rng, (min(low, 0.5 * high), high)) * math.pi / 30.0  # rad/s
    ke = RATED_EMF_SHARE * v_dc / (2.0 * rated_speed)
    rated_current = RATED_DROP_SHARE * v_dc / (2.0 * r)
    torque_limit = 2.0 * 2.0 * ke * rated_current
    control_period = min(LONGEST_CONTROL_PERIOD, max(SHORTEST_CONTROL_PERIOD, tau_e / 20.0))
    motor = {
        "motor.poles": poles,
        "motor.resistance": r,
        "motor.inductance": r * tau_e,
        "motor.mutual_inductance": 0.0,
        "motor.ke": ke,
        "motor.inertia": tau_m * (2.0 * ke) ** 2 / (2.0 * r),
        "motor.damping": 0.0,
        "motor.backemf": str(rng.choice(["trapezoidal", "sinusoidal"])),
        "motor.rated_speed_rpm": rated_speed * 30.0 / math.pi,
        "inverter.dc_voltage": v_dc,
        "control.torque_limit": torque_limit,
        "control.control_period": control_period,
        "control.pwm.frequency": 1.0 / control_period,
        "control.speed_period": control_period * round(SPEED_PERIOD / control_period),
        "reference.speed_rpm": rated_speed * 30.0 / math.pi,
        "load.torque": 0.5 * torque_limit,
    }
    reach_rpm = _reachable_rpm(motor)
    if reach_rpm < REACH_MARGIN * motor["motor.rated_speed_rpm"]:
        motor["motor.rated_speed_rpm"] = motor["reference.speed_rpm"] = reach_rpm / REACH_MARGIN
    return motor | scenario_times(motor)


def _reachable_rpm(overrides: dict[str, object]) -> float:
    """The speed the link drives the motor's load at, rpm (the load on from t = 0)."""
    settings = load_config("paper", overrides | {"load.kind": "constant"})
    return reachable_speed_rpm(settings, 1.0, 0.0)


def scenario_times(overrides: dict[str, object]) -> dict[str, float]:
    """The load step's time and the run's duration for a motor (overrides of the paper
    preset): the step after :data:`START_MARGIN` times the sensorless start-up's expected
    time (its alignment and go, as its timeout is designed from them) and
    :data:`RUN_UP_MARGIN` times the unloaded run-up to rated speed at the torque limit,
    ``J·ω_r/T_max``, but not before the preset's; the run goes on for as many run-ups, at
    least the preset's half second."""
    settings = load_config("paper", overrides | {"control.sensorless": True})
    startup = controller_params(settings).startup
    start_s = (startup.timeout_steps * settings.control.control_period
               / STARTUP_TIMEOUT_FACTOR)
    motor = settings.motor
    run_up_s = (motor.inertia * motor.rated_speed_rpm * math.pi / 30.0
                / settings.control.torque_limit)
    load_time = max(PRESET_LOAD_TIME, START_MARGIN * start_s + RUN_UP_MARGIN * run_up_s)
    return {"load.time": load_time,
            "simulation.duration": load_time + max(PRESET_HOLD, RUN_UP_MARGIN * run_up_s)}


def random_family(seed: int, count: int) -> list[dict[str, object]]:
    """``count`` motors of :func:`random_motor` from ``seed``."""
    rng = np.random.default_rng(seed)
    return [random_motor(rng) for _ in range(count)]
