"""The cases of a robustness study: the plant drawn within its tolerances, the controller's model
held at the nominal motor, each draw run in each direction.

The controller's model (``[control.motor]``) defaults to the plant's ``[motor]``, so varying
``motor.*`` alone would move both. Every ``control.motor`` field the scenario (or ``--set``)
leaves unset is therefore pinned to the scenario's nominal ``[motor]`` value first: the plant
moves, the controller's model does not.

A reverse case is the forward one mirrored: the speed reference and, unless the load is a fan
(which opposes motion either way), the load torque with their signs flipped, so that the load
brakes in both directions.
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from bldcsim import loads
from bldcsim.config import ConfigError, ControllerMotorSettings, Settings
from bldcsim.tuning.cases import Case
from bldcsim.tuning.values import setting_value

DIRECTIONS = {"forward": 1.0, "reverse": -1.0}
"""Each direction and the sign it gives the reference and the load."""

REFERENCE_KEYS = ("reference.speed_rpm", "reference.initial_speed_rpm",
                  "reference.table_speed_rpm")
LOAD_KEYS = ("load.torque", "load.initial_torque", "load.table_torque")


@dataclass(frozen=True)
class StudyCase:
    """Case ``draw`` of the draws, run in ``direction``; ``values`` are its settings."""

    draw: int
    direction: str
    values: Case


def parse_directions(text: str) -> list[str]:
    """``--directions forward,reverse`` as a list of distinct direction names.

    Raises
    ------
    ConfigError
        Naming ``--directions``: an unknown or repeated name, or none.
    """
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in DIRECTIONS]
    if not names or unknown or len(set(names)) != len(names):
        raise ConfigError(f"--directions {text!r}: expected distinct names among "
                          f"{', '.join(DIRECTIONS)} (comma-separated)")
    return names


def controller_pins(settings: Settings) -> dict[str, object]:
    """``control.motor.<field>`` overrides holding every unset field of the controller's model
    at the scenario's nominal ``[motor]`` value."""
    return {f"control.motor.{name}": getattr(settings.motor, name)
            for name in ControllerMotorSettings.model_fields
            if getattr(settings.control.motor, name) is None}


def study_cases(settings: Settings, draws: Sequence[Mapping[str, float]],
                directions: Sequence[str]) -> list[StudyCase]:
    """Every draw in every direction, draw by draw."""
    return [StudyCase(k, direction, {**values, **_signed(settings, values, direction)})
            for k, values in enumerate(draws) for direction in directions]


def _signed(settings: Settings, values: Mapping[str, float], direction: str) -> Case:
    """The reference (and an active load) of a case in ``direction``."""
    sign = DIRECTIONS[direction]
    keys = REFERENCE_KEYS + (() if loads.find(settings.load.kind).opposes_motion else LOAD_KEYS)
    signed: Case = {}
    for key in keys:
        value = values.get(key, setting_value(settings, key))
        signed[key] = [sign * v for v in value] if isinstance(value, list) else sign * value
    return signed
