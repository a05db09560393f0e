"""Tables generated from the code into hand-written pages, at ``<!-- bldcsim:NAME -->``.

The paper's criteria (:mod:`bldcsim.analysis.criteria`) and the departures from the printed
paper (:mod:`bldcsim.analysis.departures`) are the report's own lists; the pages show the
same, so they cannot say otherwise than the code.
"""

from __future__ import annotations

import re
from collections.abc import Callable

MARKER = re.compile(r"<!-- bldcsim:([a-z_]+) -->")


def criteria() -> str:
    """The paper's criteria as a Markdown table: what, which metric, its limit, its window."""
    from bldcsim.analysis import criteria as c

    rows = [("every case", limit) for limit in c.DRIVE_LIMITS + c.ESTIMATION_LIMITS]
    rows += [("the MMRAS case", limit) for limit in c.MMRAS_LIMITS]
    lines = ["| criterion | metric | limit | over | applies to |", "|---|---|---|---|---|"]
    for case, limit in rows:
        lines.append(f"| {limit.name} | `{limit.metric}` | {limit.text()} | {limit.window} "
                     f"| {case} |")
    lines.append("| Fig. 12: PI overshoots more than MMRAS | `overshoot_pct` | > the MMRAS "
                 f"case's | {c.STEP} | both cases |")
    return "\n".join(lines)


def departures() -> str:
    """The departures from the printed paper as a Markdown list."""
    from bldcsim.analysis.departures import DEPARTURES

    return "\n".join(f"- {text}" for text in DEPARTURES)


GENERATORS: dict[str, Callable[[], str]] = {"criteria": criteria, "departures": departures}


def expand(markdown: str) -> str:
    """Replace every ``<!-- bldcsim:NAME -->`` in a page by what its generator gives.

    Parameters
    ----------
    markdown : str
        A page's Markdown.

    Returns
    -------
    str
        The page with its markers expanded.

    Raises
    ------
    KeyError
        For a marker with no generator.
    """
    return MARKER.sub(lambda match: GENERATORS[match.group(1)](), markdown)
