"""Every use bldcsim makes of numba beyond its documented interface, in one module.

numba changes its internals between versions; what bldcsim relies on is here, checked by
``tests/test_numba_internals.py`` against the numba versions in :data:`CHECKED_NUMBA`:

- :func:`bound`: a compiled function's entry point for fixed argument types, so that numba
  does not type the arguments at every call. The dispatcher types every argument at each call,
  and for the loop's nested parameter records that costs several times the call itself (75 µs
  against 9 µs for a control period of the paper's drive): too much for an environment that
  steps one control period at a time.
- :func:`loop_variant`: one function compiled under another name (its own entry in the disk
  cache) and with or without numba's reference counting of arrays.
- :func:`save_only`: a compiled function that saves to the disk cache only the
  specialisations a test accepts (it still loads any the cache holds).
- :func:`load_cached`: a function's specialisation for given argument types taken from the
  disk cache if it is there, and nothing compiled if it is not (what ``Dispatcher.compile``
  does on a cache hit), so that a caller can tell what would have to be compiled.
"""

import types
from collections.abc import Callable
from typing import Any

from numba import njit, typeof
from numba.core.compiler_lock import global_compiler_lock
from numba.core.dispatcher import Dispatcher
from numba.core.typing.typeof import Purpose

CHECKED_NUMBA = ((0, 68), (0, 68))
"""The oldest and the newest numba minor versions these internals were checked on."""


def bound(function: Any, *example_args: Any) -> Callable[..., Any]:
    """``function`` compiled for the types of ``example_args`` (compiling it if need be), to be
    called with arguments of those same types; run uncompiled (``NUMBA_DISABLE_JIT=1``), the
    function itself."""
    if not isinstance(function, Dispatcher):
        return function
    return function.compile(tuple(typeof(arg, Purpose.argument) for arg in example_args))


def loop_variant(function: Callable[..., Any], name: str, reference_counting: bool,
                 **options: Any) -> Dispatcher:
    """``function`` compiled as ``name`` (cached on disk under that name), with or without
    numba's reference counting (``_nrt``): without it the function may create no array, and
    saves two atomic operations for each array it takes from a record or hands on."""
    clone = types.FunctionType(function.__code__, function.__globals__, name)
    clone.__qualname__ = name
    return njit(cache=True, _nrt=reference_counting, **options)(clone)


def is_compiled(value: Any) -> bool:
    """Whether ``value`` is a numba-compiled function (a dispatcher)."""
    return isinstance(value, Dispatcher)


def save_only(dispatcher: Dispatcher, keep: Callable[[tuple], bool]) -> None:
    """From now on, ``dispatcher`` saves a specialisation it compiles to the disk cache only if
    ``keep(signature)`` (the tuple of the arguments' numba types); loading is unchanged. What
    ``Dispatcher.compile`` calls after compiling is its cache's ``save_overload``."""
    cache = dispatcher._cache
    save = cache.save_overload

    def save_kept(signature, compiled) -> None:
        if keep(tuple(getattr(signature, "args", signature))):
            save(signature, compiled)
    cache.save_overload = save_kept


def load_cached(function: Any, *example_args: Any) -> bool:
    """Whether ``function`` is compiled for the types of ``example_args``, in this process or
    in the disk cache; one the cache holds is loaded (the next :func:`bound` takes it), one it
    does not is not compiled. Run uncompiled (``NUMBA_DISABLE_JIT=1``): True."""
    if not isinstance(function, Dispatcher):
        return True
    signature = tuple(typeof(arg, Purpose.argument) for arg in example_args)
    with global_compiler_lock:
        if function.overloads.get(signature) is not None:
            return True
        loaded = function._cache.load_overload(signature, function.targetctx)
        if loaded is None:
            return False
        function._cache_hits[signature] += 1
        if not loaded.objectmode:
            function.targetctx.insert_user_function(loaded.entry_point, loaded.fndesc,
                                                    [loaded.library])
        function.add_overload(loaded)
    return True
