"""The sensors' noise generator of one run: a Mersenne Twister (MT19937) carried in the run's
loop state, so that a seed fixes a run whatever else runs in the process or the thread.

It draws the same numbers as numba's own ``np.random.seed(seed)`` then ``np.random.normal``
(Knuth's initialisation of the 624 words from a 32-bit seed, 53-bit doubles from two words,
normal pairs by the polar Box–Muller method, the second of a pair kept for the next draw), so
a run's noise is that of the generator it replaces; unlike numba's, which is one per thread,
each run has its own.

The state is one float64 array (:func:`new_noise_state`): the 624 words (integers below
2³²), the index of the next word, whether a normal number is kept, and that number.
"""

import math

import numpy as np
from numba import njit

WORDS = 624
_SHIFT = 397
INDEX = WORDS
HAS_KEPT = WORDS + 1
KEPT = WORDS + 2
SIZE = WORDS + 3
_MASK = 0xFFFFFFFF
_UPPER = 0x80000000
_LOWER = 0x7FFFFFFF
_MATRIX = 0x9908B0DF


def new_noise_state() -> np.ndarray:
    """An unseeded generator (:func:`seed_noise` before the first draw)."""
    return np.zeros(SIZE)


@njit(cache=True)
def seed_noise(state, seed: int) -> None:
    """Start the generator ``state`` from ``seed`` (its low 32 bits)."""
    word = seed & _MASK
    for position in range(WORDS):
        state[position] = word
        word = (1812433253 * (word ^ (word >> 30)) + position + 1) & _MASK
    state[INDEX] = WORDS
    state[HAS_KEPT] = 0.0
    state[KEPT] = 0.0


@njit(cache=True)
def _twist(state) -> None:
    """The next 624 words."""
    for i in range(WORDS):
        y = (int(state[i]) & _UPPER) | (int(state[(i + 1) % WORDS]) & _LOWER)
        word = int(state[(i + _SHIFT) % WORDS]) ^ (y >> 1)
        if y & 1:
            word ^= _MATRIX
        state[i] = word


@njit(cache=True)
def _next_word(state) -> int:
    """The next tempered 32-bit word."""
    index = int(state[INDEX])
    if index >= WORDS:
        _twist(state)
        index = 0
    y = int(state[index])
    state[INDEX] = index + 1
    y ^= y >> 11
    y ^= (y << 7) & 0x9D2C5680
    y ^= (y << 15) & 0xEFC60000
    y ^= y >> 18
    return y


@njit(cache=True)
def uniform(state) -> float:
    """A double in [0, 1) from two words (53 bits)."""
    a = _next_word(state) >> 5
    b = _next_word(state) >> 6
    return (a * 67108864.0 + b) / 9007199254740992.0


@njit(cache=True)
def normal(state, loc: float, scale: float) -> float:
    """A Gaussian number of mean ``loc`` and standard deviation ``scale``."""
    if state[HAS_KEPT] != 0.0:
        state[HAS_KEPT] = 0.0
        value = state[KEPT]
    else:
        while True:
            x1 = 2.0 * uniform(state) - 1.0
            x2 = 2.0 * uniform(state) - 1.0
            r2 = x1 * x1 + x2 * x2
            if r2 < 1.0 and r2 != 0.0:
                break
        f = math.sqrt(-2.0 * math.log(r2) / r2)
        state[KEPT] = f * x1
        state[HAS_KEPT] = 1.0
        value = f * x2
    return loc + scale * value
