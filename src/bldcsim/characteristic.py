"""``bldcsim motor``: a motor's characteristic at its nominal voltage, simulated, beside the
datasheet's ideal line (Theory, "The ideal line and the checks").

Each point is a run at a constant load torque with the speed reference out of reach, so the
sensored six-step stage (Hall sensors) runs at full duty: the rotor starts at the ideal line's
speed and settles where the motor holds that load. The stage commutates at control instants,
so the control period is made short enough that this costs at most
:data:`COMMUTATION_ERROR_DEG` electrical degrees at the no-load speed. Measured over the last
:data:`STEADY_SHARE` of each run: speed, supply current, input and output power, efficiency.

The ideal line of the same motor (its model's terminal values, ``R_tt = 2R``, ``k_M = κ·Ke``
with the shape's pair constant κ, 2 for the 120° trapezoid, the friction ``T_f = k_M·I₀``):
``n = k_n·(U − R_tt·(I₀ + M/k_M))``, ``I = I₀ + M/k_M``. The two part where the winding's
inductance holds the current back at commutation: ``ω_e·L_s/R`` at the speed tells how much (the
current of the pair that takes over needs ``L/R`` to rise while a sector lasts ``π/(3·ω_e)``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from bldcsim.analysis.figures import save_figures
from bldcsim.analysis.reach import ReachWarning
from bldcsim.config import ConfigError, Settings
from bldcsim.control.motor_model import pair_torque_constant
from bldcsim.files import write_text_atomic
from bldcsim.simulation import simulate
from bldcsim.tuning.values import with_values

COMMUTATION_ERROR_DEG = 2.0  # largest commutation delay at the no-load speed, electrical
STEADY_SHARE = 0.2  # the share of each run the figures are the mean of
SETTLING_TIME_CONSTANTS = 30.0  # each run lasts this many ideal mechanical time constants
# (at least): commutation slows the settling to about twice the ideal J·R_tt/k_M²
MIN_DURATION_S = 0.1
OUT_OF_REACH = 2.0  # the speed reference, in no-load speeds


@dataclass(frozen=True)
class IdealMotor:
    """The motor's terminal values and its ideal line at the voltage ``voltage``."""

    voltage: float  # U, V
    r_tt: float  # Ω
    k_m: float  # N·m/A
    friction_nm: float  # T_f, N·m (Coulomb, and the viscous share at the no-load speed)
    inertia: float  # kg·m²

    @property
    def no_load_current(self) -> float:
        """I₀ = T_f/k_M, A."""
        return self.friction_nm / self.k_m

    def speed_rpm(self, torque_nm: float) -> float:
        """The ideal line's speed at the load ``torque_nm``, rpm."""
        return 30.0 / (math.pi * self.k_m) * (self.voltage - self.r_tt * self.current(torque_nm))

    def current(self, torque_nm: float) -> float:
        """The ideal supply current at the load ``torque_nm``, A."""
        return self.no_load_current + torque_nm / self.k_m

    @property
    def gradient_rpm_per_nm(self) -> float:
        """Δn/ΔM = (30/π)·R_tt/k_M², rpm per N·m."""
        return 30.0 / math.pi * self.r_tt / self.k_m**2

    @property
    def stall_torque_nm(self) -> float:
        """The torque at which the ideal line reaches zero speed, N·m."""
        return self.k_m * self.voltage / self.r_tt - self.friction_nm

    @property
    def time_constant_s(self) -> float:
        """The mechanical time constant J·R_tt/k_M², s."""
        return self.inertia * self.r_tt / self.k_m**2


def ideal_motor(settings: Settings) -> IdealMotor:
    """The ideal line of the scenario's motor at its DC-link voltage."""
    m = settings.motor
    k_m = pair_torque_constant(m)
    omega_0 = settings.inverter.dc_voltage / k_m  # (the damping's share, taken at no load)
    return IdealMotor(voltage=settings.inverter.dc_voltage, r_tt=2.0 * m.resistance, k_m=k_m,
                      friction_nm=m.friction_torque + m.damping * omega_0, inertia=m.inertia)


