"""The parts bldcsim ships: importing this module registers them (:mod:`bldcsim.control.parts`)."""

from bldcsim.control import (  # noqa: F401
    c_commutation,
    c_speed_law,
    comparator,
    dtc,
    esc,
    external,
    mmras,
    nominal_shaft,
    position,
    rls,
    six_step,
    smo_source,
    speed_pi,
    zero_crossing,
)
