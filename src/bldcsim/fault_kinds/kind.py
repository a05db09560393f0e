"""A kind of injected fault (``[[faults]] kind``) and the registry of the kinds.

A kind is one module of :mod:`bldcsim.fault_kinds`: the fields of a ``[[faults]]`` entry it
takes besides ``kind`` and ``time`` and how it writes the entry into the loop's fault record
(:class:`bldcsim.model.faults.FaultParams`: per switch, phase and sensor, the time each fault
acts from and its value; the supply's sag). The record's channels are what the plant and the
sensors obey; a kind is any combination of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bldcsim.registry import Registry

PHASES = {"a": 0, "b": 1, "c": 2}
"""A phase's (or leg's) letter to its index in the fault record."""


@dataclass(frozen=True)
class FaultKind:
    """One kind of injected fault.

    Attributes
    ----------
    name : str
        Its value of ``kind``.
    description : str
        What happens from its ``time`` on (for the docs' table and the settings reference).
    fields : tuple of str
        The fields of ``[[faults]]`` it needs besides ``kind`` and ``time``; it takes no other.
    write : callable
        ``write(fault, record) -> record``: the validated entry ``fault`` written into the fault
        record. The entries are written in the order of their times, so a kind keeps an
        earlier entry where a later one would act on the same switch, phase or sensor.
    """

    name: str
    description: str
    fields: tuple[str, ...]
    write: Callable[[Any, Any], Any]


KINDS: Registry[FaultKind] = Registry("fault kind", "bldcsim.fault_kinds",
                                      lambda kind: getattr(kind.write, "__module__", ""))
"""The fault kinds, by their name."""

register, names, find, kinds = KINDS.register, KINDS.names, KINDS.find, KINDS.kinds