def characteristic(settings: Settings, torques_nm: np.ndarray) -> pd.DataFrame:
    """The simulated characteristic at the loads ``torques_nm`` beside the ideal line.

    Columns: ``load_torque_nm``, ``speed_rpm``, ``current_a`` (supply), ``input_power_w``,
    ``output_power_w``, ``efficiency_pct``, the ideal ``ideal_speed_rpm`` and
    ``ideal_current_a``, and ``omega_l_over_r`` (``ω_e·L_s/R`` at the simulated speed).
    """
    ideal = ideal_motor(settings)
    m = settings.motor
    no_load_e = m.poles / 2 * ideal.speed_rpm(0.0) * math.pi / 30.0
    period = math.radians(COMMUTATION_ERROR_DEG) / no_load_e
    duration = max(MIN_DURATION_S, SETTLING_TIME_CONSTANTS * ideal.time_constant_s)
    l_s = m.inductance - m.mutual_inductance
    rows = []
    for torque in torques_nm:
        start_rpm = max(ideal.speed_rpm(float(torque)), 0.0)
        case = with_values(settings, {
            "control.sensorless": False, "sensors.position": "hall",
            "control.commutation": "six_step", "control.pwm.frequency": 1.0 / period,
            "control.control_period": period,
            "control.speed_period": period * max(1, round(1e-3 / period)),
            "control.torque_limit": max(settings.control.torque_limit, 2.0 * float(torque)),
            "reference.kind": "step", "reference.speed_rpm": OUT_OF_REACH * ideal.speed_rpm(0.0),
            "reference.initial_speed_rpm": OUT_OF_REACH * ideal.speed_rpm(0.0),
            "reference.time": 0.0,
            "load.kind": "constant", "load.torque": float(torque),
            "simulation.initial_speed_rpm": start_rpm, "simulation.duration": duration,
            "verdict.settling_time": duration, "protection.trip_current": None,
            "faults": []})
        with warnings.catch_warnings():  # (the reference lies beyond reach on purpose)
            warnings.simplefilter("ignore", ReachWarning)
            result = simulate(case)
        steady = result.frame[result.frame.t >= (1.0 - STEADY_SHARE) * duration]
        speed = float(steady.speed_rpm.mean())
        current = float(steady.i_dc.mean())
        p_in = ideal.voltage * current
        p_out = float(torque) * speed * math.pi / 30.0
        rows.append({
            "load_torque_nm": float(torque), "speed_rpm": speed, "current_a": current,
            "input_power_w": p_in, "output_power_w": p_out,
            "efficiency_pct": 100.0 * p_out / p_in if p_in > 0.0 else math.nan,
            "ideal_speed_rpm": ideal.speed_rpm(float(torque)),
            "ideal_current_a": ideal.current(float(torque)),
            "omega_l_over_r": m.poles / 2 * speed * math.pi / 30.0 * l_s / m.resistance,
        })
    return pd.DataFrame(rows)


def gradient_rpm_per_nm(table: pd.DataFrame) -> float:
    """The simulated speed–torque gradient, rpm per N·m: the slope of a line fitted to the
    points (positive: the speed falls with the load)."""
    return -float(np.polyfit(table.load_torque_nm, table.speed_rpm, 1)[0])


def characteristic_figure(table: pd.DataFrame, name: str) -> Figure:
    """Speed, current and efficiency against the load, simulated and ideal."""
    fig = Figure(figsize=(9.0, 7.5))
    axes = fig.subplots(3, 1, sharex=True)
    torque_mnm = 1e3 * table.load_torque_nm
    axes[0].plot(torque_mnm, table.speed_rpm, "o-", label="simulated")
    axes[0].plot(torque_mnm, table.ideal_speed_rpm, "--", label="datasheet's ideal line")
    axes[0].set_ylabel("speed [rpm]")
    axes[0].legend()
    axes[1].plot(torque_mnm, table.current_a, "o-", label="simulated")
    axes[1].plot(torque_mnm, table.ideal_current_a, "--", label="ideal")
    axes[1].set_ylabel("supply current [A]")
    axes[2].plot(torque_mnm, table.efficiency_pct, "o-")
    axes[2].set_ylabel("efficiency [%]")
    axes[2].set_xlabel("load torque [mN·m]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"{name}: characteristic at the nominal voltage")
    fig.tight_layout()
    return fig


def write_characteristic(settings: Settings, folder: Path, points: int,
                         max_torque_nm: float | None) -> tuple[pd.DataFrame, str]:
    """Simulate, write ``characteristic.csv`` and ``figures/characteristic.png`` into
    ``folder`` (prepared); return the table and a summary of where it parts from the line.

    Raises
    ------
    ConfigError
        If the points or the torque range are not usable.
    """
    if points < 2:
        raise ConfigError(f"--points: {points}, need at least 2")
    ideal = ideal_motor(settings)
    top = max_torque_nm if max_torque_nm is not None else 0.5 * ideal.stall_torque_nm
    if not 0.0 < top < ideal.stall_torque_nm:
        raise ConfigError(f"--max-torque: {top:g} N*m must lie between 0 and the ideal stall "
                          f"torque {ideal.stall_torque_nm:.4g} N*m")
    table = characteristic(settings, np.linspace(0.0, top, points))
    write_text_atomic(folder / "characteristic.csv", table.to_csv(index=False))
    save_figures({"characteristic": characteristic_figure(table, settings.name)},
                 folder / "figures")
    return table, summary(table, ideal)


def summary(table: pd.DataFrame, ideal: IdealMotor) -> str:
    """Where the simulated characteristic parts from the ideal line, and why."""
    simulated = gradient_rpm_per_nm(table)
    no_load = table.iloc[0]
    ratio = table.omega_l_over_r.iloc[0]
    lines = [
        f"no-load speed {no_load.speed_rpm:.1f} rpm (ideal {no_load.ideal_speed_rpm:.1f}), "
        f"no-load current {no_load.current_a:.4g} A (ideal {no_load.ideal_current_a:.4g})",
        f"speed-torque gradient {simulated / 1e3:.4g} rpm/mN*m, the ideal line's "
        f"{ideal.gradient_rpm_per_nm / 1e3:.4g} ({simulated / ideal.gradient_rpm_per_nm:.2f}x)",
        f"w_e*L/R at no load: {ratio:.2f}",
    ]
    if ratio >= 0.3:
        lines.append("the winding's L/R is not short against a sector: the current of the pair "
                     "that takes over rises late, and the speed falls faster with the load than "
                     "the ideal line says")
    return "\n".join(lines)
