"""A load measured against speed (a pump's, a dynamometer's, a propeller's torque–speed curve):
``sign(ω)·T(|ω|)``, so it always opposes motion. ``T`` is the piecewise-linear table
``[load.speed_table]`` of the shaft speed, held beyond its last speed and falling linearly to
zero at a standstill below its first (a torque at rest would turn a resting shaft: a breakaway
torque is the motor's Coulomb friction, ``motor.friction_torque``)."""

from itertools import pairwise
from typing import NamedTuple, Self

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, model_validator

from bldcsim.loads.kind import LoadKind, register
from bldcsim.profiles import interpolate
from bldcsim.signals import RPM_TO_RAD_S


class SpeedTableSettings(BaseModel):
    """``[load.speed_table]``: the load torque at shaft speeds."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, strict=True)

    speed_rpm: list[float] = Field(description="shaft speeds, increasing from >= 0 [rpm]")
    torque: list[float] = Field(description="load torque at `speed_rpm`, against the motion "
                                "[N*m]")

    @model_validator(mode="after")
    def _a_table(self) -> Self:
        if len(self.speed_rpm) < 2:
            raise ValueError(f"speed_rpm needs at least 2 points (got {len(self.speed_rpm)})")
        if len(self.torque) != len(self.speed_rpm):
            raise ValueError(f"torque must have as many entries as speed_rpm (got "
                             f"{len(self.torque)} vs {len(self.speed_rpm)})")
        if self.speed_rpm[0] < 0.0 or any(b <= a for a, b in pairwise(self.speed_rpm)):
            raise ValueError("speed_rpm must increase strictly from >= 0 (got "
                             f"{self.speed_rpm})")
        if min(self.torque) < 0.0:
            raise ValueError("torque must be >= 0 (it is taken against the motion; got "
                             f"{min(self.torque):g})")
        if self.speed_rpm[0] == 0.0 and self.torque[0] != 0.0:
            raise ValueError(f"torque must be 0 at 0 rpm (got {self.torque[0]:g}): a torque at "
                             "rest would turn a resting shaft; a breakaway torque is "
                             "motor.friction_torque")
        return self


class SpeedTable(NamedTuple):
    """The table as the loop reads it."""

    speed: np.ndarray  # rad/s (mechanical), increasing
    torque: np.ndarray  # N·m


def _table(settings: SpeedTableSettings) -> SpeedTable:
    """The table, from a standstill (where it has no torque) on."""
    speed, torque = settings.speed_rpm, settings.torque
    if speed[0] > 0.0:
        speed, torque = [0.0, *speed], [0.0, *torque]
    return SpeedTable(np.asarray(speed, dtype=np.float64) * RPM_TO_RAD_S,
                      np.asarray(torque, dtype=np.float64))


@njit(cache=True)
def speed_table_torque(t, omega_m, load, own):
    """``sign(ω)·T(|ω|)`` from the table ``own`` (:class:`SpeedTable`)."""
    torque = interpolate(abs(omega_m), own.speed, own.torque)
    return torque if omega_m >= 0.0 else -torque


SPEED_TABLE = register(LoadKind(
    "speed_table", "a torque-speed curve against the motion, from the section load.speed_table "
    "(`speed_rpm`, `torque`)", speed_table_torque, settings=SpeedTableSettings, record=SpeedTable,
    own=_table, opposes_motion=True))
