"""A motor from its datasheet: the makers' terminal values to the model's star-equivalent phase
(Theory, "From a datasheet to the model").

A datasheet gives what is measured at the three terminals, two phases in series as block
commutation drives them (its constants are those of that drive): the terminal resistance ``R_tt``
and inductance ``L_tt``, the torque constant ``k_M`` (N·m/A, the torque per current of the
conducting pair) and the speed constant ``k_n`` (rpm/V of the line-to-line EMF). The model's phase
of the equivalent star (the same terminal values whichever way the winding is connected: a delta's
own phases are three times the star's impedance) has

- ``R = R_tt/2``, ``L_s = L_tt/2`` (no mutual inductance: ``L_tt`` is measured with it),
- ``Ke = k_M/κ`` (V·s/rad, the phase EMF's peak per rad/s), with ``κ`` the pair constant of the
  shape (:func:`bldcsim.emf_shapes.pair_constant`): the mean line-to-line EMF of the pair that
  six-step conduction drives, per ``Ke·ω``. ``κ = 2`` for a star of trapezoids with a 120° flat
  top (the line-to-line flat top is twice the phase one; the sinusoid's √3 does not apply),
  ``3√3/π`` for a sine, 7/4 for a delta of 120° trapezoids. ``k_M = 30000/(π·k_n)`` when the
  speed constant is given (it sets the EMF, and with it the no-load speed), else the torque
  constant,
- the friction torque ``T_f = k_M·I₀`` from the no-load current, as Coulomb friction
  (``friction_torque``) or as the viscous damping that gives it at the no-load speed
  (``B = T_f/ω₀``); of a delta, less the torque its circulating current brakes with at the
  no-load speed (:mod:`bldcsim.motors.delta`), which the no-load current also pays for.

Checks: the speed and the torque constant (when both are given), and the no-load speed against
``k_n·(U − R_tt·I₀)``, more than :data:`WARN_SHARE` apart warn, naming the fields; more than
:data:`CONTRADICTION_SHARE` apart they contradict each other (one value is in another convention:
per phase, RMS, line to line, or with a √3), which is an error.
"""

import math
from typing import Any

from bldcsim.emf_shapes import half_ramp_rad, pair_constant, shape_code
from bldcsim.motors.delta import circulating_torque

WARN_SHARE = 0.02  # relative disagreement that warns (datasheets round to about 1 %)
CONTRADICTION_SHARE = 0.25  # relative disagreement that is an error
SECTION = "motor.datasheet"

RESOLVED = ("poles", "resistance", "inductance", "mutual_inductance", "ke", "inertia", "damping",
            "friction_torque", "winding")
"""The ``[motor]`` fields a datasheet sets."""


def torque_constant_of_speed_constant(speed_constant_rpm_per_v: float) -> float:
    """``k_M = 30000/(π·k_n)``, N·m/A (= V·s/rad), of a speed constant in rpm/V."""
    return 30.0 / (math.pi * speed_constant_rpm_per_v)


