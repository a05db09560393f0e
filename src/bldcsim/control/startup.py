"""Start-up from standstill for the sensorless drive (Theory, "Start-up from standstill").

At standstill the back-EMF is zero, so the observer sees nothing. The rotor is first parked:
two alignment steps, each pulsing one vector at a low duty with the zero state (all three lower
switches on; for a crossing source, which watches the third phase for the rotor's rest, the
active pair's) between the pulses — voltage-mode alignment, whose EMF-driven currents damp the
swing. The active pair's EMFs are equal at the parking angle, so the pair alone would not damp
the last small swing about it; the zero state shorts the third phase with them, whose EMF is
largest there. The damping is ``≈ (Ke²/R)·Σ(f − f̄)²``; where that is small against ``J·Ω``
(``Ω`` the swing's frequency: ``maxon_ec45_flat_24v``) the rotor still swings when "go"
starts.
Forward, the first step parks the rotor at θ_e = 210° (V1) and the second at 150° (V6), the
start of Θ1; the first step moves a rotor away from V6's unstable point (330°). Then "go":
Θ1 is held with the torque-increasing vector V2 under torque hysteresis until the low-passed
``|ê|`` has stayed above the hand-over level for a while, and the observer takes over.
Reverse mirrors this: park at 210°, go with V5 (Θ1's torque-decreasing vector).

A source that detects crossings (``Part.startup = "from_rest"``) cannot take over in
mid-flight: it needs the phases commutated. It is started at "go" instead, on the parked rotor
at rest at the start of Θ1 (in the sense of rotation), and commutates from its first crossing on
at the torque of the start's acceleration (``startup.acceleration_rpm_per_s``); the drive hands
over once the source is locked on its crossings, and begins again if it sees the synchronism
lost first. Such a start needs the rotor at rest: the second alignment step lasts until the
source, from the floating phase's EMF, has seen the rotor still and the parking pair carry its
current (:func:`rotor_still`) for half a period of its swing about the parking angle.

With ``startup.method = "ipd"`` the first start begins with the initial position detection
(:mod:`bldcsim.control.ipd`, mode ``DETECTING``) instead: it goes from the detected angle
(:func:`go_angle`), or aligns if the readings do not show the magnet. It runs once: a retry and
a start after a hand-back align (the detection needs the rotor at rest).

The direction is the sign of the speed reference when the start-up begins. While the reference
is below the hand-over speed (zero, in particular) the start-up waits with the legs off: the
sensorless drive cannot run that slowly. It follows the reference: a start-up whose reference
falls below the hand-over speed or changes sign is begun again (or left waiting) at once, and
the running drive hands back to it (the supervisor's ``HANDED_BACK``,
:mod:`bldcsim.control.sensorless_period`) once it has braked below the hand-over speed for a
reference it cannot follow in its direction.

Supervision: a start-up that has not handed over within ``timeout_steps`` is begun again from
the alignment, up to ``retries`` times; then the drive trips (mode ``TRIPPED``): legs off for
good, protection code :data:`~bldcsim.control.protection.PROTECTION_STARTUP`.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.control import ipd
from bldcsim.control import supervisor as sv
from bldcsim.control.dtc import VECTOR_LEGS
from bldcsim.control.protection import PROTECTION_NONE, PROTECTION_STARTUP
from bldcsim.control.supervisor import (
    ALIGN_FIRST,
    ALIGN_SECOND,
    GO,
    STARTING,
    TRIPPED,
    WAITING,
    transition,
)
from bldcsim.emf_shapes import wrap_angle
from bldcsim.state_layout import slots

# The start-up state: its real numbers, and its counts, flags and mode.
Floats, FLOAT_SLOTS = slots("Floats", __name__, "EMF_FILTERED STILL_FILTERED STILL_CURRENT "
                            "DETECTED_ANGLE READINGS", {"READINGS": ipd.MOST_DIRECTIONS})
Ints, INT_SLOTS = slots("Ints", __name__, "MODE MODE_STEPS HANDOVER_HOLD DIRECTION "
                        "ATTEMPT_STEPS RETRIES_USED SOURCE_STARTED STILL_HOLD "
                        "DETECTION_ALLOWED DETECTED PULSE PULSE_STEPS")


class StartupState(NamedTuple):
    """The start-up's and the supervisor's state (:data:`Floats`, :data:`Ints`)."""

    floats: np.ndarray
    ints: np.ndarray  # int64


EMF_FILTER_TIME_CONSTANT_S = 1e-3

GO_ANGLE_RAD = math.pi  # the middle of Θ1, used for the torque estimate while going
RIPPLE_SECOND_SHARE = 0.5  # of the second alignment step the identification ripple takes
PARK_OFFSET_RAD = math.pi / 6.0  # the parked rotor lies this far before Θ1's middle
FORWARD_VECTORS = (1, 6)  # V1 parks at 210°, V6 at 150°
REVERSE_VECTORS = (6, 1)


def new_startup_state(detect: bool = False, mode: int = WAITING) -> StartupState:
    """Waiting for a reference (:func:`follow_reference` begins the start-up), forward; with
    ``detect`` the first start begins with the initial position detection. A drive that does
    not start from the alignment begins in its own first ``mode``."""
    state = StartupState(np.zeros(FLOAT_SLOTS), np.zeros(INT_SLOTS, np.int64))
    state.ints[Ints.MODE] = mode
    state.ints[Ints.DIRECTION] = 1
    state.ints[Ints.DETECTION_ALLOWED] = 1 if detect else 0
    return state


@njit(cache=True)
def demanded_direction(speed_ref: float, handover_speed: float) -> int:
    """+1 or −1, the sign of ``speed_ref``; 0 if ``|speed_ref|`` is below ``handover_speed``
    (both mechanical rad/s): a speed the sensorless drive cannot hold."""
    if abs(speed_ref) < handover_speed:
        return 0
    return 1 if speed_ref > 0.0 else -1


@njit(cache=True)
def follow_reference(state, demand: int) -> None:
    """Begin, abandon or turn round the start-up when the demanded direction differs from its
    own (0 while waiting); the running, the tripped and the coasting drive are left alone.

    Parameters
    ----------
    state : StartupState
        Updated in place.
    demand : int
        :func:`demanded_direction` of the reference now.
    """
    mode = state.ints[Ints.MODE]
    if mode != WAITING and mode not in STARTING:
        return  # running, tripped or coasting
    own = 0 if mode == WAITING else state.ints[Ints.DIRECTION]
    if demand == own:
        return
    if demand == 0:
        transition(state.ints, Ints.MODE, sv.REFERENCE_GONE)
        return
    state.ints[Ints.DIRECTION] = demand
    state.ints[Ints.RETRIES_USED] = 0
    _begin(state)


@njit(cache=True)
def supervise(state, timeout_steps: int, retries: int) -> None:
    """Count the periods of this attempt; past ``timeout_steps`` without a hand-over begin the
    alignment again, or trip once ``retries`` attempts have been repeated. Only a start-up is
    supervised (one that has just handed over, or given up this period, is not)."""
    if state.ints[Ints.MODE] not in STARTING:
        return
    state.ints[Ints.ATTEMPT_STEPS] += 1
    if state.ints[Ints.ATTEMPT_STEPS] >= timeout_steps:
        retry(state, retries)


@njit(cache=True)
def retry(state, retries: int) -> None:
    """This attempt has failed: begin the alignment again, or trip once ``retries`` attempts
    have been repeated."""
    if state.ints[Ints.RETRIES_USED] < retries:
        state.ints[Ints.RETRIES_USED] += 1
        _begin(state)
    else:
        transition(state.ints, Ints.MODE, sv.GAVE_UP)


@njit(cache=True)
def protection(state) -> int:
    """The protection code of the start-up: ``PROTECTION_STARTUP`` once tripped, else none."""
    return PROTECTION_STARTUP if state.ints[Ints.MODE] == TRIPPED else PROTECTION_NONE


@njit(cache=True)
def _begin(state) -> None:
    """Enter the initial position detection, while it is allowed, else the first alignment
    step, with the hand-over test and the attempt timer at zero."""
    transition(state.ints, Ints.MODE,
               sv.DETECT if state.ints[Ints.DETECTION_ALLOWED] != 0 else sv.ALIGN)
    state.ints[Ints.DETECTED] = 0
    state.ints[Ints.PULSE] = 0
    state.ints[Ints.PULSE_STEPS] = 0
    state.ints[Ints.MODE_STEPS] = 0
    state.floats[Floats.EMF_FILTERED] = 0.0
    state.ints[Ints.HANDOVER_HOLD] = 0
    state.ints[Ints.ATTEMPT_STEPS] = 0
    state.ints[Ints.SOURCE_STARTED] = 0
    state.floats[Floats.STILL_FILTERED] = 0.0
    state.floats[Floats.STILL_CURRENT] = 0.0
    state.ints[Ints.STILL_HOLD] = 0


@njit(cache=True)
def ready_to_hand_over(state, emf: float, sense: float, direction: int, threshold: float,
                       hold_steps: int, period: float) -> bool:
    """True once the low-passed ``|ê|`` has exceeded ``threshold`` for ``hold_steps`` periods
    while ê turns in ``direction``: a noise burst of the observer does not end the start-up."""
    filtered = _low_pass(state.floats, Floats.EMF_FILTERED, emf, period)
    return _held(state.ints, Ints.HANDOVER_HOLD, filtered > threshold and sense == direction,
                 hold_steps)


@njit(cache=True)
def alignment_legs(state, direction: int, pwm_steps: int, pwm_on_steps: int,
                   ripple_steps: int, second_steps: int, short_all: bool, legs_out) -> int:
    """Leg commands of the alignment PWM; returns the vector number (0 for the zero state).

    With ``ripple_steps > 0`` the off-time alternates the opposite vector and the vector, each
    held that many periods (their mean is the zero state's): a current ripple that carries no
    torque on average and from which the observer identifies its inductance. It does so over the
    first step and the first :data:`RIPPLE_SECOND_SHARE` of the second (``second_steps``
    periods); after that the off-time is the zero state, which damps the swing about the
    parking angle before the go.

    The zero state shorts every phase to the lower rail with ``short_all``; without it only the
    active pair's legs, and the third phase floats (a crossing source watches it for the
    rotor's rest).
    """
    vectors = FORWARD_VECTORS if direction > 0 else REVERSE_VECTORS
    vector = vectors[0] if state.ints[Ints.MODE] == ALIGN_FIRST else vectors[1]
    phase = state.ints[Ints.MODE_STEPS] % pwm_steps
    identifying = (state.ints[Ints.MODE] == ALIGN_FIRST
                   or state.ints[Ints.MODE_STEPS] < RIPPLE_SECOND_SHARE * second_steps)
    off = phase - pwm_on_steps
    if off < 0:
        sign = 1
    elif ripple_steps > 0 and identifying and off < 2 * ripple_steps * (
            (pwm_steps - pwm_on_steps) // (2 * ripple_steps)):
        sign = -1 if (off // ripple_steps) % 2 == 0 else 1
    else:
        sign = 0
    for x in range(3):
        leg = VECTOR_LEGS[vector - 1, x]
        if sign == 0:
            legs_out[x] = -1 if short_all or leg != 0 else 0  # the zero state
        else:
            legs_out[x] = sign * leg
    if sign == 0:
        return 0
    return vector if sign > 0 else (vector + 2) % 6 + 1


@njit(cache=True)
def rotor_still(state, speed_magnitude: float, current: float, speed_threshold: float,
                current_threshold: float, hold_steps: int, period: float) -> bool:
    """True once, for ``hold_steps`` periods in a row, the low-passed speed the source sees
    (mechanical rad/s) has stayed below ``speed_threshold`` and the low-passed current of the
    parking pair (A) above ``current_threshold``: a parked rotor that no longer swings.

    The current tells a parked rotor from one still creeping towards the parking angle, whose
    EMF holds off the alignment's voltage, and whose floating phase's EMF may read nothing
    where that phase's shape crosses zero.
    """
    speed = _low_pass(state.floats, Floats.STILL_FILTERED, speed_magnitude, period)
    pair = _low_pass(state.floats, Floats.STILL_CURRENT, current, period)
    return _held(state.ints, Ints.STILL_HOLD,
                 speed < speed_threshold and pair > current_threshold,
                 hold_steps)


@njit(cache=True)
def _low_pass(floats, slot: int, value: float, period: float) -> float:
    """``floats[slot]`` low-passed towards ``value`` over :data:`EMF_FILTER_TIME_CONSTANT_S`."""
    floats[slot] += min(period / EMF_FILTER_TIME_CONSTANT_S, 1.0) * (value - floats[slot])
    return floats[slot]


@njit(cache=True)
def _held(ints, slot: int, condition: bool, hold_steps: int) -> bool:
    """Count the periods ``condition`` has held in a row in ``ints[slot]``; True from
    ``hold_steps`` on."""
    ints[slot] = ints[slot] + 1 if condition else 0
    return ints[slot] >= hold_steps


@njit(cache=True)
def advance_mode(state, first_steps: int, second_steps: int, handover: bool,
                 still: bool = True) -> None:
    """Count control periods in the present mode and move on when it is over (the second
    alignment step also waits for ``still``)."""
    state.ints[Ints.MODE_STEPS] += 1
    mode = state.ints[Ints.MODE]
    if mode == ALIGN_FIRST and state.ints[Ints.MODE_STEPS] >= first_steps:
        event = sv.FIRST_STEP_DONE
    elif mode == ALIGN_SECOND and state.ints[Ints.MODE_STEPS] >= second_steps and still:
        event = sv.PARKED
    elif mode == GO and handover:
        event = sv.HANDED_OVER
    else:
        return
    transition(state.ints, Ints.MODE, event)
    state.ints[Ints.MODE_STEPS] = 0


@njit(cache=True)
def detect(state, currents, directions: int, pulse_steps: int, wait_steps: int,
           legs_out) -> None:
    """One period of the initial position detection (:mod:`bldcsim.control.ipd`): the legs of
    the present pulse, its reading at its end, and once every direction has been pulsed the
    go from the detected angle, or the alignment if the readings do not show the magnet.

    The detection runs once, at the first start: it needs the rotor at rest, which a retry
    or a start after a hand-back cannot count on; those align.
    """
    pulse = state.ints[Ints.PULSE]
    step = state.ints[Ints.PULSE_STEPS]
    if step == pulse_steps:
        state.floats[Floats.READINGS + pulse] = ipd.reading(pulse, directions, currents)
    ipd.detection_legs(pulse, step, directions, pulse_steps, legs_out)
    step += 1
    if step >= pulse_steps + wait_steps:
        step = 0
        pulse += 1
    state.ints[Ints.PULSE] = pulse
    state.ints[Ints.PULSE_STEPS] = step
    if pulse < directions:
        return
    angle, contrast = ipd.rotor_angle(state.floats[Floats.READINGS:Floats.READINGS + directions],
                                      directions)
    state.ints[Ints.DETECTION_ALLOWED] = 0
    state.ints[Ints.MODE_STEPS] = 0
    if contrast >= ipd.MIN_CONTRAST:
        state.ints[Ints.DETECTED] = 1
        state.floats[Floats.DETECTED_ANGLE] = angle
        transition(state.ints, Ints.MODE, sv.DETECTED)
    else:
        transition(state.ints, Ints.MODE, sv.NOT_DETECTED)


@njit(cache=True)
def go_angle(state, direction: int, acceleration: float, top_speed: float,
             period: float) -> tuple[float, float]:
    """The angle the go commutates on (electrical rad) and its speed (electrical rad/s, ≥ 0).

    The paper's go holds Θ1's middle after the alignment, whose rotor is parked at its start
    (a detected angle a sector's half ahead in the sense of rotation, the same lead). Where
    that fixed vector cannot bring the rotor to the hand-over speed (``acceleration > 0``,
    :func:`bldcsim.control.supervisor_design.startup_params`), the angle ramps from there in
    the sense of rotation at ``acceleration`` up to ``top_speed``, and the rotor follows it a
    load angle behind, as a synchronous machine follows its field.
    """
    detected = state.ints[Ints.DETECTED] != 0
    start = (state.floats[Floats.DETECTED_ANGLE] + direction * PARK_OFFSET_RAD if detected
             else GO_ANGLE_RAD)
    if acceleration <= 0.0:
        return start, 0.0
    t = state.ints[Ints.MODE_STEPS] * period
    rise = top_speed / acceleration
    if t <= rise:
        return wrap_angle(start + direction * 0.5 * acceleration * t * t), acceleration * t
    return wrap_angle(start + direction * top_speed * (t - 0.5 * rise)), top_speed

