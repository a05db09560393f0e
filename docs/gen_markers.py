"""Tables generated from the code into hand-written pages, at ``<!-- bldcsim:NAME -->``.

The paper's criteria (:mod:`bldcsim.analysis.criteria`) and the departures from the printed
paper (:mod:`bldcsim.analysis.departures`) are the report's own lists, the supervisor's states
its own table (:mod:`bldcsim.control.supervisor`); the pages show the same, so they cannot say
otherwise than the code.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Callable
from pathlib import Path

MARKER = re.compile(r"<!-- bldcsim:([a-z_]+) -->")
DATASHEET_TEST = Path(__file__).resolve().parents[1] / "tests" / "test_datasheet.py"
"""The test that holds the motor library's figures (its ``LIBRARY_FIGURES``)."""
MOTORS = {
    "maxon_ec13_12v": "maxon EC 13, 6 W, 305192",
    "maxon_ecmax22_12v": "maxon EC-max 22, 25 W, 283856",
    "faulhaber_3564b_48v": "FAULHABER 3564 K 048 B, ~100 W",
    "maxon_ec4pole32_48v": "maxon EC-4pole 32 HD, ~200 W",
    "maxon_ec45_flat_24v": "maxon EC 45 flat, 50 W",
    "maxon_ec90_flat_48v": "maxon EC 90 flat, 260 W, 500267",
    "maxon_ec87_flat_uav_24v": "maxon EC 87 flat UAV KV147, ~450 W, 773484",
}
"""The library's presets and the motor each is."""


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


def library_figures(path: Path = DATASHEET_TEST) -> dict[str, tuple[float, ...]]:
    """The figures ``tests/test_datasheet.py`` asserts for each library motor.

    Parameters
    ----------
    path : Path
        The test file.

    Returns
    -------
    dict
        ``{preset: (no-load speed rpm, no-load current A, ω_e·L_s/R, gradient ratio)}``.
    """
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Assign) and any(
                isinstance(target, ast.Name) and target.id == "LIBRARY_FIGURES"
                for target in node.targets):
            return ast.literal_eval(node.value)
    raise LookupError(f"no LIBRARY_FIGURES in {path}")


def _thousands(value: float) -> str:
    """``27067`` as ``27 067``."""
    return f"{value:,.0f}".replace(",", " ")


def motor_library() -> str:
    """The motor library's table: each preset's simulated no-load point beside its datasheet."""
    import bldcsim

    lines = ["| preset | motor | poles | U (V) | no-load speed, sim / sheet (rpm) | no-load "
             "current, sim / sheet (A) | `ω_e·L_s/R` at rated speed | gradient / the line's |",
             "|---|---|---|---|---|---|---|---|"]
    for preset, (speed, current, ratio, gradient) in library_figures().items():
        sheet = bldcsim.load_config(preset).motor.datasheet
        offset = f"{100.0 * (speed / sheet.no_load_speed_rpm - 1.0):+.2f}".replace("-", "−")
        lines.append(
            f"| `{preset}` | {MOTORS.get(preset, '')} | {2 * sheet.pole_pairs} | "
            f"{sheet.nominal_voltage:g} | {_thousands(speed)} / "
            f"{_thousands(sheet.no_load_speed_rpm)} ({offset} %) | {current:g} / "
            f"{sheet.no_load_current:g} | {ratio:g} | {gradient:g} |")
    return "\n".join(lines)


def supervisor() -> str:
    """The supervisor's modes and its transitions (:mod:`bldcsim.control.supervisor`) as two
    Markdown tables; the transitions that share an event and a target on one row."""
    from bldcsim.control.supervisor import TRANSITIONS, Mode

    lines = ["| `mode` | name | what the drive does |", "|---|---|---|"]
    lines += [f"| {mode.value} | `{mode.name}` | {mode.meaning} |" for mode in Mode]
    rows: dict[tuple, list] = {}
    for before, event, after in TRANSITIONS:
        rows.setdefault((event, after), []).append(before)
    lines += ["", "| from | on | to |", "|---|---|---|"]
    for (event, after), befores in rows.items():
        sources = ", ".join(f"`{before.name}`" for before in befores)
        lines.append(f"| {sources} | `{event.name}`: {event.meaning} | `{after.name}` |")
    return "\n".join(lines)


def fault_kinds() -> str:
    """The fault kinds (:mod:`bldcsim.fault_kinds`) as a Markdown table: each kind, the fields
    it needs (with their choices) and what happens."""
    import typing

    from bldcsim import fault_kinds as registry
    from bldcsim.config import FaultSettings

    def shown(name: str) -> str:
        choices = typing.get_args(typing.get_args(FaultSettings.model_fields[name].annotation)[0])
        return f"`{name}`" + (f" ({'/'.join(f'`{c}`' for c in choices)})" if choices else "")

    lines = ["| kind | needs | what happens |", "|---|---|---|"]
    lines += [f"| `{kind.name}` | {', '.join(shown(name) for name in kind.fields)} | "
              f"{kind.description} |" for kind in registry.kinds()]
    return "\n".join(lines)


GENERATORS: dict[str, Callable[[], str]] = {"criteria": criteria, "departures": departures,
                                            "fault_kinds": fault_kinds,
                                            "motor_library": motor_library,
                                            "supervisor": supervisor}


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