def star_equivalent(sheet: dict[str, Any], backemf: str = "trapezoidal",
                    flat_top_deg: float = 120.0, zero_sequence_inductance: float | None = None
                    ) -> tuple[dict[str, Any], list[str]]:
    """The ``[motor]`` fields of a datasheet (:data:`RESOLVED`), and the warnings of its checks.

    Parameters
    ----------
    sheet : dict
        The validated ``[motor.datasheet]`` values (SI; the speed constant in rpm/V, speeds in
        rpm), ``None`` where not given.
    backemf, flat_top_deg
        The EMF's shape (``[motor]``'s, each winding's for a delta): they set ``κ``.
    zero_sequence_inductance : float, optional
        A delta's ``L₀`` (H) if given; else ``3·L_s``.

    Raises
    ------
    ValueError
        Naming the fields, if values contradict each other or a needed one is missing.
    """
    warnings: list[str] = []
    k_n, k_m = sheet["speed_constant_rpm_per_v"], sheet["torque_constant"]
    if k_n is None and k_m is None:
        raise ValueError(f"{SECTION}: give speed_constant_rpm_per_v or torque_constant (or both)")
    if k_n is not None:
        from_speed = torque_constant_of_speed_constant(k_n)
        if k_m is not None:
            _compare(from_speed, k_m, f"{SECTION}.speed_constant_rpm_per_v ({k_n:g} rpm/V: "
                     f"k_M = {from_speed:.4g} N*m/A)", f"{SECTION}.torque_constant ({k_m:g} N*m/A)",
                     warnings)
        k_m = from_speed
    r_tt = sheet["terminal_resistance"]
    kind = shape_code(backemf, sheet["winding"])
    half_ramp = half_ramp_rad(flat_top_deg)
    ke = k_m / pair_constant(kind, half_ramp)
    friction = 0.0
    i_0, u, n_0 = sheet["no_load_current"], sheet["nominal_voltage"], sheet["no_load_speed_rpm"]
    if i_0 is not None:
        friction = k_m * i_0
        if sheet["winding"] == "delta" and (n_0 is not None or u is not None):
            circulating = circulating_torque(
                ke, sheet["pole_pairs"], r_tt / 2.0,
                zero_sequence_inductance or 1.5 * sheet["terminal_inductance"], kind, half_ramp,
                _no_load_speed(n_0, u, k_m, r_tt, i_0))
            if circulating > friction:
                warnings.append(
                    f"{SECTION}.no_load_current ({i_0:g} A) is less than the current the "
                    f"delta's circulating current alone draws at the no-load speed "
                    f"({circulating / k_m:.4g} A): no friction is left")
            friction = max(friction - circulating, 0.0)
    if n_0 is not None and u is not None:
        ideal = 30.0 / (math.pi * k_m) * (u - r_tt * (i_0 or 0.0))
        _compare(n_0, ideal, f"{SECTION}.no_load_speed_rpm ({n_0:g} rpm)",
                 f"k_n*(nominal_voltage - terminal_resistance*no_load_current) ({ideal:.4g} rpm)",
                 warnings)
    damping = 0.0
    if sheet["friction"] == "viscous" and friction > 0.0:
        if n_0 is None and u is None:
            raise ValueError(f"{SECTION}.friction: 'viscous' needs no_load_speed_rpm or "
                             "nominal_voltage (the speed at which the no-load current flows)")
        damping, friction = friction / _no_load_speed(n_0, u, k_m, r_tt, i_0), 0.0
    fields = {
        "poles": 2 * sheet["pole_pairs"],
        "resistance": r_tt / 2.0,
        "inductance": sheet["terminal_inductance"] / 2.0,
        "mutual_inductance": 0.0,
        "ke": ke,
        "inertia": sheet["rotor_inertia"],
        "damping": damping,
        "friction_torque": friction,
        "winding": sheet["winding"],
    }
    return fields, warnings


def _no_load_speed(n_0: float | None, u: float | None, k_m: float, r_tt: float, i_0: float
                   ) -> float:
    """The no-load speed, rad/s: the sheet's, else the ideal line's ``(U − R_tt·I₀)/k_M``."""
    if n_0 is not None:
        return n_0 * math.pi / 30.0
    return (u - r_tt * i_0) / k_m


def _compare(value: float, reference: float, value_name: str, reference_name: str,
             warnings: list[str]) -> None:
    """Warn if ``value`` is more than :data:`WARN_SHARE` from ``reference``, raise beyond
    :data:`CONTRADICTION_SHARE`."""
    share = abs(value - reference) / abs(reference)
    if share > CONTRADICTION_SHARE:
        raise ValueError(f"{value_name} and {reference_name} are {100 * share:.0f} % apart: one "
                         "of them is in another convention (per phase, RMS, line to line, a "
                         "factor sqrt(3))")
    if share > WARN_SHARE:
        warnings.append(f"{value_name} and {reference_name} are {100 * share:.1f} % apart")
