"""The controller's nominal motor, as the design rules of its parts read it.

Helpers from :class:`~bldcsim.config.MotorSettings` to the quantities the parts are sized by:
the EMF shape's code and ramp, and the EMF magnitude at rated speed.
"""

import functools
import math

import numpy as np

from bldcsim.config import MotorSettings
from bldcsim.control.emf_position import unit_emf_magnitude
from bldcsim.emf_shapes import half_ramp_rad, pair_constant, shape_code
from bldcsim.signals import RPM_TO_RAD_S


def shape_kind(motor: MotorSettings) -> int:
    """The :mod:`bldcsim.emf_shapes` code of the motor's back-EMF shape (a delta's: its
    equivalent star's)."""
    return shape_code(motor.backemf, motor.winding)


def pair_torque_constant(motor: MotorSettings) -> float:
    """``k_M``, the torque per current of the pair six-step conduction drives (the pair
    constant times ``ke``; Theory, "The pair constant"), N·m/A."""
    return pair_constant(shape_kind(motor), half_ramp_rad(motor.flat_top_deg)) * motor.ke


def inductance_s(motor: MotorSettings) -> float:
    """``L_s = L − M``, H."""
    return motor.inductance - motor.mutual_inductance


def unit_emf_peak(motor: MotorSettings) -> float:
    """``max |f_αβ(θ)|`` of the unit EMF shape: 4/3 for the 120° trapezoid, 1 for a sine."""
    return _shape_emf_peak(shape_kind(motor), half_ramp_rad(motor.flat_top_deg))


@functools.cache
def _shape_emf_peak(kind: int, half_ramp: float) -> float:
    """:func:`unit_emf_peak` of a shape, computed once per shape."""
    return max(unit_emf_magnitude(theta, kind, half_ramp)
               for theta in np.linspace(0.0, 2.0 * math.pi, 721))


def rated_emf(motor: MotorSettings) -> float:
    """Peak ``|e_αβ|`` at rated speed, V: the scale of the sensorless thresholds."""
    return motor.ke * motor.rated_speed_rpm * RPM_TO_RAD_S * unit_emf_peak(motor)
