"""A stand-in for compiling a case ahead of its run: it notes which process took which case,
and waits until every case has been taken (so that cases taken one after the other by one
process fail it). ``tests/test_compile_ahead.py``'s worker processes import it by name."""

import os
import time
from pathlib import Path

from bldcsim.config import Settings

CASES = 2
WAIT_S = 120.0


def note_process(settings: Settings) -> float:
    folder = Path(os.environ["COMPILE_STUB_FOLDER"])
    (folder / f"{settings.control.speed_controller}.pid").write_text(str(os.getpid()))
    started = time.monotonic()
    while len(list(folder.glob("*.pid"))) < CASES:
        if time.monotonic() - started > WAIT_S:
            raise TimeoutError("the other case was not taken meanwhile")
        time.sleep(0.05)
    return time.monotonic() - started
