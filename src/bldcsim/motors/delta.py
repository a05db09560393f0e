"""A delta winding's circulating current at a steady speed (Theory, "A delta winding").

Round a delta, the windings' zero-sequence EMF ``e₀ = Ke·ω_m·h(θ_e)``
(:func:`bldcsim.emf_shapes.zero_sequence_shape`; a triangle at three times the electrical
frequency for trapezoidal windings, none for sinusoidal ones) drives a current ``i₀`` that no
terminal sees: ``R_w·i₀ + L₀·di₀/dt = −e₀`` with the winding's resistance ``R_w = 3R`` (``R``
the equivalent star's) and the path's inductance ``L₀``. It brakes the rotor with
``3·e₀·i₀/ω_m`` and heats the windings with ``3·R_w·i₀²``. At a steady speed each harmonic of
``e₀`` drives its own through ``R_w + j·k·ω_e·L₀``; this module sums them, for a datasheet's
no-load current (:mod:`bldcsim.motors.datasheet`) and as the plant's check.
"""

import math

import numpy as np

from bldcsim.emf_shapes import zero_sequence_shape

SAMPLES = 7200  # angles over an electrical period at which the zero-sequence EMF is sampled


def circulating_current_rms(ke: float, pole_pairs: float, resistance: float,
                            zero_sequence_inductance: float, shape_kind: int,
                            half_ramp_rad: float, speed_rad_s: float) -> float:
    """RMS of the steady current round the delta at the speed ``speed_rad_s``, A.

    Parameters
    ----------
    ke : float
        The equivalent star's EMF constant, V·s/rad.
    pole_pairs : float
    resistance : float
        The equivalent star's phase resistance ``R``, Ω (a winding's is ``3R``).
    zero_sequence_inductance : float
        ``L₀`` of the path round the delta, H.
    shape_kind, half_ramp_rad
        The shape's code (a ``SHAPE_DELTA_*``) and its trapezoid's half ramp, rad.
    speed_rad_s : float
        Mechanical speed, rad/s.
    """
    angles = 2.0 * math.pi * np.arange(SAMPLES) / SAMPLES
    unit = np.array([zero_sequence_shape(a, shape_kind, half_ramp_rad) for a in angles])
    amplitudes = 2.0 * np.abs(np.fft.rfft(unit))[1:] / SAMPLES * ke * abs(speed_rad_s)
    harmonics = np.arange(1, amplitudes.size + 1)
    omega_e = pole_pairs * abs(speed_rad_s)
    currents = amplitudes / np.hypot(3.0 * resistance, harmonics * omega_e
                                     * zero_sequence_inductance)
    return float(np.sqrt(0.5 * np.sum(currents**2)))


def circulating_torque(ke: float, pole_pairs: float, resistance: float,
                       zero_sequence_inductance: float, shape_kind: int, half_ramp_rad: float,
                       speed_rad_s: float) -> float:
    """The braking torque of the steady current round the delta, ``3·(3R)·i₀²/ω_m``, N·m
    (0 at standstill)."""
    if speed_rad_s == 0.0:
        return 0.0
    rms = circulating_current_rms(ke, pole_pairs, resistance, zero_sequence_inductance,
                                  shape_kind, half_ramp_rad, speed_rad_s)
    return 9.0 * resistance * rms**2 / abs(speed_rad_s)
