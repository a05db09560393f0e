"""Keep numba's on-disk cache consistent with the source of the whole package.

numba invalidates a cached function only when its own file changes, not when a function it
calls (and inlined) changes in another file. The cache folder is therefore keyed by a digest of
every source file of the package that holds compiled code: any edit of one starts a fresh cache,
an unchanged set reuses it.
The base folder is ``NUMBA_CACHE_DIR`` if set, else ``~/.cache/bldcsim``.

A process that runs a controller part from outside the package stops using the disk cache
(:func:`stop_disk_cache`): every compiled function the part's record type passes through would
save its specialisation there, keyed by that type, and a later process that cannot import the
part's module could then not read the cache's index at all.
"""

import hashlib
import os
import sys
import warnings
from pathlib import Path

import numba
from numba.core.caching import NullCache
from numba.core.dispatcher import Dispatcher
from numba.core.errors import NumbaIRAssumptionWarning


def source_digest(package_root: Path) -> str:
    """Short digest of the package's Python sources that use numba (paths and contents): those
    with compiled functions, the overloads that compose the controller's parts, or intrinsics
    (the calls into C)."""
    digest = hashlib.sha256()
    for path in sorted(package_root.rglob("*.py")):
        source = path.read_bytes()
        if not any(word in source for word in (b"njit", b"overload", b"intrinsic")):
            continue
        digest.update(path.relative_to(package_root).as_posix().encode())
        digest.update(source)
    return digest.hexdigest()[:16]


def quiet_inlining_check() -> None:
    """Hide numba's pedantic SSA check that fires on the parts' nested ``inline="always"``
    functions ("variable ... is not in scope"): an internal consistency warning of numba's
    inliner, not a fault of the compiled code (the recorded runs are bit-identical to those of
    the same functions called without inlining)."""
    warnings.filterwarnings("ignore", message=r"variable '.*' is not in scope",
                            category=NumbaIRAssumptionWarning)


def configure_cache() -> Path:
    """Point numba's cache at a folder keyed by the current source; return that folder."""
    base = Path(os.environ.get("NUMBA_CACHE_DIR") or Path.home() / ".cache" / "bldcsim")
    folder = base / f"bldcsim-{source_digest(Path(__file__).parent)}"
    numba.config.CACHE_DIR = str(folder)
    return folder


def stop_disk_cache() -> None:
    """From now on, compile bldcsim's functions in this process without reading or writing the
    disk cache (what is compiled already stays usable)."""
    for name, module in list(sys.modules.items()):
        if name == "bldcsim" or name.startswith("bldcsim."):
            for value in vars(module).values():
                if isinstance(value, Dispatcher):
                    value._cache = NullCache()  # what Dispatcher.__init__ sets without caching
