"""The variables of bldcsim's FMUs, with their units, declared to pythonfmu.

pythonfmu's variables carry no unit: :class:`UnitReal` adds the ``unit`` attribute to the
``Real`` element, and :func:`completed` puts the ``UnitDefinitions`` those units need into a
model description, in the place the FMI 2.0 schema gives them (before ``LogCategories``), and
lists the outputs among the ``InitialUnknowns`` (they are calculated at initialization).

The slaves take pythonfmu's names from here, so that a Python without pythonfmu is told which
extra it lacks.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple
from xml.etree.ElementTree import Element, SubElement

try:
    from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Integer, Real
    from pythonfmu.enums import Fmi2Status, Fmi2Variability
except ImportError as error:
    raise ImportError(f'bldcsim.fmu needs pythonfmu, the fmu extra ({error}): '
                      'pip install "bldcsim[fmu]"') from error

__all__ = ["DefaultExperiment", "Fmi2Causality", "Fmi2Slave", "Fmi2Status", "UnitReal",
           "Variable", "completed", "declare", "variable_table"]

UNITS: dict[str, dict[str, str]] = {
    "rpm": {"rad": "1", "s": "-1", "factor": repr(math.pi / 30.0)},
    "rad": {"rad": "1"},
    "A": {"A": "1"},
    "V": {"kg": "1", "m": "2", "s": "-3", "A": "-1"},
    "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "1": {},
}
"""The units the FMUs use, as FMI 2.0 ``BaseUnit`` exponents (SI; rpm as rad/s times π/30)."""


class Variable(NamedTuple):
    """One variable of an FMU: its name, unit (``""``: an integer code), meaning, and whether
    it changes only at communication points (an input's variability)."""

    name: str
    unit: str
    description: str
    discrete: bool = False


class UnitReal(Real):
    """A pythonfmu ``Real`` that declares its unit."""

    def __init__(self, name: str, unit: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self) -> Element:
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node


def declare(slave: Any, variables: tuple[Variable, ...], causality: Fmi2Causality) -> None:
    """Register ``variables`` on the pythonfmu slave ``slave`` with ``causality``: a Real for
    each one with a unit, an Integer for each code; each reads and writes the slave's
    attribute of its name."""
    for variable in variables:
        kwargs = {"causality": causality, "description": variable.description}
        if causality == Fmi2Causality.input:
            kwargs["variability"] = (Fmi2Variability.discrete if variable.discrete
                                     else Fmi2Variability.continuous)
        if variable.unit:
            slave.register_variable(UnitReal(variable.name, variable.unit, **kwargs))
        else:
            kwargs["variability"] = Fmi2Variability.discrete
            slave.register_variable(Integer(variable.name, **kwargs))


def completed(root: Element, variables: tuple[Variable, ...]) -> Element:
    """The model description ``root`` with the ``UnitDefinitions`` of ``variables``' units and
    its outputs listed as ``InitialUnknowns``."""
    used = sorted({variable.unit for variable in variables if variable.unit})
    definitions = Element("UnitDefinitions")
    for name in used:
        unit = SubElement(definitions, "Unit", {"name": name})
        SubElement(unit, "BaseUnit", UNITS[name])
    root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None:
        initial = SubElement(structure, "InitialUnknowns")
        for unknown in outputs:
            SubElement(initial, "Unknown", {"index": unknown.get("index")})
    return root


def variable_table(variables: tuple[Variable, ...]) -> str:
    """The variables as Markdown table rows (name, unit, meaning), for the documentation."""
    return "\n".join(f"| `{v.name}` | {v.unit or 'code'} | {v.description} |" for v in variables)
