"""FMI 2 co-simulation FMUs of bldcsim drives (pythonfmu): :func:`export_fmu` writes a
scenario's whole drive (:mod:`bldcsim.fmu.drive_slave`) or its plant alone
(:mod:`bldcsim.fmu.plant_slave`)."""

from bldcsim.fmu.export import export_fmu

__all__ = ["export_fmu"]
