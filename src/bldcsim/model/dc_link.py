"""The DC link: a capacitor fed by the supply, drained by the inverter and a brake chopper.

``C·dv/dt = i_supply − i_dc − i_brake`` (Theory, "The DC link"), with
``i_supply = (V_s − v)/R_s``, or
only its positive part when the supply cannot sink current (a diode rectifier, a battery's
protection), ``i_dc`` the current the inverter draws from the positive rail and
``i_brake = v/R_brake`` while the chopper conducts: it switches on above ``brake_voltage`` and
off again :data:`BRAKE_HYSTERESIS` below it. Without a capacitance the link is stiff: ``v = V_s``.

A bench supply that cannot take current back may still absorb a little above its set voltage
(its output stage's own load): ``i_supply = −min((v − V_s)/R_sink, I_sink_max)`` for
``v > V_s``, with the sink's resistance and greatest current.

Over one plant interval ``i_dc`` is held (its mean over the interval) and which of the supply,
its sink (linear, or at its greatest current) and the chopper conduct is decided at its start;
the remaining linear equation is integrated exactly.
"""

import math

from numba import njit

from bldcsim.params import PlantParams

BRAKE_HYSTERESIS = 0.02
"""The chopper turns off this share of ``brake_voltage`` below it."""


@njit(cache=True)
def dc_link_step(v_dc: float, brake_on: bool, i_dc: float, supply_voltage: float,
                 plant: PlantParams, h: float) -> tuple[float, bool]:
    """The link voltage after a plant interval ``h`` (s) and whether the chopper conducts.

    Parameters
    ----------
    v_dc : float
        Link voltage at the start, V.
    brake_on : bool
        Whether the chopper conducted in the last interval.
    i_dc : float
        Mean current drawn by the inverter from the positive rail over the interval, A.
    supply_voltage : float
        The supply's voltage V_s, V.
    plant : PlantParams
    h : float
    """
    if plant.dc_capacitance <= 0.0:
        return supply_voltage, False
    if plant.brake_conductance > 0.0:
        if v_dc > plant.brake_voltage:
            brake_on = True
        elif v_dc < (1.0 - BRAKE_HYSTERESIS) * plant.brake_voltage:
            brake_on = False
    supplying = plant.supply_sinks_current or v_dc < supply_voltage
    g_supply = plant.supply_conductance if supplying else 0.0
    g_brake = plant.brake_conductance if brake_on else 0.0
    source = g_supply * supply_voltage - i_dc
    if not supplying and plant.sink_conductance > 0.0:
        if (v_dc - supply_voltage) * plant.sink_conductance < plant.sink_current_max:
            g_supply = plant.sink_conductance
            source += g_supply * supply_voltage
        else:
            source -= plant.sink_current_max
    conductance = g_supply + g_brake
    if conductance <= 0.0:
        return v_dc + h * source / plant.dc_capacitance, brake_on
    settled = source / conductance
    decay = math.exp(-conductance * h / plant.dc_capacitance)
    return settled + (v_dc - settled) * decay, brake_on
