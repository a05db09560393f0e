"""The BLDC machine in the phase domain, advanced exactly from event to event (Theory, "The
machine").

Per phase ``L_s·di_x/dt = v_xN − v_nN − R·i_x − e_x`` (eq. 1 with ``L_s = L − M`` and the
neutral voltage made explicit), torque ``Te = Ke·Σ f_x(θ_e)·i_x`` (eq. 2 in the shape-function
form, regular at standstill) and the shaft of :mod:`bldcsim.model.mechanics`, or a shaft held at
standstill by a brake (``load.kind = "locked"``).

The engine hands the plant intervals with the leg commands held (it cuts them at the control
instants, the commutation stage's switching edges, the ends of dead times and the logged
instants). Within an interval the plant cuts again where a freewheeling current reaches zero
(located exactly: the diode blocks there and the phase floats after it) and at the corners of
the EMF shapes. Over each piece the driving voltage of each branch is taken at the piece's
middle angle, and the R–L current is integrated exactly for it:
``i(τ) = i·exp(−R·τ/L_s) + (u/R)·(1 − exp(−R·τ/L_s))``.

A delta winding is its equivalent star at the terminals (:mod:`bldcsim.emf_shapes`) and one
more current ``i₀`` round the delta, which no terminal sees, integrated exactly like a branch
over each piece (:mod:`bldcsim.model.winding`; a star's loop compiles without it).

A saturating plant (:mod:`bldcsim.model.saturation`) gives each phase its own ``L_x``, taken at
the current (and, for the magnet's law, the angle) at the start of the piece and held over it,
and the magnet's law adds its motional EMFs (currents at the piece's start, angle at its middle)
and its torque (at the mean currents and the middle angle); each branch is then integrated exactly
with its own ``L_x``. The neutral voltage is
weighted by ``1/L_x`` (:func:`bldcsim.model.inverter.terminal_voltages`), which makes
``Σ di_x/dt = 0`` at the piece's start; the voltage held over the piece is that value
corrected by the ``O(τ)`` amount that makes the exact currents sum to zero at its end. With
equal inductances the correction vanishes and is not computed. A saturating plant is therefore
as exact as its ``simulation.step`` is short.

The state travels as the tuple ``(i_a, i_b, i_c, ω_m, θ_m, i₀)`` and phase quantities as 3-tuples,
so the compiled loop keeps them in registers.
"""

import math
from typing import NamedTuple

from numba import njit

from bldcsim.emf_shapes import angle_to_next_corner, phase_shapes, wrap_angle
from bldcsim.model.inverter import LEG_OFF, LEG_UPPER, conduction_loss, terminal_voltages
from bldcsim.model.mechanics import shaft_motion
from bldcsim.model.saturation import motional_emfs, phase_inductances, saturation_torque
from bldcsim.model.winding import ring_step, ring_torque
from bldcsim.params import PlantParams

MAX_EVENTS_PER_INTERVAL = 24


class Interval(NamedTuple):
    """Outcome of one plant interval."""

    state: tuple  # (i_a, i_b, i_c, ω_m, θ_m, i₀) at the end
    v_integral: tuple  # V·s, ∫ v_xN dt over the interval
    dc_charge: float  # A·s, ∫ i_dc dt: the charge drawn from the positive rail
    conduction_loss: float  # J, lost in the inverter's conducting switches and diodes
    duration: float  # s, the interval advanced: the whole one asked for, or up to its first
    # diode block (stop_at_block)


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
def plant_outputs(state, legs, plant: PlantParams, v_dc: float, open_phases):
    """What the plant shows at an instant: torque (N·m), terminal voltages and EMFs (V)."""
    shapes, emf = phase_emf(plant, state[3], state[4])
    currents = (state[0], state[1], state[2])
    theta_e = plant.motor.pole_pairs * state[4]
    v_term, _, _ = terminal_voltages(
        legs, currents, _with_motional(emf, currents, theta_e, plant, state[3]), v_dc,
        plant.diode_drop, open_phases, phase_inductances(currents, theta_e, plant),
        plant.motor.resistance, plant.on_resistance)
    torque = (electromagnetic_torque(plant.motor.ke, shapes, currents)
              + saturation_torque(currents, theta_e, plant)
              + ring_torque(plant.winding, plant.motor, state[4], state[5]))
    return torque, v_term, emf


