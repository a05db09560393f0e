"""Scenarios: TOML in, fully resolved TOML out.

A scenario is a built-in preset (``presets/<name>.toml``) or a TOML file, optionally changed by
overrides on dotted paths (``{"motor.inertia": 0.008}``, CLI ``--set motor.inertia=0.008``).
:func:`set_dotted` is the one writer of a setting by its dotted path, for a scenario being read
and for validated settings changed per case (:func:`bldcsim.tuning.values.with_values`).
"""

import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import BaseModel, ValidationError

from bldcsim.config import (
    ConfigError,
    Settings,
    is_setting,
    show_value,
    sub_model,
    unknown_setting,
    validation_error,
)

__all__ = ["load_config", "parse_set_options", "preset_names", "set_dotted", "settings_to_toml"]


def _presets() -> Traversable:
    """The folder of the built-in scenario files."""
    return resources.files("bldcsim").joinpath("presets")


def preset_names() -> list[str]:
    """Return the names of the built-in scenarios, sorted."""
    return sorted(
        p.name.removesuffix(".toml") for p in _presets().iterdir() if p.name.endswith(".toml")
    )


def load_config(
    name_or_path: str | os.PathLike[str] = "paper", overrides: Mapping[str, object] | None = None
) -> Settings:
    """Load, override and validate a scenario.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A preset name (a string without ``/`` not ending in ``.toml``) or the path of a TOML file.
    overrides : mapping, optional
        Values by dotted path (``"control.pi.bandwidth"``), applied before validation. String
        values are read as TOML values (``"0.008"`` -> 0.008, ``"true"`` -> True), or kept as
        plain strings if they are not valid TOML (``hall``).

    Returns
    -------
    Settings

    Raises
    ------
    ConfigError
        On an unknown preset, an unreadable or malformed file, an unknown setting or a bad value.
    """
    raw = _read_scenario(name_or_path)
    for path, value in (overrides or {}).items():
        set_dotted(raw, path, _parse_value(value) if isinstance(value, str) else value)
    try:
        return Settings.model_validate(raw)
    except ValidationError as exc:
        raise validation_error(exc) from None


def parse_set_options(items: Sequence[str]) -> dict[str, object]:
    """Turn CLI ``--set key=value`` strings into overrides for :func:`load_config`.

    Values stay strings; :func:`load_config` reads them as TOML values.

    Raises
    ------
    ConfigError
        If an item has no ``=`` or an empty key.
    """
    overrides: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ConfigError(f"--set {item!r}: expected key=value")
        if not key.strip():
            raise ConfigError(f"--set {item!r}: empty key")
        overrides[key.strip()] = value.strip()
    return overrides


def settings_to_toml(settings: Settings) -> str:
    """Return every setting (defaults included, None omitted) as TOML that reloads equal."""
    header = "# bldcsim scenario, every setting resolved (SI units)\n"
    return header + tomli_w.dumps(settings.model_dump(exclude_none=True))


def _read_scenario(name_or_path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a preset (by name) or a TOML file (by path) into a raw dict."""
    text = os.fspath(name_or_path)
    if isinstance(name_or_path, str) and "/" not in text and not text.endswith(".toml"):
        resource = _presets().joinpath(f"{text}.toml")
        if not resource.is_file():
            raise ConfigError(
                f"scenario {text!r}: unknown preset (known: {', '.join(preset_names())})"
            )
        return _parse_toml(resource.read_bytes(), f"presets/{text}.toml")
    try:
        data = Path(text).read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"file {text!r}: not found") from None
    except OSError as exc:
        raise ConfigError(f"file {text!r}: cannot read ({exc.strerror})") from None
    return _anchor_paths(_parse_toml(data, text), Path(text).resolve().parent)


FILE_SETTINGS = (("control", "c", "source"), ("control", "c", "library"))
"""Settings that name a file: relative to the scenario file that gives them."""


def _anchor_paths(raw: dict[str, Any], folder: Path) -> dict[str, Any]:
    """Make the relative paths of :data:`FILE_SETTINGS` in a scenario file's ``raw`` settings
    relative to the file's ``folder`` (an override on the command line stays relative to the
    working folder)."""
    for keys in FILE_SETTINGS:
        node = raw
        for key in keys[:-1]:
            node = node.get(key) if isinstance(node, dict) else None
        value = node.get(keys[-1]) if isinstance(node, dict) else None
        if isinstance(value, str) and value and not Path(value).is_absolute():
            node[keys[-1]] = str(folder / value)
    return raw


def _parse_toml(data: bytes, label: str) -> dict[str, Any]:
    """Parse TOML bytes; errors name the file ``label`` and the line."""
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"file {label!r}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        what = str(exc)
        m = re.fullmatch(r"(.*) \((at line \d+, column \d+|at end of document)\)", what)
        if m:
            what = f"{m[2]}: {m[1][:1].lower()}{m[1][1:]}"
        raise ConfigError(f"file {label!r}: TOML syntax error {what}") from None


def _parse_value(text: str) -> object:
    """Read an override string as a TOML value, or keep it as a plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def set_dotted(raw: dict[str, Any], path: str, value: object) -> None:
    """Set ``raw[a][b][c] = value`` for ``path = "a.b.c"``, which must name a known setting."""
    keys = path.split(".")
    model: type[BaseModel] = Settings
    node = raw
    for i, key in enumerate(keys):
        here = ".".join(keys[: i + 1])
        if not is_setting(model, key):
            raise ConfigError(unknown_setting(here, key, model))
        if i == len(keys) - 1:
            node[key] = value
            return
        sub = sub_model(model, key)
        if sub is None:
            raise ConfigError(f"{path}: unknown setting ({here} has no sub-settings)")
        model, node = sub, node.setdefault(key, {})
        if not isinstance(node, dict):
            raise ConfigError(f"{here}: must be a table (got {show_value(node)})")
