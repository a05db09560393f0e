"""The loads that follow the clock, not the speed: none, a constant torque, a step, a ramp and a
piecewise-linear table (:func:`bldcsim.profiles.profile_value`)."""

from numba import njit

from bldcsim.loads.kind import LoadKind, register
from bldcsim.profiles import (
    PROFILE_RAMP,
    PROFILE_STEP,
    PROFILE_TABLE,
    profile_value,
    sloped_segments,
)


@njit(cache=True)
def no_torque(t, omega_m, load, own):
    """No load."""
    return 0.0


@njit(cache=True)
def constant_torque(t, omega_m, load, own):
    """``torque`` at all times."""
    return load.torque


@njit(cache=True)
def step_torque(t, omega_m, load, own):
    """``initial_torque`` until ``time``, ``torque`` from then on."""
    return profile_value(t, PROFILE_STEP, load.initial_torque, load.torque, load.time,
                         load.ramp_duration, load.table_time, load.table_torque)


@njit(cache=True)
def ramp_torque(t, omega_m, load, own):
    """``initial_torque`` until ``time``, then linearly to ``torque`` over ``ramp_duration``."""
    return profile_value(t, PROFILE_RAMP, load.initial_torque, load.torque, load.time,
                         load.ramp_duration, load.table_time, load.table_torque)


@njit(cache=True)
def table_torque(t, omega_m, load, own):
    """``table_torque`` at ``table_time``, linear between, held outside."""
    return profile_value(t, PROFILE_TABLE, load.initial_torque, load.torque, load.time,
                         load.ramp_duration, load.table_time, load.table_torque)


def _stepped(load) -> list[tuple[float, float]]:
    return [(load.time, load.time)] if load.torque != load.initial_torque else []


def _ramped(load) -> list[tuple[float, float]]:
    return ([(load.time, load.time + load.ramp_duration)]
            if load.torque != load.initial_torque else [])


def _step_instant(load) -> float:
    return load.time


def _table_changes(load) -> list[tuple[float, float]]:
    return sloped_segments(load.table_time, load.table_torque)


NONE = register(LoadKind("none", "no load", no_torque))
CONSTANT = register(LoadKind("constant", "`torque` at all times", constant_torque))
STEP = register(LoadKind("step", "`initial_torque`, then `torque` from `time` on", step_torque,
                         changes=_stepped, step_time=_step_instant))
RAMP = register(LoadKind("ramp", "`initial_torque`, then linearly to `torque` from `time` over "
                         "`ramp_duration`", ramp_torque, changes=_ramped,
                         step_time=_step_instant))
TABLE = register(LoadKind("table", "`table_torque` at `table_time`, linear between",
                          table_torque, uses_table=True, changes=_table_changes))
