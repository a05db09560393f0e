"""The loop's load record (:class:`~bldcsim.params.LoadParams`) from the ``[load]`` settings."""

from typing import Any

import numpy as np

from bldcsim.loads.kind import code, find
from bldcsim.params import LoadParams
from bldcsim.signals import RPM_TO_RAD_S


def load_params(load: Any, rated_speed_rpm: float) -> LoadParams:
    """The record of the validated ``[load]`` section ``load``; a fan's speed defaults to the
    motor's rated speed (rpm)."""
    kind = find(load.kind)
    fan_rpm = load.fan_speed_rpm or rated_speed_rpm
    return LoadParams(
        kind=code(load.kind),
        torque=load.torque,
        initial_torque=load.initial_torque,
        time=load.time,
        ramp_duration=load.ramp_duration,
        fan_speed=fan_rpm * RPM_TO_RAD_S,
        table_time=np.asarray(load.table_time or [0.0, 1.0], dtype=np.float64),
        table_torque=np.asarray(load.table_torque or [0.0, 0.0], dtype=np.float64),
        own=() if kind.own is None else kind.own(getattr(load, kind.name)),
    )
