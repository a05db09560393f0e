"""Loss-of-synchronism detection of the running sensorless drive, coast and catch.

A drive that has lost synchronism runs on estimates that no longer describe the rotor, but they
stay self-consistent enough to fool the guards of the speed observer: with the plant's
inductance 20 % below the controller's model, the observer's EMF is dominated by the error
``ΔL·di/dt`` of the torque loop's current ripple, whose magnitude reads 650 rpm and whose angle
turns with the applied vectors, while the rotor stands. Two inconsistencies, from measurements
and estimates only, reveal it when they prevail for the detection time (a counter rises while
they are inconsistent and falls while they are not):

- **torque shortfall**: the torque estimate does not follow the torque loop. The DTC holds
  ``T̂e`` within its hysteresis band of ``T*`` whatever the rotor speed, as long as the angle it
  switches on is the rotor's; the mean shortfall ``sign(T*)·(T* − T̂e)``, low-passed, stays
  below 0.17·T_max in every healthy run measured (noisy currents, the first tens of ms after a
  hand-over) and above 0.5·T_max in the lost one.
- **speed mismatch**: ``|ω̂|`` far from the low-passed EMF speed ``|ê|/(Ke·|f_αβ|)`` (no
  wrapping, no speed observer): the mean of ``||ω̂| − ω_emf|/max(ω_emf, ω_h)`` (ω_h the hand-over
  speed, below which the EMF is not trusted) above 0.2. The drive that limps on after a restart
  with the same inductance error, at an erratic estimate, stays above it for seconds. It also
  covers an observer claiming speed where the EMF shows next to none, a state the
  speed observer's relock guard leaves alone below ω_h.

The speed observer's pole ``p_o`` sets the times: shortfall and mismatch are low-passed over
:data:`FILTER_POLE_TIMES`/p_o (20 ms for p_o = 500 rad/s), and the default detection time is
:data:`DETECTION_POLE_TIMES`/p_o (0.5 s for p_o = 500 rad/s). It must outlast a start-up that
left the rotor turning backwards and recovers through zero, which is allowed: the longest
inconsistency measured in a healthy run is 42 ms on the paper drive (0.05 A current noise,
just after a hand-over) and 0.26 s on the maxon EC 45 flat with its L model 20 % low.

The drive's reaction (in :mod:`bldcsim.control.sensorless_period`): coast with every leg off,
so that the currents die out and the observer sees the back-EMF in the floating terminal
voltages; after the coast time catch the rotor from its EMF when it turns faster than the
hand-over speed, else hand back to the start-up. After ``retries`` such restarts the next loss
of sync trips the drive.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.control.protection import PROTECTION_LOSS_OF_SYNC, PROTECTION_NONE
from bldcsim.state_layout import slots

# The loss-of-sync state: its low-passed readings, and its counts, flag and cause.
Floats, FLOAT_SLOTS = slots("Floats", __name__, "SHORTFALL MISMATCH CATCH_SPEED")
Ints, INT_SLOTS = slots("Ints", __name__, "SUSPECT_STEPS COAST_STEPS RESTARTS TRIPPED CAUSE")


class LossOfSyncState(NamedTuple):
    """The detection's state (:data:`Floats`, :data:`Ints`)."""

    floats: np.ndarray
    ints: np.ndarray  # int64

# What made the drive see the synchronism lost (the ``sync_loss`` column: the last one's).
SYNC_LOSS_NONE = 0
SYNC_LOSS_ESTIMATES = 1  # the estimates inconsistent for the detection time (this module)
SYNC_LOSS_CROSSINGS = 2  # the position source's crossings missed or unconfirmed in a row
SYNC_LOSS_OVERDUE = 3  # no crossing in its pattern for the interval of the slowest rotor
SYNC_LOSS_NAMES = {
    SYNC_LOSS_ESTIMATES: "the torque or speed estimates were inconsistent for the detection "
                         "time (protection.sync_detection_time)",
    SYNC_LOSS_CROSSINGS: "the zero crossings were missed or already past zero in a row "
                         "(observer.zero_crossing.desync_crossings)",
    SYNC_LOSS_OVERDUE: "no zero crossing came in its pattern for the 60-degree interval of a "
                       "rotor at half the hand-over speed",
}
"""What each nonzero code of the ``sync_loss`` column means."""
SHORTFALL_SHARE = 0.3  # inconsistent: low-passed torque shortfall above this share of T_max
MISMATCH_SHARE = 0.2  # inconsistent: low-passed relative speed mismatch above this
FILTER_POLE_TIMES = 10.0  # time constant of both low-passes, in units of 1/p_o
DETECTION_POLE_TIMES = 250.0  # default detection time, in units of 1/p_o
CATCH_FILTER_TIME_CONSTANT_S = 2e-3  # low-pass of the coasting EMF speed
CATCH_FILTER_SETTLING = 5.0  # filter time constants of the coast after the currents died out


