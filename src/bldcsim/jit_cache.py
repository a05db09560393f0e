"""Keep numba's on-disk cache consistent with the source of the whole package.

numba invalidates a cached function only when its own file changes, not when a function it
calls (and inlined) changes in another file. The cache folder is therefore keyed by a digest of
every source file of the package that holds compiled code: any edit of one starts a fresh cache,
an unchanged set reuses it.
The base folder is ``NUMBA_CACHE_DIR`` if set, else ``~/.cache/bldcsim``.
"""

import hashlib
import os
from pathlib import Path

import numba


def source_digest(package_root: Path) -> str:
    """Short digest of the package's Python sources that use numba (paths and contents): those
    with compiled functions or the overloads that compose the controller's parts."""
    digest = hashlib.sha256()
    for path in sorted(package_root.rglob("*.py")):
        source = path.read_bytes()
        if b"njit" not in source and b"overload" not in source:
            continue
        digest.update(path.relative_to(package_root).as_posix().encode())
        digest.update(source)
    return digest.hexdigest()[:16]


def configure_cache() -> Path:
    """Point numba's cache at a folder keyed by the current source; return that folder."""
    base = Path(os.environ.get("NUMBA_CACHE_DIR") or Path.home() / ".cache" / "bldcsim")
    folder = base / f"bldcsim-{source_digest(Path(__file__).parent)}"
    numba.config.CACHE_DIR = str(folder)
    return folder
