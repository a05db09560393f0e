"""The kinds of load torque (``[load] kind``), each a module of this package.

Importing the package registers the kinds bldcsim ships, in the order of their codes. Adding a
kind is a module here that registers a :class:`~bldcsim.loads.kind.LoadKind`, and its import
below.
"""

from bldcsim.loads import clock, fan, locked, speed_table  # noqa: F401  the shipped kinds
from bldcsim.loads.dispatch import load_torque
from bldcsim.loads.kind import LoadKind, code, find, kinds, names, register
from bldcsim.loads.record import load_params

__all__ = ["LoadKind", "code", "find", "kinds", "load_params", "load_torque", "names",
           "register"]
