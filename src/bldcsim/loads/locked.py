"""A brake that holds the rotor at standstill (the stall test): the plant's locked shaft, with
no load torque of its own."""

from numba import njit

from bldcsim.loads.kind import LoadKind, register


@njit(cache=True)
def braked_torque(t, omega_m, load, own):
    """None: the brake holds the shaft in the plant."""
    return 0.0


LOCKED = register(LoadKind("locked", "a brake holds the rotor at standstill (the stall test)",
                           braked_torque, locks_shaft=True))
