"""A C controller's shared library: compiled from its source with the system C compiler, cached
by content, loaded with cffi and checked against the interface bldcsim ships
(``bldcsim/include/bldcsim_controller.h``).

The compiled library lives in ``<cache>/c/<digest>/``, where ``<cache>`` is ``NUMBA_CACHE_DIR``
if set, else ``~/.cache/bldcsim``, and the digest covers the source, the header, the compiler
and its flags: an unchanged controller is compiled once, an edited one again. A library is
written under a temporary name and renamed into place, so a run interrupted while compiling
leaves no half-written library behind.
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from bldcsim.config import ConfigError
from bldcsim.jit_cache import cache_base

INCLUDE_DIR = Path(__file__).resolve().parent.parent / "include"
"""The folder of ``bldcsim_controller.h``, for a controller's own build (``-I``)."""
HEADER = INCLUDE_DIR / "bldcsim_controller.h"
ABI_VERSION = 2
"""The version of the header's structures this bldcsim calls (``BLDCSIM_CONTROLLER_ABI``)."""
COMMON_ENTRY_POINTS = ("bldcsim_abi_version", "bldcsim_state_size", "bldcsim_init")
SPEED_LAW_ENTRY_POINTS = COMMON_ENTRY_POINTS + ("bldcsim_speed_law_reset",
                                                "bldcsim_speed_law_step")
"""What a C speed law defines."""
COMMUTATION_ENTRY_POINTS = COMMON_ENTRY_POINTS + ("bldcsim_commutation_step",)
"""What a C commutation stage defines."""
SPEED_LAW_SETTLING_TIME = "bldcsim_speed_law_settling_time"
"""A C speed law's optional entry point: its settling time for the verdict."""
COMPILE_TIMEOUT_S = 120.0


@dataclass(frozen=True)
class Library:
    """A loaded controller library.

    Attributes
    ----------
    path : Path
        The shared library.
    ffi : cffi.FFI
        The interface's declarations.
    lib : Any
        The library opened through ``ffi`` (``lib.bldcsim_init`` …).
    """

    path: Path
    ffi: Any
    lib: Any

    def address(self, name: str) -> int:
        """The address of the entry point ``name``, for a call from compiled code; 0 if the
        library does not define it."""
        if not _defines(self.lib, name):
            return 0
        return int(self.ffi.cast("uintptr_t", getattr(self.lib, name)))


def _declarations() -> str:
    """The header's declarations, between its ``BEGIN`` and ``END DECLARATIONS`` marks."""
    text = HEADER.read_text()
    found = re.search(r"BEGIN DECLARATIONS[^\n]*\n(.*)/\* END DECLARATIONS", text, re.S)
    if found is None:  # pragma: no cover - the shipped header has them
        raise RuntimeError(f"{HEADER} lacks its declaration marks")
    return found.group(1)


@cache
def interface() -> Any:
    """The header's declarations as a ``cffi.FFI``.

    Raises
    ------
    ConfigError
        If cffi is not installed.
    """
    try:
        import cffi
    except ImportError as error:
        raise ConfigError("control.c: a controller part in C needs cffi (pip install "
                          "'bldcsim[c]')") from error
    ffi = cffi.FFI()
    ffi.cdef(_declarations())
    return ffi


def cache_root() -> Path:
    """Where compiled controllers are kept."""
    return cache_base() / "c"


def compiler_command(compiler: str | None) -> list[str]:
    """The C compiler to call: ``compiler`` as given (it may carry flags), else ``$CC``, else
    ``cc``.

    Raises
    ------
    ConfigError
        If it is not on the ``PATH``.
    """
    words = shlex.split(compiler or os.environ.get("CC") or "cc")
    if not words or shutil.which(words[0]) is None:
        name = words[0] if words else ""
        raise ConfigError(f"control.c.compiler: no C compiler {name!r} found (install one, "
                          "e.g. gcc, or name it in control.c.compiler or CC)")
    return words


def first_error_line(output: str) -> str:
    """The compiler's first line that reports an error (else its first non-empty line)."""
    lines = [line.strip() for line in output.splitlines() if line.strip()]
    for line in lines:
        if re.search(r"\berror\b", line, re.I):
            return line
    return lines[0] if lines else "(the compiler printed nothing)"


def compile_source(source: Path, compiler: str | None, flags: list[str]) -> Path:
    """The shared library of the C file ``source``, compiled unless the cache holds it.

    Raises
    ------
    ConfigError
        If the source cannot be read, the compiler is missing, or the source does not compile
        (with the compiler's first error line).
    """
    try:
        text = source.read_bytes()
    except OSError as error:
        raise ConfigError(f"control.c.source: cannot read {source}: {error.strerror}") from None
    command = compiler_command(compiler)
    digest = hashlib.sha256()
    for part in (text, HEADER.read_bytes(), "\0".join(command + flags).encode()):
        digest.update(part)
        digest.update(b"\0")
    folder = cache_root() / digest.hexdigest()[:20]
    library = folder / f"{source.stem}.so"
    if library.exists():
        return library
    folder.mkdir(parents=True, exist_ok=True)
    handle, partial = tempfile.mkstemp(dir=folder, prefix=f".{source.stem}-", suffix=".so")
    os.close(handle)
    try:
        done = subprocess.run(
            [*command, *flags, "-shared", "-fPIC", "-I", str(INCLUDE_DIR), "-o", partial,
             str(source), "-lm"], capture_output=True, text=True, timeout=COMPILE_TIMEOUT_S)
        if done.returncode != 0:
            raise ConfigError(f"control.c.source: {source} does not compile: "
                              f"{first_error_line(done.stderr + done.stdout)}")
        os.replace(partial, library)
    except subprocess.TimeoutExpired:
        raise ConfigError(f"control.c.source: compiling {source} took more than "
                          f"{COMPILE_TIMEOUT_S:.0f} s") from None
    finally:
        if os.path.exists(partial):
            os.unlink(partial)
    return library


def load(path: Path, setting: str, entry_points: tuple[str, ...], what: str) -> Library:
    """Open the shared library ``path`` and check it against the interface, for the part
    ``what`` (``"speed law"`` …).

    Raises
    ------
    ConfigError
        Naming ``setting``, if it cannot be opened, lacks one of ``entry_points``, or was
        built for another version of the interface.
    """
    ffi = interface()
    try:
        lib = ffi.dlopen(str(path))
    except OSError as error:
        reason = str(error).splitlines()[0] if str(error) else "cannot be opened"
        raise ConfigError(f"{setting}: {path} is not a loadable shared library ({reason})") \
            from None
    missing = [name for name in entry_points if not _defines(lib, name)]
    if "bldcsim_abi_version" in missing:
        raise ConfigError(f"{setting}: {path} has no bldcsim_abi_version: it was not built "
                          "against bldcsim_controller.h (put BLDCSIM_EXPORT_ABI in its source)")
    version = int(lib.bldcsim_abi_version())
    if version != ABI_VERSION:
        raise ConfigError(f"{setting}: {path} was built for controller ABI {version}; this "
                          f"bldcsim calls ABI {ABI_VERSION} (rebuild it against "
                          f"{HEADER.name})")
    if missing:
        raise ConfigError(f"{setting}: {path} lacks {', '.join(missing)} (a C {what} "
                          f"defines {', '.join(entry_points)})")
    return Library(path, ffi, lib)


def _defines(lib: Any, name: str) -> bool:
    try:
        getattr(lib, name)
    except AttributeError:
        return False
    return True
