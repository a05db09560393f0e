"""What the FMUs' model scripts need from the loader that runs them.

pythonfmu 0.7.0's binary, at each instantiation of an FMU, imports the model script, runs it
again in the module's namespace and then releases one reference to that namespace that it
never took. Left alone, the namespace of a model module is freed after its first
instantiation in a process (a second one then fails, or the process crashes later). Each run
of the script calls :func:`hold_namespace`, which takes that reference back.
"""

from typing import Any

_HELD: list[dict[str, Any]] = []


def hold_namespace(namespace: dict[str, Any]) -> None:
    """Keep one more reference to a model script's ``globals()`` for the life of the process."""
    _HELD.append(namespace)