@njit(cache=True)
def _with_motional(emf, currents, theta_e: float, plant: PlantParams, omega_m: float):
    """The magnet's EMFs plus the saturation's motional ones (:mod:`bldcsim.model.saturation`),
    the voltages the branches' currents meet besides their ``R`` and ``L``."""
    extra = motional_emfs(currents, theta_e, plant.motor.pole_pairs * omega_m, plant)
    return (emf[0] + extra[0], emf[1] + extra[1], emf[2] + extra[2])


@njit(cache=True)
def time_to_next_corner(plant: PlantParams, omega_m: float, theta_m: float) -> float:
    """Time (s) until the rotor reaches the next corner of the EMF shapes at speed ``omega_m``."""
    speed_e = plant.motor.pole_pairs * abs(omega_m)
    if speed_e == 0.0:
        return math.inf
    return angle_to_next_corner(plant.motor.pole_pairs * theta_m, omega_m >= 0.0,
                                plant.motor.shape_kind, plant.motor.half_ramp_rad) / speed_e


@njit(cache=True)
def plant_interval(state, legs, plant: PlantParams, torque_load: float, duration: float,
                   v_dc: float, open_phases, stop_at_block: bool = False) -> Interval:
    """Advance the plant over an interval under fixed leg commands.

    The interval is cut at its events: a freewheeling (diode) current that reaches zero (the
    diode blocks there, and the phase floats after it) and a corner of the EMF shapes. Over
    each piece the EMFs are taken at the piece's middle angle: between corners they are linear
    in time, so this is their exact mean, and the R–L response to it is exact to second
    order in the piece (error ``≈ ė·R·τ³/(12·L_s²)``). A conducting switch's drop
    ``R_on·i`` is held at the piece's start current: first order in the piece
    (``≈ R_on·(di/dt)·τ²/(2·L_s)`` of current). The shaft takes the torque at the
    middle angle of the piece's exact mean R–L currents (the mean of the ends misses it by
    ``≈ (R·τ/L)²/12`` of the current's swing, about 3 % over a piece of ``0.74·L/R``, the
    off-time of a fast motor's PWM period). A diode's zero time is found with the drives of
    the piece up to it, evaluated again at that shorter piece's middle.

    Parameters
    ----------
    state : tuple
        ``(i_a, i_b, i_c, ω_m, θ_m, i₀)`` in A, rad/s, rad, A.
    legs : 3-tuple of int
        Leg commands held over the interval.
    plant : PlantParams
    torque_load : float
        Load torque over the interval, N·m.
    duration : float
        The interval, s.
    v_dc : float
        DC-link voltage over the interval, V.
    open_phases : 3-tuple of bool
        Broken phase leads (an injected fault), whose current is zero.
    stop_at_block : bool
        End the interval where a diode first blocks (``Interval.duration`` says where): what
        the terminals show changes there, which a front end reading them within the period
        (the comparator's) must see.
    """
    i_a, i_b, i_c, omega, theta, i_0 = state
    r = plant.motor.resistance
    l_s = plant.motor.inductance_s
    remaining = duration
    s_a = s_b = s_c = 0.0
    charge = loss = 0.0
    for _ in range(MAX_EVENTS_PER_INTERVAL + 1):
        currents = (i_a, i_b, i_c)
        inductances = phase_inductances(currents, plant.motor.pole_pairs * theta, plant)
        bound = min(remaining, time_to_next_corner(plant, omega, theta))
        tau = bound
        blocked = -1
        for attempt in range(2):
            middle = theta + 0.5 * tau * omega
            shapes, emf = phase_emf(plant, omega, middle)
            emf = _with_motional(emf, currents, plant.motor.pole_pairs * middle, plant, omega)
            v_term, v_n, floating = terminal_voltages(legs, currents, emf, v_dc,
                                                      plant.diode_drop, open_phases,
                                                      inductances, r, plant.on_resistance)
            u_a = 0.0 if floating[0] else v_term[0] - v_n - emf[0]
            u_b = 0.0 if floating[1] else v_term[1] - v_n - emf[1]
            u_c = 0.0 if floating[2] else v_term[2] - v_n - emf[2]
            # The earliest zero crossing of a freewheeling (diode) current ends this piece.
            earliest = math.inf
            phase = -1
            for x in range(3):
                t_zero = _diode_zero_time(legs[x], currents[x], (u_a, u_b, u_c)[x], r,
                                          inductances[x])
                if t_zero < earliest:
                    earliest = t_zero
                    phase = x
            if attempt == 0:
                if earliest >= tau:
                    break  # no diode blocks within the piece: its drives stand
                tau, blocked = earliest, phase
            elif earliest < bound:  # the zero again, with the drives of the shorter piece
                tau, blocked = earliest, phase
            else:  # (it moved past the piece's end: no diode blocks within it)
                tau, blocked = bound, -1
        l_a, l_b, l_c = inductances
        if l_a == l_s and l_b == l_s and l_c == l_s:
            d_a = d_b = d_c = math.exp(-r * tau / l_s)
        else:
            d_a, d_b, d_c = (math.exp(-r * tau / l_a), math.exp(-r * tau / l_b),
                             math.exp(-r * tau / l_c))
            u_a, u_b, u_c = _balanced_drives(currents, (u_a, u_b, u_c), (d_a, d_b, d_c),
                                             floating, r)
        charge += tau * (_upper_rail_mean(legs[0], i_a, u_a, r, d_a, tau, l_a)
                         + _upper_rail_mean(legs[1], i_b, u_b, r, d_b, tau, l_b)
                         + _upper_rail_mean(legs[2], i_c, u_c, r, d_c, tau, l_c))
        e_a, e_b, e_c = (_exact_rl(i_a, u_a, r, d_a), _exact_rl(i_b, u_b, r, d_b),
                         _exact_rl(i_c, u_c, r, d_c))
        if blocked >= 0:
            e_a, e_b, e_c = _block_phase(e_a, e_b, e_c, blocked, floating)
        loss += tau * (
            conduction_loss(legs[0], i_a, e_a, plant.diode_drop, plant.on_resistance)
            + conduction_loss(legs[1], i_b, e_b, plant.diode_drop, plant.on_resistance)
            + conduction_loss(legs[2], i_c, e_c, plant.diode_drop, plant.on_resistance))
        means = (_rl_mean(i_a, e_a, u_a, r, d_a, tau, l_a),
                 _rl_mean(i_b, e_b, u_b, r, d_b, tau, l_b),
                 _rl_mean(i_c, e_c, u_c, r, d_c, tau, l_c))
        torque = (electromagnetic_torque(plant.motor.ke, shapes, means)
                  + saturation_torque(means, plant.motor.pole_pairs * middle, plant))
        i_0, ring = ring_step(plant.winding, plant.motor, i_0, middle, omega, tau)
        torque += ring
        i_a, i_b, i_c = e_a, e_b, e_c
        theta, omega = _turn(plant, theta, omega, torque - torque_load, tau)
        s_a += v_term[0] * tau
        s_b += v_term[1] * tau
        s_c += v_term[2] * tau
        remaining -= tau
        if remaining <= 1e-12 * duration:
            break
        if stop_at_block and blocked >= 0:
            return Interval((i_a, i_b, i_c, omega, theta, i_0), (s_a, s_b, s_c), charge, loss,
                            duration - remaining)
    if remaining > 1e-12 * duration:
        # More events than allowed (diode currents ending one after another at the interval's
        # end): the rest of it passes with the currents held where the last event left them,
        # so that the interval still covers its whole length.
        held = (electromagnetic_torque(plant.motor.ke, shapes, (i_a, i_b, i_c))
                + saturation_torque((i_a, i_b, i_c), plant.motor.pole_pairs * theta, plant)
                + ring_torque(plant.winding, plant.motor, theta, i_0))
        theta, omega = _turn(plant, theta, omega, held - torque_load, remaining)
        charge += remaining * (_upper_rail_current(legs[0], i_a) + _upper_rail_current(legs[1], i_b)
                               + _upper_rail_current(legs[2], i_c))
        loss += remaining * (
            conduction_loss(legs[0], i_a, i_a, plant.diode_drop, plant.on_resistance)
            + conduction_loss(legs[1], i_b, i_b, plant.diode_drop, plant.on_resistance)
            + conduction_loss(legs[2], i_c, i_c, plant.diode_drop, plant.on_resistance))
        s_a += v_term[0] * remaining
        s_b += v_term[1] * remaining
        s_c += v_term[2] * remaining
    return Interval((i_a, i_b, i_c, omega, theta, i_0), (s_a, s_b, s_c), charge, loss,
                    duration)