def new_loss_of_sync_state() -> LossOfSyncState:
    """No inconsistency seen, no restart yet."""
    return LossOfSyncState(np.zeros(FLOAT_SLOTS), np.zeros(INT_SLOTS, np.int64))


@njit(cache=True)
def restart_detection(state) -> None:
    """Begin the detection afresh (at a hand-over or a catch)."""
    state.floats[Floats.SHORTFALL] = 0.0
    state.floats[Floats.MISMATCH] = 0.0
    state.ints[Ints.SUSPECT_STEPS] = 0


@njit(cache=True)
def sync_lost(state, torque_ref: float, torque_est: float, speed_est: float,
              emf_speed: float, torque_limit: float, handover_speed: float, weight: float,
              detection_steps: int) -> bool:
    """True once the estimates have been inconsistent for ``detection_steps`` periods more
    than consistent, counted from the last time they were consistent throughout.

    Parameters
    ----------
    state : LossOfSyncState
        Updated in place.
    torque_ref, torque_est : float
        The torque loop's reference and estimate, N·m.
    speed_est : float
        The speed observer's ω̂, mechanical rad/s.
    emf_speed : float
        Low-passed ``|ê|/(Ke·|f_αβ|)``, mechanical rad/s.
    torque_limit : float
        N·m, the scale of the shortfall.
    handover_speed : float
        Mechanical rad/s, the lowest speed the sensorless drive runs at: the floor of the
        mismatch's scale.
    weight : float
        ``Tc/τ`` of the shortfall and mismatch low-passes.
    detection_steps : int
        Control periods an inconsistency must last.
    """
    shortfall = math.copysign(1.0, torque_ref) * (torque_ref - torque_est) / torque_limit
    mismatch = abs(abs(speed_est) - emf_speed) / max(emf_speed, handover_speed)
    floats = state.floats
    floats[Floats.SHORTFALL] += weight * (shortfall - floats[Floats.SHORTFALL])
    floats[Floats.MISMATCH] += weight * (mismatch - floats[Floats.MISMATCH])
    inconsistent = (floats[Floats.SHORTFALL] > SHORTFALL_SHARE
                    or floats[Floats.MISMATCH] > MISMATCH_SHARE)
    # Up while inconsistent, down while consistent: an estimate that flips in and out of
    # consistency (a drive limping on at an erratic estimate) still adds up.
    suspect = state.ints[Ints.SUSPECT_STEPS]
    state.ints[Ints.SUSPECT_STEPS] = suspect + 1 if inconsistent else max(suspect - 1, 0)
    return state.ints[Ints.SUSPECT_STEPS] >= detection_steps


@njit(cache=True)
def react(state, retries: int, cause: int) -> bool:
    """Note the loss's ``cause`` (a ``SYNC_LOSS_*`` code), count a restart and begin the coast;
    False (trip) once ``retries`` are used up."""
    state.ints[Ints.CAUSE] = cause
    if state.ints[Ints.RESTARTS] >= retries:
        state.ints[Ints.TRIPPED] = 1
        return False
    state.ints[Ints.RESTARTS] += 1
    state.ints[Ints.COAST_STEPS] = 0
    state.floats[Floats.CATCH_SPEED] = 0.0
    return True


@njit(cache=True)
def coast(state, emf_speed: float, coast_steps: int, period: float) -> bool:
    """Low-pass the coasting rotor's EMF speed ``|ê|/(Ke·|f_αβ|)`` (mechanical rad/s); True
    once the coast has lasted ``coast_steps`` periods (the catch speed is then settled)."""
    weight = min(period / CATCH_FILTER_TIME_CONSTANT_S, 1.0)
    state.floats[Floats.CATCH_SPEED] += weight * (emf_speed - state.floats[Floats.CATCH_SPEED])
    state.ints[Ints.COAST_STEPS] += 1
    return state.ints[Ints.COAST_STEPS] >= coast_steps


@njit(cache=True)
def protection(state) -> int:
    """:data:`PROTECTION_LOSS_OF_SYNC` once tripped, else none."""
    return PROTECTION_LOSS_OF_SYNC if state.ints[Ints.TRIPPED] != 0 else PROTECTION_NONE
