"""A kind of load torque (``[load] kind``) and the registry of the kinds.

A kind is one module of :mod:`bldcsim.loads`: its compiled torque, what it means for the
settings (whether it locks the shaft, when it changes, what a valid one needs) and, if it takes
settings of its own beyond the ``[load]`` fields every kind shares, their model, mounted at
``[load.<name>]``, and the record its torque reads them from. The kind's code in the loop's
record (``LoadParams.kind``) is its place in the registry.

The kinds are registered inside the package only: the compiled loop is cached on disk with the
kinds registered when it was compiled, and a kind registered by another module in one process
only would be missing from that code in the next.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from bldcsim.registry import Registry


def no_changes(load: Any) -> list[tuple[float, float]]:
    """A load that never changes by itself (it may still depend on the speed)."""
    return []


def no_step(load: Any) -> float | None:
    """A load without a step instant."""
    return None


def no_problem(load: Any) -> str | None:
    """Every value of the shared ``[load]`` fields is valid for the kind."""
    return None


@dataclass(frozen=True)
class LoadKind:
    """One kind of load torque.

    Attributes
    ----------
    name : str
        Its value of ``[load] kind``.
    description : str
        What it is, for the settings reference (one phrase).
    torque : compiled function
        ``torque(t, omega_m, load, own) -> N·m`` at time ``t`` (s) and shaft speed ``omega_m``
        (mechanical rad/s), from the loop's :class:`~bldcsim.params.LoadParams` ``load`` and
        the kind's own record ``own`` (``load.own``); positive brakes forward rotation.
    settings : pydantic model, optional
        The settings of its own, at ``[load.<name>]``.
    record : NamedTuple class, optional
        The record of those settings the torque reads, built by ``own``.
    own : callable, optional
        ``own(settings) -> record`` from the validated ``[load.<name>]``.
    locks_shaft : bool
        A brake holds the rotor at standstill (the plant's locked shaft).
    opposes_motion : bool
        A drag that takes its sign from the motion (a fan's): a reversed run keeps its torque.
    uses_table : bool
        It reads ``table_time`` / ``table_torque``.
    changes : callable
        ``changes(load) -> [(start, end), …]``: the intervals (s) in which it changes by itself,
        from the ``[load]`` section (``start == end`` for a step).
    step_time : callable
        ``step_time(load) -> s | None``: the instant of its step, if it has one.
    problem : callable
        ``problem(load) -> str | None``: what is wrong with the shared fields for this kind, as
        ``"load.field: …"``.
    """

    name: str
    description: str
    torque: Callable[..., float]
    settings: type[BaseModel] | None = None
    record: type | None = None
    own: Callable[[Any], Any] | None = None
    locks_shaft: bool = False
    opposes_motion: bool = False
    uses_table: bool = False
    changes: Callable[[Any], list[tuple[float, float]]] = no_changes
    step_time: Callable[[Any], float | None] = no_step
    problem: Callable[[Any], str | None] = no_problem


KINDS: Registry[LoadKind] = Registry("load kind", "bldcsim.loads",
                                     lambda kind: getattr(kind.torque, "__module__", ""))
"""The load kinds, by their name and their code."""


def register(kind: LoadKind) -> LoadKind:
    """Add a kind (from a module of :mod:`bldcsim.loads`); its code is its place.

    Raises
    ------
    ValueError
        For a second kind of the same name, a module outside :mod:`bldcsim.loads`, or settings
        without their record and its builder.
    """
    if (kind.settings is None) != (kind.record is None) or (kind.record is None) != (
            kind.own is None):
        raise ValueError(f"load kind {kind.name!r}: its settings, its record and `own` go "
                         "together")
    return KINDS.register(kind)


names, find, code, kinds = KINDS.names, KINDS.find, KINDS.code, KINDS.kinds
