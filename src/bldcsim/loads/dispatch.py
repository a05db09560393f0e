"""The load torque of the loop's load record, whatever its kind (:func:`load_torque`).

Called from Python it looks the kind up by its code; compiled, an overload generates the
choice among the registered kinds that read the record's ``own`` type (the kinds without
settings of their own share the empty one, so one compiled loop serves them all).
"""

from typing import Any

from numba import types
from numba.extending import overload

from bldcsim.inlining import INLINE
from bldcsim.loads.kind import LoadKind, kinds


def load_torque(t: float, omega_m: float, load: Any) -> float:
    """Load torque ``T_L`` in N·m at time ``t`` (s) and shaft speed ``omega_m`` (mechanical
    rad/s) of the record ``load`` (:class:`~bldcsim.params.LoadParams`); positive brakes forward
    rotation (paper eq. 3). A locked shaft is held by its brake in the plant and has none."""
    kind = kinds()[load.kind]
    return kind.torque(t, omega_m, load, load.own)


def _reads(kind: LoadKind, own_type: Any) -> bool:
    """Whether ``kind`` reads an ``own`` record of this numba type."""
    if kind.record is None:
        return isinstance(own_type, types.BaseTuple) and len(own_type) == 0
    return getattr(own_type, "instance_class", None) is kind.record


_CHOICE = """\
def impl(t, omega_m, load):
    kind = load.kind
{branches}    return 0.0
"""


@overload(load_torque, inline=INLINE)
def _load_torque_compiled(t, omega_m, load):
    own_type = load.types[load.fields.index("own")]
    namespace: dict[str, Any] = {}
    branches = ""
    for number, kind in enumerate(kinds()):
        if _reads(kind, own_type):
            namespace[f"torque_{number}"] = kind.torque
            branches += (f"    if kind == {number}:\n"
                         f"        return torque_{number}(t, omega_m, load, load.own)\n")
    exec(compile(_CHOICE.format(branches=branches), "<bldcsim load kinds>", "exec"),  # noqa: S102
         namespace)
    return namespace["impl"]
