"""Where a drive commutates: the true rotor angle at each change of the drive's sector against
the sector's border (Theory, "Scoring the methods")."""

import math

import numpy as np
import pandas as pd

from bldcsim.control.supervisor import COASTING

# A commutation this far from its border is a desync (Theory, "Scoring the methods").
DESYNC_DEG = 60.0


def commutation_errors(frame: pd.DataFrame, from_s: float = 0.0) -> np.ndarray:
    """Electrical degrees by which each commutation after ``from_s`` (s) comes late (negative:
    early) in the sense of rotation.

    A commutation is a change of ``sector_est`` between two sectors (not into or out of the
    start-up's 0), read from a record logged at every control instant; its border is the
    start of the sector entered turning forward, its end turning backward (sector Θk spans
    ``[150° + 60°·(k − 1), 210° + 60°·(k − 1))``).
    """
    sector = frame["sector_est"].to_numpy()
    changed = np.flatnonzero((np.diff(sector) != 0) & (sector[1:] > 0) & (sector[:-1] > 0)) + 1
    changed = changed[frame.t.to_numpy()[changed] >= from_s]
    if changed.size == 0:
        return np.zeros(0)
    sense = np.where(frame.speed_rpm.to_numpy()[changed] >= 0.0, 1.0, -1.0)
    border = np.radians(150.0 + 60.0 * (sector[changed] - 1) + np.where(sense < 0, 60.0, 0.0))
    late = sense * (frame.theta_e.to_numpy()[changed] - border)
    return np.degrees((late + math.pi) % (2.0 * math.pi) - math.pi)


def desyncs(frame: pd.DataFrame, from_s: float = 0.0) -> int:
    """Losses of synchronism after ``from_s``: the drive's own detections (it coasts) and
    commutations more than :data:`DESYNC_DEG` from their border."""
    mode = frame["mode"].to_numpy()
    late = frame.t.to_numpy()[1:] >= from_s
    detected = int(np.sum((mode[1:] == COASTING) & (mode[:-1] != COASTING) & late))
    return detected + int(np.sum(np.abs(commutation_errors(frame, from_s)) > DESYNC_DEG))


def commutation_timing_errors(frame: pd.DataFrame, advance_deg: float = 0.0,
                              from_s: float = 0.0) -> np.ndarray:
    """Electrical degrees by which each commutation the inverter made after ``from_s`` (s)
    comes late (negative: early) against its ideal instant, the border of the rotor's true
    sector less ``advance_deg``, in the sense of rotation.

    A commutation is a change of the open leg (the ``legs`` column: the one leg with both
    switches off, a six-step pair's floating phase), read from a record logged finely enough
    to resolve it (its error is at most a log period's angle late). Samples with two or three
    legs open (a high- or low-side PWM's off-time, a dead time, a drive that coasts) are
    skipped: read a complementary PWM.
    """
    legs = frame["legs"].to_numpy()
    open_legs = np.stack([legs // 100, legs // 10 % 10, legs % 10]) == 1
    single = np.flatnonzero(open_legs.sum(axis=0) == 1)
    floating = np.argmax(open_legs[:, single], axis=0)
    at = single[np.flatnonzero(np.diff(floating) != 0) + 1]
    at = at[frame.t.to_numpy()[at] >= from_s]
    sense = np.where(frame.speed_rpm.to_numpy()[at] >= 0.0, 1.0, -1.0)
    advanced = np.degrees(frame.theta_e.to_numpy()[at]) + sense * advance_deg
    within = (advanced - 150.0) % 60.0  # past the last border turning forward
    late = np.where(within < 30.0, within, within - 60.0)
    return sense * late
