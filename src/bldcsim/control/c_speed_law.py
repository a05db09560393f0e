"""Speed law ``"c"``: a speed law written in C, called from the compiled loop.

``control.speed_controller = "c"`` takes the speed law from a shared library that defines the
entry points of ``bldcsim/include/bldcsim_controller.h`` (:mod:`bldcsim.c.library`): from
``control.c.source``, compiled with the system C compiler and cached by content, or from
``control.c.library`` as built. At each speed-loop instant the loop writes the inputs the
compiled PI gets (:class:`bldcsim.control.external.SpeedLawInputs`, as the header's
``bldcsim_speed_law_inputs``) into the part's state array and calls
``bldcsim_speed_law_step`` by its address, with no Python in between; its torque reference is
held within the range the commutation stage can produce.

The part's state is one float64 array: the inputs' slots, the output's slot, then the
controller's opaque state (:mod:`bldcsim.c.parts`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.c.calls import call_reset, call_step
from bldcsim.c.library import SPEED_LAW_ENTRY_POINTS, SPEED_LAW_SETTLING_TIME, interface
from bldcsim.c.parts import SLOT_BYTES, initialised_state, open_library
from bldcsim.config import ConfigError, CSettings, MotorSettings, Settings
from bldcsim.control.parts import Part, register

INPUTS_SLOT = 0  # bldcsim_speed_law_inputs: 8 doubles
INPUT_COUNT = 8
OUTPUTS_SLOT = 8  # bldcsim_speed_law_outputs: 1 double
STATE_SLOT = 10  # the controller's own state, 16-byte aligned
WHAT = "speed law"


class CLawParams(NamedTuple):
    """The entry points' addresses and the controller's state after ``bldcsim_init``."""

    step_address: int
    reset_address: int
    settling_address: int  # 0: the library states no settling time
    initial_state: np.ndarray  # float64, the slots above then the controller's state


def build_c_law(settings: Settings, nominal: MotorSettings) -> CLawParams:
    """Open the library, size its state and run its ``bldcsim_init`` on the controller's
    motor model and ``control.c.parameters``.

    Raises
    ------
    ConfigError
        If the library is refused (:func:`bldcsim.c.parts.open_library`) or its
        ``bldcsim_init`` fails.
    """
    library = open_library(settings, "control.speed_controller", WHAT, SPEED_LAW_ENTRY_POINTS)
    state = initialised_state(library, settings, nominal, STATE_SLOT, WHAT)
    settling = library.address(SPEED_LAW_SETTLING_TIME)
    if settling == 0 and settings.verdict.settling_time is None:
        raise ConfigError(f"verdict.settling_time: the C speed law defines no "
                          f"{SPEED_LAW_SETTLING_TIME}; give the time the verdict allows after "
                          "each change [s]")
    return CLawParams(library.address("bldcsim_speed_law_step"),
                      library.address("bldcsim_speed_law_reset"), settling, state)


def new_c_law_state(params: CLawParams, signals: np.ndarray) -> np.ndarray:
    """The state ``bldcsim_init`` left, copied for this run."""
    return params.initial_state.copy()


@njit(cache=True)
def c_law_step(params, state, speed_ref, speed_est, load_est, inertia, damping, torque_min,
               torque_max, period, signals) -> float:
    """The C speed law's torque reference, held within ``[torque_min, torque_max]``."""
    state[INPUTS_SLOT] = speed_ref
    state[INPUTS_SLOT + 1] = speed_est
    state[INPUTS_SLOT + 2] = 0.0 if math.isnan(load_est) else load_est
    state[INPUTS_SLOT + 3] = inertia
    state[INPUTS_SLOT + 4] = damping
    state[INPUTS_SLOT + 5] = torque_min
    state[INPUTS_SLOT + 6] = torque_max
    state[INPUTS_SLOT + 7] = period
    status = call_step(params.step_address, state, STATE_SLOT, INPUTS_SLOT, OUTPUTS_SLOT)
    if status != 0:
        raise ConfigError("control.c: the speed law's bldcsim_speed_law_step returned an "
                          "error (a code other than 0)")
    torque = state[OUTPUTS_SLOT]
    if not math.isfinite(torque):
        raise ConfigError("control.c: the speed law's bldcsim_speed_law_step gave a torque "
                          "reference that is not a finite number")
    return min(max(torque, torque_min), torque_max)


@njit(cache=True)
def c_law_reset(params, state, speed, signals) -> None:
    """``bldcsim_speed_law_reset`` on the speed the loop restarts on."""
    call_reset(params.reset_address, state, STATE_SLOT, speed)


def c_settling_time(params: CLawParams, inertia: float, damping: float,
                    tolerance_pct: float) -> float:
    """The library's ``bldcsim_speed_law_settling_time`` on its initialised state, s
    (``verdict.settling_time`` takes precedence).

    Raises
    ------
    ConfigError
        If the library defines none, or gives no positive finite time.
    """
    if params.settling_address == 0:
        raise ConfigError(f"verdict.settling_time: the C speed law defines no "
                          f"{SPEED_LAW_SETTLING_TIME}; give the allowance [s]")
    ffi = interface()
    function = ffi.cast("double (*)(const void *, double, double, double)",
                        params.settling_address)
    state = ffi.cast("const void *",
                     params.initial_state.ctypes.data + STATE_SLOT * SLOT_BYTES)
    seconds = float(function(state, inertia, damping, tolerance_pct))
    if not (math.isfinite(seconds) and seconds > 0.0):
        raise ConfigError(f"control.c: the speed law's {SPEED_LAW_SETTLING_TIME} gave "
                          f"{seconds} s, not a positive time")
    return seconds


C_LAW = register(Part(
    kind="speed_law", name="c", params_type=CLawParams, build=build_c_law,
    new_state=new_c_law_state, functions={"step": c_law_step, "reset": c_law_reset},
    settling_time=c_settling_time,
    settings=CSettings,
))
