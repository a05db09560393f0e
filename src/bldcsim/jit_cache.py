"""Keep numba's on-disk cache consistent with the source of the whole package.

numba invalidates a cached function only when its own file changes, not when a function it
calls (and inlined) changes in another file. The cache folder is therefore keyed by a digest of
every source file of the package that holds compiled code: any edit of one starts a fresh cache,
an unchanged set reuses it.
The base folder is ``NUMBA_CACHE_DIR`` if set, else ``~/.cache/bldcsim``. ``import bldcsim``
points numba at that folder only while it defines its own compiled functions
(:func:`import_compiled_modules`), which keep it; numba's setting for the rest of the process is
left as it was.

bldcsim's compiled functions save to the disk cache only the specialisations whose argument
types are bldcsim's own (:func:`keep_foreign_types_off_disk`): one compiled for a controller
part from outside the package is keyed by that part's record type, and a later process that
cannot import the part's module could not read the cache's index at all. Those are compiled
in each process that runs them; everything else still loads from the cache.
"""

import contextlib
import hashlib
import importlib
import logging
import os
import sys
import threading
import warnings
from collections.abc import Iterator
from pathlib import Path

import numba
from numba.core.errors import NumbaIRAssumptionWarning

from bldcsim.inlining import INLINE
from bldcsim.numba_internals import is_compiled, save_only

PACKAGE_ROOT = Path(__file__).resolve().parent
_COMPILED_WORDS = (b"njit", b"overload", b"intrinsic")


def source_digest(package_root: Path) -> str:
    """Short digest of the package's Python sources that use numba (paths and contents): those
    with compiled functions, the overloads that compose the controller's parts, or intrinsics
    (the calls into C)."""
    digest = hashlib.sha256()
    for path in sorted(package_root.rglob("*.py")):
        source = path.read_bytes()
        if not any(word in source for word in _COMPILED_WORDS):
            continue
        digest.update(path.relative_to(package_root).as_posix().encode())
        digest.update(source)
    return digest.hexdigest()[:16]


INLINING_CHECK = r".*variable '.*' is not in scope"
"""The text of numba's pedantic SSA check that fires on the parts' nested ``inline="always"``
functions: an internal consistency warning of numba's inliner, not a fault of the compiled code
(the recorded runs are bit-identical to those of the same functions called without inlining).
It may open with terminal colour codes."""


LOG = logging.getLogger("bldcsim")
COMPILE_NOTICE_AFTER_S = 3.0
"""How long a compiled function's preparation may take before it is said to be compiling (a
combination the disk cache holds loads in about a second)."""


@contextlib.contextmanager
def compile_notice(what: str, after_s: float = COMPILE_NOTICE_AFTER_S) -> Iterator[None]:
    """Log (``bldcsim`` logger, INFO) that ``what`` is being compiled if the block lasts longer
    than ``after_s``: the first run of a combination of parts, which is then cached."""
    timer = threading.Timer(after_s, LOG.info, args=(
        f"compiling {what}: the first run of this combination of parts, typically one to a "
        "few minutes; later runs load it from the cache",))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


@contextlib.contextmanager
def quiet_inlining() -> Iterator[None]:
    """Within the block, hide :data:`INLINING_CHECK` (the filters outside it are left as they
    were)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=INLINING_CHECK,
                                category=NumbaIRAssumptionWarning)
        yield


def cache_base() -> Path:
    """Where bldcsim keeps what it compiles: ``NUMBA_CACHE_DIR`` if set, else
    ``~/.cache/bldcsim``."""
    return Path(os.environ.get("NUMBA_CACHE_DIR") or Path.home() / ".cache" / "bldcsim")


def cache_folder() -> Path:
    """The folder of bldcsim's compiled functions: under ``NUMBA_CACHE_DIR`` if set, else
    ``~/.cache/bldcsim``, keyed by the current source (:func:`source_digest`) and, for code
    compiled without inlining, by that (:mod:`bldcsim.inlining`)."""
    mode = "" if INLINE == "always" else f"-inline-{INLINE}"
    return cache_base() / f"bldcsim-{source_digest(PACKAGE_ROOT)}{mode}"


_IN_USE: Path | None = None


def folder_in_use() -> Path:
    """The cache folder bldcsim's compiled functions were defined with
    (:func:`import_compiled_modules`, run by ``import bldcsim``)."""
    return _IN_USE if _IN_USE is not None else cache_folder()


def compiled_modules() -> list[str]:
    """The names of the package's modules whose source holds compiled code (those
    :func:`source_digest` covers)."""
    names = []
    for path in sorted(PACKAGE_ROOT.rglob("*.py")):
        source = path.read_bytes()
        if any(word in source for word in _COMPILED_WORDS) and path.name != "jit_cache.py":
            parts = path.relative_to(PACKAGE_ROOT.parent).with_suffix("").parts
            names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def import_compiled_modules() -> Path:
    """Import every module of :func:`compiled_modules` with numba's cache folder pointed at
    :func:`cache_folder`, then put numba's setting back; return the folder.

    numba fixes where a function's cache lives when the function is defined, so bldcsim's
    compiled functions keep their folder while the rest of the process keeps its own.
    """
    global _IN_USE
    folder = _IN_USE = cache_folder()
    before = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(folder)
    try:
        for name in compiled_modules():
            importlib.import_module(name)
    finally:
        numba.config.CACHE_DIR = before
    keep_foreign_types_off_disk()
    return folder


def keep_foreign_types_off_disk() -> None:
    """Make each of bldcsim's compiled functions save to the disk cache only the
    specialisations whose argument types are bldcsim's own or numba's (no record type from
    another module, at any depth: :func:`own_types_only`)."""
    for name, module in list(sys.modules.items()):
        if name == "bldcsim" or name.startswith("bldcsim."):
            for value in vars(module).values():
                if is_compiled(value):
                    save_only(value, own_types_only)


def own_types_only(signature: tuple) -> bool:
    """Whether no numba type in ``signature`` (nested in tuples and records too) is a record
    of a class from outside bldcsim."""
    pending = list(signature)
    while pending:
        numba_type = pending.pop()
        record = getattr(numba_type, "instance_class", None)
        if record is not None and not record.__module__.startswith("bldcsim."):
            return False
        inner = getattr(numba_type, "types", None)
        if isinstance(inner, tuple):
            pending.extend(inner)
    return True
