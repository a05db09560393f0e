"""Saturation of the plant's phase inductance (``[motor.saturation]``).

Only the plant saturates; the controller's model keeps ``L0 = L − M``. Each law is an
incremental inductance per phase, ``dψ_x = L_x·di_x + (∂ψ_x/∂θ_e)·dθ_e``.

``kind = "current"`` (:data:`SATURATION_CURRENT`): the phase's own current alone, ::

    L_x(i) = L0                                   for |i| <= I_s
    L_x(i) = L0 − (L0 − L_sat)·(|i| − I_s)/I_s    for I_s < |i| < 2·I_s
    L_x(i) = L_sat                                for |i| >= 2·I_s

with ``I_s`` the knee and ``L_sat`` the saturated inductance. The flux ``ψ(i) = ∫ L_x di`` is
continuous and monotonic; the energy stored in a phase is ``W(i) = ∫₀^|i| x·L_x(x) dx``.

``kind = "magnet"`` (:data:`SATURATION_MAGNET`): the phase's current and the rotor's angle. The
magnet's flux runs through the phase's iron as ``c_x(θ_e) = −cos(θ_e − φ_x)`` (the fundamental
of its linkage with phase x, ``φ = 0, +2π/3, −2π/3``: the linkage whose derivative is the EMF
shape ``f_x``). A current whose field adds to the magnet's (``i·c_x > 0``) drives the iron
further into saturation and sees less inductance; one that opposes it sees more::

    L_x(i, θ_e) = L0·(1 − δ·c_x(θ_e)·g(i/I_k)),   g(u) = u/√(1 + u²)

with ``δ`` the swing (``inductance_swing``, below 1) and ``I_k`` the current scale
(``knee_current``). The current's own linkage is its integral,
``ψ_x = L0·i − L0·δ·I_k·c_x·G(u)`` with ``G(u) = √(1 + u²) − 1``, and its co-energy
``W'_x = ½·L0·i² − L0·δ·I_k²·c_x·H(u)`` with ``H(u) = ∫₀^u G = ½·(u·√(1 + u²) + asinh u) − u``.
The angle dependence brings two terms that close the energy balance (``i·dψ/dt = dW/dt + T·ω``):

- a motional EMF ``e'_x = ω_e·∂ψ_x/∂θ_e = −ω_e·L0·δ·I_k·G(u)·sin(θ_e − φ_x)``
  (:func:`motional_emfs`), zero at zero current (a floating phase shows the magnet's EMF alone);
- a torque ``T = ∂W'/∂θ_m = −p·L0·δ·I_k²·Σ_x H(u_x)·sin(θ_e − φ_x)`` (:func:`saturation_torque`).

The field energy of a phase is ``W_x = i·ψ_x − W'_x``. To measure ``δ`` and ``I_k``: hold the
rotor with phase A's axis on the magnet's (θ_e = π, where phase A's EMF crosses zero
falling) and measure the inductance A to B∥C at a test current ``I_t`` in both directions,
``L₊`` and ``L₋``; then ``δ·g(I_t/I_k) = (L₋ − L₊)/(L₋ + L₊)``, and two test currents give
both (Theory, "Inductance saturation").
"""

import math

from numba import njit

from bldcsim.params import PlantParams

SATURATION_NONE = 0
SATURATION_CURRENT = 1
SATURATION_MAGNET = 2
SATURATION_KINDS = {"none": SATURATION_NONE, "current": SATURATION_CURRENT,
                    "magnet": SATURATION_MAGNET}
PHASE_AXES_RAD = (0.0, 2.0 * math.pi / 3.0, -2.0 * math.pi / 3.0)


@njit(cache=True)
def phase_inductance(current: float, plant: PlantParams) -> float:
    """Incremental phase inductance ``L_x(i)`` of the current law, H (``L0`` for any other
    kind)."""
    if plant.saturation_kind != SATURATION_CURRENT:
        return plant.motor.inductance_s
    excess = abs(current) - plant.knee_current
    if excess <= 0.0:
        return plant.motor.inductance_s
    if excess >= plant.knee_current:
        return plant.saturated_inductance
    drop = plant.motor.inductance_s - plant.saturated_inductance
    return plant.motor.inductance_s - drop * excess / plant.knee_current


@njit(cache=True)
def magnet_inductance(current: float, theta_e: float, axis: float, plant: PlantParams
                      ) -> float:
    """Incremental inductance ``L0·(1 − δ·c(θ_e)·g(i/I_k))`` of a phase on ``axis``, H."""
    u = current / plant.knee_current
    c = -math.cos(theta_e - axis)
    return plant.motor.inductance_s * (1.0 - plant.inductance_swing * c * u
                                       / math.sqrt(1.0 + u * u))


@njit(cache=True)
def phase_inductances(currents, theta_e: float, plant: PlantParams):
    """The three phases' incremental inductances as a 3-tuple, H."""
    if plant.saturation_kind == SATURATION_MAGNET:
        return (magnet_inductance(currents[0], theta_e, PHASE_AXES_RAD[0], plant),
                magnet_inductance(currents[1], theta_e, PHASE_AXES_RAD[1], plant),
                magnet_inductance(currents[2], theta_e, PHASE_AXES_RAD[2], plant))
    return (phase_inductance(currents[0], plant), phase_inductance(currents[1], plant),
            phase_inductance(currents[2], plant))


@njit(cache=True)
def _linkage_slope(current: float, theta_e: float, axis: float, plant: PlantParams) -> float:
    """``∂ψ_x/∂θ_e = −L0·δ·I_k·G(u)·sin(θ_e − φ_x)`` of the magnet law, V·s/rad."""
    u = current / plant.knee_current
    grow = math.sqrt(1.0 + u * u) - 1.0
    return (-plant.motor.inductance_s * plant.inductance_swing * plant.knee_current * grow
            * math.sin(theta_e - axis))


@njit(cache=True)
def motional_emfs(currents, theta_e: float, speed_e: float, plant: PlantParams):
    """The magnet law's motional EMFs ``e'_x = ω_e·∂ψ_x/∂θ_e`` as a 3-tuple, V (zeros for the
    other kinds)."""
    if plant.saturation_kind != SATURATION_MAGNET:
        return (0.0, 0.0, 0.0)
    return (speed_e * _linkage_slope(currents[0], theta_e, PHASE_AXES_RAD[0], plant),
            speed_e * _linkage_slope(currents[1], theta_e, PHASE_AXES_RAD[1], plant),
            speed_e * _linkage_slope(currents[2], theta_e, PHASE_AXES_RAD[2], plant))


@njit(cache=True)
def _coenergy_integral(u: float) -> float:
    """``H(u) = ∫₀^u (√(1 + v²) − 1) dv``."""
    root = math.sqrt(1.0 + u * u)
    return 0.5 * (u * root + math.asinh(u)) - u


@njit(cache=True)
def saturation_torque(currents, theta_e: float, plant: PlantParams) -> float:
    """The magnet law's torque ``∂W'/∂θ_m``, N·m (0 for the other kinds)."""
    if plant.saturation_kind != SATURATION_MAGNET:
        return 0.0
    total = 0.0
    for x in range(3):
        total += (_coenergy_integral(currents[x] / plant.knee_current)
                  * math.sin(theta_e - PHASE_AXES_RAD[x]))
    return (-plant.motor.pole_pairs * plant.motor.inductance_s * plant.inductance_swing
            * plant.knee_current ** 2 * total)
