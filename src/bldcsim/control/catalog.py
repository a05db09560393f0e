"""The parts bldcsim ships: importing this module registers them (:mod:`bldcsim.control.parts`)."""

from bldcsim.control import dtc, mmras, position, six_step, smo_source, speed_pi  # noqa: F401
