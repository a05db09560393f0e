"""The tolerances of a robustness study: which settings move, between which bounds, how drawn.

``--tolerance`` takes one of three forms, each naming a real-valued setting by its dotted path:

- ``KEY=±X%`` (or ``KEY=+-X%``): uniform within ``X`` % of the scenario's value;
- ``KEY=xA:B`` (or ``×A:B``): the scenario's value times a factor between ``A`` and ``B``,
  drawn log-uniform (a factor and its inverse are equally likely);
- ``KEY=LO:HI``: uniform between the absolute bounds.

A tolerance replaces the default of the same setting, or adds one. Bad input is one
:class:`~bldcsim.config.ConfigError` line naming the option.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel

from bldcsim.config import ConfigError, Settings
from bldcsim.tuning.values import setting_value

DEFAULT_TOLERANCES = (
    "motor.resistance=±30%",
    "motor.inductance=±20%",
    "motor.ke=±10%",
    "motor.inertia=x0.5:2",
    "sensors.current_noise=0:0.05",
    "simulation.initial_angle_deg=0:360",
)
"""The plant's tolerances, its sensor's noise and its operating point that a study varies
unless told otherwise; and the load torque, from none to the scenario's own
(:func:`default_tolerances`)."""


def default_tolerances(settings: Settings) -> list[str]:
    """:data:`DEFAULT_TOLERANCES` and ``load.torque`` between 0 and the scenario's value (0 … 3
    N·m on the paper preset, 0 … half the rated torque on the maxon presets)."""
    low, high = sorted((0.0, settings.load.torque))
    return [*DEFAULT_TOLERANCES, f"load.torque={low!r}:{high!r}"]


@dataclass(frozen=True)
class Tolerance:
    """The setting ``key`` drawn between ``low`` and ``high``, log-uniform if ``log``.

    ``text`` is the range as given (``"±30%"``), for tables.
    """

    key: str
    low: float
    high: float
    log: bool
    text: str


def parse_tolerances(items: Sequence[str], settings: Settings) -> list[Tolerance]:
    """The defaults, each replaced or extended by the ``--tolerance`` options ``items``.

    Parameters
    ----------
    items : sequence of str
        ``--tolerance`` options (forms in the module docstring).
    settings : Settings
        The scenario with its ``--set`` overrides: the values relative ranges refer to.

    Raises
    ------
    ConfigError
        ``--tolerance '<item>': <what is wrong>``: no ``=``, an unknown setting or one that is
        not a real number, bounds that do not parse, are not finite or are reversed, a relative
        range of a setting without a value, a factor that is not positive, a key given twice.
    """
    tolerances = {t.key: t for t in (_parse(item, settings)
                                     for item in default_tolerances(settings))}
    given: set[str] = set()
    for item in items:
        tolerance = _parse(item, settings)
        if tolerance.key in given:
            raise ConfigError(f"--tolerance {item!r}: {tolerance.key} is given twice")
        given.add(tolerance.key)
        tolerances[tolerance.key] = tolerance
    return list(tolerances.values())


def draw(tolerances: Sequence[Tolerance], n: int, seed: int) -> list[dict[str, float]]:
    """``n`` draws of every tolerance (seeded; the same seed gives the same draws)."""
    rng = np.random.default_rng(seed)
    columns = []
    for t in tolerances:
        if t.log:
            columns.append(np.exp(rng.uniform(math.log(t.low), math.log(t.high), n)))
        else:
            columns.append(rng.uniform(t.low, t.high, n))
    return [{t.key: float(column[k]) for t, column in zip(tolerances, columns, strict=True)}
            for k in range(n)]


def _parse(item: str, settings: Settings) -> Tolerance:
    option = f"--tolerance {item!r}"
    key, sep, text = (part.strip() for part in item.partition("="))
    if not sep or not key or not text:
        raise ConfigError(f"{option}: expected KEY=±X%, KEY=xA:B or KEY=LO:HI")
    value = _nominal(key, option, settings)
    if text[0] == "±" or text.startswith("+-"):
        share = _number(text.lstrip("±+-").removesuffix("%"), option, "X") / 100.0
        if not text.endswith("%") or share < 0.0:
            raise ConfigError(f"{option}: expected ±X% with X >= 0")
        bounds = sorted((_relative_to(value, option) * (1.0 - share),
                         _relative_to(value, option) * (1.0 + share)))
        return Tolerance(key, bounds[0], bounds[1], False, text)
    factor = text[0] in "x×"
    low_text, colon, high_text = text.lstrip("x×").partition(":")
    if not colon:
        raise ConfigError(f"{option}: expected KEY=±X%, KEY=xA:B or KEY=LO:HI")
    low, high = _number(low_text, option, "LO"), _number(high_text, option, "HI")
    if low > high:
        raise ConfigError(f"{option}: the low bound must not exceed the high one "
                          f"(got {low:g} > {high:g})")
    if not factor:
        return Tolerance(key, low, high, False, text)
    if low <= 0.0:
        raise ConfigError(f"{option}: a factor range needs factors > 0 (got {low:g})")
    nominal = _relative_to(value, option)
    if nominal <= 0.0:
        raise ConfigError(f"{option}: a factor range needs a positive scenario value "
                          f"(got {nominal:g})")
    return Tolerance(key, nominal * low, nominal * high, True, text)


def _nominal(key: str, option: str, settings: Settings) -> float | None:
    """The scenario's value of ``key``, which must name a real-valued (or unset) setting."""
    try:
        value = setting_value(settings, key)
    except AttributeError:
        raise ConfigError(f"{option}: {key}: unknown setting") from None
    if isinstance(value, BaseModel) or not (value is None or isinstance(value, float)):
        raise ConfigError(f"{option}: {key}: not a real-valued setting")
    return value


def _relative_to(value: float | None, option: str) -> float:
    if value is None:
        raise ConfigError(f"{option}: the scenario leaves the setting unset; give LO:HI")
    return value


def _number(text: str, option: str, name: str) -> float:
    try:
        number = float(text)
    except ValueError:
        raise ConfigError(f"{option}: {name} must be a number (got {text.strip()!r})") from None
    if not math.isfinite(number):
        raise ConfigError(f"{option}: {name} must be finite")
    return number
