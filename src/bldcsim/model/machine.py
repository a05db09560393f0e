"""The BLDC machine in the phase domain and its exact-exponential sub-step (paper-notes §2).

Per phase ``L_s·di_x/dt = v_xN − v_nN − R·i_x − e_x`` (eq. 1 with ``L_s = L − M`` and the
neutral voltage made explicit), torque ``Te = Ke·Σ f_x(θ_e)·i_x`` (eq. 2 in the shape-function
form, regular at standstill) and the shaft of :mod:`bldcsim.model.mechanics`, or a shaft held at
standstill by a brake (``load.kind = "locked"``).

Between events the driving voltage of each branch is held, so the R–L current is integrated
exactly: ``i(τ) = i·exp(−R·τ/L_s) + (u/R)·(1 − exp(−R·τ/L_s))``. A freewheeling current that
reaches zero inside a sub-step is located exactly (the diode blocks there) and the rest of the
sub-step is taken with that phase floating.

A saturating plant (:mod:`bldcsim.model.saturation`) gives each phase its own ``L_x``, taken at
the current at the start of the sub-step (or of the interval after a diode blocks) and held
over it; each branch is then integrated exactly with its own ``L_x``. The neutral voltage is
weighted by ``1/L_x`` (:func:`bldcsim.model.inverter.terminal_voltages`), which makes
``Σ di_x/dt = 0`` at the interval's start; the voltage held over the interval is that value
corrected by the ``O(τ)`` amount that makes the exact currents sum to zero at its end. With
equal inductances the correction vanishes and is not computed.

The state travels as the tuple ``(i_a, i_b, i_c, ω_m, θ_m)`` and phase quantities as 3-tuples,
so the compiled loop keeps them in registers.
"""

import math
from typing import NamedTuple

from numba import njit

from bldcsim.emf_shapes import phase_shapes
from bldcsim.model.inverter import LEG_OFF, LEG_UPPER, terminal_voltages
from bldcsim.model.mechanics import shaft_acceleration
from bldcsim.model.saturation import phase_inductances
from bldcsim.params import PlantParams

MAX_EVENTS_PER_STEP = 6


class Substep(NamedTuple):
    """Outcome of one plant sub-step."""

    state: tuple  # (i_a, i_b, i_c, ω_m, θ_m) at the end
    torque: float  # N·m, at the start
    v_term: tuple  # V, terminal voltages at the start
    emf: tuple  # V, phase EMFs at the start
    v_integral: tuple  # V·s, ∫ v_xN dt over the sub-step
    dc_charge: float  # A·s, ∫ i_dc dt: the charge drawn from the positive rail


@njit(cache=True)
def electromagnetic_torque(ke: float, shapes, currents) -> float:
    """``Te = Ke·(f_a·i_a + f_b·i_b + f_c·i_c)``, N·m (eq. 2 / eq. 4, shape-function form)."""
    return ke * (shapes[0] * currents[0] + shapes[1] * currents[1] + shapes[2] * currents[2])


@njit(cache=True)
def phase_emf(plant: PlantParams, omega_m: float, theta_m: float):
    """Unit shapes ``f_x`` and EMFs ``e_x = Ke·ω_m·f_x(θ_e)``, both as 3-tuples."""
    f_a, f_b, f_c = phase_shapes(plant.motor.pole_pairs * theta_m, plant.motor.shape_kind,
                                 plant.motor.half_ramp_rad)
    k = plant.motor.ke * omega_m
    return (f_a, f_b, f_c), (k * f_a, k * f_b, k * f_c)


