"""``export_fmu``: write a scenario's drive, or its plant alone, as an FMI 2 co-simulation FMU.

The FMU is built with pythonfmu: its resources hold the scenario (``scenario.toml``, every
setting resolved, so that the FMU no longer needs the scenario's file), a two-line model script
that subclasses :class:`bldcsim.fmu.drive_slave.DriveSlave` or
:class:`bldcsim.fmu.plant_slave.PlantSlave`, and pythonfmu's own Python files. The model runs
in the Python that loads the FMU, which must have bldcsim installed (with numba's cache
writable: the first run of a drive compiles it).

The FMU is built into a temporary file beside ``out`` and renamed onto it: a failed export
leaves no file behind, and an existing ``out`` is replaced only by a complete FMU.
"""

from __future__ import annotations

import importlib.metadata
import os
import sys
import tempfile
from pathlib import Path

from bldcsim import loads
from bldcsim.build import check_buildable
from bldcsim.config import ConfigError, Settings
from bldcsim.scenarios import settings_to_toml

SCENARIO_RESOURCE = "scenario.toml"
"""The file in the FMU's resources that holds its scenario."""

MODELS = {
    "drive": ("BldcsimDrive", "bldcsim.fmu.drive_slave", "DriveSlave"),
    "gates": ("BldcsimPlant", "bldcsim.fmu.plant_slave", "PlantSlave"),
    "duties": ("BldcsimPlantDuty", "bldcsim.fmu.plant_slave", "DutyPlantSlave"),
}
"""By what the FMU is (the drive, or the plant driven by gate signals or leg duties): its model
name, and the module and class of its slave."""
PLANT_INPUTS = ("gates", "duties")
"""What drives a plant FMU's legs."""
CAPABILITIES = {"drive": {"canGetAndSetFMUstate": True}, "gates": {}, "duties": {}}
"""The FMI capabilities each slave has beyond pythonfmu's defaults (the drive saves and
restores its whole run: FMI ``getFMUstate`` / ``setFMUstate``)."""

SCRIPT = '''"""{model} FMU of the bldcsim scenario '{scenario}' (bldcsim {version}).

The model is bldcsim's own; it runs in the Python that loads the FMU, which needs bldcsim.
"""

from bldcsim.fmu.loader import hold_namespace
from {module} import {base}

hold_namespace(globals())  # pythonfmu's loader releases a reference to it: bldcsim.fmu.loader


class {model}({base}):
    """{model}: see {module}."""
'''


def export_fmu(settings: Settings, out: Path, plant_only: bool = False,
               plant_inputs: str = "gates") -> Path:
    """Write the drive of ``settings`` (or with ``plant_only`` its plant alone) as an FMU.

    Parameters
    ----------
    settings : Settings
        Validated settings; they travel inside the FMU.
    out : Path
        The FMU file to write (``.fmu``); an existing file is replaced.
    plant_only : bool
        The plant alone instead of the whole drive.
    plant_inputs : str
        What drives the plant's legs: ``"gates"`` (the six gate signals) or ``"duties"`` (three
        leg duties, each communication step a PWM period).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    ConfigError
        If the settings cannot make the FMU, ``out`` cannot be written, or pythonfmu is
        missing.
    """
    try:
        from pythonfmu import FmuBuilder
    except ImportError as error:
        raise ConfigError(f"bldcsim fmu needs pythonfmu, the fmu extra ({error}): "
                          'pip install "bldcsim[fmu]"') from None
    if plant_inputs not in PLANT_INPUTS:
        raise ConfigError(f"--plant-inputs {plant_inputs!r}: not one of "
                          f"{', '.join(PLANT_INPUTS)}")
    if plant_inputs != "gates" and not plant_only:
        raise ConfigError("--plant-inputs: a plant FMU's inputs; give --plant-only too")
    check_buildable(settings)
    if loads.find(settings.load.kind).locks_shaft:
        raise ConfigError("load.kind: 'locked' holds the shaft with a brake; an FMU with a "
                          "load torque input needs another kind")
    out = Path(out)
    partial = _partial_file(out)
    what = plant_inputs if plant_only else "drive"
    model, module, base = MODELS[what]
    try:
        with tempfile.TemporaryDirectory(prefix="bldcsim-fmu-") as folder:
            script = Path(folder) / f"{model.lower()}.py"
            script.write_text(SCRIPT.format(
                model=model, scenario=settings.name, module=module, base=base,
                version=importlib.metadata.version("bldcsim")), encoding="utf-8")
            scenario = Path(folder) / SCENARIO_RESOURCE
            scenario.write_text(settings_to_toml(settings), encoding="utf-8")
            try:
                FmuBuilder.build_FMU(script, dest=partial, project_files=[scenario],
                                     **CAPABILITIES[what])
            finally:  # pythonfmu leaves the script's folder on the path and its module loaded
                while folder in sys.path:
                    sys.path.remove(folder)
                sys.modules.pop(script.stem, None)
        os.chmod(partial, 0o666 & ~_umask())
        os.replace(partial, out)
    except OSError as error:
        raise ConfigError(f"--out {str(out)!r}: cannot write the FMU ({error.strerror or error})"
                          ) from None
    finally:
        partial.unlink(missing_ok=True)
    return out


def _partial_file(out: Path) -> Path:
    """A new empty file beside ``out`` to build the FMU in.

    Raises
    ------
    ConfigError
        If ``out`` is no ``.fmu`` file name, is a folder, or its folder cannot be written.
    """
    if out.suffix != ".fmu":
        raise ConfigError(f"--out {str(out)!r}: an FMU's file name ends in .fmu")
    if out.is_dir():
        raise ConfigError(f"--out {str(out)!r}: is a folder; give the FMU's file name")
    try:
        handle, name = tempfile.mkstemp(prefix=f".{out.stem}-", suffix=".part.fmu",
                                        dir=out.parent)
    except OSError as error:
        raise ConfigError(f"--out {str(out)!r}: cannot write there ({error.strerror})"
                          ) from None
    os.close(handle)
    return Path(name)


def _umask() -> int:
    """The process's file-creation mask."""
    mask = os.umask(0)
    os.umask(mask)
    return mask
