"""The cases of a sweep: Monte Carlo or a grid over ranges of settings, or the rows of a CSV file.

A case is a mapping of dotted settings to values, applied over the scenario and its ``--set``
overrides. Every case is validated before anything runs, so a bad range or file is one
:class:`~bldcsim.config.ConfigError` naming the option, never a failure hours later.
"""

import csv
import itertools
import math
import os
import typing
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel

from bldcsim.config import ConfigError, DatasheetWarning, Settings, sub_model
from bldcsim.scenarios import load_config
from bldcsim.tuning.values import setting_value

Case = dict[str, object]


@dataclass(frozen=True)
class Range:
    """``--vary KEY=LO:HI``: the dotted setting ``key`` between ``low`` and ``high``."""

    key: str
    low: float
    high: float


def parse_vary(items: Sequence[str]) -> list[Range]:
    """Read ``--vary`` options ``KEY=LO:HI``.

    Raises
    ------
    ConfigError
        Naming the option: no ``=`` or ``:``, an empty key, a number that does not parse or is
        not finite, ``LO > HI``, or a key given twice.
    """
    ranges: list[Range] = []
    for item in items:
        option = f"--vary {item!r}"
        key, sep, bounds = item.partition("=")
        low_text, colon, high_text = bounds.partition(":")
        if not sep or not colon or not key.strip():
            raise ConfigError(f"{option}: expected KEY=LO:HI")
        try:
            low, high = float(low_text), float(high_text)
        except ValueError:
            raise ConfigError(f"{option}: LO and HI must be numbers") from None
        if not (math.isfinite(low) and math.isfinite(high)):
            raise ConfigError(f"{option}: LO and HI must be finite")
        if low > high:
            raise ConfigError(f"{option}: LO must not exceed HI (got {low:g} > {high:g})")
        if any(r.key == key.strip() for r in ranges):
            raise ConfigError(f"{option}: {key.strip()} is varied twice")
        ranges.append(Range(key.strip(), low, high))
    return ranges


def monte_carlo(ranges: Sequence[Range], n: int, seed: int) -> list[Case]:
    """``n`` cases, each setting drawn uniformly in its range (seeded); an integer setting is
    rounded to the nearest integer."""
    rng = np.random.default_rng(seed)
    columns = [_typed(r.key, rng.uniform(r.low, r.high, n)) for r in ranges]
    return [{r.key: column[k] for r, column in zip(ranges, columns, strict=True)}
            for k in range(n)]


def grid(ranges: Sequence[Range], n: int) -> list[Case]:
    """Every combination of ``n`` evenly spaced values per range (``n**len(ranges)`` cases,
    the last range varying fastest); an integer setting is rounded."""
    axes = [_typed(r.key, np.linspace(r.low, r.high, n)) for r in ranges]
    return [dict(zip((r.key for r in ranges), values, strict=True))
            for values in itertools.product(*axes)]


def read_cases(path: str | os.PathLike[str]) -> tuple[list[str], list[Case]]:
    """The settings and cases of a CSV file: a header of dotted settings, one row per case.

    Cells are read as TOML values (``0.5``, ``true``, ``"hall"`` or plain ``hall``) by
    :func:`bldcsim.load_config`; an empty cell keeps the scenario's value.

    Raises
    ------
    ConfigError
        Naming ``--cases FILE``: unreadable, not UTF-8, empty, an empty or repeated column name,
        a row with another number of cells than the header, no rows.
    """
    option = f"--cases {os.fspath(path)!r}"
    try:
        with open(path, newline="", encoding="utf-8") as stream:
            rows = list(csv.reader(stream))
    except FileNotFoundError:
        raise ConfigError(f"{option}: file not found") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{option}: not UTF-8 text") from None
    except (OSError, csv.Error) as error:
        raise ConfigError(f"{option}: cannot read ({error})") from None
    rows = [row for row in rows if any(cell.strip() for cell in row)]
    if not rows:
        raise ConfigError(f"{option}: empty file (expected a header of dotted settings)")
    header = [name.strip() for name in rows[0]]
    if not all(header) or len(set(header)) != len(header):
        raise ConfigError(f"{option}: column names must be distinct and non-empty "
                          f"(got {','.join(header)})")
    cases = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ConfigError(f"{option}: row {line} has {len(row)} cells, the header "
                              f"{len(header)}")
        cases.append({key: cell.strip() for key, cell in zip(header, row, strict=True)
                      if cell.strip()})
    if not cases:
        raise ConfigError(f"{option}: no cases (only a header)")
    return header, cases


def resolve_cases(scenario: str | os.PathLike[str], overrides: Mapping[str, object],
                  cases: Sequence[Case], keys: Sequence[str], describe: Callable[[int], str]
                  ) -> tuple[Settings, list[Case]]:
    """Validate every case and return the scenario's settings and each case's typed values.

    Parameters
    ----------
    scenario : str or os.PathLike
        Preset name or TOML path.
    overrides : mapping
        ``--set`` overrides; a case's own value of the same setting wins.
    cases : sequence of dict
        Values by dotted setting (strings are read as TOML values).
    keys : sequence of str
        The varied settings; each case's returned values hold all of them, as validated.
    describe : callable
        ``describe(k)`` names case ``k`` in an error (``"--vary: case 3"``).

    Raises
    ------
    ConfigError
        ``<describe(k)>: <what is wrong>`` for the first invalid case.
    """
    base = load_config(scenario, overrides)
    typed = []
    for k, case in enumerate(cases):
        try:
            with warnings.catch_warnings():  # a varied motor field departs from its
                warnings.simplefilter("ignore", DatasheetWarning)  # datasheet on purpose
                settings = load_config(scenario, {**overrides, **case})
        except ConfigError as error:
            raise ConfigError(f"{describe(k)}: {error}") from None
        values = {key: setting_value(settings, key) for key in keys}
        sections = [key for key, value in values.items() if isinstance(value, BaseModel)]
        if sections:
            raise ConfigError(f"{describe(k)}: {sections[0]}: names a table of settings, "
                              "not one setting")
        typed.append(values)
    return base, typed


def _typed(key: str, values: np.ndarray) -> list[object]:
    """``values`` as Python numbers, rounded for an integer setting."""
    if _is_integer_setting(key):
        return [int(round(v)) for v in values]
    return [float(v) for v in values]


def _is_integer_setting(key: str) -> bool:
    """Whether the dotted ``key`` names an integer setting (False for an unknown key, which the
    validation then reports)."""
    model: type[BaseModel] | None = Settings
    annotation: object = None
    for part in key.split("."):
        if model is None:
            return False
        field = model.model_fields.get(part)
        annotation = None if field is None else field.annotation
        model = sub_model(model, part)  # a registered part's section has no field
        if field is None and model is None:
            return False
    return annotation is int or int in typing.get_args(annotation)

