"""Six-switch inverter with freewheeling diodes and the floating phase (Theory, "The inverter").

Each leg is commanded ``+1`` (upper switch on), ``-1`` (lower switch on) or ``0`` (both off).
A conducting switch drops ``R_on·i``, a conducting diode its forward drop.
With both off, a leg carrying current is clamped by a diode (lower diode for ``i > 0``, upper for
``i < 0``); a leg with both off and no current floats: its terminal voltage follows its own
back-EMF, ``v_xN = e_x + v_nN``, until that would leave the rails, where a diode takes over.
Voltages are measured from the DC negative rail N. Phase quantities travel as 3-tuples
``(a, b, c)`` so the compiled loop keeps them in registers.
"""

import math

from numba import njit

LEG_UPPER = 1
LEG_LOWER = -1
LEG_OFF = 0


@njit(cache=True)
def terminal_voltages(legs, currents, emf, dc_voltage: float, diode_drop: float, open_phases,
                      inductances, resistance: float, on_resistance: float):
    """Terminal voltages ``v_xN``, the neutral voltage ``v_nN`` and which phases float.

    Parameters
    ----------
    legs : 3-tuple of int
        Leg commands ``+1`` / ``-1`` / ``0``.
    currents : 3-tuple of float
        Phase currents into the motor, A (sum zero).
    emf : 3-tuple of float
        Phase back-EMFs, V.
    dc_voltage, diode_drop : float
        DC-link voltage and diode forward drop, V.
    open_phases : 3-tuple of bool
        Broken phase leads: such a phase floats whatever its leg does, and no diode clamps
        it (its leg is commanded off and its current is zero).
    inductances : 3-tuple of float
        Phase inductances ``L_x`` (H), unequal under saturation: they weigh the neutral.
    resistance : float
        Phase resistance R, Ω.
    on_resistance : float
        A conducting switch's resistance, Ω: its drop ``R_on·i`` is taken at ``currents``.

    Returns
    -------
    (v_term, v_neutral, floating)
        3-tuple of terminal voltages (V), the neutral voltage (V) and a 3-tuple of bools,
        True for phases that carry no current and have no conducting device. Phase ``x``
        sees ``v_term[x] − v_neutral − e_x`` across its R–L_s branch.
    """
    upper = dc_voltage + diode_drop
    lower = -diode_drop
    v_a, f_a = _leg_voltage(legs[0], currents[0], dc_voltage, upper, lower, on_resistance)
    v_b, f_b = _leg_voltage(legs[1], currents[1], dc_voltage, upper, lower, on_resistance)
    v_c, f_c = _leg_voltage(legs[2], currents[2], dc_voltage, upper, lower, on_resistance)
    e_a, e_b, e_c = emf
    if f_a and f_b and f_c:
        return _all_open(emf, dc_voltage, upper, lower, open_phases)
    # An open phase's voltage is e_x + v_nN; where that leaves the rails a diode clamps it.
    # A clamp changes v_nN, so check again; at most two phases can be open.
    for _ in range(2):
        v_n = _neutral((v_a, v_b, v_c), (f_a, f_b, f_c), emf, currents, inductances, resistance)
        v_a, f_a, clamped_a = _clamp_open(v_a, f_a and not open_phases[0], e_a + v_n, upper,
                                          lower)
        v_b, f_b, clamped_b = _clamp_open(v_b, f_b and not open_phases[1], e_b + v_n, upper,
                                          lower)
        v_c, f_c, clamped_c = _clamp_open(v_c, f_c and not open_phases[2], e_c + v_n, upper,
                                          lower)
        f_a, f_b, f_c = f_a or open_phases[0], f_b or open_phases[1], f_c or open_phases[2]
        if not (clamped_a or clamped_b or clamped_c):
            break
    v_n = _neutral((v_a, v_b, v_c), (f_a, f_b, f_c), emf, currents, inductances, resistance)
    if f_a:
        v_a = e_a + v_n
    if f_b:
        v_b = e_b + v_n
    if f_c:
        v_c = e_c + v_n
    return (v_a, v_b, v_c), v_n, (f_a, f_b, f_c)


@njit(cache=True)
def current_limit_reached(state, current_limit: float) -> bool:
    """The cycle-by-cycle comparator: True once a phase current of the plant state
    ``(i_a, i_b, i_c, …)`` reaches ``current_limit`` (A) in magnitude."""
    return max(abs(state[0]), abs(state[1]), abs(state[2])) >= current_limit


@njit(cache=True)
def _leg_voltage(leg: int, current: float, dc_voltage: float, upper: float, lower: float,
                 on_resistance: float):
    """Voltage a leg imposes, or ``(0, True)`` if it floats."""
    if leg == LEG_UPPER:
        return dc_voltage - on_resistance * current, False
    if leg == LEG_LOWER:
        return -on_resistance * current, False
    if current > 0.0:
        return lower, False
    if current < 0.0:
        return upper, False
    return 0.0, True