@njit(cache=True)
def _turn(plant: PlantParams, theta: float, omega: float, drive: float, tau: float
          ) -> tuple[float, float]:
    """The rotor's angle (wrapped to [0, 2π)) and speed after ``tau`` (s) under
    ``drive = Te − T_L`` (N·m); a locked shaft keeps its speed (zero).

    The angle is wrapped at every step, so its precision does not fall as the rotor turns: the
    electrical angle ``p·θ_m`` of an unwrapped angle past 2^14 rad carries rounding errors
    larger than the tolerance of :func:`bldcsim.emf_shapes.angle_to_next_corner`, whose
    corners then came one after another a rounding error apart until an interval ran out of
    events. ``p`` is whole, so a mechanical turn is a whole number of electrical turns.
    """
    if plant.shaft_locked:
        return wrap_angle(theta + tau * omega), omega
    m = plant.motor
    angle, omega = shaft_motion(omega, drive, tau, m.inertia, m.damping, m.friction_torque)
    return wrap_angle(theta + angle), omega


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
    return _rl_mean(current, current, drive, r, decay, tau, l_s)


@njit(cache=True)
def _rl_mean(current: float, end: float, drive: float, r: float, decay: float, tau: float,
             l_s: float) -> float:
    """A phase's exact mean current over an interval under a held branch voltage ``drive``,
    ``u/R + (i − u/R)·(1 − decay)·L_s/(R·τ)``, A (a floating phase's: 0); the mean of
    ``current`` and ``end`` (the interval's end) where the interval is too short for the
    formula's division."""
    if r * tau < 1e-9 * l_s:
        return 0.5 * (current + end)
    settled = drive / r
    return settled + (current - settled) * (1.0 - decay) * l_s / (r * tau)


