"""The drive's own protections, from measurements only (Theory, "The drive's protections").

A protection that latches opens every leg for good; the engine records its code in the
``protection`` column, where the verdict reads it. The cycle-by-cycle current limit is the
inverter's comparator, not the controller's, and lives in :mod:`bldcsim.model.inverter`.
"""

from numba import njit

PROTECTION_NONE = 0
PROTECTION_OVERCURRENT = 1
PROTECTION_STARTUP = 2
PROTECTION_OVERVOLTAGE = 3
PROTECTION_LOSS_OF_SYNC = 4
PROTECTION_NAMES = {
    PROTECTION_OVERCURRENT: "over-current trip (protection.trip_current)",
    PROTECTION_STARTUP: "start-up supervision: no hand-over after the retries "
                        "(startup.timeout, startup.retries)",
    PROTECTION_OVERVOLTAGE: "over-voltage trip of the DC link (protection.overvoltage)",
    PROTECTION_LOSS_OF_SYNC: "loss of synchronism after the restarts (protection.loss_of_sync, "
                             "protection.sync_retries)",
}
"""What each nonzero code of the ``protection`` column means."""


@njit(cache=True)
def latched_protection(controller_code: int, meas, params) -> int:
    """The protection that latches at this control instant, or :data:`PROTECTION_NONE`.

    Parameters
    ----------
    controller_code : int
        What the controller itself reports (its start-up supervision).
    meas : Measurements
        This instant's measurements.
    params : ControllerParams
        ``trip_current`` (A) and ``overvoltage`` (V), inf where unused.
    """
    if controller_code != PROTECTION_NONE:
        return controller_code
    over = over_current_trip(meas.currents, params.trip_current)
    if over != PROTECTION_NONE:
        return over
    if meas.dc_voltage > params.overvoltage:
        return PROTECTION_OVERVOLTAGE
    return PROTECTION_NONE


@njit(cache=True)
def over_current_trip(currents, trip_current: float) -> int:
    """:data:`PROTECTION_OVERCURRENT` if a measured phase current exceeds ``trip_current``
    (A), else :data:`PROTECTION_NONE`."""
    for x in range(3):
        if abs(currents[x]) > trip_current:
            return PROTECTION_OVERCURRENT
    return PROTECTION_NONE


@njit(cache=True)
def open_all_legs(legs) -> None:
    """Both switches of every leg off (in place)."""
    for x in range(3):
        legs[x] = 0