@njit(cache=True)
def _clamp_open(v: float, floating: bool, v_open: float, upper: float, lower: float):
    """Clamp an open phase whose open-circuit voltage leaves the rails; report if it did."""
    if floating:
        if v_open > upper:
            return upper, False, True
        if v_open < lower:
            return lower, False, True
    return v, floating, False


@njit(cache=True)
def _neutral(v_term, floating, emf, currents, inductances, resistance: float) -> float:
    """Neutral voltage over the conducting phases, from ``Σ di_x/dt = 0`` (as Σ i = 0).

    Each conducting phase obeys ``L_x·di_x/dt = v_xN − v_nN − e_x − R·i_x``, so
    ``v_nN = Σ (v_xN − e_x − R·i_x)/L_x / Σ 1/L_x``. With equal inductances this is the mean of
    ``v_xN − e_x`` (the R terms cancel, since the conducting currents sum to zero), which is
    what is computed then.
    """
    l_a, l_b, l_c = inductances
    equal = l_a == l_b and l_b == l_c
    total = 0.0
    weight = 0.0
    for x in range(3):
        if floating[x]:
            continue
        if equal:
            total += v_term[x] - emf[x]
            weight += 1.0
        else:
            total += (v_term[x] - emf[x] - resistance * currents[x]) / inductances[x]
            weight += 1.0 / inductances[x]
    return total / weight


@njit(cache=True)
def _all_open(emf, dc_voltage: float, upper: float, lower: float, open_phases):
    """All switches off and no current: the star floats unless the EMF exceeds the rails.

    Below conduction the neutral is set only by stray capacitance, not by this model; it is
    placed mid-way in its feasible range. If the largest line-to-line EMF exceeds the clamps,
    the highest and the lowest phase start conducting through their diodes. With a broken
    phase lead no such conduction is modelled.
    """
    e_a, e_b, e_c = emf
    e_max = max(e_a, e_b, e_c)
    e_min = min(e_a, e_b, e_c)
    if e_max - e_min <= upper - lower or open_phases[0] or open_phases[1] or open_phases[2]:
        v_n = 0.5 * (dc_voltage - e_max - e_min)
        return (e_a + v_n, e_b + v_n, e_c + v_n), v_n, (True, True, True)
    high = 0 if e_a == e_max else (1 if e_b == e_max else 2)
    low = 0 if e_a == e_min else (1 if e_b == e_min else 2)
    v_n = 0.5 * (upper - emf[high] + lower - emf[low])
    mid = 3 - high - low
    v_mid = emf[mid] + v_n
    return (
        (_pick(0, high, low, upper, lower, v_mid), _pick(1, high, low, upper, lower, v_mid),
         _pick(2, high, low, upper, lower, v_mid)),
        v_n,
        (mid == 0, mid == 1, mid == 2),
    )


@njit(cache=True)
def _pick(phase: int, high: int, low: int, upper: float, lower: float, v_mid: float) -> float:
    """Voltage of ``phase`` when ``high`` and ``low`` conduct through their diodes."""
    if phase == high:
        return upper
    if phase == low:
        return lower
    return v_mid


@njit(cache=True)
def limit_crossing_share(start, end, current_limit: float) -> float:
    """Share of an interval after which a phase current first reaches ``current_limit`` (A) in
    magnitude, the currents taken as linear between the plant states ``start`` and ``end``; 1
    if none reaches it. Over an interval far shorter than ``L_s/R`` the R–L current is linear
    to first order."""
    share = 1.0
    for x in range(3):
        if abs(start[x]) < current_limit <= abs(end[x]):
            target = math.copysign(current_limit, end[x])
            share = min(share, (target - start[x]) / (end[x] - start[x]))
    return share


@njit(cache=True)
def conduction_loss(leg: int, start: float, end: float, diode_drop: float,
                    on_resistance: float) -> float:
    """Mean power (W) a leg loses over an interval in which its phase current goes linearly
    from ``start`` to ``end`` (A): ``R_on·i²`` in a conducting switch, ``V_d·|i|`` in a
    diode (a leg that is off and carries current)."""
    if leg != LEG_OFF:
        return on_resistance * (start * start + start * end + end * end) / 3.0
    return diode_drop * 0.5 * (abs(start) + abs(end))


@njit(cache=True)
def switchings(before: int, after: int) -> tuple[int, int, int]:
    """A leg going from the state ``before`` to ``after``: (upper switch turned on, lower
    switch turned on, switches that turned on or off)."""
    upper_on = int(after == LEG_UPPER and before != LEG_UPPER)
    lower_on = int(after == LEG_LOWER and before != LEG_LOWER)
    changed = int((before == LEG_UPPER) != (after == LEG_UPPER)) + int(
        (before == LEG_LOWER) != (after == LEG_LOWER))
    return upper_on, lower_on, changed
