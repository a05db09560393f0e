"""Bench captures: the throttle an ESC was commanded and the telemetry it reported.

Two formats are read (``.gz`` compressed or not):

- **AM32 jsonl** (``*.jsonl``): one JSON object per line; ``cmd`` rows give ``t`` [s] and
  ``throttle`` [0..1], logged when the throttle changes; ``status`` rows give ``t``, ``rpm``
  (mechanical), ``volt`` [V], ``curr`` [A] and ``err`` (the firmware's cumulative desync
  count); a ``square_config`` row gives a square-wave profile's ``mid`` throttle. Other rows
  are ignored.
- **CSV** (``*.csv``): columns ``t`` [s], ``throttle`` [0..1] and ``rpm``, optionally
  ``v_bus`` [V] and ``i_bus`` [A]. Each row is one sample; the commands are the rows where the
  throttle changes. A CSV without ``rpm`` (or with it empty) is a throttle profile to predict.

Times are kept as the capture gives them: a replay runs from ``t = 0`` with the throttle at 0
until the first command.
"""

from __future__ import annotations

import gzip
import io
import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from bldcsim.config import ConfigError

FORMATS = {".jsonl": "jsonl", ".csv": "csv"}
"""File name suffix (before an optional ``.gz``) to format."""
STATUS_COLUMNS = ("t", "rpm", "v_bus", "i_bus", "desyncs")


class CaptureError(ConfigError):
    """A capture that cannot be read; the message names the file and what is wrong."""


@dataclass(frozen=True)
class Capture:
    """A bench capture.

    Attributes
    ----------
    commands : pandas.DataFrame
        ``t`` [s] and ``throttle`` [0..1], one row per change, in time order.
    status : pandas.DataFrame
        ``t`` [s], ``rpm`` (mechanical), ``v_bus`` [V], ``i_bus`` [A] and ``desyncs`` (the
        ESC's cumulative count; NaN where not reported), in time order; empty for a
        throttle profile without measurements.
    square_mid : float or None
        A square-wave profile's mid throttle, where the capture names it.
    source : str
        Where it was read from.
    """

    commands: pd.DataFrame
    status: pd.DataFrame
    square_mid: float | None
    source: str

    @property
    def measured(self) -> bool:
        """Whether the capture holds measured speeds (else it is a profile to predict)."""
        return bool(self.status["rpm"].notna().any()) if len(self.status) else False

    @property
    def end_time_s(self) -> float:
        """The last instant the capture covers, s."""
        last = float(self.commands["t"].iloc[-1])
        if len(self.status):
            last = max(last, float(self.status["t"].iloc[-1]))
        return last


def read_capture(path: str | Path) -> Capture:
    """Read and check a capture (module docstring for the formats).

    Raises
    ------
    CaptureError
        If the file is missing or of an unknown format, has no throttle command, a throttle
        outside [0, 1], rows out of time order or unreadable rows.
    """
    path = Path(path)
    name = path.name.lower()
    stem = name[:-3] if name.endswith(".gz") else name
    kind = FORMATS.get(Path(stem).suffix)
    if kind is None:
        raise CaptureError(f"{path}: unknown capture format (expected .jsonl or .csv, "
                           "optionally .gz)")
    try:
        raw = path.read_bytes()
        text = (gzip.decompress(raw) if name.endswith(".gz") else raw).decode("utf-8")
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as error:
        raise CaptureError(f"{path}: cannot be read ({error})") from None
    commands, status, mid = (_from_jsonl if kind == "jsonl" else _from_csv)(text, path)
    _check(commands, status, path)
    return Capture(commands.reset_index(drop=True), status.reset_index(drop=True), mid,
                   str(path))


def _from_jsonl(text: str, path: Path) -> tuple[pd.DataFrame, pd.DataFrame, float | None]:
    commands, status, mid = [], [], None
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            kind = row.get("type")
            if kind == "cmd":
                commands.append((float(row["t"]), float(row["throttle"])))
            elif kind == "status":
                status.append((float(row["t"]), float(row["rpm"]),
                               float(row.get("volt", math.nan)),
                               float(row.get("curr", math.nan)),
                               float(row.get("err", math.nan))))
            elif kind == "square_config":
                mid = float(row["mid"])
        except (ValueError, TypeError, KeyError, AttributeError) as error:
            raise CaptureError(f"{path}, line {number}: not a capture row ({error})") from None
    return (pd.DataFrame(commands, columns=["t", "throttle"]),
            pd.DataFrame(status, columns=list(STATUS_COLUMNS)), mid)


def _from_csv(text: str, path: Path) -> tuple[pd.DataFrame, pd.DataFrame, None]:
    try:
        table = pd.read_csv(io.StringIO(text))
    except (ValueError, pd.errors.ParserError) as error:
        raise CaptureError(f"{path}: not a CSV table ({error})") from None
    missing = [c for c in ("t", "throttle") if c not in table.columns]
    if missing:
        raise CaptureError(f"{path}: no column {', '.join(missing)} (a CSV capture has t, "
                           "throttle and rpm, optionally v_bus and i_bus)")
    try:
        table = table.apply(pd.to_numeric)
    except ValueError as error:
        raise CaptureError(f"{path}: a value is not a number ({error})") from None
    table = table.dropna(subset=["t", "throttle"])
    changes = table["throttle"].ne(table["throttle"].shift())
    commands = table.loc[changes, ["t", "throttle"]]
    status = pd.DataFrame({
        "t": table["t"],
        "rpm": table.get("rpm", np.nan),
        "v_bus": table.get("v_bus", np.nan),
        "i_bus": table.get("i_bus", np.nan),
        "desyncs": np.nan,
    })
    if not status["rpm"].notna().any():
        status = status.iloc[:0]
    return commands, status, None


def _check(commands: pd.DataFrame, status: pd.DataFrame, path: Path) -> None:
    if commands.empty:
        raise CaptureError(f"{path}: no throttle command in the capture")
    throttle = commands["throttle"].to_numpy()
    bad = np.flatnonzero(~((throttle >= 0.0) & (throttle <= 1.0)))
    if bad.size:
        row = commands.iloc[bad[0]]
        raise CaptureError(f"{path}: throttle {row['throttle']:g} at t = {row['t']:g} s is "
                           "outside [0, 1]")
    for label, frame in (("throttle commands", commands), ("status rows", status)):
        t = frame["t"].to_numpy()
        if not np.isfinite(t).all():
            raise CaptureError(f"{path}: a time of the {label} is not a number")
        back = np.flatnonzero(np.diff(t) < 0.0)
        if back.size:
            raise CaptureError(f"{path}: {label} out of time order (t = {t[back[0] + 1]:g} s "
                               f"after {t[back[0]]:g} s)")
    if commands["t"].iloc[0] < 0.0:
        raise CaptureError(f"{path}: a throttle command at negative time "
                           f"{commands['t'].iloc[0]:g} s")


def throttle_at(commands: pd.DataFrame, t: np.ndarray) -> np.ndarray:
    """The commanded throttle at the instants ``t`` (0 before the first command)."""
    index = np.searchsorted(commands["t"].to_numpy(), t, side="right") - 1
    values = commands["throttle"].to_numpy()
    return np.where(index >= 0, values[np.maximum(index, 0)], 0.0)
