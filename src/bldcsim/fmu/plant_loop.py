"""The plant alone advanced under given leg states: the plant FMU's compiled step.

The engine's plant intervals without the controller, the sensors and the recorder: over a
communication step the legs and the load torque are held, the plant
(:func:`bldcsim.model.machine.plant_interval`) is advanced in pieces of at most ``longest``
seconds (the scenario's plant step), the injected plant faults (open switches, broken phases,
a sagging supply) taken at the start of each piece, and the DC link after each one
(:func:`bldcsim.model.dc_link.dc_link_step`).
"""

import numpy as np
from numba import njit

from bldcsim.model.dc_link import dc_link_step
from bldcsim.model.faults import FaultParams, active_faults, faulty_legs, supply_voltage
from bldcsim.model.machine import open_phase_currents, plant_interval, plant_outputs
from bldcsim.params import PlantParams

# Layout of the plant FMU's outputs array.
OUT_CURRENTS, OUT_TERMINALS, OUT_TORQUE, OUT_SIZE = 0, 3, 6, 7
TIME_TOLERANCE = 1e-9  # share of a piece within which the step's end is reached


@njit(cache=True)
def advance_plant(plant_state: np.ndarray, dc_link: np.ndarray, legs: np.ndarray,
                  torque_load: float, t_start: float, duration: float, longest: float,
                  plant: PlantParams, faults: FaultParams, out: np.ndarray) -> None:
    """Advance the plant from ``t_start`` over ``duration`` (s) under the leg states ``legs``
    (int64, +1 upper on, −1 lower on, 0 both off) and the load torque ``torque_load`` (N·m).

    ``plant_state`` (``i_a, i_b, i_c, ω_m, θ_m, i₀``) and ``dc_link`` (link voltage, V;
    chopper conducting 1 or 0) are advanced in place; ``out`` receives the currents (A), the
    terminal voltages to the negative rail (V) and the electromagnetic torque (N·m) at the end.
    """
    p = plant_state
    state = (p[0], p[1], p[2], p[3], p[4], p[5])
    v_dc, brake_on = dc_link[0], dc_link[1] > 0.5
    t = 0.0
    tolerance = TIME_TOLERANCE * longest
    while t < duration - tolerance:
        tau = min(longest, duration - t)
        active = active_faults(t_start + t, faults)
        applied = faulty_legs(legs, active)
        state = open_phase_currents(state, active.phase_open)
        step = plant_interval(state, applied, plant, torque_load, tau, v_dc, active.phase_open,
                              False)
        state = step.state
        v_dc, brake_on = dc_link_step(v_dc, brake_on, step.dc_charge / tau,
                                      supply_voltage(t_start + t, plant.dc_voltage, faults),
                                      plant, tau)
        t += tau
    active = active_faults(t_start + duration, faults)
    torque, v_terminals, _ = plant_outputs(state, faulty_legs(legs, active), plant, v_dc,
                                           active.phase_open)
    for j in range(6):
        p[j] = state[j]
    dc_link[0] = v_dc
    dc_link[1] = 1.0 if brake_on else 0.0
    for j in range(3):
        out[OUT_CURRENTS + j] = state[j]
        out[OUT_TERMINALS + j] = v_terminals[j]
    out[OUT_TORQUE] = torque
