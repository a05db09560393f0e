"""A seeded family of random motors, each with a drive sized from it: for checking that a
method or a design rule works on motors nobody tuned it for.

Each motor is drawn log-uniformly within bounds a library of small and mid-sized BLDC motors
spans (:data:`BOUNDS`): its poles, link voltage, resistance, electrical time constant
``L_s/R`` and mechanical time constant ``2R·J/(2·Ke)²``. The rest follows from the voltage:
the rated speed is where the pair's EMF ``2·Ke·ω`` is :data:`RATED_EMF_SHARE` of the link, the
rated current is what :data:`RATED_DROP_SHARE` of the link drives through the pair's
resistance, the torque limit twice the rated current's torque, and the load (``load.torque``,
at the preset's step) half the limit's. The drive is the paper preset's, with its control
period a twentieth of ``L_s/R`` (between 1 µs and the preset's 20 µs) and its speed period
1 ms.
"""

from __future__ import annotations

import math

import numpy as np

BOUNDS = {
    "poles": (2, 16),
    "dc_voltage": (12.0, 300.0),  # V
    "resistance": (0.05, 5.0),  # Ω per phase
    "electrical_time_constant": (1e-4, 1e-2),  # s
    "mechanical_time_constant": (5e-3, 2.0),  # s
}
RATED_EMF_SHARE = 0.8
RATED_DROP_SHARE = 0.1
LONGEST_CONTROL_PERIOD = 2e-5  # s, the paper preset's
SHORTEST_CONTROL_PERIOD = 1e-6  # s
SPEED_PERIOD = 1e-3  # s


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
    rated_speed = float(rng.uniform(1000.0, 20000.0)) * math.pi / 30.0  # rad/s
    ke = RATED_EMF_SHARE * v_dc / (2.0 * rated_speed)
    rated_current = RATED_DROP_SHARE * v_dc / (2.0 * r)
    torque_limit = 2.0 * 2.0 * ke * rated_current
    control_period = min(LONGEST_CONTROL_PERIOD, max(SHORTEST_CONTROL_PERIOD, tau_e / 20.0))
    return {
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
        "control.speed_period": control_period * round(SPEED_PERIOD / control_period),
        "reference.speed_rpm": rated_speed * 30.0 / math.pi,
        "load.torque": 0.5 * torque_limit,
    }


def random_family(seed: int, count: int) -> list[dict[str, object]]:
    """``count`` motors of :func:`random_motor` from ``seed``."""
    rng = np.random.default_rng(seed)
    return [random_motor(rng) for _ in range(count)]