@njit(cache=True)
def _exact_rl(current: float, drive: float, r: float, decay: float) -> float:
    """Exact R–L response to a held branch voltage ``drive`` over one interval."""
    return current * decay + drive / r * (1.0 - decay)


@njit(cache=True)
def open_phase_currents(state, open_phases):
    """The plant state with the current of every broken phase lead set to zero (Σ i = 0)."""
    i_a, i_b, i_c, omega, theta, i_0 = state
    for x in range(3):
        if open_phases[x]:
            i_a, i_b, i_c = _block_phase(i_a, i_b, i_c, x, open_phases)
    return (i_a, i_b, i_c, omega, theta, i_0)


@njit(cache=True)
def _block_phase(i_a: float, i_b: float, i_c: float, blocked: int, floating):
    """Zero the blocked phase's current and share the residue between the other two so that
    Σ i = 0; if one of them floats, the last one is alone and carries none either."""
    if blocked == 0:
        if floating[1] or floating[2]:
            return 0.0, 0.0, 0.0
        half = 0.5 * (i_b - i_c)
        return 0.0, half, -half
    if blocked == 1:
        if floating[0] or floating[2]:
            return 0.0, 0.0, 0.0
        half = 0.5 * (i_c - i_a)
        return -half, 0.0, half
    if floating[0] or floating[1]:
        return 0.0, 0.0, 0.0
    half = 0.5 * (i_a - i_b)
    return half, -half, 0.0
