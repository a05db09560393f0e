"""Saturation of the plant's phase inductance (``motor.saturation_current``,
``motor.saturated_inductance``).

The law, per phase and in the incremental sense ``dψ_x/dt = L_s(i_x)·di_x/dt``::

    L_s(i) = L0                                   for |i| <= I_s
    L_s(i) = L0 − (L0 − L_sat)·(|i| − I_s)/I_s    for I_s < |i| < 2·I_s
    L_s(i) = L_sat                                for |i| >= 2·I_s

with ``L0 = L − M`` the unsaturated inductance, ``I_s`` the knee and ``L_sat`` the saturated
inductance. The flux ``ψ(i) = ∫ L_s di`` is continuous and monotonic; the energy stored in a
phase is ``W(i) = ∫₀^|i| x·L_s(x) dx`` (the field energy ``∫ i dψ``). Without saturation
``I_s = ∞`` and ``L_s = L0`` everywhere. Only the plant saturates; the controller's model keeps
``L0``.
"""

from numba import njit

from bldcsim.params import PlantParams


@njit(cache=True)
def phase_inductance(current: float, plant: PlantParams) -> float:
    """Incremental phase inductance ``L_s(i)`` of the law above, H."""
    excess = abs(current) - plant.saturation_current
    if excess <= 0.0:
        return plant.motor.inductance_s
    if excess >= plant.saturation_current:
        return plant.saturated_inductance
    drop = plant.motor.inductance_s - plant.saturated_inductance
    return plant.motor.inductance_s - drop * excess / plant.saturation_current


@njit(cache=True)
def phase_inductances(currents, plant: PlantParams):
    """``L_s(i_x)`` of the three phases as a 3-tuple, H."""
    return (phase_inductance(currents[0], plant), phase_inductance(currents[1], plant),
            phase_inductance(currents[2], plant))
