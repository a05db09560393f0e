"""A registry of named kinds that the package ships, one module each (the load kinds, the fault
kinds): each kind registers itself from its module, and is found by its name or its code, its
place in the registry."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

Kind = TypeVar("Kind")


class Registry(Generic[Kind]):
    """The kinds of one sort, in the order of registration.

    Parameters
    ----------
    sort : str
        What the kinds are, for messages (``"load kind"``).
    package : str
        The package whose modules may register one (``"bldcsim.loads"``).
    module_of : callable
        The module a kind comes from (that of its compiled function, say).
    """

    def __init__(self, sort: str, package: str, module_of: Callable[[Kind], str]) -> None:
        self.sort, self.package, self._module_of = sort, package, module_of
        self._kinds: list[Kind] = []

    def register(self, kind: Kind) -> Kind:
        """Add ``kind``; its code is its place.

        Raises
        ------
        ValueError
            For a second kind of the same name or one from outside :attr:`package`.
        """
        name, module = _name(kind), self._module_of(kind)
        if not module.startswith(self.package + "."):
            raise ValueError(f"{self.sort} {name!r}: a {self.sort} is a module of "
                             f"{self.package} (this one is from {module!r})")
        if name in self.names():
            raise ValueError(f"{self.sort} {name!r}: registered twice")
        self._kinds.append(kind)
        return kind

    def names(self) -> tuple[str, ...]:
        """Every kind's name, in the order of their codes."""
        return tuple(_name(kind) for kind in self._kinds)

    def find(self, name: str) -> Kind:
        """The kind called ``name``."""
        for kind in self._kinds:
            if _name(kind) == name:
                return kind
        raise KeyError(f"no {self.sort} {name!r} (known: {', '.join(self.names())})")

    def code(self, name: str) -> int:
        """The kind's place in the registry (its code in the loop's records)."""
        return self.names().index(_name(self.find(name)))

    def kinds(self) -> tuple[Kind, ...]:
        """The kinds, in the order of their codes."""
        return tuple(self._kinds)


def _name(kind: Any) -> str:
    return kind.name
