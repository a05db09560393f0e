"""The ESC's comparator front end: each terminal against the virtual neutral, as a comparator's
output the firmware reads (Theory, "The comparator front end").

A resistor star on the three terminals gives the virtual neutral ``(v_a + v_b + v_c)/3``; each
terminal's difference to it, ``u_x = v_x − (v_a + v_b + v_c)/3``, reaches a comparator through
the divider's RC low-pass (time constant ``τ``, none at 0) with band-limited Gaussian input
noise ``n_x`` (rms ``σ``, first-order band ``f_n``: an Ornstein-Uhlenbeck process). The
comparator's output goes high where ``y_x + n_x`` exceeds ``+h/2`` and low where it falls below
``−h/2`` (hysteresis ``h``, none at 0). Where the floating phase carries no current, ``u_x`` is
its apparent EMF whatever the PWM does (:mod:`bldcsim.control.floating_phase`); where its
diode conducts, the terminal sits at a rail and the comparator shows that.

The engine advances the front end over every plant interval (:func:`front_end_interval`), with
``u`` at both ends of the interval under the interval's legs and linear between them, the RC
filter integrated exactly for that ramp and the noise drawn at the interval's end; a toggle is
located within the interval by linear interpolation. So the front end resolves what happens
within the PWM period, as the comparator does, down to the plant's interval; noise is resolved
down to it too, so ``f_n`` should lie below half the rate of the plant's intervals. At each
control instant the firmware reads every comparator's level and how long it has held it
(:class:`bldcsim.signals.ComparatorReading`), which is what its edge interrupt and its re-reads
know.
"""

import math

import numpy as np
from numba import njit

from bldcsim.inlining import INLINE
from bldcsim.model.noise import normal
from bldcsim.params import ComparatorFrontEnd

# Rows of the front end's state, one column per phase.
FILTERED, NOISE, LEVEL, HELD_SINCE = range(4)
FRONT_END_ROWS = 4


def new_front_end_state() -> np.ndarray:
    """At power-up: no input, every comparator low since time 0."""
    return np.zeros((FRONT_END_ROWS, 3))


@njit(cache=True, inline=INLINE)
def neutral_differences(v_terminals) -> tuple[float, float, float]:
    """``u_x = v_x − (v_a + v_b + v_c)/3``: each terminal against the virtual neutral, V."""
    neutral = (v_terminals[0] + v_terminals[1] + v_terminals[2]) / 3.0
    return (v_terminals[0] - neutral, v_terminals[1] - neutral, v_terminals[2] - neutral)


@njit(cache=True, inline=INLINE)
def front_end_interval(front: ComparatorFrontEnd, s, u_start, u_end, t_start: float,
                       tau: float, noise) -> None:
    """Advance the front end's state ``s`` over a plant interval of ``tau`` s from
    ``t_start`` (s), its inputs ``u`` going linearly from ``u_start`` to ``u_end`` (V), the
    input noise drawn from the generator ``noise`` (:mod:`bldcsim.model.noise`)."""
    if tau <= 0.0:
        return
    decay = math.exp(-tau / front.time_constant) if front.time_constant > 0.0 else 0.0
    keep = math.exp(-tau / front.noise_time_constant) if front.noise > 0.0 else 0.0
    spread = front.noise * math.sqrt(max(1.0 - keep * keep, 0.0))
    half_band = 0.5 * front.hysteresis
    for x in range(3):
        u0, u1 = u_start[x], u_end[x]
        if front.time_constant > 0.0:
            y0 = s[FILTERED, x]
            slope_lag = (u1 - u0) / tau * front.time_constant  # the ramp's lag behind u
            y1 = u1 - slope_lag + (y0 - u0 + slope_lag) * decay
        else:
            y0, y1 = u0, u1
        n0 = s[NOISE, x]
        n1 = n0 * keep + spread * normal(noise, 0.0, 1.0) if front.noise > 0.0 else 0.0
        s[FILTERED, x] = y1
        s[NOISE, x] = n1
        w0, w1 = y0 + n0, y1 + n1
        high = s[LEVEL, x] > 0.5
        threshold = -half_band if high else half_band
        if (high and w1 < threshold) or (not high and w1 > threshold):
            share = (threshold - w0) / (w1 - w0) if w1 != w0 else 0.0
            s[LEVEL, x] = 0.0 if high else 1.0
            s[HELD_SINCE, x] = t_start + tau * min(max(share, 0.0), 1.0)