@njit(cache=True)
def plant_substep(state, legs, plant: PlantParams, torque_load: float, h: float,
                  decay: float, v_dc: float, open_phases) -> Substep:
    """Advance the plant by one sub-step ``h`` under fixed leg commands.

    Parameters
    ----------
    state : tuple
        ``(i_a, i_b, i_c, ω_m, θ_m)`` in A, rad/s, rad.
    legs : 3-tuple of int
        Leg commands held over the sub-step.
    plant : PlantParams
    torque_load : float
        Load torque over the sub-step, N·m.
    h : float
        Sub-step, s.
    decay : float
        ``exp(−R·h/L_s)`` with the unsaturated ``L_s``, precomputed for the regular sub-step.
    v_dc : float
        DC-link voltage over the sub-step, V.
    open_phases : 3-tuple of bool
        Broken phase leads (an injected fault), whose current is zero.
    """
    i_a, i_b, i_c, omega, theta = state
    r = plant.motor.resistance
    l_s = plant.motor.inductance_s
    remaining = h
    torque_start = 0.0
    v_start = (0.0, 0.0, 0.0)
    emf_start = (0.0, 0.0, 0.0)
    s_a = s_b = s_c = 0.0
    charge = 0.0
    for event in range(MAX_EVENTS_PER_STEP + 1):
        shapes, emf = phase_emf(plant, omega, theta)
        currents = (i_a, i_b, i_c)
        inductances = phase_inductances(currents, plant)
        v_term, v_n, floating = terminal_voltages(legs, currents, emf, v_dc, plant.diode_drop,
                                                  open_phases, inductances, r)
        torque = electromagnetic_torque(plant.motor.ke, shapes, currents)
        if event == 0:
            torque_start, v_start, emf_start = torque, v_term, emf
        u_a = 0.0 if floating[0] else v_term[0] - v_n - emf[0]
        u_b = 0.0 if floating[1] else v_term[1] - v_n - emf[1]
        u_c = 0.0 if floating[2] else v_term[2] - v_n - emf[2]
        # The earliest zero crossing of a freewheeling (diode) current ends this interval.
        tau = remaining
        blocked = -1
        for x in range(3):
            t_zero = _diode_zero_time(legs[x], currents[x], (u_a, u_b, u_c)[x], r,
                                      inductances[x])
            if t_zero < tau:
                tau = t_zero
                blocked = x
        l_a, l_b, l_c = inductances
        if l_a == l_s and l_b == l_s and l_c == l_s:
            d_a = d_b = d_c = decay if tau == h else math.exp(-r * tau / l_s)
        else:
            d_a, d_b, d_c = (math.exp(-r * tau / l_a), math.exp(-r * tau / l_b),
                             math.exp(-r * tau / l_c))
            u_a, u_b, u_c = _balanced_drives(currents, (u_a, u_b, u_c), (d_a, d_b, d_c),
                                             floating, r)
        charge += tau * (_upper_rail_mean(legs[0], i_a, u_a, r, d_a, tau, l_a)
                         + _upper_rail_mean(legs[1], i_b, u_b, r, d_b, tau, l_b)
                         + _upper_rail_mean(legs[2], i_c, u_c, r, d_c, tau, l_c))
        i_a = _exact_rl(i_a, u_a, r, d_a)
        i_b = _exact_rl(i_b, u_b, r, d_b)
        i_c = _exact_rl(i_c, u_c, r, d_c)
        if blocked >= 0:
            i_a, i_b, i_c = _block_phase(i_a, i_b, i_c, blocked)
        alpha = 0.0 if plant.shaft_locked else shaft_acceleration(
            torque, torque_load, omega, plant.motor.inertia, plant.motor.damping)
        theta += tau * (omega + 0.5 * tau * alpha)
        omega += tau * alpha
        s_a += v_term[0] * tau
        s_b += v_term[1] * tau
        s_c += v_term[2] * tau
        remaining -= tau
        if remaining <= 1e-12 * h:
            break
    if remaining > 1e-12 * h:
        # More events than allowed (diode currents ending one after another at the sub-step's
        # end): the rest of the sub-step passes with the currents held where the last event
        # left them, so that the sub-step still covers its whole length.
        alpha = 0.0 if plant.shaft_locked else shaft_acceleration(
            electromagnetic_torque(plant.motor.ke, shapes, (i_a, i_b, i_c)), torque_load, omega,
            plant.motor.inertia, plant.motor.damping)
        theta += remaining * (omega + 0.5 * remaining * alpha)
        omega += remaining * alpha
        charge += remaining * (_upper_rail_current(legs[0], i_a) + _upper_rail_current(legs[1], i_b)
                               + _upper_rail_current(legs[2], i_c))
        s_a += v_term[0] * remaining
        s_b += v_term[1] * remaining
        s_c += v_term[2] * remaining
    return Substep((i_a, i_b, i_c, omega, theta), torque_start, v_start, emf_start,
                   (s_a, s_b, s_c), charge)


