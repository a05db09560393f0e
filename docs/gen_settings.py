"""The settings reference, generated from the settings' schema (:class:`bldcsim.config.Settings`).

Every field of every section becomes one row: its dotted path, its type, its unit (where its
description names one in square brackets), its default, its bounds and its description. The
page is built by the documentation's hook (``docs/hooks.py``) and never written by hand.
"""

from __future__ import annotations

import re
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Literal

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from bldcsim import loads
from bldcsim.config import LoadSettings, Settings

TITLE = "Settings reference"

UNIT = re.compile(r"\[([^\[\]]+)\]")
"""A unit as the descriptions give it: ``[ohm]``, ``[N*m]``, ``[-]``."""

NOT_UNITS = {"0", "1", "throttle", "motor", "faults"}
"""Bracketed words in descriptions that are an index or a section, not a unit."""

BOUNDS = ((annotated_types.Gt, "gt", ">"), (annotated_types.Ge, "ge", "≥"),
          (annotated_types.Lt, "lt", "<"), (annotated_types.Le, "le", "≤"))


@dataclass(frozen=True)
class FieldRow:
    """One setting as the reference lists it.

    Attributes
    ----------
    path : str
        Dotted path, as ``--set`` takes it; ``faults[].kind`` for a field of a list's tables.
    section : str
        The dotted path of its table (``""`` for the top level).
    type : str
        Its type as TOML sees it.
    unit : str
        Its unit, or ``""`` where the description gives none.
    default : str
        Its default, or ``"required"``.
    bounds : str
        Its bounds (``> 0``, ``≥ 0, < 180``), or ``""``.
    description : str
        Its description from the schema.
    """

    path: str
    section: str
    type: str
    unit: str
    default: str
    bounds: str
    description: str


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The settings models an annotation holds (itself, inside ``X | None`` or ``list[X]``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _models_in(arg)]


def _is_list(annotation: Any) -> bool:
    """Whether an annotation is a list (possibly optional)."""
    if typing.get_origin(annotation) is list:
        return True
    return any(_is_list(arg) for arg in typing.get_args(annotation)
               if typing.get_origin(annotation) in (typing.Union, types.UnionType))


def type_name(annotation: Any) -> str:
    """A field's type in TOML's words: ``float``, ``"a" | "b"``, ``list[float]``, ``… | None``.

    Parameters
    ----------
    annotation : Any
        The field's annotation.

    Returns
    -------
    str
        Its name in the reference.
    """
    origin = typing.get_origin(annotation)
    if annotation is type(None):
        return "None"
    if origin is Literal:
        return " | ".join(f'"{v}"' if isinstance(v, str) else str(v)
                          for v in typing.get_args(annotation))
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_name(arg) for arg in typing.get_args(annotation))
    if origin is typing.Annotated:
        return type_name(typing.get_args(annotation)[0])
    if origin in (list, tuple):
        return f"{origin.__name__}[{', '.join(type_name(a) for a in typing.get_args(annotation))}]"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "table"
    return getattr(annotation, "__name__", str(annotation))


def unit_of(description: str) -> str:
    """The unit a description names: its last bracketed word that is no index or section.

    Parameters
    ----------
    description : str
        The field's description.

    Returns
    -------
    str
        The unit, or ``""``.
    """
    units = [u for u in UNIT.findall(description)
             if u not in NOT_UNITS and not u.startswith(("advance at", "["))]
    return units[-1] if units else ""


def _bounds_of(info: FieldInfo) -> str:
    """``> 0``, ``≥ 1, ≤ 3`` from a field's constraints (also those inside an Annotated type)."""
    metadata = list(info.metadata)
    for arg in typing.get_args(info.annotation):
        if typing.get_origin(arg) is typing.Annotated:
            metadata.extend(arg.__metadata__)
    parts = []
    for item in metadata:
        for kind, attribute, sign in BOUNDS:
            if isinstance(item, kind):
                parts.append(f"{sign} {getattr(item, attribute)}")
    return ", ".join(parts)


