"""The first run of several cases: their loops compiled side by side, one process each.

A run compiles its loop the first time its combination of parts runs (a minute or two each,
in one process one after the other). :func:`compile_ahead` finds the cases whose loops the disk
cache does not hold and, where there are two or more and the cores for them, compiles them
each in a process of its own into the cache, from which the cases' runs then load them.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

from bldcsim.config import ConfigError, Settings
from bldcsim.control.parts import controller_parts
from bldcsim.simulation import compile_run, needs_compiling
from bldcsim.tuning.execution import available_cores, error_reason, open_executor

LOG = logging.getLogger("bldcsim")


def compile_ahead(cases: Sequence[Settings], cores: int | None = None,
                  compile_one: Callable[[Settings], float] = compile_run) -> int:
    """Compile the loops of ``cases`` that the disk cache lacks in parallel processes (at most
    ``cores``, default the cores this process may use), if there are two or more; return how
    many were compiled so. A case whose settings a part's design rules refuse is left to its
    run, which reports it; so is every case if compiling ahead fails (a notice says why).
    ``compile_one`` is what each process does with its case (a module-level function: the
    processes are spawned)."""
    missing = []
    for settings in cases:
        try:
            if needs_compiling(settings):
                missing.append(settings)
        except ConfigError:
            continue
    workers = min(len(missing), cores or available_cores())
    if len(missing) < 2 or workers < 2:
        return 0
    combinations = ", ".join(" + ".join(controller_parts(s).values()) for s in missing)
    LOG.info("compiling %d drives in %d processes (%s): the first run of these combinations "
             "of parts, typically one to a few minutes; later runs load them from the cache",
             len(missing), workers, combinations)
    try:
        with open_executor(workers) as executor:
            for _ in executor.run(compile_one, missing):
                pass
    except Exception as error:  # (ahead of time only: each run compiles what is missing)
        LOG.info("compiling ahead stopped (%s); each case compiles in its run", error_reason(error))
        return 0
    return len(missing)
