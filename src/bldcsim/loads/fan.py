"""A fan's (or a propeller's) drag: ``torque·(ω/ω_fan)·|ω/ω_fan|``, so it always opposes
motion."""

from numba import njit

from bldcsim.loads.kind import LoadKind, register


@njit(cache=True)
def fan_torque(t, omega_m, load, own):
    """``torque`` at the fan speed ``fan_speed`` (rad/s), with the square of the speed and the
    sign of the motion."""
    ratio = omega_m / load.fan_speed
    return load.torque * ratio * abs(ratio)


def _problem(load) -> str | None:
    if load.torque < 0.0:
        return (f"load.torque: must be >= 0 for a fan load (got {load.torque:g}): a negative "
                "one drives the rotor the harder the faster it turns, to an infinite speed in a "
                "finite time")
    return None


FAN = register(LoadKind("fan", "torque*(w/w_fan)*|w/w_fan|, `torque` at `fan_speed_rpm`",
                        fan_torque, opposes_motion=True, problem=_problem))
