"""What every controller part in C shares: its library from ``[control.c]`` and its state after
``bldcsim_init`` (the speed law :mod:`bldcsim.control.c_speed_law`, the commutation stage
:mod:`bldcsim.control.c_commutation`).

A part's state is one float64 array: the slots of its inputs and outputs, then the
controller's opaque state (``bldcsim_state_size()`` bytes, from ``state_slot`` on, 16-byte
aligned). ``bldcsim_init`` runs once, when the drive is built, on a zeroed state; each run
starts from a copy of the state it left.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bldcsim.c.library import Library, compile_source, load
from bldcsim.config import ConfigError, MotorSettings, Settings
from bldcsim.control.motor_model import pair_torque_constant

SLOT_BYTES = 8

_OPEN: dict[tuple[Path, tuple[str, ...]], Library] = {}
"""The libraries opened in this process, kept open while their addresses may be called."""


def open_library(settings: Settings, chooser: str, what: str,
                 entry_points: tuple[str, ...]) -> Library:
    """The library from ``control.c``, compiled from ``source`` or as built, checked for the
    ``entry_points`` of the part ``what`` that the setting ``chooser`` asks for.

    Raises
    ------
    ConfigError
        If neither or both of ``source`` and ``library`` are given, or the library cannot be
        compiled, opened or checked.
    """
    try:
        import cffi  # noqa: F401 - the interface's, checked here to name the setting
    except ImportError:
        raise ConfigError(f"{chooser}: 'c' needs cffi (pip install 'bldcsim[c]')") from None
    c = settings.control.c
    if (c.source is None) == (c.library is None):
        raise ConfigError(f"control.c.source: {chooser} = 'c' needs the C file of the {what} "
                          f"in control.c.source or a built library in control.c.library (one "
                          f"of them)")
    if c.source is not None:
        path, setting = compile_source(Path(c.source), c.compiler, list(c.flags)), \
            "control.c.source"
    else:
        path, setting = Path(c.library), "control.c.library"
        if not path.is_file():
            raise ConfigError(f"control.c.library: {path} not found")
    key = (path.resolve(), entry_points)
    if key not in _OPEN:
        _OPEN[key] = load(key[0], setting, entry_points, what)
    return _OPEN[key]


def initialised_state(library: Library, settings: Settings, nominal: MotorSettings,
                      state_slot: int, what: str) -> np.ndarray:
    """A state of ``state_slot`` slots then the controller's own, after its ``bldcsim_init``
    on the controller's motor model and ``control.c.parameters``; read-only (each run copies
    it).

    Raises
    ------
    ConfigError
        If ``bldcsim_init`` refuses the parameters.
    """
    ffi, lib = library.ffi, library.lib
    state_bytes = int(lib.bldcsim_state_size())
    state = np.zeros(state_slot + -(-state_bytes // SLOT_BYTES))
    c = settings.control
    parameters = ffi.new("double[]", max(len(c.c.parameters), 1))
    for k, value in enumerate(c.c.parameters):
        parameters[k] = value
    config = ffi.new("bldcsim_config *", {
        "speed_period_s": c.speed_period, "control_period_s": c.control_period,
        "inertia_kg_m2": nominal.inertia, "damping_nm_s": nominal.damping,
        "ke_v_s": nominal.ke, "resistance_ohm": nominal.resistance,
        "pair_torque_constant_nm_a": pair_torque_constant(nominal),
        "inductance_h": nominal.inductance, "pole_pairs": nominal.poles / 2,
        "torque_limit_nm": c.torque_limit, "dc_voltage_v": settings.inverter.dc_voltage,
        "parameters": parameters, "parameter_count": len(c.c.parameters)})
    own_state = ffi.cast("void *", state.ctypes.data + state_slot * SLOT_BYTES)
    status = int(lib.bldcsim_init(own_state, config))
    if status != 0:
        raise ConfigError(f"control.c.parameters: the {what}'s bldcsim_init refused "
                          f"{list(c.c.parameters)} (it returned {status})")
    state.flags.writeable = False
    return state
