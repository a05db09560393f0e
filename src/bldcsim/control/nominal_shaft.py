"""Shaft estimator ``"none"``: the drive uses the controller's nominal J and B throughout."""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import MotorSettings, Settings
from bldcsim.control.parts import Part, register
from bldcsim.inlining import INLINE


class NominalShaftParams(NamedTuple):
    """Nothing to tune."""


def build_nominal_shaft(settings: Settings, nominal: MotorSettings) -> NominalShaftParams:
    return NominalShaftParams()


@njit(cache=True, inline=INLINE)
def nominal_update(params, state, speed, speed_angle, torque_mean, speed_ref, speed_smooth, emf,
                   locked) -> None:
    """Nothing is identified."""


@njit(cache=True, inline=INLINE)
def nominal_estimates(params, state):
    """Never identified."""
    return math.nan, math.nan, False, 1.0


@njit(cache=True, inline=INLINE)
def nominal_restart(params, state) -> None:
    """Nothing to restart."""


NOMINAL_SHAFT = register(Part(
    kind="shaft", name="none", params_type=NominalShaftParams, build=build_nominal_shaft,
    new_state=lambda params, signals: np.zeros(1),
    functions={"update": nominal_update, "estimates": nominal_estimates,
               "restart": nominal_restart},
))
