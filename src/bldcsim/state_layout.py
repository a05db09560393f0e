"""Named slots of a compiled part's state: the index constants of its arrays, and a readable
view of them for tests and debugging.

A compiled part keeps its state in arrays, which numba passes by reference: its real numbers in
one float array, its counts, flags and modes in one integer array. :func:`slots` makes the
index constants of one such array from their names, an ``IntEnum`` that compiled code indexes
with (``state.ints[Ints.MODE]``); a name may take a block of several slots. :func:`view` reads
an array back by those names.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


def slots(name: str, module: str, names: str,
          blocks: dict[str, int] | None = None) -> tuple[type[IntEnum], int]:
    """The index constants of an array's slots, in the order of ``names``, and its length.

    Parameters
    ----------
    name, module : str
        The enumeration's name and the module that defines it (for pickling, which numba's
        cache does).
    names : str
        The slots' names, separated by white space.
    blocks : dict, optional
        The names that take more than one slot, and how many; the member is the block's first.

    Raises
    ------
    ValueError
        For a block whose name is not among ``names``, or a name given twice.
    """
    blocks = dict(blocks or {})
    listed = names.split()
    if len(set(listed)) != len(listed) or not set(blocks) <= set(listed):
        raise ValueError(f"{name}: a name given twice, or a block of no slot ({names!r}, "
                         f"{blocks!r})")
    members, index = [], 0
    for slot in listed:
        members.append((slot, index))
        index += blocks.get(slot, 1)
    layout = IntEnum(name, members, module=module)
    layout.blocks = blocks
    return layout, index


def view(array: np.ndarray, layout: type[IntEnum]) -> dict[str, object]:
    """``{name: value}`` of ``array`` laid out by ``layout`` (a block as a list)."""
    sizes = getattr(layout, "blocks", {})
    return {slot.name: (array[slot].item() if slot.name not in sizes
                        else array[slot:slot + sizes[slot.name]].tolist())
            for slot in layout}