def _default_of(info: FieldInfo) -> str:
    """The default as TOML would write it, ``required`` where there is none."""
    if info.default is PydanticUndefined and info.default_factory is None:
        return "required"
    value = info.get_default(call_default_factory=True)
    if value is None:
        return "unset"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, BaseModel):
        return "table"
    return repr(value)


def walk(model: type[BaseModel] = Settings, prefix: str = "") -> Iterator[FieldRow]:
    """Every field of a settings model and of the tables inside it, in schema order.

    Parameters
    ----------
    model : type of BaseModel
        The model to walk (the root :class:`bldcsim.config.Settings` by default).
    prefix : str
        The dotted path of ``model`` itself, with its trailing dot.

    Yields
    ------
    FieldRow
        One per field; a table's own row comes before its fields'.
    """
    for name, info in model.model_fields.items():
        path = prefix + name
        description = " ".join((info.description or "").split())
        yield FieldRow(path=path, section=prefix.rstrip("."), type=type_name(info.annotation),
                       unit=unit_of(description), default=_default_of(info),
                       bounds=_bounds_of(info), description=description)
        for sub in _models_in(info.annotation):
            yield from walk(sub, path + ("[]." if _is_list(info.annotation) else "."))
    if model is LoadSettings:  # the sections of the load kinds that take settings of their own
        for kind in loads.kinds():
            if kind.settings is not None:
                path = prefix + kind.name
                yield FieldRow(path=path, section=prefix.rstrip("."), type="table", unit="",
                               default="table", bounds="",
                               description=f"load.kind {kind.name}: its own settings")
                yield from walk(kind.settings, path + ".")


def _cell(text: str) -> str:
    """Text made safe for a Markdown table cell."""
    return (text.replace("|", "\\|").replace("<", "&lt;").replace(">", "&gt;")
            .replace("[", "\\[").replace("]", "\\]"))


def _code(text: str) -> str:
    """Text in a code span within a table cell."""
    return f"`{text}`" if text else ""


def anchor(path: str) -> str:
    """The HTML id of a setting's row: ``motor.ke`` -> ``motor-ke``."""
    return re.sub(r"[^a-z0-9]+", "-", path.lower()).strip("-")


def section_anchor(section: str) -> str:
    """The HTML id of a section's heading: ``control.pi`` -> ``section-control-pi``."""
    return f"section-{anchor(section)}" if section else "section-top-level"


def render(rows: list[FieldRow] | None = None) -> str:
    """The settings reference as a Markdown page, one table per section.

    Parameters
    ----------
    rows : list of FieldRow, optional
        The fields to list; all of :func:`walk`'s by default.

    Returns
    -------
    str
        The page's Markdown.
    """
    rows = list(walk()) if rows is None else rows
    sections: dict[str, list[FieldRow]] = {}
    for row in rows:
        sections.setdefault(row.section, []).append(row)
    lines = [f"# {TITLE}", "",
             "Every setting of a scenario, generated from the settings' schema "
             "(`bldcsim.config.Settings`) when the documentation is built. A scenario file "
             "gives them as TOML tables; `--set` and `overrides` take the dotted path. "
             "Units are SI unless the name or the unit column says otherwise; a setting "
             "left unset takes the default, which for several is derived from the motor "
             "(see [Scenarios and settings](../guide/scenarios.md)).", ""]
    for section, members in sections.items():
        title = (f"`[[{section[:-2]}]]`" if section.endswith("[]") else f"`[{section}]`") \
            if section else "Top level"
        lines += [f"## {title} {{ #{section_anchor(section)} }}", ""]
        lines += ["| setting | type | unit | default | bounds | description |",
                  "|---|---|---|---|---|---|"]
        for row in members:
            table = row.path in sections or f"{row.path}[]" in sections
            shown = f"[`{row.path}`](#{section_anchor(row.path)})" if table else f"`{row.path}`"
            lines.append(
                f'| <span id="{anchor(row.path)}"></span>{shown} | {_code(row.type)} | '
                f"{_cell(row.unit)} | {_code(row.default)} | {_cell(row.bounds)} | "
                f"{_cell(row.description)} |")
        lines.append("")
    return "\n".join(lines)
