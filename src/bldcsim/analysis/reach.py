"""The speed a drive can reach: the motor's voltage limit at its DC link under the run's load.

At full voltage a six-step or DTC drive puts the DC link across one pair of phases. In steady
state the pair's EMF and its drops then meet the link voltage,

    k_M·|ω| + (R + (3/π)·ω_e·L_s)·T_e·sgn(ω)/k_M = V_dc,

with ``k_M`` the pair's torque constant (the pair constant times ``ke``: 2·ke for a trapezoid
with a flat top of 120° or more; (Theory, "The pair constant")), ``R = 2·(R_phase + R_on)`` plus the
supply's resistance where the link has a capacitance (at full duty the phase current is the
supply current), and ``T_e = T_load(ω) + B·ω + T_c·sgn(ω)`` the torque the motor must give:
its drops add while the motor drives the load and subtract while the load drives it. The
commutation's overlap takes ``(3/π)·ω_e·L_s`` per ampere (``ω_e`` the electrical speed,
``L_s`` the phase's inductance), as in a six-pulse bridge: every sector, the current moves from
one phase to the next through their inductances, and the link supplies the incoming phase's
flux while the outgoing one's returns. On the paper's motor under its 3 N·m at its reach
(about 3300 rpm) that is 20 V, 7 % of the link's voltage. The largest ``|ω|`` in the
reference's sense that meets it is the *reachable speed*: no speed law holds a faster one at
that voltage, but for a six-step drive's timing advance (``control.pwm.advance_deg``), which
weakens the field and lifts it somewhat.
"""

from __future__ import annotations

import math
import warnings

from scipy.optimize import brentq

from bldcsim import loads
from bldcsim.build import load_params
from bldcsim.config import Settings, SettingsWarning
from bldcsim.control.motor_model import pair_torque_constant
from bldcsim.signals import RPM_TO_RAD_S

WARN_BEYOND = 1.1
"""A reference this many times the reachable speed is warned of before the run."""


class ReachWarning(SettingsWarning):
    """A speed reference beyond what the motor can reach at its DC-link voltage."""


def reachable_speed_rpm(settings: Settings, sense: float, t: float) -> float:
    """The largest speed (rpm, ≥ 0) the motor can hold in the sense ``sense`` (±1) at the DC
    link's voltage under the load at ``t`` (module docstring); 0 for a locked rotor or a load
    beyond the stall torque."""
    m, inv = settings.motor, settings.inverter
    if loads.find(settings.load.kind).locks_shaft:
        return 0.0
    k_m = pair_torque_constant(m)
    loop = 2.0 * (m.resistance + inv.on_resistance) + (
        inv.supply_resistance if inv.dc_capacitance is not None else 0.0)
    load = load_params(settings)
    overlap = 3.0 / math.pi * m.poles / 2 * (m.inductance - m.mutual_inductance)  # Ω per rad/s

    def shortfall(speed: float) -> float:  # volts needed above the link's to hold ``speed``
        omega = sense * speed
        torque = (loads.load_torque(t, omega, load) + m.damping * omega
                  + (m.friction_torque * sense if speed > 0.0 else 0.0))
        return k_m * speed + (loop + overlap * speed) * torque * sense / k_m - inv.dc_voltage

    if shortfall(0.0) >= 0.0:
        return 0.0
    high = 2.0 * inv.dc_voltage / k_m
    for _ in range(60):
        if shortfall(high) > 0.0:
            break
        high *= 2.0
    else:
        return math.inf  # (a load that drives the rotor faster the faster it turns)
    return brentq(shortfall, 0.0, high, xtol=1e-9 * high) / RPM_TO_RAD_S


def warn_of_unreachable_references(settings: Settings, stretches) -> None:
    """Warn (:class:`ReachWarning`, once) of the first held reference beyond
    :data:`WARN_BEYOND` times the reachable speed under its stretch's load."""
    for stretch in stretches:
        if stretch.speed_rpm == 0.0:
            continue
        sense = math.copysign(1.0, stretch.speed_rpm)
        reach = reachable_speed_rpm(settings, sense, 0.5 * (stretch.start_s + stretch.stop_s))
        if abs(stretch.speed_rpm) > WARN_BEYOND * reach:
            warnings.warn(
                f"reference: {stretch.speed_rpm:+.0f} rpm from t = {stretch.start_s:.4g} s is "
                f"beyond the motor's reach at {settings.inverter.dc_voltage:g} V under its "
                f"load (about {sense * reach:+.0f} rpm); the verdict will be not_tracking",
                ReachWarning, stacklevel=3)
            return
