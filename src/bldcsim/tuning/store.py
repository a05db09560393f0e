"""The durable state of a batch run: its options and one small JSON file per finished case.

Layout of the output folder::

    run.json              what the run is (its command and every option that decides its cases)
                          and how many times it has been started
    records/<name>.json   one per finished case, written atomically the moment it completes

Every file goes through :mod:`bldcsim.files`, so a crash (Ctrl-C, ``kill -9``, power loss)
leaves each file either absent or complete. Tables are rebuilt from the records, so after an
interruption a run opened again with ``resume=True`` sees everything that was finished and
needs to compute only the rest.
"""

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bldcsim.config import ConfigError
from bldcsim.files import json_safe, write_text_atomic

RUN_FILE = "run.json"
RECORDS_FOLDER = "records"


@dataclass(frozen=True)
class RecordStore:
    """Records of one run folder.

    Attributes
    ----------
    folder : Path
        The run's output folder.
    session : int
        How many times the run had been started before this one (0 for a new run); stored in
        each record written now, so a resumed run's own work can be told from what it read back.
    """

    folder: Path
    session: int

    @classmethod
    def open(cls, folder: Path, spec: Mapping[str, Any], resume: bool) -> "RecordStore":
        """Start a run in ``folder``, or continue the one saved there.

        Parameters
        ----------
        folder : Path
            Output folder. A new run needs it absent or empty.
        spec : mapping
            JSON-able description of the run: everything that decides which cases it computes.
        resume : bool
            Continue the run saved in ``folder``, which must have been started with the same
            ``spec``; an absent or empty folder starts a new run.

        Raises
        ------
        ConfigError
            ``--out`` if the folder holds files and ``resume`` is false; ``--resume`` if it holds
            no run or one with other options.
        """
        spec = json.loads(json.dumps(spec))
        occupied = folder.exists() and (not folder.is_dir() or any(folder.iterdir()))
        if occupied and not resume:
            raise ConfigError(f"--out: '{folder}' already exists and is not empty "
                              "(--resume continues the run saved there)")
        session = 0
        if occupied:
            session = _saved_sessions(folder, spec)
            for leftover in [*folder.glob(".*.tmp"), *folder.glob(f"{RECORDS_FOLDER}/.*.tmp")]:
                leftover.unlink()
        (folder / RECORDS_FOLDER).mkdir(parents=True, exist_ok=True)
        run = {"spec": spec, "sessions": session + 1}
        write_text_atomic(folder / RUN_FILE, json.dumps(run, indent=1) + "\n")
        return cls(folder, session)

    def records(self) -> dict[str, dict[str, Any]]:
        """Every saved record by name; missing values (NaN when saved) read back as None."""
        return {path.stem: json.loads(path.read_text(encoding="utf-8"))
                for path in sorted((self.folder / RECORDS_FOLDER).glob("*.json"))}

    def save(self, name: str, record: Mapping[str, Any]) -> None:
        """Write ``records/<name>.json`` atomically; NaN and infinities are stored as null."""
        text = json.dumps(json_safe(dict(record)), indent=1, sort_keys=True, allow_nan=False)
        write_text_atomic(self.folder / RECORDS_FOLDER / f"{name}.json", text + "\n")


def _saved_sessions(folder: Path, spec: dict[str, Any]) -> int:
    """Sessions of the run saved in ``folder``, which must have been started with ``spec``."""
    try:
        saved = json.loads((folder / RUN_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"--resume: '{folder}' holds no bldcsim batch run "
                          f"({RUN_FILE} is missing)") from None
    if saved["spec"] != spec:
        changed = sorted(key for key in spec.keys() | saved["spec"].keys()
                         if spec.get(key) != saved["spec"].get(key))
        raise ConfigError(f"--resume: the run in '{folder}' was started with other options "
                          f"(differing: {', '.join(changed)})")
    return int(saved["sessions"])
