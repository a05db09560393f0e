"""What bldcsim relies on beyond numba's documented interface (bldcsim.numba_internals), on the
numba versions it was checked on."""

import importlib.util
import sys

import numba
import numpy as np
import pytest
from numba import njit

from bldcsim.numba_internals import (
    CHECKED_NUMBA,
    bound,
    is_compiled,
    load_cached,
    loop_variant,
    save_only,
)


def test_the_installed_numba_is_one_the_internals_were_checked_on():
    version = tuple(int(part) for part in numba.__version__.split(".")[:2])
    oldest, newest = CHECKED_NUMBA
    assert oldest <= version <= newest, (
        f"numba {numba.__version__}: check bldcsim.numba_internals against it (each function "
        f"here), then widen CHECKED_NUMBA")


@njit
def _scaled_sum(values, scale):
    return scale * values.sum()


def test_bound_gives_the_entry_point_for_the_examples_types():
    values = np.arange(5.0)
    entry = bound(_scaled_sum, values, 2.0)
    assert entry(values, 3.0) == _scaled_sum(values, 3.0) == 30.0
    assert len(_scaled_sum.signatures) == 1  # typed once, for those types
    assert not is_compiled(entry) and is_compiled(_scaled_sum)


def _makes_an_array(n):
    return np.zeros(n).sum() + n


def test_a_loop_variant_is_compiled_under_its_name_with_or_without_reference_counting():
    counting = loop_variant(_makes_an_array, "_makes_an_array_counting", True)
    assert counting.py_func.__qualname__ == "_makes_an_array_counting"
    assert counting(3) == 3.0
    lean = loop_variant(_makes_an_array, "_makes_an_array_lean", False)
    with pytest.raises(numba.core.errors.TypingError, match="Only accept returning of array "
                       "passed into the function"):
        lean(3)  # without reference counting no array may be created


def _module_with_cached_functions(tmp_path, cache):
    source = tmp_path / "cached_module.py"
    source.write_text("from numba import njit\n\n\n@njit(cache=True)\ndef kept(x):\n"
                      "    return x + 1.0\n\n\n@njit(cache=True)\ndef not_kept(x):\n"
                      "    return x + 2.0\n")
    before = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(cache)
    try:
        spec = importlib.util.spec_from_file_location("cached_module", source)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        numba.config.CACHE_DIR = before
        sys.modules.pop("cached_module", None)
    return module


def test_a_function_that_saves_only_some_types_writes_only_those(tmp_path):
    cache = tmp_path / "cache"
    module = _module_with_cached_functions(tmp_path, cache)
    save_only(module.not_kept, lambda signature: signature != (numba.float64,))
    assert module.kept(1.0) == 2.0 and module.not_kept(1.0) == 3.0  # float64: not saved
    written = {path.name.split(".")[1].split("-")[0] for path in cache.rglob("*.nbi")}
    assert written == {"kept"}
    assert module.not_kept(np.int64(1)) == 3.0  # int64: saved
    again = _module_with_cached_functions(tmp_path, cache)
    assert again.not_kept(np.int64(2)) == 4.0 and again.not_kept(2.0) == 4.0
    assert list(again.not_kept.stats.cache_hits.values()) == [1]  # the int64 one
    assert list(again.not_kept.stats.cache_misses.values()) == [1]  # the float64 one


def test_load_cached_takes_what_the_disk_cache_holds_and_compiles_nothing(tmp_path):
    cache = tmp_path / "cache"
    first = _module_with_cached_functions(tmp_path, cache)
    assert not load_cached(first.kept, 1.0)  # nothing cached yet, and nothing compiled
    assert first.kept.signatures == [] and not list(cache.rglob("*.nbi"))
    assert first.kept(1.0) == 2.0  # compiled and saved
    assert load_cached(first.kept, 5.0)  # (in this process already)
    # A fresh definition, as another process has: loaded from the cache, not compiled.
    again = _module_with_cached_functions(tmp_path, cache)
    assert load_cached(again.kept, 1.0)
    assert again.kept.stats.cache_hits and not again.kept.stats.cache_misses
    assert len(again.kept.signatures) == 1 and again.kept(2.0) == 3.0
    assert not load_cached(again.kept, np.int32(1))  # other types: not in the cache
    assert len(again.kept.signatures) == 1