@njit(cache=True)
def _balanced_drives(currents, drives, decays, floating, r: float):
    """Branch drives ``u_x`` with the held neutral voltage shifted by ``δ`` so that the exact
    currents at the interval's end sum to zero over the conducting phases.

    The end currents are ``i_x·d_x + (u_x − δ)·(1 − d_x)/R``; their sum vanishes for
    ``δ = R·Σ(i_x·d_x + u_x·(1 − d_x)/R) / Σ(1 − d_x)``.
    """
    residue = 0.0
    weight = 0.0
    for x in range(3):
        if not floating[x]:
            residue += currents[x] * decays[x] + drives[x] * (1.0 - decays[x]) / r
            weight += 1.0 - decays[x]
    if weight <= 0.0:
        return drives
    shift = r * residue / weight
    return (drives[0] if floating[0] else drives[0] - shift,
            drives[1] if floating[1] else drives[1] - shift,
            drives[2] if floating[2] else drives[2] - shift)


@njit(cache=True)
def _diode_zero_time(leg: int, current: float, drive: float, r: float, l_s: float) -> float:
    """Time until a diode-carried current reaches zero under ``drive``; inf if it does not."""
    if leg != LEG_OFF or current == 0.0 or drive * current >= 0.0:
        return math.inf
    return l_s / r * math.log1p(-r * current / drive)


@njit(cache=True)
def _upper_rail_current(leg: int, current: float) -> float:
    """The current a phase draws from the positive rail now (see :func:`_upper_rail_mean`)."""
    return current if leg == LEG_UPPER or (leg == LEG_OFF and current < 0.0) else 0.0


@njit(cache=True)
def _upper_rail_mean(leg: int, current: float, drive: float, r: float, decay: float, tau: float,
                     l_s: float) -> float:
    """Mean current a phase draws from the positive rail over an interval, A.

    The phase is on that rail through its upper switch (either direction of current), or
    through its upper diode while it freewheels with a negative current; its exact R–L mean is
    ``u/R + (i − u/R)·(1 − decay)·L_s/(R·τ)``.
    """
    if not (leg == LEG_UPPER or (leg == LEG_OFF and current < 0.0)):
        return 0.0
    if r * tau < 1e-9 * l_s:  # an interval too short for the formula's division: i is held
        return current
    settled = drive / r
    return settled + (current - settled) * (1.0 - decay) * l_s / (r * tau)


@njit(cache=True)
def _exact_rl(current: float, drive: float, r: float, decay: float) -> float:
    """Exact R–L response to a held branch voltage ``drive`` over one interval."""
    return current * decay + drive / r * (1.0 - decay)


@njit(cache=True)
def open_phase_currents(state, open_phases):
    """The plant state with the current of every broken phase lead set to zero (Σ i = 0)."""
    i_a, i_b, i_c, omega, theta = state
    for x in range(3):
        if open_phases[x]:
            i_a, i_b, i_c = _block_phase(i_a, i_b, i_c, x)
    return (i_a, i_b, i_c, omega, theta)


@njit(cache=True)
def _block_phase(i_a: float, i_b: float, i_c: float, blocked: int):
    """Zero the blocked phase's current and share the residue so that Σ i = 0."""
    if blocked == 0:
        half = 0.5 * (i_b - i_c)
        return 0.0, half, -half
    if blocked == 1:
        half = 0.5 * (i_c - i_a)
        return -half, 0.0, half
    half = 0.5 * (i_a - i_b)
    return half, -half, 0.0
