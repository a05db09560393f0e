"""The kinds of injected fault (``[[faults]] kind``), each in a module of this package.

Importing the package registers the kinds bldcsim ships. Adding a kind is a module here that
registers a :class:`~bldcsim.fault_kinds.kind.FaultKind`, and its import below.
"""

from bldcsim.fault_kinds import inverter, sensors, supply  # noqa: F401  the shipped kinds
from bldcsim.fault_kinds.kind import FaultKind, find, kinds, names, register

__all__ = ["FaultKind", "find", "kinds", "names", "register"]
